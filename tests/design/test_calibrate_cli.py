"""`artmouth calibrate`: its text report, what it says of a parameter the run cannot identify, and a stop.

One short ramp of known answer (the chamfered head with a jet half-width of 0.55 h) and one real
search of two model runs; the reporting branches a short search cannot reach (a parameter the
thresholds do not move with, a lost threshold, a signal between model runs) are given to the command
through its search function, the rest of the command (run file, geometry, output file) being real.
"""

from __future__ import annotations

import json
import re
import signal

import pytest
import yaml
from click.testing import CliRunner

from artmouth.cli import ArtmouthGroup
from artmouth.commands.calibrate import _stop_check, calibrate_command
from artmouth.engine.interrupts import STOP
from artmouth.errors import ArtmouthError
from artmouth.experiments import recorder_calibration as rc
from artmouth.instruments.recorder import load_geometry
from artmouth.paths import data_dir, protocols_dir
from artmouth.protocol.loader import load_protocol_text
from artmouth.runner import run_protocol

cli = ArtmouthGroup(name="artmouth", commands={"calibrate": calibrate_command})
TRUE_HALF_WIDTH = 0.55


@pytest.fixture(scope="module")
def ramp(tmp_path_factory):
    """A 20 s up/down ramp of the chamfered head whose jet half-width is 0.55 h (the file says 0.6125)."""
    d = tmp_path_factory.mktemp("calibrate_cli")
    g = yaml.safe_load((data_dir() / "geometries" / "chamfered.yaml").read_text())
    g["jet"]["half_width_over_h"] = TRUE_HALF_WIDTH
    geo = d / "b055.yaml"
    geo.write_text(yaml.safe_dump(g))
    p = yaml.safe_load((protocols_dir() / "ramp_G4.yaml").read_text())
    p["instrument"]["geometry"] = str(geo)
    p["trajectory"][1].update(up_s=10.0, down_s=10.0, high_pa=380.0)
    p["safety"]["max_rate_pa_s"] = 1000.0
    out = d / "b055.mcap"
    r = run_protocol(load_protocol_text(yaml.safe_dump(p), "b055"), output=out)
    assert r.status == "complete", r.reason
    return out


def invoke(run, out, *extra):
    return CliRunner().invoke(cli, ["calibrate", str(run), "--free", "half_width_over_h", "--geometry", "chamfered",
                                    "-o", str(out), *extra])


def test_text_report_of_a_short_search(ramp, tmp_path):
    out = tmp_path / "fitted.yaml"
    r = invoke(ramp, out, "--max-evaluations", "2")
    assert r.exit_code == 0, r.output
    assert r.stderr.startswith("calibrating half_width_over_h of ") and str(ramp) in r.stderr.splitlines()[0]
    lines = r.stdout.splitlines()
    assert len(lines) == 5, r.stdout
    m = re.fullmatch(r"half_width_over_h: ([\d.]+) -> ([\d.]+) \+- ([\d.e-]+) \(1 SE, from the thresholds' seed "
                     r"scatter\) \(range 0.2-0.6\)", lines[0])
    assert m, lines[0]
    start, fitted, se = map(float, m.groups())
    assert start == pytest.approx(load_geometry("chamfered").half_width_over_h, rel=1e-4)  # the file's value
    assert abs(fitted - TRUE_HALF_WIDTH) < abs(min(start, 0.6) - TRUE_HALF_WIDTH)  # moved towards the truth
    assert 0 < se < 0.02  # the thresholds move with the half-width: identified
    m = re.fullmatch(r"  sensitivity step ([\d.]+) \(a threshold moves ([\d.]+) x its seed scatter over it: above "
                     r"the objective's roughness\)", lines[1])
    assert m and float(m.group(2)) >= 5.0, lines[1]
    for line, key in zip(lines[2:4], ("theta_up", "theta_down"), strict=True):
        m = re.fullmatch(rf"{key}: target ([\d.]+), model ([\d.]+), seed scatter ([\d.]+); sensitivity "
                         r"d/dhalf_width_over_h ([-\d.e]+)", line)
        assert m, line
        assert float(m.group(2)) == pytest.approx(float(m.group(1)), abs=0.5)
    m = re.fullmatch(r"(\d+) model runs \(each point once; (\d+) repeats answered by the cache; objective seed 7919, "
                     rf"scatter seeds \[7920, 7921, 7922, 7923\]\) in [\d.]+ s; wrote {re.escape(str(out))}", lines[4])
    assert m, lines[4]
    runs = int(m.group(1))
    assert runs >= 2 + 4  # the search's two points, the four scatter seeds at the fit, the sensitivity steps
    geo = load_geometry(str(out))  # a geometry file, with the printed value
    assert geo.half_width_over_h == pytest.approx(fitted, rel=2e-4)
    rec = yaml.safe_load(out.read_text())["calibration"]
    assert rec["free"] == ["half_width_over_h"] and rec["evaluations"] == runs and rec["run"] == str(ramp)
    assert rec["objective_seed"] == 7919 and "seed" in rec["standard_error_method"]


