"""SIGINT/SIGTERM at random moments, single and double: the valve ends safe, the file is finished.

Every case runs the real command line in a fresh process. The test waits until the
process has installed its handlers (its SigCgt mask in /proc shows SIGTERM caught:
before that Python's default action is what a signal meets), then signals it at a
random moment of start-up (imports, planning, compiling the loop) or of the run, once
or twice 0-20 ms apart. Contract: exit 130/143, no traceback; once the run had started,
a file that both the Python and the TypeScript MCAP readers open, with
``run_end = interrupted``, the fail-safe state logged after the interruption, and no
half-written ``.partial`` left behind. A signal during start-up leaves no file at all.
The window after the loop is covered deterministically from inside the run
(``test_signal_during_clean_up``).
"""

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from artmouth.io import open_run

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "io"))
from io_helpers import check_same_as_python  # noqa: E402  (the TypeScript @mcap/core reader)

#: 4 s of simulated regulation with ten 0.1 s stalls of the loop: the run lasts over 1 s of wall
#: time on any machine, so a signal drawn inside that second meets the loop.
PROTOCOL = """\
version: 1
instrument: {model: recorder, acoustic: false}
controller: {type: adaptive-dither}
trajectory:
  - {type: ramp, from_pa: 0, to_pa: 300, duration_s: 1.0}
  - {type: hold, duration_s: 3.0}
recording: {signals: [command_v]}
safety: {max_pressure_pa: 1000.0, max_rate_pa_s: 1000.0, watchdog_s: 5.0}
faults:
""" + "".join(f"  - {{type: stall, at_s: {0.2 + 0.35 * k:.2f}, duration_s: 0.1}}\n" for k in range(10))

N_CASES = 50
#: the default tier signals the first few seeds; the slow tier all of them
DEFAULT_TIER_SEEDS = 5
SEEDS = [pytest.param(k, marks=[] if k < DEFAULT_TIER_SEEDS else [pytest.mark.slow]) for k in range(N_CASES)]

#: every test here runs the command line in a fresh process, signals it at a moment, and reads its file with
#: the TypeScript reader
pytestmark = [pytest.mark.subprocess, pytest.mark.realtime, pytest.mark.node]


def _caught(pid: int) -> int:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("SigCgt:"):
                return int(line.split()[1], 16)
    return 0


def _wait_for_handlers(p: subprocess.Popen, timeout: float = 60.0) -> None:
    t0 = time.monotonic()
    bit = 1 << (signal.SIGTERM - 1)
    while time.monotonic() - t0 < timeout:
        if p.poll() is not None:
            assert p.stderr is not None  # both callers pass stderr=PIPE
            raise AssertionError(f"exited early: {p.returncode} {p.stderr.read()}")
        if _caught(p.pid) & bit:
            return
        time.sleep(0.002)
    raise AssertionError("the handlers were never installed")


def _case(seed: int):
    rnd = random.Random(seed)
    sig = rnd.choice([signal.SIGINT, signal.SIGTERM])
    phase = rnd.choice(["start-up", "run", "run"])
    double = rnd.random() < 0.5
    gap = rnd.uniform(0.0, 0.020)
    delay = rnd.uniform(0.0, 0.4) if phase == "start-up" else rnd.uniform(0.0, 1.0)
    return sig, phase, double, gap, delay


