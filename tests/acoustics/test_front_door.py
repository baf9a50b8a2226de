"""`artmouth analyze` through the one front door (artmouth/sources/front_door.py): the same result as the
WAV stream, DAQ files by channel name at their own rates, a separate pressure log on its own clock,
calibration stated in the JSON and on the axes, doubtful mappings warned, bad inputs one error line."""

import json
import sys

import numpy as np
import pytest
import soundfile as sf
from click.testing import CliRunner
from scipy.io import wavfile

from artmouth.cli import main
from artmouth.sources.front_door import Calibration, analyze_path


def _synth():
    return sys.modules["acoustics_synthetic"]  # loaded by this folder's conftest.py


@pytest.fixture(scope="module")
def ramp():
    s = _synth()
    return s.ramp_recording(s.Truth(), duration_s=16, fs_pm=25_000)


ARGS = ["--f1", "392", "--W", "0.0045"]


def _run(*args):
    return CliRunner().invoke(main, ["analyze", *[str(a) for a in args]])


def _ups(d):
    return {(t["from_regime"], t["to_regime"]): t["theta"] for t in d["transitions"] if t["direction"] == "up"}


def _one_line_error(res, *fragments):
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in res.output, res.stderr
    for f in fragments:
        assert f in lines[0], lines[0]


def test_the_front_door_gives_the_wav_streams_result(ramp, tmp_path):
    from artmouth.acoustics.stream import analyze_file

    s = _synth()
    path = tmp_path / "rec.wav"
    pm = np.interp(np.arange(len(ramp.acoustic_pa)) / 50_000, np.arange(len(ramp.mouth_pa)) / 25_000, ramp.mouth_pa)
    data = np.stack([ramp.acoustic_pa / 2000.0, pm / 2000.0], axis=1)
    wavfile.write(path, 50_000, np.round(data * 32767).astype(np.int16))
    old = analyze_file(path, acoustic_scale=2000.0, mouth_scale=2000.0, f1_hz=s.F1, W_m=s.W)
    stats: dict = {}
    new = analyze_path(path, acoustic=0, mouth=1, calibration=Calibration(2000.0, "given", 2000.0), f1_hz=s.F1,
                       W_m=s.W, stats=stats)
    a, b = old.to_dict(), new.to_dict()
    extra = set(b["recording"]) - set(a["recording"])
    assert extra == {"format", "mouth_calibration", "t0_s"}
    for k in extra:
        b["recording"].pop(k)
    assert (a["recording"].pop("acoustic_channel"), b["recording"].pop("acoustic_channel")) == ("channel 0", "0")
    assert (a["recording"].pop("mouth_channel"), b["recording"].pop("mouth_channel")) == ("channel 1", "1")
    assert b["recording"]["calibration"] == "given"
    b["recording"]["calibration"] = a["recording"]["calibration"]
    assert a == b
    assert stats["blocks"] == 4 and stats["block_samples"] == 250_000  # 16 s in 5 s blocks


def test_a_tdms_file_by_channel_names_at_two_rates(ramp, tmp_path):
    from nptdms import ChannelObject, GroupObject, TdmsWriter

    p = tmp_path / "daq.tdms"
    with TdmsWriter(str(p)) as w:
        w.write_segment([GroupObject("DAQ"),
                         ChannelObject("DAQ", "Pm", ramp.mouth_pa / 100, properties={"wf_increment": 1 / 25_000}),
                         ChannelObject("DAQ", "mic", ramp.acoustic_pa, properties={"wf_increment": 1 / 50_000})])
    res = _run(p, "--acoustic-channel", "DAQ/mic", "--mouth-channel", "DAQ/Pm", "--pm-gain", "100",
               "--acoustic-scale", "1", *ARGS, "--json", "-")
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["schema"] == "artmouth.analysis/2"
    r = d["recording"]
    assert (r["acoustic_rate_hz"], r["mouth_rate_hz"]) == (50_000, 25_000)
    assert r["acoustic_channel"] == "DAQ/mic" and r["mouth_channel"] == "DAQ/Pm" and r["format"] == "tdms"
    assert r["calibration"] == "--acoustic-scale 1 Pa per unit" and r["level_reference"] == "dB re 20 uPa"
    assert abs(_ups(d)[(1, 2)] - 10.6) < 0.1
    _one_line_error(_run(p, "--acoustic-channel", "DAQ/mic", "--mouth-channel", "DAQ/pressure", *ARGS),
                    "--mouth-channel", "'DAQ/pressure'", "'DAQ/Pm', 'DAQ/mic'")


