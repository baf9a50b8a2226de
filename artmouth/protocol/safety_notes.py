"""What a protocol's safety fields switch off: none of it silently.

Each :class:`SafetyNote` becomes, at run start (t = 0), one event of the run: kind
``warning`` (printed as one ``warning: ...`` line, like ``safety.interlocks: false``) or,
for an explicit switch-off that is the run's normal setting, kind ``safety_setting``
(recorded only). Its fields: ``field`` (the user-facing name), ``value``, ``message``.
``artmouth protocol validate`` and ``--dry-run`` print the same warnings.

A value the protocol sets (one that differs from the schema's default: the defaults are
the house's, made for runs of a second or more, and a shorter run with them is a short
run, not a switched-off trip) defeats a trip when the trip can never fire during the run
(the run's duration T is the trajectory's total length, ``wait_until_settled`` counted
at its timeout):

- ``safety.stuck_sensor_s`` >= T: a reading frozen from the first sample is not yet
  judged stuck when the run ends;
- ``safety.track_time_s`` >= T: no run of bad tracking samples lasts that long;
- ``safety.track_error_pa`` >= ``safety.max_pressure_pa``: targets lie in
  [0, max_pressure_pa] and so does the mouth pressure (never below the atmosphere; above
  the limit the overpressure trip acts first), so |measured - target| never exceeds it;
- ``safety.trip_rate_pa_s`` >= Q_full / nu: the fastest rise the rig can produce, the valve's
  full-open flow at the highest supply it can see (``rig.supply.regulator.relief_bar``, else
  ``rig.supply.network_bar``) into the cavity's compliance nu = V / (n Patm), no outflow.

``safety.track_error_pa: off`` switches the regulation-lost monitor off: recorded with an
open-loop controller (it tracks no target), a warning with a feedback controller. An
open-loop controller with a tolerance there: a warning (the monitor is off all the same).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from artmouth.protocol.schema import TRACKING_OFF, SafetySection

if TYPE_CHECKING:
    from artmouth.protocol.plan import Plan


@dataclass(frozen=True)
class SafetyNote:
    """One safety field that switches a check off, or cannot make it trip."""

    field: str  #: user-facing name, e.g. safety.track_time_s
    value: Any
    message: str  #: one line, naming the field, the value and why
    warn: bool = True  #: a ``warning`` event and line; False: a ``safety_setting`` event only
    extra: dict[str, Any] = dataclasses.field(default_factory=dict)  #: further event fields

    @property
    def kind(self) -> str:
        return "warning" if self.warn else "safety_setting"

    def event_fields(self) -> dict[str, Any]:
        return {**self.extra, "field": self.field, "value": self.value, "message": self.message}


def tracking_tolerance_pa(plan: Plan) -> float | None:
    """The regulation-lost monitor's tolerance (Pa), or None when it is off (``off``, or an open loop)."""
    value = plan.protocol.safety.track_error_pa
    if value == TRACKING_OFF or plan.controller.open_loop:
        return None
    return float(value)


def fastest_rise_pa_s(plan: Plan) -> float:
    """Fastest rise of the mouth pressure the rig can produce (Pa/s): full opening at its highest supply."""
    rig = plan.rig
    return rig.max_flow_m3s(rig.supply_bound_bar) / rig.nu_m3_per_pa


def _given(sa: SafetySection, name: str) -> bool:
    """Whether the protocol gives ``name`` a value of its own (not the schema's default)."""
    return bool(getattr(sa, name) != type(sa).model_fields[name].default)


