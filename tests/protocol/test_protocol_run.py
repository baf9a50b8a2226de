"""Running protocols: what is logged, how runs end, recovery (signals: tests/safety/test_interrupts.py)."""

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from artmouth.cli import main
from artmouth.io import open_run, recover
from artmouth.protocol.loader import load_protocol
from artmouth.runner import run_protocol
from artmouth.signals import CONTROL_SIGNALS

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "io"))
from io_helpers import check_same_as_python  # noqa: E402  (the TypeScript @mcap/core reader)


def _run_short(tmp_path, short_protocol, **kw):
    blocks = []
    result = run_protocol(load_protocol(short_protocol), output=tmp_path / "run.mcap",
                          extra_sinks=(blocks.append,), **kw)
    return result, blocks


@pytest.mark.node
def test_round_trip_bit_exact_and_self_describing(tmp_path, short_protocol):
    result, blocks = _run_short(tmp_path, short_protocol)
    assert result.status == "complete"
    run = open_run(result.output)
    control = run.control_arrays()
    for name in CONTROL_SIGNALS:
        written = np.concatenate([b.control[name] for b in blocks]).astype(np.float32)
        np.testing.assert_array_equal(np.asarray(control[name], dtype=np.float32), written, err_msg=name)
    acoustic = run.acoustic()
    written = np.concatenate([b.acoustic["p_acoustic_pa"] for b in blocks]).astype(np.float32)
    np.testing.assert_array_equal(acoustic["p_acoustic_pa"].to_numpy(dtype=np.float32), written)
    assert acoustic["t_s"].iloc[1] - acoustic["t_s"].iloc[0] == pytest.approx(1 / 50_000)
    meta = run.metadata
    assert meta["instrument"]["fingering"] == "G4" and meta["instrument"]["f1_hz"] == pytest.approx(392.0)
    assert meta["instrument"]["W_m"] > 0 and meta["seed"] == 3
    assert meta["controller"]["type"] == "adaptive-dither"
    assert meta["protocol"]["trajectory"][1]["to_pa"] == 200.0
    assert run.run_end["status"] == "complete"
    check_same_as_python(result.output)
    kinds = list(run.events()["kind"])
    assert kinds.count("segment_start") == 4 and kinds.count("segment_end") == 4
    assert "fail_safe" in kinds


def test_segment_statistics_and_settling(tmp_path, short_protocol):
    result, blocks = _run_short(tmp_path, short_protocol)
    segs = result.segments
    assert [s.kind for s in segs] == ["hold", "ramp", "wait_until_settled", "steps"]
    assert segs[2].settled is True and segs[2].duration_s < 0.5
    err = np.concatenate([b.control["pm_measured_pa"] - b.control["target_pa"] for b in blocks])
    ramp = slice(segs[1].start_index, segs[1].start_index + segs[1].n_samples)
    assert segs[1].stats.mean == pytest.approx(err[ramp].mean(), abs=1e-9)
    assert segs[1].stats.max_abs == pytest.approx(np.abs(err[ramp]).max())


def test_same_seed_same_signals(tmp_path, short_protocol):
    a, _ = _run_short(tmp_path / "a", short_protocol)
    b, _ = _run_short(tmp_path / "b", short_protocol)
    ra, rb = open_run(a.output).control_arrays(), open_run(b.output).control_arrays()
    for name in CONTROL_SIGNALS:
        np.testing.assert_array_equal(ra[name], rb[name])
    pa, pb = open_run(a.output).acoustic(), open_run(b.output).acoustic()
    np.testing.assert_array_equal(pa["p_acoustic_pa"].to_numpy(), pb["p_acoustic_pa"].to_numpy())