def test_a_separate_pressure_log_with_offset_and_drift(ramp, tmp_path):
    sound = tmp_path / "mic.flac"
    sf.write(sound, ramp.acoustic_pa / 1000, 50_000, subtype="PCM_24")
    # the logger's clock: t_log = 12.5 s + t (1 + 300 ppm); it logs at 1 kHz from t_log = 10 s to 40 s
    tl = np.arange(10.0, 40.0, 1e-3)
    ts = (tl - 12.5) / (1 + 300e-6)
    pm = np.interp(ts, np.arange(len(ramp.mouth_pa)) / 25_000, ramp.mouth_pa)
    log = tmp_path / "logger.csv"
    log.write_text("time_s,p_mouth\n" + "\n".join(f"{a:.6f},{b:.6f}" for a, b in zip(tl, pm, strict=True)) + "\n")
    res = _run(sound, "--acoustic-scale", "1000", "--pm-log", log, "--pm-channel", "p_mouth",
               "--pm-offset", "12.5", "--pm-drift", "300", *ARGS, "--json", "-")
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["recording"]["mouth_rate_hz"] == pytest.approx(1000)
    assert d["recording"]["pm_log"] == str(log) and d["recording"]["pm_drift_ppm"] == 300
    assert abs(_ups(d)[(1, 2)] - 10.6) < 0.1
    _one_line_error(_run(sound, "--pm-log", log, "--pm-offset", "100", *ARGS), "--pm-log logger.csv",
                    "do not overlap")
    _one_line_error(_run(sound, "--pm-log", log, "--pm-channel", "Pm", *ARGS), "--pm-channel", "'p_mouth'")


def test_uncalibrated_says_so_in_the_json_and_on_the_axes(ramp, tmp_path):
    from artmouth.acoustics.plotting import plot_spectrogram, plot_transition_diagram

    s = _synth()
    p = tmp_path / "rec.wav"
    wavfile.write(p, 50_000, np.stack([ramp.acoustic_pa[::2] / 1000, ramp.mouth_pa], 1)[:, ::-1].astype(np.float32))
    res = _run(p, "--acoustic-channel", "1", "--mouth-channel", "0", *ARGS, "--json", "-")
    assert res.exit_code == 0, res.output
    rec = json.loads(res.stdout)["recording"]
    assert rec["calibration"] == "uncalibrated" and rec["level_reference"] == "dB FS"
    summary = _run(p, "--acoustic-channel", "1", "--mouth-channel", "0", *ARGS).stdout
    assert "(microphone uncalibrated: levels in dB FS;" in summary
    result = analyze_path(p, acoustic=1, mouth=0, f1_hz=s.F1, W_m=s.W)
    assert plot_transition_diagram(result).get_ylabel() == "amplitude (dB FS)"
    ax = plot_spectrogram(result)
    assert ax.figure.axes[-1].get_ylabel() == "dB FS"
    calibrated = analyze_path(p, acoustic=1, mouth=0, f1_hz=s.F1, W_m=s.W, calibration=Calibration(1000.0, "x"))
    assert plot_transition_diagram(calibrated).get_ylabel() == "amplitude (dB re 20 \u00b5Pa)"


