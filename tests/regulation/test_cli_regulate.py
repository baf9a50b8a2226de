"""`artmouth regulate`: output contract and one-line errors for bad input."""

import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from artmouth.cli import main


def run(args):
    return CliRunner().invoke(main, args)


def test_json_summary_contract():
    r = run(["regulate", "--target", "500", "--duration", "2", "--json", "--seed", "3"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    for key in ("mean_error_pa", "rms_error_pa", "max_abs_error_pa", "wall_s"):
        assert isinstance(d[key], float)
    assert abs(d["mean_error_pa"]) < 1.0 and d["max_abs_error_pa"] < 30.0


def test_text_summary_and_options():
    r = run(["regulate", "--target", "200", "--duration", "1", "--controller", "fixed",
             "--dither-amplitude", "0.08", "--dither-frequency", "240", "--load", "leak", "--no-noise"])
    assert r.exit_code == 0, r.output
    assert "mean error" in r.output and "real time" in r.output


def _one_line_error(result, *needles):
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1, result.output
    assert lines[0].startswith("error: ")
    assert "Traceback" not in result.output
    for n in needles:
        assert n in lines[0], lines[0]


@pytest.mark.parametrize("args,needles", [
    (["--target", "-5"], ["-5", ">= 0"]),
    (["--target", "nan"], ["nan"]),
    (["--target", "9000"], ["9000", "6000"]),
    (["--target", "100", "--controller", "magic"], ["magic", "fixed"]),
    (["--target", "100", "--duration", "0"], ["duration", "0"]),
    (["--target", "100", "--dither-amplitude", "-1"], ["dither_amplitude_v", "-1"]),
    (["--target", "abc"], ["abc"]),
    (["--target", "100", "--load", "trumpet"], ["trumpet"]),
])
def test_bad_arguments(args, needles):
    _one_line_error(run(["regulate", *args]), *needles)


@pytest.mark.parametrize("yaml_text,needles", [
    ("valve:\n  i_open_ma: 450\n", ["i_open_ma", "450", "400"]),
    ("cavity:\n  volume_m3: -1e-6\n", ["volume_m3", "-1e-06"]),
    ("cavity:\n  volume_m3: 0\n", ["volume_m3"]),
    ("valve:\n  kvv: 1\n", ["kvv"]),
    ("supply: [1, 2\n", ["invalid YAML"]),
    ("valve:\n  friction: maybe\n", ["friction", "maybe"]),
])
def test_bad_rig_files(tmp_path, yaml_text, needles):
    f = tmp_path / "rig.yaml"
    f.write_text(yaml_text)
    _one_line_error(run(["regulate", "--target", "100", "--duration", "0.1", "--rig", str(f)]), *needles)


def test_missing_rig_file(tmp_path):
    _one_line_error(run(["regulate", "--target", "100", "--rig", str(tmp_path / "nope.yaml")]), "nope.yaml")


@pytest.mark.subprocess
def test_console_script_exit_code_and_stderr():
    """The installed entry point: exit 2, one line on stderr, nothing on stdout."""
    p = subprocess.run([sys.executable, "-m", "artmouth.cli", "regulate", "--target", "-1"],
                       capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stdout == ""
    assert p.stderr.count("\n") == 1 and p.stderr.startswith("error: ")