def fake_result(sensitivity, se=float("inf"), theta_down=None) -> rc.CalibrationResult:
    return rc.CalibrationResult(
        free=["half_width_over_h"], start={"half_width_over_h": 0.6}, fitted={"half_width_over_h": 0.58},
        bounds={"half_width_over_h": (0.2, 0.6)}, targets={"theta_up": 10.05, "theta_down": 8.51},
        achieved={"theta_up": 10.2, "theta_down": theta_down}, tolerance=0.05, evaluations=3, wall_s=0.1,
        geometry="chamfered", fingering="G4", standard_error={"half_width_over_h": se},
        sensitivity={"half_width_over_h": sensitivity}, objective_seed=7919,
        identifiability={"scatter": {"theta_up": 0.004, "theta_down": None},
                         "matrix": {"theta_up": {"half_width_over_h": sensitivity[0]},
                                    "theta_down": {"half_width_over_h": sensitivity[1]}},
                         "step": {"half_width_over_h": 0.08}, "step_moves_over_scatter": {"half_width_over_h": None},
                         "scatter_seeds": [7919, 7920], "correlation": None, "method": "test"})


@pytest.mark.parametrize("sensitivity, says", [
    ([None, 12.0], "standard error not defined (a threshold is lost at the sensitivity step, or has no scatter)"),
], ids=["narrow"])
def test_an_undefined_standard_error_is_explained(ramp, tmp_path, monkeypatch, sensitivity, says):
    monkeypatch.setattr(rc, "calibrate", lambda *a, **k: fake_result(sensitivity))
    out = tmp_path / "fitted.yaml"
    r = invoke(ramp, out)
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[0] == f"half_width_over_h: 0.6 -> 0.58 {says} (range 0.2-0.6)"
    assert lines[1] == ("  sensitivity step 0.08 (a threshold moves - x its seed scatter over it: above the "
                        "objective's roughness)")
    assert lines[2] == "theta_up: target 10.050, model 10.200, seed scatter 0.004; sensitivity d/dhalf_width_over_h -"
    assert lines[3] == "theta_down: target 8.510, model -, seed scatter -; sensitivity d/dhalf_width_over_h 12"
    rec = yaml.safe_load(out.read_text())["calibration"]
    assert rec["standard_error"] == {"half_width_over_h": None} and rec["achieved"]["theta_down"] is None
    d = json.loads(invoke(ramp, tmp_path / "j.yaml", "--json").stdout)
    assert d["standard_error"] == {"half_width_over_h": None}  # JSON has no infinity
    assert d["output"] == str(tmp_path / "j.yaml")


def test_a_signal_between_model_runs_stops_with_its_code_and_no_file(ramp, tmp_path, monkeypatch):
    def search(*a, checkpoint, **k):
        assert STOP.guarded  # the command records signals from its start: raising one here cannot kill pytest
        signal.raise_signal(signal.SIGTERM)
        checkpoint()  # between two model runs
        raise AssertionError("the checkpoint let the search go on after a signal")

    monkeypatch.setattr(rc, "calibrate", search)
    out = tmp_path / "never.yaml"
    r = invoke(ramp, out)
    assert r.exit_code == 143, r.output
    lines = [line for line in r.stderr.splitlines() if line.startswith("error: ")]
    assert lines == ["error: SIGTERM received: calibration stopped after its last model run, no file written"]
    assert not out.exists() and not list(tmp_path.iterdir())
    assert not STOP.set  # the in-process command gave the flag back


def test_stop_check_passes_without_a_signal_and_raises_with_one(monkeypatch):
    monkeypatch.setattr(STOP, "signum", None)
    _stop_check()  # no signal: the search goes on
    monkeypatch.setattr(STOP, "signum", signal.SIGINT)
    with pytest.raises(ArtmouthError, match="^SIGINT received: calibration stopped") as exc:
        _stop_check()
    assert exc.value.exit_code == 130