def test_calibrations_and_their_bad_inputs(ramp, tmp_path):
    p = tmp_path / "rec.wav"
    x = np.stack([ramp.acoustic_pa[::2] / 1000, ramp.mouth_pa], 1).astype(np.float32)  # both at 25 kHz
    wavfile.write(p, 25_000, x)
    t = np.arange(50_000) / 25_000
    cal = tmp_path / "cal94.wav"  # 1.0024 Pa rms read through 1000 Pa per unit: amplitude 1.0024 * sqrt2 / 1000
    wavfile.write(cal, 25_000, np.stack([np.sqrt(2) * 1.0024e-3 * np.sin(2 * np.pi * 1000 * t)] * 2, 1)
                  .astype(np.float32))
    res = _run(p, "--mic-calibrator", cal, "--calibrator-db", "94", *ARGS, "--json", "-")
    assert res.exit_code == 0, res.output
    rec = json.loads(res.stdout)["recording"]
    assert rec["calibration"].startswith("calibrator 94 dB at 100")
    assert float(rec["calibration"].split(": ")[-1].split()[0]) == pytest.approx(1000, rel=1e-4)
    res = _run(p, "--mic-sensitivity-mv-pa", "1", "--adc-full-scale-v", "1", *ARGS, "--json", "-")
    assert json.loads(res.stdout)["recording"]["calibration"].endswith(": 1000 Pa per unit")
    noise = tmp_path / "noise.wav"
    wavfile.write(noise, 25_000, np.random.default_rng(0).standard_normal((50_000, 2)).astype(np.float32))
    _one_line_error(_run(p, "--mic-calibrator", noise, "--calibrator-db", "94", *ARGS), "--mic-calibrator noise.wav",
                    "not a calibrator tone")
    _one_line_error(_run(p, "--mic-calibrator", cal, "--calibrator-db", "90", *ARGS), "--calibrator-db", "94 or 114")
    _one_line_error(_run(p, "--acoustic-scale", "1000", "--mic-sensitivity-mv-pa", "1", *ARGS),
                    "--mic-sensitivity-mv-pa", "one microphone calibration")
    _one_line_error(_run(p, "--align", *ARGS), "--align", "with --pm-log")
    _one_line_error(_run(p, "--mic-sensitivity-mv-pa", "12", *ARGS), "--adc-full-scale-v", "with --mic-sensitivity")
    (tmp_path / "x.flac").write_bytes(b"\0" * 100)
    _one_line_error(_run(tmp_path / "x.flac", *ARGS), "x.flac")
    (tmp_path / "x.xyz").write_bytes(b"\0" * 100)
    _one_line_error(_run(tmp_path / "x.xyz", *ARGS), "unsupported recording type '.xyz'", "tdms")
    _one_line_error(_run(p, "--acoustic-channel", "mic", *ARGS), "--acoustic-channel", "'mic'", "index 0..1")


def test_doubtful_mappings_are_warned(ramp, tmp_path):
    p = tmp_path / "clip.wav"  # Pm through a 250 Pa sensor range: clipped at the top of the ramp
    x = np.stack([ramp.acoustic_pa[::2] / 1000, np.minimum(ramp.mouth_pa / 250, 1.0)], 1)
    wavfile.write(p, 25_000, np.clip(np.round(x * 32767), -32768, 32767).astype(np.int16))
    res = _run(p, "--acoustic-scale", "1000", "--pm-gain", "250", *ARGS)
    assert res.exit_code == 0, res.output
    warnings = [ln for ln in res.stderr.splitlines() if ln.startswith("warning:")]
    assert len(warnings) == 1 and "'1' is at full scale in" in warnings[0], res.stderr
    swapped = tmp_path / "swapped.wav"  # the microphone where the mouth pressure should be
    wavfile.write(swapped, 25_000, np.stack([ramp.mouth_pa, ramp.acoustic_pa[::2]], 1).astype(np.float32))
    res = _run(swapped, "--acoustic-scale", "1", *ARGS)
    warnings = [ln for ln in res.stderr.splitlines() if ln.startswith("warning:")]
    assert len(warnings) == 1 and "mouth pressure channel '1' has a negative or zero mean" in warnings[0], res.stderr


