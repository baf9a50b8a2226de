"""Synthetic MCAP runs with known thresholds for the report tests (built here, with
no analysis code), and short real protocol files.

A synthetic run is a triangular mouth-pressure ramp (linear in Pm) whose theta goes
from ``theta_lo`` to ``theta_hi`` and back ``n_cycles`` times. The instrument is
silent below ``onset``, plays pipe mode 1 (f1) until ``up`` on the way up (until
``down`` on the way down), mode 2 (2 f1) above.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from artmouth.io import RunWriter
from artmouth.signals import CONTROL_SIGNALS, SignalBlock

F1, W, RHO = 392.0, 4.5e-3, 1.2
CONTROL_RATE, ACOUSTIC_RATE = 10_000.0, 20_000.0


def pressure_for(theta):
    """Pm (Pa) for a dimensionless jet velocity theta (Bernoulli)."""
    return 0.5 * RHO * (np.asarray(theta, dtype=float) * F1 * W) ** 2


def metadata(fingering="G4", geometry="chamfered", seed=0, controller="adaptive-dither") -> dict:
    return {
        "protocol": {"name": f"synthetic_{geometry}"},
        "instrument": {"model": "recorder", "fingering": fingering, "geometry": geometry, "f1_hz": F1,
                       "mode_frequencies_hz": [F1 * k for k in range(1, 9)], "W_m": W, "rho_kg_m3": RHO},
        "controller": {"type": controller},
        "software": {"artmouth": "test"},
        "seed": seed,
        "start_time_utc": "2026-01-02T03:04:05+00:00",
    }


def write_synthetic_run(path, *, up=10.6, down=8.6, onset=4.5, geometry="chamfered", fingering="G4",
                        duration_s=16.0, n_cycles=1, theta_lo=2.5, theta_hi=13.0, offset_pa=0.0,
                        noise_pa=0.3, acoustic=True, seed=0) -> Path:
    """Write the run; the measured pressure is target + offset_pa + white noise (noise_pa)."""
    rng = np.random.default_rng(seed)
    p_lo, p_hi = float(pressure_for(theta_lo)), float(pressure_for(theta_hi))
    path = Path(path)
    n_total = int(duration_s * CONTROL_RATE)
    block = int(0.1 * CONTROL_RATE)
    ratio = int(ACOUSTIC_RATE / CONTROL_RATE)
    with RunWriter(path, metadata(fingering, geometry, seed), telemetry=False) as w:
        for i in range(0, n_total, block):
            n = min(block, n_total - i)
            t = (i + np.arange(n)) / CONTROL_RATE
            ta = (i * ratio + np.arange(n * ratio)) / ACOUSTIC_RATE

            def target_of(tt):
                phase = (tt / duration_s * n_cycles) % 1.0
                tri = 1 - np.abs(2 * phase - 1)
                return p_lo + (p_hi - p_lo) * tri, phase < 0.5

            target, _ = target_of(t)
            ctrl = {k: np.zeros(n) for k in CONTROL_SIGNALS}
            ctrl.update(target_pa=target, pm_measured_pa=target + offset_pa + noise_pa * rng.standard_normal(n),
                        pm_true_pa=target + offset_pa)
            blk_kw: dict[str, Any] = {}
            if acoustic:
                pa, rising = target_of(ta)
                th = np.sqrt(2 * pa / RHO) / (F1 * W)
                mode2 = np.where(rising, th >= up, th >= down)
                sounding = th >= onset
                amp = 0.05 * pa
                x = np.where(mode2, amp * np.sin(2 * np.pi * 2 * F1 * ta), amp * np.sin(2 * np.pi * F1 * ta))
                x = np.where(sounding, x, 0.0) + 0.02 * rng.standard_normal(len(ta))
                blk_kw = dict(acoustic_start_index=i * ratio, acoustic_rate_hz=ACOUSTIC_RATE,
                              acoustic={"p_acoustic_pa": x})
            w.write_block(SignalBlock(i, CONTROL_RATE, ctrl, **blk_kw))
    return path


SHORT_PROTOCOL = """\
version: 1
description: short up/down ramp for the report tests ({geometry})
instrument:
  model: recorder
  fingering: G4
  geometry: {geometry}
  acoustic: true
controller:
  type: {controller}
trajectory:
  - {{type: hold, pressure_pa: 10.0, duration_s: 0.5}}
  - {{type: up_down_ramp, low_pa: 10.0, high_pa: 320.0, up_s: {ramp_s}, down_s: {ramp_s}}}
recording:
  acoustic: {acoustic}
safety:
  max_pressure_pa: 1000.0
  max_rate_pa_s: 100.0
seed: 1
"""


def short_protocol(directory, geometry="chamfered", ramp_s=6.0, acoustic=True, name=None,
                   controller="adaptive-dither") -> Path:
    """A short version of ramp_G4(_straight).yaml written to ``directory`` (the paper's dithered
    controller by default; the shipped recorder protocols use ``adaptive``)."""
    p = Path(directory) / f"{name or 'short_' + geometry}.yaml"
    p.write_text(SHORT_PROTOCOL.format(geometry=geometry, ramp_s=ramp_s, controller=controller,
                                       acoustic="true" if acoustic else "false"))
    return p


def run_short(directory, geometry="chamfered", ramp_s=6.0, acoustic=True, name=None,
              controller="adaptive-dither") -> Path:
    """Run the short protocol on the simulated rig; returns the MCAP path."""
    from artmouth.protocol.loader import load_protocol
    from artmouth.runner import run_protocol

    proto = short_protocol(directory, geometry, ramp_s, acoustic, name, controller)
    out = Path(directory) / f"{proto.stem}.mcap"
    run_protocol(load_protocol(proto), output=out)
    return out
