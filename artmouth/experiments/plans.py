"""A protocol value from Python-level pieces: rig parameters, controller settings, a target, a command.

The paper's experiments are plans like any shipped protocol: these helpers turn
what an experiment states (a :class:`~artmouth.plant.parameters.RigParameters`, a
:class:`~artmouth.regulate.settings.ControllerSettings`, a
:class:`~artmouth.regulate.targets.PiecewiseLinear` target, a DAC command profile)
into a validated :class:`~artmouth.protocol.schema.Protocol`, which
:func:`artmouth.protocol.plan.make_plan` plans and the engine runs.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from artmouth.plant.parameters import RigParameters
from artmouth.protocol.loader import parse_protocol
from artmouth.protocol.schema import Protocol
from artmouth.regulate.settings import ControllerSettings
from artmouth.regulate.targets import PiecewiseLinear


def trajectory(target: PiecewiseLinear) -> list[dict]:
    """Protocol segments (holds and ramps) of a piecewise-linear target; a jump starts the next segment."""
    segs = []
    knots = list(zip(target.times_s, target.pressures_pa, strict=False))
    for (t0, p0), (t1, p1) in zip(knots, knots[1:], strict=False):
        if t1 - t0 <= 0.0:
            continue
        if p0 == p1:
            segs.append({"type": "hold", "pressure_pa": float(p0), "duration_s": float(t1 - t0)})
        else:
            segs.append({"type": "ramp", "from_pa": float(p0), "to_pa": float(p1), "duration_s": float(t1 - t0)})
    return segs


def protocol_for(params: RigParameters, controller: ControllerSettings, target: PiecewiseLinear | list[dict], *,
                 command: Sequence[dict] = (), equilibrium_pa: float | None = None, seed: int = 0,
                 description: str = "", track_error_pa: float | str | None = None, block_ms: float = 40.0,
                 plant_variation: int | None = None, calibration: str | None = None,
                 preset: tuple[str, dict] | None = None) -> Protocol:
    """The protocol that runs ``target`` (or trajectory segments) on ``params`` with ``controller``.

    The load's kind becomes the instrument (quiet: no acoustic model); the safety
    section carries the rig's safety parameters; ramps are not limited in rate.
    ``track_error_pa`` sets the regulation-lost monitor (Pa): ``"off"`` for analysis runs
    that measure large errors or oscillations on purpose; None: off for an open-loop
    controller (it tracks no target), else 20 Pa. ``plant_variation`` and
    ``calibration`` become ``rig.plant_variation`` and ``controller.calibration``.
    ``preset``: (name, overrides) that made ``controller``, written as the protocol's controller
    type and settings instead of every field, so that a calibration's tuning rules
    (:func:`artmouth.regulate.tuning.tune_from_identification`) know which fields were set.
    """
    if track_error_pa is None:
        track_error_pa = "off" if controller.open_loop else 20.0
    d = params.to_dict()
    load, sa = d.pop("load"), d.pop("safety")
    instrument = {"model": load["kind"], "acoustic": False}
    if load["kind"] == "leak":
        instrument["leak_area_m2"] = load["leak_area_m2"]
    d["load"] = {"recorder_area_m2": load["recorder_area_m2"], "leak_area_m2": load["leak_area_m2"]}
    d["safety"] = {"stuck_command_v": sa["stuck_command_v"], "trip_lead_s": sa["trip_lead_s"]}
    data: dict[str, Any] = {
        "version": 1, "description": description,
        "rig": {"overrides": d},
        "instrument": instrument,
        "controller": ({"type": preset[0], "settings": dict(preset[1])} if preset is not None
                       else {"type": "fixed", "settings": controller.to_dict()}),
        "trajectory": trajectory(target) if isinstance(target, PiecewiseLinear) else list(target),
        "recording": {"block_ms": block_ms, "acoustic": False},
        "safety": {"max_pressure_pa": sa["max_pressure_pa"], "max_rate_pa_s": 1e9, "interlocks": sa["interlocks"],
                   "trip_rate_pa_s": sa["trip_rate_pa_s"], "stuck_sensor_s": sa["stuck_sensor_s"],
                   "track_error_pa": track_error_pa},
        "command": [dict(c) for c in command],
        "seed": seed,
    }
    if plant_variation is not None:
        data["rig"]["plant_variation"] = plant_variation
    if calibration is not None:
        data["controller"]["calibration"] = str(calibration)
    if equilibrium_pa is not None:
        data["start"] = {"equilibrium_pa": float(equilibrium_pa)}
    return parse_protocol(data, description or "experiment")