def test_lab_uncertainties_enter_the_budgets(ramp, tmp_path):
    p = tmp_path / "rec.wav"
    wavfile.write(p, 25_000, np.stack([ramp.acoustic_pa[::2], ramp.mouth_pa], 1).astype(np.float32))
    res = _run(p, "--acoustic-scale", "1", "--w-uncertainty-m", "2e-4", "--sensor-bandwidth-hz", "2", *ARGS,
               "--json", "-")
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["settings"]["w_uncertainty_m"] == 2e-4 and d["settings"]["sensor_bandwidth_hz"] == 2
    b = next(b for b in d["uncertainty_budgets"] if b["quantity"] == "theta_up" and b["pair"] == "1<->2")
    terms = {t["name"]: t for t in b["terms"]}
    assert terms["W"]["u"] == pytest.approx(b["value"] * 2e-4 / 0.0045)
    rate = next(t for t in d["transitions"] if t["direction"] == "up" and t["to_regime"] == 2)["theta_rate_per_s"]
    assert terms["pressure sensor bandwidth"]["u"] == pytest.approx(rate / (2 * np.pi * 2))
    _one_line_error(_run(p, "--sensor-bandwidth-hz", "-3", *ARGS), "sensor_bandwidth_hz", "-3")


def test_a_mono_file_end_to_end_acoustic_only(ramp, tmp_path):
    """A one-channel recording (no mouth pressure, no W): register changes against time, uncalibrated."""
    from PIL import Image

    p = tmp_path / "mono.flac"
    sf.write(p, ramp.acoustic_pa / 1000, 50_000, subtype="PCM_24")
    figs = tmp_path / "figs"
    res = _run(p, "--f1", "392", "--json", "-", "--figures", figs)
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    rec = d["recording"]
    assert rec["mode"] == "acoustic_only" and "mouth_channel" not in rec and rec["calibration"] == "uncalibrated"
    assert d["theta_range"] == [None, None]
    changes = [(t["from_regime"], t["to_regime"]) for t in d["transitions"]]
    assert (1, 2) in changes and (2, 1) in changes
    up = next(t for t in d["transitions"] if (t["from_regime"], t["to_regime"]) == (1, 2))
    assert up["theta"] is None and abs(up["time_s"] - 5.3) < 0.5  # theta 10.6 is reached at 5.3 s
    assert sorted(x.name for x in figs.iterdir()) == ["mode_levels.png", "pitch.png", "spectrogram.png"]
    assert Image.open(figs / "mode_levels.png").size[0] >= 1600
    assert "warning: no W" not in res.stderr  # no Pm: theta needs more than W
    from artmouth.acoustics.plotting import plot_mode_levels

    assert plot_mode_levels(analyze_path(p, mouth=None, f1_hz=392.0)).get_ylabel() == "amplitude (dB FS)"
    _one_line_error(_run(p, "--mouth-channel", "1", "--f1", "392"), "--mouth-channel", "'1'", "index 0..0")


def test_several_notes_from_the_command_line(tmp_path):
    """--per-note and --fingerings on a mono FLAC of two notes: the notes in the JSON; a bad track is one
    error line naming it."""
    fs, parts = 44_100, []
    for f1 in (392.0, 523.25):  # G4 then C5, each in register 1 then 2, 0.5 s of silence after
        for reg in (1, 2):
            t = np.arange(int(1.5 * fs)) / fs
            parts.append(sum(10 ** (-8 * (k - 1) / 20) * np.sin(2 * np.pi * k * reg * f1 * t) for k in (1, 2, 3)))
        parts.append(np.zeros(int(0.5 * fs)))
    x = np.concatenate(parts) + 1e-4 * np.random.default_rng(1).standard_normal(sum(len(q) for q in parts))
    p = tmp_path / "notes.flac"
    sf.write(p, x / 4, fs, subtype="PCM_24")
    res = _run(p, "--f1", "392", "--per-note", "--json", "-")
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert [n["note"] for n in d["notes"]] == ["G4", "C5"]
    assert [(c["from_regime"], c["to_regime"]) for c in d["register_changes"]
            if c["from_regime"] and c["to_regime"]] == [(1, 2), (1, 2)]
    track = tmp_path / "track.csv"
    track.write_text("t_start_s,t_stop_s,fingering\n0,3.2,G4\n3.4,6.8,C5\n")
    res = _run(p, "--f1", "392", "--fingerings", track, "--json", "-")
    assert res.exit_code == 0, res.output
    assert [n["register_reference"] for n in json.loads(res.stdout)["notes"]] == ["fingering", "fingering"]
    track.write_text("t_start_s,t_stop_s,fingering\n0,3.2,X4\n")
    _one_line_error(_run(p, "--f1", "392", "--fingerings", track), "--fingerings", "X4")


