"""What the commands tell a user: the identification command each protocol advertises
works, open-loop runs print their command and pressure range (not an error to a target
nobody tracks), a ramp says it is a ramp, and the dry-run size is the file's size.

(These check other packages' messages; they live here with the report's user-facing
text.)
"""

from __future__ import annotations

import re
import shlex

import pytest
import yaml
from click.testing import CliRunner

from artmouth.cli import main

IDENTIFY_PROTOCOLS = ("identify_kv", "identify_valve", "identify_armature", "identify_process")


def _protocol_file(name: str):
    from artmouth.protocol.loader import load_protocol

    return load_protocol(name).path


def _advertised(name: str) -> tuple[list[str], list[str]]:
    """(identify_with from the metadata, the ``&&`` command line of the header comment)."""
    path = _protocol_file(name)
    text = path.read_text(encoding="utf-8")
    meta = yaml.safe_load(text)["metadata"]["identify_with"]
    header = [line.lstrip("# ").strip() for line in text.splitlines() if line.startswith("#")]
    chained = [line for line in header if " && " in line]
    return shlex.split(meta), chained


def _invoke(args):
    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.mark.parametrize("name", IDENTIFY_PROTOCOLS)
def test_advertised_identify_command_is_a_command(name):
    words, chained = _advertised(name)
    assert words[:2] == ["artmouth", "identify"] and words[-1] == "RUN.mcap" and len(words) == 4, words
    r = _invoke(["identify", words[2], "--help"])
    assert r.exit_code == 0, r.output  # a real subcommand (not e.g. "valve-1.5bar")
    assert len(chained) <= 1
    for line in chained:  # "artmouth protocol run NAME.yaml -o X.mcap && artmouth identify KIND X.mcap"
        run, fit = (shlex.split(part) for part in line.split(" && "))
        assert run[:3] == ["artmouth", "protocol", "run"] and run[3] == f"{name}.yaml"
        assert fit[:3] == words[:3] and fit[3] == run[run.index("-o") + 1]


@pytest.mark.parametrize("name", IDENTIFY_PROTOCOLS)
def test_advertised_identify_command_fits_the_protocols_run(name, tmp_path):
    """Run the protocol, then exactly the advertised command on its file."""
    run_file = tmp_path / f"{name}.mcap"
    r = _invoke(["protocol", "run", f"{name}.yaml", "-o", run_file, "--quiet"])
    assert r.exit_code == 0, r.output
    words, _ = _advertised(name)
    r = _invoke([*words[1:-1], run_file, "--json"])
    assert r.exit_code == 0, r.output
    assert r.output.strip().startswith("{")


def _valve_open_loop_protocol(tmp_path):
    """The shipped valve sweep, shortened: open loop, a command ramp 2 -> 10 -> 2 V."""
    d = yaml.safe_load(_protocol_file("identify_valve").read_text(encoding="utf-8"))
    d["trajectory"] = [{"type": "hold", "pressure_pa": 0.0, "duration_s": 1.2}]
    d["command"] = [{"type": "hold", "command_v": 2.0, "duration_s": 0.2},
                    {"type": "ramp", "from_v": 2.0, "to_v": 10.0, "duration_s": 0.5},
                    {"type": "ramp", "from_v": 10.0, "to_v": 2.0, "duration_s": 0.5}]
    p = tmp_path / "sweep.yaml"
    p.write_text(yaml.safe_dump(d), encoding="utf-8")
    return p


def test_open_loop_protocol_run_prints_command_and_pressure_range(tmp_path):
    r = _invoke(["protocol", "run", _valve_open_loop_protocol(tmp_path), "-o", tmp_path / "o.mcap", "--quiet"])
    assert r.exit_code == 0, r.output
    assert "measured - target" not in r.output and "mean err" not in r.output
    assert "open loop" in r.output and "hold 2 V 0.2 s, ramp 2 -> 10 V 0.5 s, ramp 10 -> 2 V 0.5 s" in r.output
    m = re.search(r"command sent\s+([-\d.]+) \.\. ([-\d.]+) V", r.output)
    assert m and float(m[1]) == pytest.approx(2.0, abs=0.01) and float(m[2]) == pytest.approx(10.0, abs=0.01)
    m = re.search(r"mouth pressure\s+([-\d.]+) \.\. ([-\d.]+) Pa measured, mean ([-\d.]+) Pa", r.output)
    assert m, r.output
    lo, hi, mean = map(float, m.groups())
    assert lo < 5 < 50 < hi and lo < mean < hi  # the valve opened: the mouth pressure rose from ~0


def test_closed_loop_protocol_run_still_prints_the_error_table(tmp_path):
    d = yaml.safe_load(_protocol_file("hold_500Pa").read_text(encoding="utf-8"))
    d["trajectory"] = [{"type": "ramp", "from_pa": 0.0, "to_pa": 200.0, "duration_s": 0.3},
                       {"type": "hold", "duration_s": 0.3}]
    p = tmp_path / "hold.yaml"
    p.write_text(yaml.safe_dump(d), encoding="utf-8")
    r = _invoke(["protocol", "run", p, "-o", tmp_path / "h.mcap", "--quiet"])
    assert r.exit_code == 0, r.output
    assert "(Pa, measured - target)" in r.output and "open loop" not in r.output
    assert re.search(r"1:hold\s+[-\d.]+\s+[\d.]+\s+[\d.]+", r.output)


def test_regulate_open_loop_says_command_and_pressure_not_an_error():
    r = _invoke(["regulate", "--target", "500", "--duration", "0.2", "--controller", "open-loop"])
    assert r.exit_code == 0, r.output
    assert "error" not in r.output and "-500" not in r.output
    assert "open loop" in r.output and "command 0 V" in r.output and "not tracked" in r.output
    m = re.search(r"mouth pressure ([-\d.]+) Pa ± ([\d.]+) Pa", r.output)
    assert m and abs(float(m[1])) < 5  # command 0 V: the valve stays shut, the mouth at ~0 Pa


def test_regulate_ramp_says_ramp():
    r = _invoke(["regulate", "--target", "300", "--ramp-from", "0", "--duration", "0.2", "--controller", "fixed",
                 "--no-friction", "--no-noise"])
    assert r.exit_code == 0, r.output
    assert r.output.startswith("regulated ramp 0 -> 300 Pa over 0.2 s (fixed controller")
    assert "at 300 Pa" not in r.output
    r = _invoke(["regulate", "--target", "300", "--duration", "0.2", "--controller", "fixed"])
    assert r.output.startswith("regulated 0.2 s at 300 Pa (fixed controller")


def test_dry_run_size_is_the_files_size(tmp_path):
    """ramp_G4 (the README's main job): expected output within 10 % of the file."""
    out = tmp_path / "ramp_G4.mcap"
    r = _invoke(["protocol", "run", "ramp_G4.yaml", "--dry-run"])
    assert r.exit_code == 0, r.output
    m = re.search(r"expected output ~([\d.]+) MB", r.output)
    assert m, r.output
    r = _invoke(["protocol", "run", "ramp_G4.yaml", "-o", out, "--quiet"])
    assert r.exit_code == 0, r.output
    actual = out.stat().st_size / 1e6
    assert float(m[1]) == pytest.approx(actual, rel=0.10)
