"""No surprises on the command line: the protocol file a run uses (and says), the compile notice, typo
suggestions, a progress bar that completes when a settle segment ends early, and open-loop runs that show
what they measure."""

from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from artmouth.cli import main
from artmouth.io import open_run
from artmouth.paths import protocols_dir

LOCAL = """\
version: 1
description: a local copy, edited
instrument: {model: recorder, acoustic: false}
trajectory:
  - {type: hold, pressure_pa: 123.0, duration_s: 0.2}
"""


def _cli(*args: str):
    return CliRunner().invoke(main, list(args))


def _one_error(r, *needles: str) -> str:
    assert r.exit_code == 2, (r.exit_code, r.output)
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), r.output
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


# ------------------------------------------------------------------ which protocol file
def test_a_bare_name_uses_the_local_protocols_copy_and_says_so(tmp_path, monkeypatch):
    (tmp_path / "protocols").mkdir()
    local = tmp_path / "protocols" / "ramp_G4.yaml"
    local.write_text(LOCAL)
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "run.mcap"
    r = _cli("protocol", "run", "ramp_G4", "-o", str(out), "--quiet", "--json-summary", str(tmp_path / "s.json"))
    assert r.exit_code == 0, r.output
    assert f"  protocol: {local}\n" in r.stdout  # the path, not marked shipped
    run = open_run(out)
    assert run.attachments()["ramp_G4.yaml"].decode() == LOCAL  # the local text ran
    assert run.metadata["protocol"]["file"] == str(local)
    assert json.loads((tmp_path / "s.json").read_text())["protocol_file"] == str(local)
    # validate follows the same rule; --shipped forces the installed copy
    assert _cli("protocol", "validate", "ramp_G4").stdout.startswith(f"{local}: valid")
    shipped = protocols_dir() / "ramp_G4.yaml"
    r = _cli("protocol", "validate", "ramp_G4", "--shipped")
    assert r.exit_code == 0 and r.stdout.startswith(f"{shipped}: valid"), r.output
    r = _cli("protocol", "run", "ramp_G4.yaml", "--shipped", "--dry-run")
    assert r.exit_code == 0 and r.stdout.startswith(f"{shipped}: "), r.output