@pytest.mark.parametrize("seed", SEEDS)
def test_random_interrupt(tmp_path, seed):
    sig, phase, double, gap, delay = _case(seed)
    proto = tmp_path / "p.yaml"
    proto.write_text(PROTOCOL)
    out = tmp_path / "run.mcap"
    partial = out.with_name(out.name + ".partial")
    p = subprocess.Popen([sys.executable, "-m", "artmouth.cli", "protocol", "run", str(proto), "-o", str(out),
                          "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         start_new_session=True)
    try:
        _wait_for_handlers(p)
        if phase == "run":  # the run has started once its file exists
            t0 = time.monotonic()
            while not partial.exists() and not out.exists() and time.monotonic() - t0 < 60:
                time.sleep(0.002)
        time.sleep(delay)
        assert p.poll() is None, f"the run ended before its signal ({phase}, {delay:.3f} s)"
        p.send_signal(sig)
        if double:
            time.sleep(gap)
            if p.poll() is None:
                p.send_signal(sig)
        stdout, stderr = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    code = 128 + sig
    assert p.returncode == code, (p.returncode, stderr)
    assert "Traceback" not in stderr and "Exception ignored" not in stderr, stderr
    assert not partial.exists(), "a .partial file was left behind"
    if not out.exists():  # stopped during start-up: nothing was written, and it said so
        assert phase == "start-up", stderr
        assert "nothing was run or written" in stderr, stderr
        return
    run = open_run(out)
    assert run.run_end["status"] == "interrupted" and sig.name in run.run_end["reason"]
    events = run.events()
    kinds = list(events["kind"])
    assert "interrupted" in kinds and kinds.index("fail_safe") < len(kinds)
    fs = events[events["kind"] == "fail_safe"].iloc[-1]
    assert bool(fs["closed"]) and fs["current_ma"] == 0.0
    c = run.control_arrays()
    assert c["command_v"][-1] == -10.0
    assert np.allclose(np.diff(c["t_s"]), 1 / 25_000)  # every block up to the end, none lost
    check_same_as_python(out)  # the TypeScript reader agrees on counts and decoded values


CLEANUP_SCRIPT = """
import os, signal, sys
from artmouth.runner import run_protocol
from artmouth.protocol.loader import load_protocol_text
text = open(sys.argv[1]).read()
n_run = int(4.0 * 25_000)
sent = []
def sink(block):  # the closing log's block comes after the trajectory's last sample
    if block.start_index >= n_run and not sent:
        for _ in range(int(sys.argv[3])):
            os.kill(os.getpid(), getattr(signal, sys.argv[4]))
        sent.append(1)
r = run_protocol(load_protocol_text(text, "p"), output=sys.argv[2], extra_sinks=(sink,))
print(r.status, r.exit_code)
sys.exit(r.exit_code)
"""


@pytest.mark.parametrize("signame,count", [("SIGINT", 2), ("SIGTERM", 1),
                                           pytest.param("SIGINT", 1, marks=pytest.mark.slow),
                                           pytest.param("SIGTERM", 2, marks=pytest.mark.slow)])
def test_signal_during_clean_up(tmp_path, count, signame):
    """A signal (or two) while the valve is being closed and the closing log written, after the loop."""
    proto = tmp_path / "p.yaml"
    proto.write_text(PROTOCOL.split("faults:")[0])
    out = tmp_path / "run.mcap"
    p = subprocess.run([sys.executable, "-c", CLEANUP_SCRIPT, str(proto), str(out), str(count), signame],
                       capture_output=True, text=True, timeout=120)
    code = 128 + getattr(signal, signame)
    assert p.returncode == code, p.stderr
    assert p.stdout.split() == ["interrupted", str(code)]
    run = open_run(out)
    assert run.run_end["status"] == "interrupted"
    kinds = list(run.events()["kind"])
    assert kinds[-2:] == ["fail_safe", "interrupted"]
    check_same_as_python(out)


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_regulate_is_interruptible(sig):
    """`artmouth regulate` drives the valve too: guarded, it stops at its next block with the valve closed."""
    p = subprocess.Popen([sys.executable, "-m", "artmouth.cli", "regulate", "--target", "300", "--duration", "3000"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        _wait_for_handlers(p)
        time.sleep(3.0)  # start-up and some regulation (3000 s would take ~10 s of wall time)
        assert p.poll() is None
        p.send_signal(sig)
        stdout, stderr = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == 128 + sig, stderr
    assert "Traceback" not in stderr and ("fail-safe" in stderr or "nothing was run" in stderr), stderr