# ---------------------------------------------------------------------- one front door for runs, too

SHORT_RUN = ("version: 1\ninstrument: {model: recorder, fingering: G4, geometry: chamfered}\n"
             "trajectory:\n  - {type: ramp, from_pa: 10, to_pa: 300, duration_s: 2.0}\n"
             "safety: {max_pressure_pa: 1000, max_rate_pa_s: 1000}\n")


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    from artmouth.protocol.loader import load_protocol_text
    from artmouth.runner import run_protocol

    return run_protocol(load_protocol_text(SHORT_RUN, "short"), output=tmp_path_factory.mktemp("fd") / "r.mcap").output


def test_analyze_and_the_reports_open_a_run_through_the_same_front_door(short_run, monkeypatch):
    """`artmouth analyze RUN.mcap` and a report's load_run open the file with io.acoustic_input.open_mcap and
    analyse it with io.acoustic_input.stream_run, the same two functions (spied on), with the same numbers."""
    import artmouth.io.acoustic_input as front
    from artmouth.report.loaded_run import load_run

    calls: list[tuple[str, object]] = []
    opener, analyser = front.open_mcap, front.stream_run

    def open_spy(path):
        calls.append(("open", str(path)))
        return opener(path)

    def stream_spy(run, *a, **k):
        calls.append(("stream", type(run).__name__))
        return analyser(run, *a, **k)

    monkeypatch.setattr(front, "open_mcap", open_spy)
    monkeypatch.setattr(front, "stream_run", stream_spy)
    res = _run(short_run, "--json", "-")
    assert res.exit_code == 0, res.output
    by_analyze, calls[:] = list(calls), []
    report = load_run(short_run)
    by_report = list(calls)
    assert by_analyze == by_report == [("open", str(short_run)), ("stream", "Run")]
    d = json.loads(res.stdout)
    assert d["transitions"] == report.result.to_dict()["transitions"]
    assert report.control_variable is not None and report.control_variable.symbol == "theta"


def test_the_other_run_readers_are_gone():
    """The whole-array readers the reports and analyze once had (and the private openers) are deleted: no
    definition, import or use of them in the package, the benches, the tools or the tests."""
    import ast
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    gone = {"load_mcap", "load_any", "analyze_any", "stream_mcap"}
    hits = []
    for folder in ("artmouth", "bench", "tools", "tests"):
        for p in (root / folder).rglob("*.py"):
            if p.resolve() == Path(__file__).resolve():
                continue
            for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
                name = (node.name if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) else
                        node.id if isinstance(node, ast.Name) else
                        node.attr if isinstance(node, ast.Attribute) else None)
                names = [a.name for a in node.names] if isinstance(node, ast.ImportFrom) else [name]
                hits += [f"{p.relative_to(root)}:{node.lineno}: {n}" for n in names if n in gone]
    assert not hits, hits
    import artmouth.io.acoustic_input as front
    import artmouth.report.loaded_run as loaded

    assert not any(hasattr(front, n) for n in gone) and not hasattr(front, "_open")
    assert loaded._open.__code__.co_names.count("open_mcap") == 1  # the report's opener is the front door's


def _log_slope(cv, k, pm_pa, h=1e-6):
    """d ln value / d ln k of a control variable at ``pm_pa``, numerically (central difference)."""
    x0 = {"pm_pa": pm_pa, **cv.inputs()}

    def f(x):
        args = {**x0, k: x}
        pm = args.pop("pm_pa")
        return float(type(cv)(**args).value(pm))

    return (np.log(f(x0[k] * (1 + h))) - np.log(f(x0[k] * (1 - h)))) / (np.log(1 + h) - np.log(1 - h))


