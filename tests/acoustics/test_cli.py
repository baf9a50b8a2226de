"""``artmouth analyze`` through click's CliRunner: JSON contract and one-line errors."""

import json

import numpy as np
import pytest
from click.testing import CliRunner
from scipy.io import wavfile

from artmouth.cli import main
from artmouth.commands.analyze import analyze


def _synthetic():
    import sys

    return sys.modules["acoustics_synthetic"]  # loaded by this folder's conftest.py


@pytest.fixture(scope="module")
def wav(tmp_path_factory, request):
    synthetic = _synthetic()
    Truth, ramp_recording = synthetic.Truth, synthetic.ramp_recording

    rec = ramp_recording(Truth(whistles=[(3.0, 3.9, 1, -25, "up")]), duration_s=24,
                         fs_pm=50_000)
    path = tmp_path_factory.mktemp("rec") / "ramp.wav"
    data = np.stack([rec.mouth_pa / 1000, rec.acoustic_pa / 1000], 1).astype(np.float32)
    wavfile.write(path, 50_000, data)
    return path


ARGS = ["--acoustic-channel", "1", "--mouth-channel", "0", "--acoustic-scale", "1000",
        "--mouth-scale", "1000", "--f1", "392", "--W", "0.0045"]


def _run(*args):
    return CliRunner().invoke(analyze, [str(a) for a in args])


def test_json_and_figures(wav, tmp_path):
    out, figs = tmp_path / "out.json", tmp_path / "figs"
    res = _run(wav, *ARGS, "--json", out, "--figures", figs)
    assert res.exit_code == 0, res.output
    d = json.loads(out.read_text())
    ups = [t for t in d["transitions"] if t["direction"] == "up"]
    assert [(t["from_regime"], t["to_regime"]) for t in ups] == [(0, 1), (1, 2)]
    assert abs(ups[1]["theta"] - 10.6) < 0.1
    assert set(ups[1]) >= {"direction", "from_regime", "to_regime", "theta", "pressure_pa", "time_s"}
    h = [x for x in d["hysteresis"] if (x["from_regime"], x["to_regime"]) == (1, 2)][0]
    assert set(h) >= {"theta_up", "theta_down", "width"} and abs(h["width"] - 2.0) < 0.1
    assert [w["mode"] for w in d["whistle_tones"]] == [1]
    assert set(d["whistle_tones"][0]) >= {"theta_min", "theta_max", "mode", "level_db_re_main"}
    assert d["nonperiodic_fraction"] == 0.0
    assert sorted(p.name for p in figs.iterdir()) == ["pitch.png", "pressure.png", "spectrogram.png",
                                                      "transition_diagram.png"]
    assert "1->2" in res.stdout


def test_json_to_stdout(wav):
    res = _run(wav, *ARGS, "--json", "-")
    assert res.exit_code == 0
    assert "transitions" in json.loads(res.stdout)


def _one_line_error(res, *fragments):
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("error: ")
    assert "Traceback" not in res.output
    for f in fragments:
        assert f in lines[0], lines[0]


def test_bad_inputs_one_line(wav, tmp_path):
    base = ARGS[:]
    _one_line_error(_run(wav, *base, "--mouth-channel", "7"), "mouth-channel", "7", "0..1")
    no_w = [a for a in base if a not in ("--W", "0.0045")]
    res = _run(wav, *no_w)  # no W: Pm without theta (issue 28, item 4)
    assert res.exit_code == 0, res.output
    assert "no theta" in res.stdout and "warning: no W" in res.stderr
    no_f1 = [a for a in base if a not in ("--f1", "392")]
    _one_line_error(_run(wav, *no_f1), "missing f1")
    _one_line_error(_run(wav, *base, "--f1", "abc"), "--f1", "abc")
    _one_line_error(_run(tmp_path / "none.wav", *base), "not found", "none.wav")

    short = tmp_path / "short.wav"
    wavfile.write(short, 50_000, np.ones((300, 2), np.float32))
    _one_line_error(_run(short, *base), "too short", "300 samples")

    nan = tmp_path / "nan.wav"
    x = np.ones((50_000, 2), np.float32)
    x[123, 1] = np.nan
    wavfile.write(nan, 50_000, x)
    _one_line_error(_run(nan, *base), "NaN", "sample 123")

    zero = tmp_path / "zero.wav"
    x = np.ones((50_000, 2), np.float32)
    x[:, 0] = 0
    wavfile.write(zero, 50_000, x)
    _one_line_error(_run(zero, *base), "all zero")

    mulaw = tmp_path / "mulaw.wav"
    import struct

    fmt = struct.pack("<HHIIHH", 7, 2, 8000, 16000, 2, 8)
    body = b"WAVE" + b"fmt " + struct.pack("<I", 16) + fmt + b"data" + struct.pack("<I", 8) + bytes(8)
    mulaw.write_bytes(b"RIFF" + struct.pack("<I", len(body)) + body)
    _one_line_error(_run(mulaw, *base), "unsupported", "mulaw.wav")
    _one_line_error(_run(wav, *base, "--window-periods", "-1"), "window_periods", "-1")


def test_analyze_the_wav_that_export_writes_with_the_runs_mouth_pressure(tmp_path):
    """`export --to wav` holds the acoustic pressure only: --pm-from takes the mouth pressure from the run."""
    from artmouth.io.acoustic_input import open_mcap, recording_from_run, recording_with_mouth_from_run
    from artmouth.protocol.loader import load_protocol_text
    from artmouth.runner import run_protocol

    text = ("version: 1\ninstrument: {model: recorder, fingering: G4, geometry: chamfered}\n"
            "trajectory:\n  - {type: ramp, from_pa: 10, to_pa: 300, duration_s: 4.0}\n"
            "safety: {max_pressure_pa: 1000, max_rate_pa_s: 1000}\n")
    run = run_protocol(load_protocol_text(text, "short"), output=tmp_path / "r.mcap").output
    wav = tmp_path / "r.wav"
    r = CliRunner().invoke(main, ["export", str(run), "--to", "wav", "--wav-format", "float32", "-o", str(wav)])
    assert r.exit_code == 0, r.output
    rec = recording_with_mouth_from_run(wav, run)
    ref = recording_from_run(open_mcap(run), source=str(run))
    assert rec.f1_hz == ref.f1_hz and rec.W_m == ref.W_m and rec.acoustic_rate_hz == pytest.approx(ref.acoustic_rate_hz)
    np.testing.assert_allclose(rec.acoustic_pa[: ref.acoustic_pa.size], ref.acoustic_pa, rtol=0, atol=0)
    r = CliRunner().invoke(main, ["analyze", str(wav), "--pm-from", str(run), "--json", "-"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)  # stderr: the note's f1 (392 Hz) is 61 cents below the model's register 1
    assert any(t["direction"] == "up" and t["to_regime"] == 1 for t in d["transitions"])


def test_explain_prints_what_the_estimator_saw(wav):
    res = _run(wav, *ARGS, "--explain", "12.0")
    assert res.exit_code == 0, res.output
    out = res.stdout
    assert "t = 11.99" in out or "t = 12.0" in out
    assert "kind: periodic" in out and "register (playing frequency): " in out
    assert "harmonic comb: fundamental" in out and "mode 1 (392.0 Hz)" in out and "noise floor" in out
    _one_line_error(_run(wav, *ARGS, "--explain", "1e6"), "--explain", "1000000")
