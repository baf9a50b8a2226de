"""Short scenarios through every compiled kernel, run compiled here and interpreted in a child process.

:func:`run_all` returns named float64 arrays. ``test_interpreted_kernels.py`` runs it in this
process (numba-compiled) and in a child with ``NUMBA_DISABLE_JIT=1`` (the same functions as plain
Python), and requires the same bits: what numba compiles is what the Python source says, and the
kernels' lines are measured by coverage in the interpreted run (coverage cannot see compiled code).
Kept short: the interpreted recorder runs at about 1/1000 of its compiled speed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

#: control periods of the closed-loop scenarios
N_PERIODS = 400
#: acoustic samples of the instrument-alone scenarios
N_ACOUSTIC = 600


def _recorders() -> dict[str, np.ndarray]:
    from artmouth.instruments import RecorderModel

    out = {}
    pm = np.linspace(50.0, 400.0, N_ACOUSTIC)
    cases: dict[str, dict[str, Any]] = {
        "jetdrive_chamfered": {},                                     # jet from linear stability (taps)
        "jetdrive_straight": {"band_limited": False},                 # plain difference source
        "chamfered": {},                                              # the first wave's filter chain
        "straight_os1": {"geometry": "straight", "oversampling": 1},
    }
    for name, kw in cases.items():
        geometry = kw.pop("geometry", name.split("_os")[0])
        model = RecorderModel(geometry=geometry, seed=3, **kw)
        p, flow = model.drive(pm)
        out[f"recorder[{name}].p"] = np.asarray(p, dtype=np.float64)
        out[f"recorder[{name}].flow"] = np.asarray(flow, dtype=np.float64)
    from artmouth.rig.instrument import make_instrument

    windway = make_instrument(seed=4, windway_inertia=True)  # the windway's inertance and back-action
    p, flow = windway.drive(pm)
    out["recorder[windway].p"], out["recorder[windway].flow"] = np.asarray(p), np.asarray(flow)
    return out


def _closed_loops() -> dict[str, np.ndarray]:
    from artmouth.regulate import controller_preset
    from artmouth.regulate.resolve import resolve_settings
    from artmouth.rig import RigParameters, SimulatedRig
    from artmouth.rig.instrument import make_instrument, with_instrument_load

    out = {}
    target = np.concatenate([np.linspace(0.0, 300.0, N_PERIODS // 2), np.full(N_PERIODS // 2, 300.0)])
    presets = {
        "fixed": {},
        "adaptive": {},
        "adaptive-dither": {},
        "pole-compensating-dither": {"coulomb_offset_v": 0.05, "feedforward_derivative_v_per_kpa_s": 0.001},
        "open-loop": {"feedforward_static_v": -1.0},
    }
    for name, overrides in presets.items():
        rig = SimulatedRig(seed=5)
        rig.configure(resolve_settings(controller_preset(name, **overrides), rig.model))
        block = rig.run_block(target, np.zeros(N_PERIODS))
        for signal in ("command_v", "pm_measured_pa", "pm_true_pa"):
            out[f"loop[{name}].{signal}"] = np.asarray(block.control[signal], dtype=np.float64)
    # the recorder in the loop (two-way coupling through the mouth cavity)
    recorder = make_instrument(seed=6)
    rig = SimulatedRig(with_instrument_load(RigParameters(), recorder), seed=6, instrument=recorder)
    rig.configure(resolve_settings(controller_preset("adaptive-dither"), rig.model))
    block = rig.run_block(target, np.zeros(N_PERIODS))
    out["loop[recorder].pm_true_pa"] = np.asarray(block.control["pm_true_pa"], dtype=np.float64)
    out["loop[recorder].p_acoustic_pa"] = np.asarray(block.acoustic["p_acoustic_pa"], dtype=np.float64)
    # faults the safety layer sees: a stuck sensor, then a reading at full scale
    for fault in ("sensor_stuck", "sensor_saturation", "sensor_dropout", "valve_stuck"):
        rig = SimulatedRig(seed=7)
        rig.configure(resolve_settings(controller_preset("adaptive"), rig.model))
        first = rig.run_block(target[: N_PERIODS // 2], np.zeros(N_PERIODS // 2))
        rig.inject(fault, None)
        second = rig.run_block(target[N_PERIODS // 2:], np.zeros(N_PERIODS // 2))
        out[f"fault[{fault}].command_v"] = np.concatenate([first.control["command_v"], second.control["command_v"]])
    return out


def _pil_plant() -> dict[str, np.ndarray]:
    """The PIL plant's two halves with the compiled law between them, as the virtual board steps them."""
    from artmouth.kernels import loop as K
    from artmouth.kernels import pil_plant as PK
    from artmouth.kernels.law import controller_step
    from artmouth.regulate import controller_preset
    from artmouth.regulate.resolve import resolve_settings
    from artmouth.rig import RigParameters, SimulatedRig
    from artmouth.rig.instrument import make_instrument, with_instrument_load

    recorder = make_instrument(seed=8)
    rig = SimulatedRig(with_instrument_load(RigParameters(), recorder), seed=8, instrument=recorder)
    rig.configure(resolve_settings(controller_preset("adaptive-dither"), rig.model))
    q, x, rng, ip, ist, irng = rig._q, rig._x, rig._rng, rig._ip, rig._ist, rig._irng
    cp, cs = rig._cp, rig._cs
    out = np.empty((K.N_OUT, 1))
    acoustic = np.empty(256)
    commands, measured = np.empty(N_PERIODS), np.empty(N_PERIODS)
    for k in range(N_PERIODS):
        m = PK.sense(q, x, rng)
        u = controller_step(cp, cs, 250.0, m, 0.0)
        u = min(u, x[K.X_CMD_CEIL])
        PK.actuate(q, x, rng, u, out, 0, ip, ist, irng, acoustic, 0)
        commands[k], measured[k] = out[K.OUT_COMMAND, 0], m
    return {"pil.command_v": commands, "pil.measured_pa": measured}


