"""Every physical parameter of the simulated rig, with units and paper defaults.

The rig is the paper's fig. 1 and 3: compressed-air supply P1 -> proportional
servo-valve (Burkert 2832) driven by a 16-bit +/-10 V DAC and a 20 mA/V current
amplifier -> 30 cm^3 mouth cavity -> instrument (flow load) with a pressure
sensor read by a 16-bit ADC. The sections (one dataclass per part, their defaults
and the reasons for them) are in :mod:`artmouth.plant.sections`; this module gathers
them in :class:`RigParameters` with the quantities derived from them.

Parameters are plain frozen dataclasses. Override them from Python with
:meth:`RigParameters.with_overrides` (nested dicts, :mod:`artmouth.plant.overrides`) or from YAML with
:func:`load_rig_parameters`; every value is checked by :meth:`RigParameters.validate`
(:mod:`artmouth.plant.validation`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from artmouth.constants import PA_PER_BAR, PATM_PA, RHO_NORMAL, air_density
from artmouth.errors import InputFileError, ParameterError
from artmouth.plant.overrides import replace_section
from artmouth.plant.sections import (
    NETWORK_BAR,
    SUPPLY_BOUND_BAR,
    AmplifierParameters,
    CavityParameters,
    DacParameters,
    LoadParameters,
    LoopParameters,
    RegulatorParameters,
    SafetyParameters,
    SensorParameters,
    SupplyParameters,
    ValveParameters,
)
from artmouth.plant.validation import validate_rig
from artmouth.yamlio import load_yaml


@dataclass(frozen=True)
class RigParameters:
    """All parameters of the simulated rig."""

    supply: SupplyParameters = field(default_factory=SupplyParameters)
    dac: DacParameters = field(default_factory=DacParameters)
    amplifier: AmplifierParameters = field(default_factory=AmplifierParameters)
    valve: ValveParameters = field(default_factory=ValveParameters)
    cavity: CavityParameters = field(default_factory=CavityParameters)
    load: LoadParameters = field(default_factory=LoadParameters)
    sensor: SensorParameters = field(default_factory=SensorParameters)
    loop: LoopParameters = field(default_factory=LoopParameters)
    safety: SafetyParameters = field(default_factory=SafetyParameters)

    # ----------------------------------------------------------------- derived
    @property
    def rho(self) -> float:
        """Density of the air in the mouth and the jet (kg/m^3)."""
        return air_density(self.supply.temperature_k, PATM_PA)

    @property
    def nu_m3_per_pa(self) -> float:
        """Cavity compliance nu = V / (n Patm) (m^3/Pa); n = 1: isothermal, as the paper (eq. 11-13)."""
        return self.cavity.volume_m3 / (self.cavity.polytropic_index * PATM_PA)

    @property
    def load_alpha(self) -> float:
        """alpha of Ql = alpha sqrt(Pm) for the whole quasi-static load (m^3/s/Pa^0.5)."""
        area = self.load.leak_area_m2
        if self.load.kind == "recorder":
            area += self.load.recorder_area_m2
        return area * math.sqrt(2.0 / self.rho)

    @property
    def fail_safe_command_v(self) -> float:
        """The fail-safe command (V): the DAC's most negative code.

        Every end of a run (trip, abort, interrupt, exit) sends it. Through the
        amplifier it gives the minimum current, at which the valve is closed
        whatever the supply pressure; :meth:`validate` refuses a rig on which it
        is not (0 V would be 200 mA, above the opening current at high P1).
        """
        return -self.dac.range_v

    @property
    def trip_pressure_pa(self) -> float:
        """Reading above which the overpressure trip fires (Pa): ``safety.max_pressure_pa`` for the most
        adverse declared calibration, a sensor reading ``gain_tolerance`` low with the zero's residual."""
        se = self.sensor
        return self.safety.max_pressure_pa * (1.0 - se.gain_tolerance) - se.zero_residual_pa(
            self.loop.control_rate_hz)

    @property
    def fail_safe_current_ma(self) -> float:
        """Coil current of the fail-safe command (mA)."""
        a = self.amplifier
        return min(max(a.offset_ma + a.gain_ma_per_v * self.fail_safe_command_v, a.i_min_ma), a.i_max_ma)

    @property
    def highest_supply_bar(self) -> float:
        """Highest value of the nominal supply (bar, relative): P1 + fluctuation + 4 sigma drift.

        The flow-limit interlock's initial ceiling uses it; the rig's safety layer then
        recomputes the ceiling from the supply it reads. The bound of every supply the
        run can see is :attr:`supply_bound_bar`.
        """
        s = self.supply
        return s.p1_rel_bar + s.fluctuation_amplitude_bar + 4.0 * s.drift_rms_bar

    @property
    def supply_bound_bar(self) -> float:
        """Highest supply the run can see (bar, relative): the reducer's relief, else the network pressure."""
        s = self.supply
        return s.network_bar if s.regulator is None else s.regulator.relief_bar

    @property
    def supply_bound_field(self) -> str:
        """The user-facing field that sets :attr:`supply_bound_bar`."""
        return "rig.supply.network_bar" if self.supply.regulator is None else "rig.supply.regulator.relief_bar"

    def supply_interval_bar(self, steps: tuple[float, ...] = ()) -> tuple[float, float]:
        """Lowest and highest supply the run can see (bar, relative).

        Lowest: the nominal P1 less its fluctuation and 4 sigma of drift, the reducer's
        set point less its accuracy, and every injected supply step (never below 0).
        Highest: :attr:`supply_bound_bar`, or a step above it (which the plan refuses).
        """
        (lowest, _), (highest, _) = self._supply_ends(steps)
        return lowest, highest

    def _supply_ends(self, steps: tuple[float, ...] = (), step_field: str = "") -> tuple[tuple[float, str], ...]:
        """(lowest, field that sets it), (highest, field that sets it)."""
        s = self.supply
        low = [(s.p1_rel_bar, "rig.supply.p1_rel_bar")]
        if s.fluctuation_amplitude_bar > 0.0:
            low.append((s.p1_rel_bar - s.fluctuation_amplitude_bar, "rig.supply.fluctuation_amplitude_bar"))
        if s.drift_rms_bar > 0.0:
            low.append((s.p1_rel_bar - s.fluctuation_amplitude_bar - 4.0 * s.drift_rms_bar, "rig.supply.drift_rms_bar"))
        if s.regulator is not None:
            low.append((s.regulator.set_point_bar - s.regulator.accuracy_bar, "rig.supply.regulator.accuracy_bar"))
        low += [(v, step_field) for v in steps]
        lowest = min(low, key=lambda e: e[0])
        high = [(self.supply_bound_bar, self.supply_bound_field)] + [(v, step_field) for v in steps]
        highest = max(high, key=lambda e: e[0])
        return (max(lowest[0], 0.0), lowest[1]), highest

    def check_valve_closes(self, steps: tuple[float, ...] = (), step_field: str = "faults.value") -> None:
        """Refuse a rig whose fail-safe command does not close the valve at every supply the run can see.

        Over the whole interval :meth:`supply_interval_bar` the opening current
        ``i_open_ma + i_open_slope_ma_per_bar (P1 - p1_ref_rel_bar)`` must lie in
        [0, i_full_ma), and the armature at the fail-safe current plus half the friction
        play (the play can hold it that far above) must stay below it by at least 1 mA.
        The opening current is linear in P1 and the play convex (max(linear, 0)), so both
        conditions hold over the interval when they hold at its two ends (the slope may have
        either sign). The error names the field that sets the failing end.
        """
        v = self.valve
        for p1, where in self._supply_ends(steps, step_field):
            i_open = v.opening_current_ma(p1)
            held = self.fail_safe_current_ma + 0.5 * v.hysteresis_width_ma(p1)
            at = (f"at P1 = {p1:.4g} bar the valve opens at rig.valve.i_open_ma + rig.valve.i_open_slope_ma_per_bar "
                  f"x (P1 - rig.valve.p1_ref_rel_bar) = {i_open:.1f} mA")
            if not 0.0 <= i_open < v.i_full_ma:
                raise ParameterError(where, round(p1, 4),
                                     f"a supply at which 0 <= opening current < rig.valve.i_full_ma = {v.i_full_ma:g} "
                                     f"mA: {at} (beyond i_full the fail-safe command opens the valve)")
            if not held + 1.0 <= i_open:
                raise ParameterError(where, round(p1, 4),
                                     f"a supply against which the valve closes: {at} but the fail-safe current "
                                     f"holds it at up to {held:.1f} mA (lower the supply, or the amplifier's "
                                     "minimum current)")

    def max_flow_m3s(self, p1_rel_bar: float | None = None) -> float:
        """Valve flow at full opening, supercritical law eq. 4 (m^3/s at ambient density)."""
        from artmouth.kernels.valve import valve_flow_m3s  # local: avoids an import cycle

        p1 = self.supply.p1_rel_bar if p1_rel_bar is None else p1_rel_bar
        q: float = valve_flow_m3s(self.valve.kv, 1.0, (p1 * PA_PER_BAR + PATM_PA), PATM_PA,
                                  self.supply.temperature_k, self.rho)  # a compiled kernel: untyped for mypy
        return q

    # ------------------------------------------------------------- overrides
    def with_overrides(self, overrides: dict[str, Any] | None) -> RigParameters:
        """Return a copy with nested overrides, e.g. ``{"valve": {"friction": False}}``.

        ``{"supply": {"regulator": {...}}}`` overrides fields of the reducer, ``{"supply": {"regulator": None}}``
        declares none (the network feeds the valve).
        """
        if not overrides:
            return self
        if not isinstance(overrides, dict):
            raise ParameterError("rig", overrides, "a mapping of sections to values")
        new = {}
        for section, values in overrides.items():
            if section not in {f.name for f in dataclasses.fields(self)}:
                raise ParameterError(f"rig.{section}", values,
                                     "one of " + ", ".join(f.name for f in dataclasses.fields(self)))
            new[section] = replace_section(getattr(self, section), values, f"rig.{section}")
        return dataclasses.replace(self, **new).validate()

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested plain-dict form (for logs and metadata)."""
        return dataclasses.asdict(self)

    # ------------------------------------------------------------ validation
    def validate(self) -> RigParameters:
        """Check every value and their consistency (:func:`artmouth.plant.validation.validate_rig`); raise
        :class:`ParameterError`."""
        validate_rig(self)
        return self


def load_rig_parameters(path: str | Path, base: RigParameters | None = None) -> RigParameters:
    """Read rig overrides from a YAML file (same nesting as :class:`RigParameters`)."""
    data = load_yaml(path) or {}
    try:
        return (base or RigParameters()).with_overrides(data)
    except ParameterError as exc:
        raise InputFileError(f"{path}: {exc}") from None


__all__ = [
    "RigParameters", "SupplyParameters", "RegulatorParameters", "DacParameters", "AmplifierParameters",
    "ValveParameters", "CavityParameters", "LoadParameters", "SensorParameters",
    "LoopParameters", "SafetyParameters", "load_rig_parameters", "RHO_NORMAL", "NETWORK_BAR", "SUPPLY_BOUND_BAR",
]
