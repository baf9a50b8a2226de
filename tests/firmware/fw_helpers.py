"""Shared helpers of the firmware tests: tool skips, recorded rig runs, the numba replay, the cases."""

from __future__ import annotations

import numba as nb
import numpy as np
from fixtures.capabilities import require

from artmouth.firmware import build as fwbuild
from artmouth.regulate import controller_preset
from artmouth.regulate import law as L
from artmouth.regulate import targets as tg
from artmouth.rig import RigParameters


def skip_unless(target: str) -> None:
    """Skip (under CI=true: fail) unless the tools of the firmware ``target`` are installed."""
    if fwbuild.missing_tools(target):
        require("host_cc" if target in fwbuild.HOST_TARGETS else "qemu")


@nb.njit(cache=True)
def numba_replay(p, s, target_pa, measured_pa, excitation_v, u_out, states_out):
    """controller_step over recorded inputs, called from compiled code as the kernel does."""
    for k in range(target_pa.shape[0]):
        u_out[k] = L.controller_step(p, s, target_pa[k], measured_pa[k], excitation_v[k])
        for i in range(s.shape[0]):
            states_out[k, i] = s[i]


def reference(p, s, target, measured, excitation):
    n = target.shape[0]
    u = np.empty(n)
    states = np.empty((n, L.N_STATE))
    numba_replay(p.copy(), s.copy(), target, measured, excitation, u, states)
    return u, states


def bits(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


def record(rig_params, settings, target, seed=0, excitation=None, start_pa=None, inject=None):
    """Run a SimulatedRig; return its controller arrays before the run and the per-period record.

    inject: (period, kind, value) to start an injected fault during the run.
    """
    from artmouth.kernels import loop as K
    from artmouth.regulate.resolve import resolve_settings
    from artmouth.rig import SimulatedRig

    rig = SimulatedRig(rig_params, seed=seed)
    rig.configure(resolve_settings(settings, rig.model))
    if start_pa is not None:
        rig.set_pressure(start_pa)
    cp0, cs0 = rig._cp.copy(), rig._cs.copy()
    ceiling0 = float(rig._x[K.X_CMD_CEIL])
    target_pa = np.concatenate(list(target.blocks(rig.control_rate_hz, 1 << 20)))
    n = target_pa.shape[0]
    exc = np.zeros(n) if excitation is None else np.asarray(excitation, dtype=np.float64)
    cut = [0, 1, n]  # period 0 alone: the kernel recomputes its ceiling in it
    if inject is not None:
        cut = sorted(set(cut + [inject[0]]))
    blocks, ceilings = [], np.empty(n)
    for a, b in zip(cut[:-1], cut[1:], strict=False):
        if inject is not None and a == inject[0]:
            rig.inject(inject[1], inject[2])
        ceilings[a:b] = rig._x[K.X_CMD_CEIL] if a > 0 else ceiling0
        blocks.append(rig.run_block(target_pa[a:b], exc[a:b]))
    sig = {k: np.concatenate([blk.control[k] for blk in blocks]) for k in blocks[0].control}
    q = rig._q
    return {"rig": rig, "cp": cp0, "cs": cs0, "target_pa": sig["target_pa"], "measured_pa": sig["pm_measured_pa"],
            "command_v": sig["command_v"], "excitation_v": exc, "ceiling_v": ceilings, "q": q,
            "k_hat": sig["k_hat_kpa_per_v"], "ki": sig["ki_v_per_kpa_s"]}


def safety_params_from_rig(q, link_timeout=0.0):
    """The firmware's safety parameters from the kernel's plant array."""
    from artmouth.firmware.rig import safety_params

    return safety_params(q, link_timeout=link_timeout)




FULL = RigParameters()  # friction and noise on
CLEAN = RigParameters().with_overrides({"valve": {"friction": False}, "sensor": {"noise": False}})

# name -> (rig, settings, target, start_pa)
LAW_CASES = {
    "step-10pa-fixed": (FULL, controller_preset("fixed"), tg.constant(10.0, 0.6), None),
    "step-10pa-adaptive": (FULL, controller_preset("adaptive"), tg.constant(10.0, 0.6), None),
    "step-3kpa-fixed": (FULL, controller_preset("fixed"), tg.constant(3000.0, 0.6), None),
    "step-3kpa-adaptive": (FULL, controller_preset("adaptive"), tg.constant(3000.0, 0.6), None),
    "ramp-0-3kpa-adaptive-dither": (FULL, controller_preset("adaptive-dither"), tg.ramp(0.0, 3000.0, 3.0), None),
    "hold-500pa-adaptive-dither": (FULL, controller_preset("adaptive-dither"), tg.constant(500.0, 1.0), 500.0),
    "step-3kpa-pole-compensating": (FULL, controller_preset("pole-compensating"), tg.constant(3000.0, 0.6), None),
    # from rest outside the quasi-static band: K_hat held at K0 until the error first changes sign, then released
    "step-500pa-pole-compensating-dither": (FULL, controller_preset("pole-compensating-dither"),
                                            tg.constant(500.0, 0.3), None),
    "ramp-pole-compensating-dither": (FULL, controller_preset("pole-compensating-dither"),
                                      tg.ramp(0.0, 2000.0, 1.0), None),
    # the remaining branches: sine dither, feed-forward + Coulomb offset, clamps, open loop
    "sine-dither-feedforward-coulomb": (FULL, controller_preset(
        "adaptive", dither_shape="sine", dither_amplitude_v=0.1, coulomb_offset_v=0.2,
        feedforward_derivative_v_per_kpa_s=0.05, feedforward_static_v=0.1, estimator_lowpass_s=0.01),
        tg.up_down_ramp(0.0, 1500.0, 0.4, 0.4), None),
    "open-loop-excitation": (FULL, controller_preset("open-loop", feedforward_static_v=2.0), tg.constant(0.0, 0.2),
                             None),
    "saturating": (FULL.with_overrides({"supply": {"p1_rel_bar": 0.3}}), controller_preset("fixed"),
                         tg.PiecewiseLinear((0.0, 0.3, 0.3, 0.6), (3500.0, 3500.0, 200.0, 200.0)), None),
}
