"""`artmouth design ...` / `artmouth identify ...`: outputs, MCAP round trip, one-line errors with exit 2."""

import json
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner
from design_helpers import experiment_run

from artmouth.cli import ArtmouthGroup
from artmouth.commands.design import design
from artmouth.commands.identify import identify

cli = ArtmouthGroup(name="artmouth", commands={"design": design, "identify": identify})


def run(args):
    return CliRunner().invoke(cli, args)


def test_bode_prints_gain_difference_and_margins(tmp_path):
    r = run(["design", "bode", "--points", "10,3000", "--controller", "fixed", "-o", str(tmp_path / "f11.png")])
    assert r.exit_code == 0, r.output
    assert "24.77 dB" in r.output and "GM 2.14 dB" in r.output
    assert (tmp_path / "f11.png").stat().st_size > 10_000
    d = json.loads(run(["design", "bode", "--points", "10,3000", "--json"]).output)
    assert abs(d["gain_difference"]["formula_db"] - 25) < 1


def test_bode_with_the_windway_reports_the_resonance_and_the_unstable_point(tmp_path):
    """Issue 14 item 2: the paper's adaptive PI + dither with the chamfered head's windway attached."""
    args = ["design", "bode", "--points", "10,300,3000", "--controller", "adaptive-dither", "--windway", "chamfered"]
    d = json.loads(run(args + ["--json"]).output)
    assert abs(d["windway"]["helmholtz_hz"] - 125.7) < 0.5
    assert [m["closed_loop_stable"] for m in d["margins"]] == [False, True, True]
    r = run(args + ["-o", str(tmp_path / "ww.png")])
    assert r.exit_code == 0, r.output
    assert "cavity-windway resonance 125.7 Hz" in r.output and "UNSTABLE" in r.output
    assert (tmp_path / "ww.png").stat().st_size > 10_000
    both = CliRunner().invoke(cli, args + ["--json", "-o", str(tmp_path / "ww2.png")])
    assert json.loads(both.stdout)["windway"] and "figure written" in both.stderr  # stdout: one JSON object
    bad = run(["design", "bode", "--windway", "nope"])
    assert bad.exit_code == 2 and bad.output.startswith("error: geometry = 'nope'")


def test_step_and_nichols_json():
    d = json.loads(run(["design", "step", "--points", "10,3000", "--controller", "adaptive", "--json"]).output)
    rise = [s["rise_time_s"] for s in d["steps"]]
    assert 0.7 < rise[0] / rise[1] < 1.4
    d = json.loads(run(["design", "nichols", "--points", "3000", "--controller", "kp=0.3,ki=700", "--json"]).output)
    assert d["analyses"][0]["oscillates"] and 30 < d["analyses"][0]["predicted"]["frequency_hz"] < 60


@pytest.mark.parametrize("args, needle", [
    (["design", "bode", "--points", "10,0"], "--points"),
    (["design", "bode", "--points", "10,-3"], "> 0 Pa"),
    (["design", "bode", "--points", "abc"], "--points"),
    (["design", "step", "--controller", "kp=10,ki=700"], "unstable"),
    (["design", "step", "--controller", "kp=3,ki=700,kd=0.001"], "improper"),
    (["design", "step", "--controller", "open-loop"], "open-loop"),
    (["design", "bode", "--controller", "nonsense"], "--controller"),
    (["design", "tune", "--gain-margin", "-2"], "gain_margin_db"),
])
def test_bad_input_one_line_exit_2(args, needle):
    r = run(args)
    assert r.exit_code == 2, r.output
    lines = [line for line in r.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.output


def test_identify_from_mcap_runs(tmp_path):
    arm = experiment_run("armature").save(tmp_path / "arm.mcap")
    r = run(["identify", "armature", str(arm), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert abs(d["frequency_hz"]["value"] / 240 - 1) < 0.05 and d["frequency_hz"]["stderr"] > 0
    proc = experiment_run("process").save(tmp_path / "proc.mcap")
    r = run(["identify", "process", str(proc)])
    assert r.exit_code == 0 and "exponent" in r.output and "±" in r.output, r.output
    # the kv run needs its supply pressure from the run's metadata
    r = run(["identify", "kv", str(experiment_run("kv").save(tmp_path / "kv.mcap")), "--json"])
    assert r.exit_code == 0 and abs(json.loads(r.output)["kv"]["value"] / 0.052 - 1) < 0.05


def test_identify_valve_per_supply_from_experiment_command(tmp_path):
    r = run(["design", "experiment", "valve", "-o", str(tmp_path / "v.mcap")])
    assert r.exit_code == 0, r.output
    files = sorted(tmp_path.glob("v-*bar.mcap"))
    assert len(files) == 5
    r = run(["identify", "valve", str(tmp_path / "v-0.5bar.mcap"), str(tmp_path / "v-1.5bar.mcap"), "--json"])
    assert r.exit_code == 0, r.output
    sup = json.loads(r.output)["supplies"]
    assert [s["p1_rel_bar"] for s in sup] == [0.5, 1.5]
    assert sup[0]["onset_ma"]["value"] > sup[1]["onset_ma"]["value"]  # fig. 5: higher supply opens earlier


def test_identify_run_without_needed_signal(tmp_path):
    run_ = experiment_run("armature")
    arrays = {k: v for k, v in run_.arrays.items() if k != "opening"}
    np.savez(tmp_path / "no_opening.npz", **arrays, metadata=json.dumps(run_.metadata))
    r = run(["identify", "armature", str(tmp_path / "no_opening.npz")])
    assert r.exit_code == 2 and r.output.startswith("error: ") and "opening" in r.output, r.output
    r = run(["identify", "kv", str(tmp_path / "missing.mcap")])
    assert r.exit_code == 2 and "no such file" in r.output


def test_experiment_profile_is_yaml():
    import yaml

    r = run(["design", "experiment", "process", "--profile"])
    assert r.exit_code == 0, r.output
    doc = yaml.safe_load(r.output)
    assert doc["controller"]["type"] == "open-loop" and len(doc["command"]) > 30


@pytest.mark.subprocess
def test_real_process_stderr_one_line():
    code = ("from artmouth.cli import main; from artmouth.commands.design import design; "
            "from artmouth.commands.identify import identify; "
            "main.add_command(design); main.add_command(identify); main()")
    p = subprocess.run([sys.executable, "-c", code, "design", "step", "--points", "0,3000"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and p.stdout == ""
    assert len(p.stderr.strip().splitlines()) == 1 and p.stderr.startswith("error: ")


def test_tune_all_points_json():
    r = run(["design", "tune", "--points", "10,3000", "--all-points", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["pi"]["margins"]["gain_margin_db"] >= 2.0 - 1e-6
    assert all(m["closed_loop_stable"] and m["gain_margin_db"] >= 2.0 - 1e-3 for m in d["beta"]["margins"])