def _small_kernels() -> dict[str, np.ndarray]:
    from artmouth.kernels.armature import simulate_armature
    from artmouth.kernels.monitor import trailing_bad_run
    from artmouth.kernels.targets import fill_piecewise
    from artmouth.kernels.valve import valve_flow_m3s

    out = {}
    t = np.arange(2000) / 25_000.0
    current = 120.0 + 60.0 * np.sin(2 * np.pi * 50.0 * t)
    e = np.array([[0.99, 1e-5, 0.01], [-5.0, 0.98, 5.0], [0.0, 0.0, 1.0]])  # a stable ZOH armature per sub-step
    out["armature"] = np.asarray(simulate_armature(current, e, 4, 5.0, 100.0, 80.0, 110.0), dtype=np.float64)
    error = np.concatenate([np.zeros(50), np.full(30, 20.0), np.zeros(5), np.full(40, 25.0)])
    out["monitor"] = np.array([float(v) for v in trailing_bad_run(error, np.full(error.size, 100.0), 10.0)])
    times, values = np.array([0.0, 0.01, 0.03, 0.05]), np.array([0.0, 100.0, 100.0, 40.0])
    filled = np.empty(1500)
    fill_piecewise(times, values, 7, 25_000.0, filled)
    out["targets"] = filled
    out["valve"] = np.array([valve_flow_m3s(0.04, o, p1, 101325.0 + 500.0, 293.15, 1.2)
                             for o in (0.0, 0.3, 1.0) for p1 in (101325.0 + 600.0, 2.5e5, 6e5)])
    return out


def run_all() -> dict[str, np.ndarray]:
    """Every scenario's arrays, by name."""
    return {**_recorders(), **_closed_loops(), **_pil_plant(), **_small_kernels()}


if __name__ == "__main__":  # the interpreted run: NUMBA_DISABLE_JIT=1 python kernel_scenarios.py OUT.npz
    import sys

    with np.errstate(over="ignore"):  # the generator's uint64 products wrap by design (compiled code: silently)
        arrays: dict[str, Any] = dict(run_all())
        np.savez(sys.argv[1], **arrays)
