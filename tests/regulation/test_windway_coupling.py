"""The two-way windway (issue 14 item 2): the linear load branch, the coupled rig, and how the paper's
controller fares with it (docs/windway.md)."""

from __future__ import annotations

import math

import control as ct
import numpy as np
import pytest
import yaml

from artmouth.instruments import RecorderModel
from artmouth.io.reader import open_run
from artmouth.paths import protocols_dir
from artmouth.plant.parameters import RigParameters
from artmouth.protocol.loader import load_protocol, load_protocol_text
from artmouth.regulate import linear as L
from artmouth.regulate.settings import controller_preset
from artmouth.runner import run_protocol

MODEL = RecorderModel("G4", "chamfered")
WINDWAY, RIG = L.with_windway(MODEL, RigParameters())


def hold(controller: dict, pm_pa: float, seconds: float, max_pa: float = 5000.0, ramp_s: float = 0.0):
    """Hold ``pm_pa`` for ``seconds`` (after a ramp from 0 over ``ramp_s``), dynamic windway, in memory."""
    ramp = [{"type": "ramp", "from_pa": 0.0, "to_pa": pm_pa, "duration_s": ramp_s}] if ramp_s else []
    proto = {"version": 1, "rig": {"preset": "default"},
             "instrument": {"model": "recorder", "fingering": "G4", "geometry": "chamfered", "acoustic": True,
                            "windway": "dynamic"},
             "controller": controller,
             "trajectory": ramp + [{"type": "hold", "pressure_pa": pm_pa, "duration_s": seconds}],
             "safety": {"max_pressure_pa": max_pa, "max_rate_pa_s": 1e6}, "seed": 1}
    return run_protocol(load_protocol_text(yaml.safe_dump(proto), "windway_hold"), record="memory")


def test_windway_branch_keeps_the_static_gain_and_resonates_with_the_cavity():
    """P(0) = ri (the windway adds no static resistance: its steady losses are the discharge coefficient);
    the poles of the cavity + windway sit at 1/(2 pi sqrt(L nu)) (126 Hz), lightly damped at 10 Pa."""
    for pm in (10.0, 300.0, 3000.0):
        ri = L.operating_point(RIG, pm).ri_pa_s_per_m3
        assert float(ct.dcgain(L.process_tf(RIG, pm, WINDWAY))) == pytest.approx(ri, rel=1e-6)
    assert WINDWAY.helmholtz_hz(RIG) == pytest.approx(125.7, abs=0.5)
    poles = L.process_tf(RIG, 10.0, WINDWAY).poles()
    res = [p for p in poles if abs(p.imag) > 0]
    assert res, poles
    fn = abs(res[0]) / (2 * math.pi)
    zeta = -res[0].real / abs(res[0])
    assert fn == pytest.approx(WINDWAY.helmholtz_hz(RIG), rel=0.1) and 0.05 < zeta < 0.3


def test_the_coupled_rig_oscillates_where_the_linear_model_says():
    """The paper's adaptive PI at 300 Pa with the windway: one unstable pole pair (linear model); the
    simulated rig (jet-drive recorder, windway integrated at 100 kHz) grows at the same frequency (+-5 %)."""
    g = ct.feedback(L.open_loop_tf(RIG, 300.0, controller_preset("adaptive"), 20e-6, WINDWAY), 1)
    p = max(g.poles(), key=lambda z: z.real)
    assert p.real > 0
    f_lin = abs(p.imag) / (2 * math.pi)
    r = hold({"type": "adaptive"}, 300.0, 0.4)
    c = r.memory.control_arrays(0.0, 0.4)
    t, x = np.asarray(c["t_s"], float), np.asarray(c["pm_true_pa"], float)
    m = (t > 0.02) & (t < 0.15)
    xs = x[m] - x[m].mean()
    n = 8 * len(xs)
    spec = np.abs(np.fft.rfft(xs * np.hanning(len(xs)), n))
    f = np.fft.rfftfreq(n, np.median(np.diff(t)))
    f_sim = f[1 + np.argmax(spec[1:])]
    assert f_sim == pytest.approx(f_lin, rel=0.05), (f_sim, f_lin)
    assert np.std(x[t > 0.2]) > 50.0  # and it is no regulation: hundreds of Pa


def test_paper_controller_with_windway_trips_to_the_fail_safe_state(tmp_path):
    """The paper's adaptive-dither on ramp_G4 with the dynamic windway is unstable at 10 Pa in this model. The
    flow-limit interlock keeps its limit cycle below the trips (about +-370 Pa rms around 10 Pa); the
    regulation-lost monitor ends it as an oscillation, the valve closes, the file is finished."""
    data = yaml.safe_load((protocols_dir() / "ramp_G4.yaml").read_text())
    data["instrument"]["windway"] = "dynamic"
    data["controller"] = {"type": "adaptive-dither"}
    data["trajectory"] = data["trajectory"][:1] + [{"type": "hold", "duration_s": 2.0}]
    result = run_protocol(load_protocol_text(yaml.safe_dump(data), "paper_gains_windway"),
                          output=tmp_path / "run.mcap")
    assert result.status == "aborted" and "regulation lost" in result.reason and "oscillation" in result.reason
    run = open_run(result.output)
    assert run.run_end["status"] == "aborted"
    c = run.control_arrays()
    assert c["command_v"][-1] == -10.0 and c["opening"][-1] == 0.0
    assert c["pm_true_pa"].max() <= 1.05 * data["safety"]["max_pressure_pa"]


def test_retuned_dithered_pi_is_stable_with_the_windway_and_holds_10_pa():
    """protocols/ramp_G4_windway.yaml's controller: stable at 10 Pa, 300 Pa and 3 kPa with the windway
    (linear), and the coupled rig, after the protocol's 1 s start ramp, holds 10 Pa with its low-frequency
    error (< 20 Hz) within 0.5 Pa rms over the last second."""
    proto = load_protocol(protocols_dir() / "ramp_G4_windway.yaml").protocol
    assert proto.instrument.windway == "dynamic"
    ctrl = controller_preset(proto.controller.type, **proto.controller.settings)
    for m in L.margins_table(RIG, (10.0, 300.0, 3000.0), ctrl, 20e-6, WINDWAY):
        assert m.closed_loop_stable and m.gain_margin_db > 3.0 and m.phase_margin_deg > 45.0, m
    r = hold({"type": proto.controller.type, "settings": dict(proto.controller.settings)}, 10.0, 2.0, ramp_s=1.0)
    assert r.status == "complete", r.reason
    from scipy import signal

    c = r.memory.control_arrays(0.0, 3.0)
    t = np.asarray(c["t_s"], float)
    e = np.asarray(c["pm_measured_pa"], float) - np.asarray(c["target_pa"], float)
    low = signal.sosfiltfilt(signal.butter(4, 20.0, fs=25_000.0, output="sos"), e)
    assert np.sqrt(np.mean(low[t > 2.0] ** 2)) < 0.5
