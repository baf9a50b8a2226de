"""Each bench has a ``--quick`` mode, and the slow tier runs it: a bench that no longer runs fails here, not
the day someone needs its numbers.

``WITHOUT_QUICK`` lists, by name, the benches that have no ``--quick`` mode yet (the list may only shrink: a
new bench comes with one). The slow tier runs every bench that has one, as a script, in a fresh process.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
BENCHES = sorted(p for p in (REPO / "bench").glob("bench_*.py"))

#: benches still without a ``--quick`` mode (work left: give each one, then delete it here)
WITHOUT_QUICK: set[str] = set()
#: benches whose quick mode needs more than the machine always has (QEMU; git, for the older builds it looks up)
NEEDS = {"bench_link_faults": "qemu-system-arm", "bench_speed_paired": "git", "bench_firmware": "qemu-system-arm",
         "bench_serial": "gcc"}
#: benches with a --quick mode that the slow tier does not run yet, and why (work left)
NOT_RUN: dict[str, str] = {}


def _has_quick(path: Path) -> bool:
    return '"--quick"' in path.read_text()


def test_every_bench_has_a_quick_mode_or_is_listed():
    lacking = {p.stem for p in BENCHES if not _has_quick(p)}
    assert lacking == WITHOUT_QUICK, "a bench without --quick (or one that gained it: drop it from WITHOUT_QUICK)"


@pytest.mark.slow
@pytest.mark.parametrize("bench", [p.stem for p in BENCHES if _has_quick(p)])
def test_the_quick_mode_runs(bench, tmp_path):
    import shutil

    if bench in NOT_RUN:
        pytest.skip(f"{bench} --quick: {NOT_RUN[bench]}")
    if bench in NEEDS and shutil.which(NEEDS[bench]) is None:
        pytest.skip(f"{bench} --quick needs {NEEDS[bench]}")
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    done = subprocess.run([sys.executable, str(REPO / "bench" / f"{bench}.py"), "--quick"], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip(), "a bench prints its numbers"
    assert "Traceback" not in done.stderr
