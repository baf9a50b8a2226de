"""`artmouth calibrate` (issue 14 item 6): at most three parameters, recovered from a run of known answer."""

from __future__ import annotations

import json

import pytest
import yaml
from click.testing import CliRunner

from artmouth.cli import ArtmouthGroup
from artmouth.commands.calibrate import calibrate_command
from artmouth.instruments.recorder import load_geometry
from artmouth.paths import data_dir, protocols_dir
from artmouth.protocol.loader import load_protocol_text
from artmouth.runner import run_protocol

cli = ArtmouthGroup(name="artmouth", commands={"calibrate": calibrate_command})
TRUE_HALF_WIDTH = 0.55


def _ramp(tmp_path, name: str, geometry: dict, high_pa: float = 380.0):
    geo = tmp_path / f"{name}.yaml"
    geo.write_text(yaml.safe_dump(geometry))
    p = yaml.safe_load((protocols_dir() / "ramp_G4.yaml").read_text())
    p["instrument"]["geometry"] = str(geo)
    p["trajectory"][1].update(up_s=10.0, down_s=10.0, high_pa=high_pa)
    p["safety"]["max_rate_pa_s"] = 1000.0
    out = tmp_path / f"{name}.mcap"
    r = run_protocol(load_protocol_text(yaml.safe_dump(p), name), output=out)
    assert r.status == "complete", r.reason
    return out


@pytest.fixture(scope="module")
def known_run(tmp_path_factory):
    """A ramp of the chamfered head whose jet half-width is 0.55 h instead of the file's."""
    d = tmp_path_factory.mktemp("calibration")
    g = yaml.safe_load((data_dir() / "geometries" / "chamfered.yaml").read_text())
    g["jet"]["half_width_over_h"] = TRUE_HALF_WIDTH
    return d, _ramp(d, "b055", g)


def test_calibrate_recovers_a_known_half_width(known_run):
    d, run = known_run
    out = d / "fitted.yaml"
    r = CliRunner().invoke(cli, ["calibrate", str(run), "--free", "half_width_over_h", "--geometry", "chamfered",
                                 "--max-evaluations", "16", "-o", str(out), "--json"])
    assert r.exit_code == 0, r.output
    res = json.loads(r.stdout)
    assert res["fitted"]["half_width_over_h"] == pytest.approx(TRUE_HALF_WIDTH, abs=0.01)
    assert res["bounds"]["half_width_over_h"] == [0.2, 0.6]  # searched within its physical range
    se = res["standard_error"]["half_width_over_h"]
    assert 0.0 < se < 0.02  # well identified: the thresholds move with it
    assert abs(res["fitted"]["half_width_over_h"] - TRUE_HALF_WIDTH) <= 3 * se  # the truth within its SE
    assert all(v is not None and abs(v) > 1.0 for v in res["sensitivity"]["half_width_over_h"])
    # each point run once (the cache answers repeats), with one noise seed that is not the run's own (1)
    ident = res["identifiability"]
    fit_points = [(tuple(h["values"].values()), h["seed"]) for h in res["history"]]
    assert len(fit_points) == len(set(fit_points)) == res["evaluations"]
    assert res["objective_seed"] != 1 and 1 not in ident["scatter_seeds"]
    assert {h["seed"] for h in res["history"]} == set(ident["scatter_seeds"])
    assert ident["matrix"]["theta_up"]["half_width_over_h"] == res["sensitivity"]["half_width_over_h"][0]
    assert all(ident["scatter"][k] > 0 for k in ("theta_up", "theta_down"))
    assert ident["step_moves_over_scatter"]["half_width_over_h"] >= 3.0  # the step beats the roughness
    assert ident["correlation"] == [[pytest.approx(1.0)]]
    for k in ("theta_up", "theta_down"):
        assert res["achieved"][k] == pytest.approx(res["targets"][k], abs=0.15)
    geo = load_geometry(str(out))  # the output is a geometry file
    assert geo.half_width_over_h == pytest.approx(res["fitted"]["half_width_over_h"], rel=1e-5)
    assert geo.kappa == load_geometry("chamfered").kappa  # everything else as the start file says
    rec = yaml.safe_load(out.read_text())["calibration"]
    assert rec["free"] == ["half_width_over_h"] and rec["targets"] == res["targets"] and rec["run"] == str(run)


def test_a_parameter_without_effect_is_a_one_line_error(known_run, monkeypatch):
    """A free parameter that does not reach the model's sound (here: the labium offset, dropped before the
    model sees it) has zero sensitivity: one error line naming it, exit 2, no file, before the search."""
    import artmouth.instruments as instruments

    real = instruments.RecorderModel

    def deaf(*a, **k):
        k.pop("y0_over_h", None)
        return real(*a, **k)

    monkeypatch.setattr(instruments, "RecorderModel", deaf)
    d, run = known_run
    out = d / "deaf.yaml"
    r = CliRunner().invoke(cli, ["calibrate", str(run), "--free", "y0_over_h", "--geometry", "chamfered",
                                 "--max-evaluations", "6", "-o", str(out)])
    assert r.exit_code == 2, r.output
    lines = [line for line in r.output.splitlines() if line.strip() and not line.startswith(("calibrating", "  "))]
    assert len(lines) == 1 and lines[0].startswith("error: --free = 'y0_over_h'") and "zero sensitivity" in lines[0]
    assert not out.exists()