def test_without_a_local_copy_a_bare_name_is_the_shipped_one_marked_so(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = _cli("protocol", "run", "hold_500Pa", "--dry-run")
    assert r.exit_code == 0 and r.stdout.startswith(f"{protocols_dir() / 'hold_500Pa.yaml'}: "), r.output
    from artmouth.commands.protocol import _where, protocol_file

    assert _where(protocol_file("hold_500Pa")).endswith(" (shipped)")
    # an explicit path is used as given, even where a shipped protocol has its name
    (tmp_path / "hold_500Pa.yaml").write_text(LOCAL)
    assert protocol_file("hold_500Pa.yaml") == Path("hold_500Pa.yaml")


def test_protocol_file_errors_are_one_line(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    _one_error(_cli("protocol", "run", "./x.yaml", "--shipped"), "--shipped", "./x.yaml", "bare protocol name")
    _one_error(_cli("protocol", "validate", "no_such_protocol", "--shipped"), "no_such_protocol",
               "ramp_G4.yaml")
    _one_error(_cli("protocol", "validate", "no_such_protocol"), "no_such_protocol", "ramp_G4.yaml")


# ------------------------------------------------------------------ typos
@pytest.mark.parametrize("typo,meant", [("analyse", "analyze"), ("protocl", "protocol"),
                                        ("calibrat", "calibrate"), ("firmwar", "firmware")])
def test_a_top_level_typo_gets_a_suggestion(typo, meant):
    line = _one_error(_cli(typo, "x"), f"No such command '{typo}'")
    assert line.endswith(f"Did you mean '{meant}'?") or f"'{meant}'" in line.split("Did you mean", 1)[1], line


def test_an_unknown_command_far_from_any_has_no_suggestion():
    line = _one_error(_cli("xyzzy"), "No such command 'xyzzy'")
    assert "Did you mean" not in line


# ------------------------------------------------------------------ compile notice
class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_compile_notice_is_one_line_on_a_terminal_when_the_cache_is_cold(monkeypatch):
    from artmouth.commands import jit_notice as J

    monkeypatch.setattr(J, "kernels_cached", lambda target="sim": False)
    tty, pipe = _Tty(), io.StringIO()
    assert J.compile_notice("sim", tty) and not J.compile_notice("sim", pipe)
    assert tty.getvalue().count("\n") == 1 and tty.getvalue().startswith("compiling the simulation kernels")
    assert pipe.getvalue() == ""
    assert not J.compile_notice("serial:/dev/ttyACM0", _Tty())  # a board: nothing compiled here
    monkeypatch.setattr(J, "kernels_cached", lambda target="sim": True)
    assert not J.compile_notice("pil", _Tty())  # cached: silent
    monkeypatch.setattr(J, "kernels_cached", lambda target="sim": None)
    t = _Tty()
    assert J.compile_notice("sim", t) and t.getvalue().startswith("preparing")  # cannot tell: says so


def test_kernels_cached_reads_numbas_index(tmp_path):
    """Warm in a process that ran the loop; cold with an empty cache directory (a fresh process: nothing is
    compiled to find out)."""
    from artmouth.commands.jit_notice import kernels_cached
    from artmouth.runner import run_plan  # noqa: F401 - a run in this process has compiled the loop

    r = _cli("regulate", "--target", "100", "--duration", "0.01")
    assert r.exit_code == 0, r.output
    assert kernels_cached("sim") is True and kernels_cached("serial:/dev/x") is None
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env.update(XDG_CACHE_HOME=str(tmp_path), PYTHONPATH=str(Path(__file__).resolve().parents[2]))
    p = subprocess.run([sys.executable, "-c", "from artmouth.commands.jit_notice import kernels_cached as k; "
                        "print(k('sim'), k('pil'))"], env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.split() == ["False", "False"], p.stdout + p.stderr


# ------------------------------------------------------------------ progress and open loop
PROGRESS = re.compile(r"^(?P<label>\S+) \[[#-]{30}\] +(?P<pct>\d+)% +(?P<t>[\d.]+)/(?P<total>[\d.]+) s  (?P<what>.*)$")

SETTLE = """\
version: 1
instrument: {model: recorder, acoustic: false}
trajectory:
  - {type: hold, pressure_pa: 200.0, duration_s: 0.3}
  - {type: wait_until_settled, tolerance_pa: 30.0, window_s: 0.05, timeout_s: 20.0}
  - {type: hold, pressure_pa: 200.0, duration_s: 0.2}
"""


def test_the_progress_bar_reaches_100_percent_when_a_settle_segment_ends_early(tmp_path):
    proto = tmp_path / "settle.yaml"
    proto.write_text(SETTLE)
    r = _cli("protocol", "run", str(proto), "-o", str(tmp_path / "run.mcap"))
    assert r.exit_code == 0, r.output
    assert re.search(r"1:wait_until_settled .* settled$", r.stdout, re.M), r.stdout  # it settled early
    ended = float(re.search(r"^complete: ([\d.]+) s simulated", r.stdout, re.M)[1])
    assert ended < 2.0  # far under the 20.5 s planned
    bars = [PROGRESS.match(s) for s in r.stderr.splitlines() if s.startswith("settle [")]
    assert bars and all(bars), r.stderr
    last = bars[-1]
    assert last["pct"] == "100" and float(last["t"]) == pytest.approx(ended, abs=0.05)
    assert float(last["total"]) == pytest.approx(ended, abs=0.05)
    assert [int(b["pct"]) for b in bars] == sorted(int(b["pct"]) for b in bars)  # never backwards


OPEN_LOOP = """\
version: 1
description: open-loop valve step (identification-like)
instrument: {model: leak, acoustic: false, leak_area_m2: 2.0e-05}
controller: {type: open-loop}
trajectory:
  - {type: hold, pressure_pa: 0.0, duration_s: 0.6}
safety: {max_pressure_pa: 10000.0, track_error_pa: 'off'}
command:
  - {type: hold, command_v: 0.0, duration_s: 0.1}
  - {type: hold, command_v: 6.0, duration_s: 0.5}
"""


def test_an_open_loop_run_shows_what_it_measures_not_a_tracking_error(tmp_path):
    proto = tmp_path / "open.yaml"
    proto.write_text(OPEN_LOOP)
    out, summary = tmp_path / "run.mcap", tmp_path / "s.json"
    r = _cli("protocol", "run", str(proto), "-o", str(out), "--json-summary", str(summary))
    assert r.exit_code == 0, r.output
    assert "rms err" not in r.stdout and "rms error" not in r.stderr, r.output
    bars = [PROGRESS.match(s) for s in r.stderr.splitlines() if s.startswith("open [")]
    assert bars and all(b and b["what"].endswith("Pa measured (open loop)") for b in bars), r.stderr
    ctl = open_run(out).control_arrays(end_s=0.6, signals=["command_v", "pm_measured_pa"])
    lo, hi = float(np.min(ctl["pm_measured_pa"])), float(np.max(ctl["pm_measured_pa"]))
    assert "command sent    0.000 .. 6.000 V" in r.stdout, r.stdout
    assert f"mouth pressure  {lo:.1f} .. {hi:.1f} Pa measured" in r.stdout, r.stdout
    assert hi > 100  # the valve opened: a pressure built up in the leak
    d = json.loads(summary.read_text())
    cmd = [float(np.min(ctl["command_v"])), float(np.max(ctl["command_v"]))]
    assert d["open_loop"]["command_v"] == pytest.approx(cmd) and cmd == pytest.approx([0.0, 6.0], abs=1e-3)  # DAC
    assert d["open_loop"]["pm_measured_pa"] == pytest.approx([lo, hi], abs=1e-3)
    assert d["open_loop"]["pm_mean_pa"] == pytest.approx(float(np.mean(ctl["pm_measured_pa"])), rel=1e-6)
    assert not any(k.endswith("error_pa") for seg in d["segments"] for k in seg), d["segments"]


def test_the_monitors_compiled_check_is_ready_before_the_watchdog_is_armed(monkeypatch):
    """A cold numba cache compiles the regulation-lost monitor's kernel in seconds on a loaded machine: done
    before the stall watchdog starts counting, so a first run is not aborted as stalled."""
    from artmouth.engine import core
    from artmouth.experiments.plans import protocol_for
    from artmouth.protocol.plan import make_plan
    from artmouth.regulate import controller_preset
    from artmouth.regulate import targets as tg
    from artmouth.rig import RigParameters
    from artmouth.rig.factory import make_rig

    order: list[str] = []
    update, watchdog = core.TrackingMonitor.update, core.Watchdog

    def recorded_update(self, error_pa, target_pa):
        order.append(f"update {len(error_pa)}")
        return update(self, error_pa, target_pa)

    def recorded_watchdog(*args, **kwargs):
        order.append("watchdog")
        return watchdog(*args, **kwargs)

    monkeypatch.setattr(core.TrackingMonitor, "update", recorded_update)
    monkeypatch.setattr(core, "Watchdog", recorded_watchdog)
    plan = make_plan(protocol_for(RigParameters(), controller_preset("adaptive"), tg.constant(100.0, 0.05)))
    assert core.run(plan, make_rig(plan, 0)).status == "complete"
    assert order[:2] == ["update 0", "watchdog"] and len(order) > 2, order[:4]
