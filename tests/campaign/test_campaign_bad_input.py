"""Bad campaign input: one `error:` line naming the problem and the value, exit 2, before any point runs."""

import json
import shutil
import socket
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from artmouth.cli import main

HERE = Path(__file__).parent


def _campaign(tmp_path, axes: str, extra: str = "") -> Path:
    shutil.copy(HERE / "short_ramp.yaml", tmp_path / "short_ramp.yaml")
    f = tmp_path / "bad.yaml"
    f.write_text(f"version: 1\nprotocol: short_ramp.yaml\naxes:\n{axes}{extra}")
    return f


BAD = [
    ("path does not exist", "  - {path: instrument.flue_height_mm, values: [1.0]}\n",
     ["instrument.flue_height_mm", "does not exist", "no field 'flue_height_mm'"]),
    ("path into a value", "  - {path: instrument.geometry.chamfer_mm, values: [0.5]}\n",
     ["instrument.geometry.chamfer_mm", "does not exist", "'chamfered'"]),
    ("index out of range", "  - {path: 'trajectory[5].duration_s', values: [1.0]}\n",
     ["trajectory[5].duration_s", "does not exist", "2 item(s)"]),
    ("malformed path", "  - {path: 'trajectory[x]', values: [1.0]}\n", ["trajectory[x]", "malformed"]),
    ("value the schema rejects", "  - {path: 'trajectory[1].up_s', values: [1.5, -2.0]}\n",
     ["point 1", "trajectory[1].up_s = -2.0", "greater than 0"]),
    ("value the planner rejects", "  - {path: 'trajectory[1].up_s', values: [1.5, 0.1]}\n",
     ["point 1", "trajectory[1].up_s = 0.1", "ramp rate"]),
    ("unknown rig parameter", "  - {path: rig.overrides.valve.no_such_parameter, values: [1.0]}\n",
     ["rig.overrides.valve.no_such_parameter"]),
    ("string seed", "  - {path: seed, values: [1, '2']}\n", ["point 1", "seed = '2'"]),
    ("empty axis", "  - {path: seed, values: []}\n", ["axes[0]", "seed", "empty"]),
    ("empty zip member", "  - zip:\n      - {path: seed, values: []}\n", ["seed", "empty"]),
    ("zip of unequal lengths", "  - zip:\n      - {path: seed, values: [1, 2]}\n"
     "      - {path: 'trajectory[1].up_s', values: [1.5]}\n", ["same number of values", "seed: 2"]),
    ("range with both num and step", "  - {path: seed, range: {start: 1, stop: 3, num: 3, step: 1}}\n",
     ["exactly one of num and step"]),
    ("unknown key", "  - {path: seed, valeus: [1]}\n", ["axes[0].valeus", "unknown key"]),
    ("axis given twice", "  - {path: seed, values: [1]}\n  - {path: seed, values: [2]}\n", ["seed", "twice"]),
]


@pytest.mark.parametrize("label,axes,needles", BAD, ids=[b[0] for b in BAD])
@pytest.mark.parametrize("command", ["validate", "run"])
def test_bad_campaign_one_line(tmp_path, label, axes, needles, command):
    f = _campaign(tmp_path, axes)
    out = tmp_path / "out"
    args = ["campaign", command, str(f)] + (["-o", str(out)] if command == "run" else [])
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), r.output
    for n in needles:
        assert n in lines[0], lines[0]
    assert not out.exists()  # no point ran, nothing written


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.realtime
@pytest.mark.slow
def test_unreachable_scheduler(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1]}\n")
    out = tmp_path / "out"
    port = _free_port()  # nothing listens there
    t0 = time.monotonic()
    r = CliRunner().invoke(main, ["campaign", "run", str(f), "-o", str(out), "--scheduler", f"tcp://127.0.0.1:{port}"])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: --scheduler tcp://127.0.0.1:"), r.output
    assert "cannot reach" in lines[0]
    assert time.monotonic() - t0 < 30
    assert not out.exists()


@pytest.mark.parametrize("address", ["http://127.0.0.1:8786", "tcp://", "tcp://host:notaport"])
def test_malformed_scheduler_address(tmp_path, address):
    f = _campaign(tmp_path, "  - {path: seed, values: [1]}\n")
    r = CliRunner().invoke(main, ["campaign", "run", str(f), "-o", str(tmp_path / "out"), "--scheduler", address])
    assert r.exit_code == 2, r.output
    assert r.output.count("\n") == 1 and r.output.startswith("error: --scheduler"), r.output


def test_directory_of_another_campaign(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1]}\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "campaign.json").write_text(json.dumps({"name": "ramp_rate_G4", "file": "campaigns/ramp_rate_G4.yaml",
                                                   "points": []}))
    r = CliRunner().invoke(main, ["campaign", "run", str(f), "-o", str(out)])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "holds another campaign" in lines[0] and "'ramp_rate_G4'" in lines[0], r.output
    assert sorted(p.name for p in out.iterdir()) == ["campaign.json"]  # untouched


def test_directory_with_other_files(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1]}\n")
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    r = CliRunner().invoke(main, ["campaign", "run", str(f), "-o", str(out)])
    assert r.exit_code == 2, r.output
    assert "holds no campaign" in r.output and r.output.count("\n") == 1, r.output


def test_workers_with_scheduler(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1]}\n")
    r = CliRunner().invoke(main, ["campaign", "run", str(f), "--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"])
    assert r.exit_code == 2 and r.output.startswith("error: --workers"), r.output


def test_missing_campaign_file():
    r = CliRunner().invoke(main, ["campaign", "run", "/no/such/campaign.yaml"])
    assert r.exit_code == 2 and "not found" in r.output and r.output.count("\n") == 1, r.output


def test_shipped_campaigns_validate():
    r = CliRunner().invoke(main, ["campaign", "list"])
    assert r.exit_code == 0 and "ramp_rate_G4.yaml" in r.output and "chamfer_G4.yaml" in r.output
    for name in ("ramp_rate_G4", "chamfer_G4"):
        r = CliRunner().invoke(main, ["campaign", "validate", name])
        assert r.exit_code == 0, r.output
    r = CliRunner().invoke(main, ["campaign", "validate", "ramp_rate_G4"])
    assert "24 points" in r.output