@pytest.mark.parametrize("args, needle", [
    (["--free", "kappa,y0_over_h,dipole_factor,vortex_alpha"], "at most 3"),
    (["--free", "warp_factor"], "--free"),
    (["--free", "kappa", "--theta-up", "10.6"], "both targets"),
    (["--free", "y0_over_h", "--theta-up", "-3", "--theta-down", "8"], "--theta-up = -3.0"),
    (["--free", "y0_over_h", "--theta-up", "8", "--theta-down", "10"], "--theta-down = 10.0"),
    (["--free", "y0_over_h", "--theta-up", "nan", "--theta-down", "8"], "--theta-up = nan"),
    (["--free", "kappa", "--geometry", "jetdrive_chamfered"], "a field jet.model stability reads"),
])
def test_bad_calibration_requests_are_one_line_errors(known_run, args, needle):
    d, run = known_run
    r = CliRunner().invoke(cli, ["calibrate", str(run), *args, "-o", str(d / "never.yaml")])
    assert r.exit_code == 2, r.output
    lines = [line for line in r.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.output
    assert not (d / "never.yaml").exists()


def test_a_run_without_a_regime_change_is_refused(tmp_path):
    g = yaml.safe_load((data_dir() / "geometries" / "chamfered.yaml").read_text())
    run = _ramp(tmp_path, "low", g, high_pa=100.0)  # theta <= 7: regime 1 only
    out = tmp_path / "x.yaml"
    out.write_text("kept")
    r = CliRunner().invoke(cli, ["calibrate", str(run), "--free", "y0_over_h", "-o", str(out), "--force"])
    assert r.exit_code != 0 and "no up 1 <-> 2 regime change" in r.output, r.output
    assert out.read_text() == "kept"  # nothing written


@pytest.mark.subprocess
@pytest.mark.realtime
@pytest.mark.slow
@pytest.mark.parametrize("sig_name,code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_signal_during_the_search_ends_it_cleanly(known_run, sig_name, code):
    """Ctrl-C (or SIGTERM) at a random moment of the search: one error line, the signal's exit code, no file."""
    import random
    import signal
    import subprocess
    import sys
    import time

    d, run = known_run
    out = d / f"signal_{sig_name}.yaml"
    proc = subprocess.Popen([sys.executable, "-c", "from artmouth.cli import main; main()", "calibrate", str(run),
                             "--free", "y0_over_h", "--geometry", "chamfered", "--max-evaluations", "30",
                             "-o", str(out)], stderr=subprocess.PIPE, text=True)
    first = proc.stderr.readline()  # "calibrating ...": the command is guarded from here on
    assert first.startswith("calibrating"), first
    time.sleep(random.uniform(0.0, 2.0))
    proc.send_signal(getattr(signal, sig_name))
    rest = proc.stderr.read()
    assert proc.wait(timeout=60) == code, rest
    errors = [line for line in rest.splitlines() if line.startswith("error: ")]
    assert errors == [f"error: {sig_name} received: calibration stopped after its last model run, no file written"]
    assert "Traceback" not in rest and not out.exists()


def test_a_missing_threshold_costs_more_than_any_misplaced_one():
    """The search must never prefer a model without the regime change (before this, a model that lost
    its 2 -> 1 change going down cost less than one showing it 0.4 off, and the search went there)."""
    from artmouth.experiments.recorder_calibration import threshold_cost

    targets = {"theta_up": 10.6, "theta_down": 8.6}
    span = 12.7  # the theta the ramp reaches
    worst_shown = threshold_cost({"theta_up": 0.0, "theta_down": span}, targets, 0.05, span)
    lost_one = threshold_cost({"theta_up": 10.6, "theta_down": None}, targets, 0.05, span)
    assert lost_one > worst_shown > threshold_cost({"theta_up": 10.2, "theta_down": 8.2}, targets, 0.05, span)
    assert threshold_cost(targets, targets, 0.05, span) == 0.0


def test_a_point_the_model_refuses_is_a_cost_not_an_abort(known_run, monkeypatch):
    """A jet too long for its taps (or any other ParameterError of the model) at one point of the range
    used to end the whole search with an error; now that point costs more than any run and the search
    goes on."""
    import artmouth.instruments as instruments
    from artmouth.errors import ParameterError
    from artmouth.experiments.recorder_calibration import calibrate, threshold_cost
    from artmouth.io import open_run
    from artmouth.io.acoustic_input import recording_from_run

    real = instruments.RecorderModel

    def refusing(*a, **k):
        if k.get("half_width_over_h", 0.0) > 0.58:
            raise ParameterError("W_m", 0.0045, "a flue-labium distance whose jet needs <= 64 taps")
        return real(*a, **k)

    monkeypatch.setattr(instruments, "RecorderModel", refusing)
    _, run = known_run
    rec = recording_from_run(open_run(run), source=str(run))
    res = calibrate(rec, "G4", "chamfered", ["half_width_over_h"], max_evaluations=6, log=lambda m: None)
    searched = [h for h in res.history if "cost" in h]  # the search's points (not the scatter seeds)
    refused = [h for h in searched if h["refused"]]
    shown = [h for h in searched if not h["refused"]]
    assert refused and shown and "64 taps" in refused[0]["refused"]
    assert min(h["cost"] for h in refused) > max(h["cost"] for h in shown)
    assert res.fitted["half_width_over_h"] <= 0.58
    assert threshold_cost(res.achieved, res.targets, res.tolerance, 1.0) < 1e6