def safety_notes(plan: Plan) -> list[SafetyNote]:
    """The notes of a plan, in the order of the fields of the safety section."""
    sa = plan.protocol.safety
    total = plan.duration_s
    notes = []
    if not sa.interlocks:
        notes.append(SafetyNote(
            "safety.interlocks", False,
            "interlocks are off (safety.interlocks: false): no trip will close the valve; a run that exceeds "
            f"safety.max_pressure_pa = {sa.max_pressure_pa:g} Pa ends aborted", extra={"interlocks": False}))
    else:
        fastest = fastest_rise_pa_s(plan) if _given(sa, "trip_rate_pa_s") else None
        if fastest is not None and sa.trip_rate_pa_s >= fastest:
            notes.append(SafetyNote("safety.trip_rate_pa_s", sa.trip_rate_pa_s, (
                f"safety.trip_rate_pa_s = {sa.trip_rate_pa_s:g} Pa/s is not below the fastest rise the rig can "
                f"produce ({fastest:.4g} Pa/s: the valve fully open at {plan.rig.supply_bound_field} = "
                f"{plan.rig.supply_bound_bar:g} bar): the rate trip can never fire")))
        reach = _reach_note(plan)
        if reach is not None:
            notes.append(reach)
        if _given(sa, "stuck_sensor_s") and sa.stuck_sensor_s >= total:
            notes.append(SafetyNote("safety.stuck_sensor_s", sa.stuck_sensor_s, (
                f"safety.stuck_sensor_s = {sa.stuck_sensor_s:g} s is not shorter than the run ({total:g} s): the "
                "stuck-sensor trip can never fire")))
    tolerance = sa.track_error_pa
    if tolerance == TRACKING_OFF:
        open_loop = plan.controller.open_loop
        notes.append(SafetyNote("safety.track_error_pa", TRACKING_OFF, (
            "the regulation-lost monitor is off (safety.track_error_pa: off)" +
            (": open loop, no target is tracked" if open_loop else
             ": a stuck valve or a lost supply will not end the run")), warn=not open_loop))
    elif plan.controller.open_loop:
        notes.append(SafetyNote("safety.track_error_pa", tolerance, (
            f"safety.track_error_pa = {tolerance:g} Pa is never applied: the controller is open loop (no "
            "target is tracked), so the regulation-lost monitor is off; write safety.track_error_pa: off")))
    else:
        if (_given(sa, "track_error_pa") or _given(sa, "max_pressure_pa")) and float(tolerance) >= sa.max_pressure_pa:
            notes.append(SafetyNote("safety.track_error_pa", tolerance, (
                f"safety.track_error_pa = {tolerance:g} Pa is not below safety.max_pressure_pa = "
                f"{sa.max_pressure_pa:g} Pa, the largest tracking error the mouth can show: the regulation-lost "
                "monitor can never trip (write safety.track_error_pa: off to switch it off)")))
        if _given(sa, "track_time_s") and sa.track_time_s >= total:
            notes.append(SafetyNote("safety.track_time_s", sa.track_time_s, (
                f"safety.track_time_s = {sa.track_time_s:g} s is not shorter than the run ({total:g} s): the "
                "regulation-lost monitor can never trip")))
    return notes


def _reach_note(plan: Plan) -> SafetyNote | None:
    """A warning when the highest target lies above what the declared rig reaches under the flow-limit interlock."""
    from artmouth.plant.flow_cap import nominal_reach_pa

    if plan.controller.open_loop:
        return None
    declared = plan.nominal_rig or plan.rig
    reach = nominal_reach_pa(declared)
    highest = plan.pressure_range_pa[1]
    if reach is None or highest <= reach:
        return None
    return SafetyNote("safety.max_pressure_pa", plan.protocol.safety.max_pressure_pa, (
        f"the highest target, {highest:g} Pa, is above the {reach:.0f} Pa the declared rig reaches under the "
        f"flow-limit interlock at {declared.supply.p1_rel_bar:g} bar (it holds safety.max_pressure_pa = "
        f"{declared.safety.max_pressure_pa:g} Pa for the most adverse valve within the declared tolerances, "
        "docs/flow-limit-bound.md): expect regulation lost there; raise safety.max_pressure_pa"))


def safety_warnings(plan: Plan) -> list[str]:
    """The warning lines of :func:`safety_notes` (without the ``warning:`` prefix)."""
    return [n.message for n in safety_notes(plan) if n.warn]