def test_control_variables_known_answers():
    """theta = sqrt(2 Pm / rho) / (f1 W) and gamma = Pm / pM at known points; their inverses; the stated
    logarithmic sensitivities equal the numerical ones."""
    from artmouth.acoustics.control_variable import (
        ControlVariable,
        JetVelocityRatio,
        PressureRatio,
        pressure_uncertainty,
        scatter,
    )

    th = JetVelocityRatio(400.0, 4.5e-3, 1.2)
    # Pm = 240 Pa: Uj = sqrt(400) = 20 m/s, theta = 20 / (400 * 4.5e-3) = 11.111
    assert float(th.value(240.0)) == pytest.approx(20.0 / 1.8, rel=1e-15)
    assert float(th.pressure_for(20.0 / 1.8)) == pytest.approx(240.0, rel=1e-12)
    assert float(th.value(-5.0)) == 0.0  # a suction gives no jet
    gm = PressureRatio(2000.0)
    assert float(gm.value(500.0)) == 0.25 and float(gm.pressure_for(0.25)) == 500.0
    for cv in (th, gm):
        assert isinstance(cv, ControlVariable) and cv.unit == "" and cv.name
        for k, s in cv.sensitivities().items():
            assert _log_slope(cv, k, 240.0) == pytest.approx(s, abs=1e-6), (cv.symbol, k)
    assert th.symbol == "theta" and gm.symbol == "gamma"
    # a 2 Pa error at 240 Pa scatters theta by theta * 2 / (2 * 240), gamma by gamma * 2 / 240
    assert scatter(th, 11.0, 240.0, 2.0) == pytest.approx(11.0 / 240.0, rel=1e-15)
    assert scatter(gm, 0.12, 240.0, 2.0) == pytest.approx(0.12 * 2.0 / 240.0, rel=1e-15)
    assert pressure_uncertainty(th, 10.0, 0.1, 200.0) == pytest.approx(4.0, rel=1e-15)
    assert np.isnan(pressure_uncertainty(th, 0.0, 0.1, 200.0))


def test_the_resolver_decides_f1_w_and_rho_once():
    """Given values beat the metadata, the metadata beats the fingering's note; without W no control
    variable; the live view's instrument is the offline one (same rho from the logged environment)."""
    from artmouth.acoustics.control_variable import resolve_instrument
    from artmouth.acoustics.readers import note_frequency
    from artmouth.engine.analysis_subscriber import _instrument

    env = {"temperature_c": 30.0, "relative_humidity": 0.5, "pressure_pa": 95_000.0, "source": "measured"}
    meta = {"instrument": {"f1_hz": 403.7, "W_m": 4.5e-3, "fingering": "G4", "geometry": "chamfered",
                           "mode_frequencies_hz": [403.7, 810.0], "rho_kg_m3": 1.2}, "environment": env}
    r = resolve_instrument(meta)
    assert (r.f1_hz, r.W_m, r.mode_frequencies_hz, r.fingering) == (403.7, 4.5e-3, (403.7, 810.0), "G4")
    assert r.labels == {"fingering": "G4", "geometry": "chamfered"}
    assert r.rho_kg_m3 < 1.12 and r.environment["density_from"].startswith("environment")  # warm, thin air
    cv = r.control_variable
    assert cv is not None and cv.inputs() == {"f1_hz": 403.7, "W_m": 4.5e-3, "rho_kg_m3": r.rho_kg_m3}
    assert resolve_instrument(meta, f1_hz=390.0, W_m=5e-3, rho_kg_m3=1.3).control_variable.inputs() == \
        {"f1_hz": 390.0, "W_m": 5e-3, "rho_kg_m3": 1.3}
    bare = resolve_instrument({"instrument": {"fingering": "G4"}})
    assert bare.f1_hz == note_frequency("G4") and bare.W_m is None and bare.control_variable is None
    assert resolve_instrument(None).f1_hz is None and resolve_instrument(None).control_variable is None
    live = _instrument(meta)
    assert live == {"f1_hz": 403.7, "W_m": 4.5e-3, "rho_kg_m3": r.rho_kg_m3, "mode_frequencies_hz": (403.7, 810.0)}
    assert _instrument({"instrument": {"fingering": "G4"}}) is None  # no W: the live view stays off