def test_cli_json_summary(tmp_path, short_protocol):
    out, summary = tmp_path / "r.mcap", tmp_path / "s.json"
    r = CliRunner().invoke(main, ["protocol", "run", str(short_protocol), "-o", str(out), "--seed", "5",
                                  "--json-summary", str(summary), "--quiet"])
    assert r.exit_code == 0, r.output
    d = json.loads(summary.read_text())
    assert d["output"] == str(out) and d["seed"] == 5
    assert d["duration_s"] == pytest.approx(sum(s["duration_s"] for s in d["segments"]))
    assert d["wall_s"] > 0
    for s in d["segments"]:
        assert {"mean_error_pa", "rms_error_pa", "max_abs_error_pa"} <= set(s)
    assert re.search(r"output: .*r\.mcap \([0-9.]+ [kMG]?B\)", r.output)


LONG = """\
version: 1
instrument: {model: recorder, fingering: G4, geometry: chamfered}
controller: {type: adaptive-dither}
trajectory:
  - {type: up_down_ramp, low_pa: 10.0, high_pa: 300.0, up_s: 30.0, down_s: 30.0}
safety: {max_pressure_pa: 1000.0, max_rate_pa_s: 100.0, watchdog_s: 120.0}
faults: [{type: stall, at_s: 5.0, duration_s: 60.0}]  # the loop waits 60 s (wall) at t = 5 s: killed meanwhile
seed: 2
"""


def _start(tmp_path, name):
    proto = tmp_path / "long.yaml"
    proto.write_text(LONG)
    out = tmp_path / f"{name}.mcap"
    p = subprocess.Popen([sys.executable, "-m", "artmouth.cli", "protocol", "run", str(proto), "-o", str(out),
                          "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    t0 = time.monotonic()
    partial = out.with_name(out.name + ".partial")
    while (not partial.exists() or partial.stat().st_size < 200_000) and time.monotonic() - t0 < 120:
        time.sleep(0.05)
    return p, partial


@pytest.mark.subprocess
def test_sigkill_then_recover(tmp_path):
    p, out = _start(tmp_path, "killed")
    time.sleep(1.0)  # inside the stall: 5 s of the run are in the writer, most of them on disk
    assert p.poll() is None
    os.killpg(p.pid, signal.SIGKILL)
    p.communicate(timeout=60)
    fixed = tmp_path / "fixed.mcap"
    recover(out, fixed)
    run = open_run(fixed)
    control = run.control_arrays()
    assert control["t_s"].size > 25_000
    assert np.allclose(np.diff(control["t_s"]), 1 / 25_000)
    assert run.run_end is not None and run.run_end["status"] != "complete"


def test_recording_signal_subset(tmp_path, short_protocol):
    text = short_protocol.read_text() + "recording: {signals: [command_v], acoustic: false}\n"
    short_protocol.write_text(text)
    result = run_protocol(load_protocol(short_protocol), output=tmp_path / "subset.mcap")
    run = open_run(result.output)
    assert set(run.control_arrays()) == {"t_s", "target_pa", "pm_measured_pa", "command_v"}
    assert "/acoustic" not in {c.topic for c in run.channels() if c.messages}


def test_identification_protocol_drives_the_valve_open_loop(tmp_path):
    """The shipped armature experiment runs open loop from its command profile and identifies the armature."""
    result = run_protocol(load_protocol("identify_armature.yaml"), output=tmp_path / "arm.mcap")
    assert result.status == "complete"
    r = CliRunner().invoke(main, ["identify", "armature", str(result.output), "--json"])
    assert r.exit_code == 0, r.output
    fit = json.loads(r.output)
    assert fit["frequency_hz"]["value"] == pytest.approx(240.0, rel=0.05)
    assert fit["damping"]["value"] == pytest.approx(0.3, rel=0.2)


def test_command_longer_than_trajectory_is_refused(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text("version: 1\ncontroller: {type: open-loop}\ninstrument: {model: leak, leak_area_m2: 2.0e-5}\n"
                 "trajectory: [{type: hold, pressure_pa: 0, duration_s: 1}]\n"
                 "command: [{type: ramp, from_v: 2, to_v: 9, duration_s: 3}]\n")
    r = CliRunner().invoke(main, ["protocol", "validate", str(p)])
    assert r.exit_code == 2 and "command" in r.output and "3 s" in r.output
