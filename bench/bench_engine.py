"""The one engine against the code before it, in the same run: 120 s of regulation and the ramp_G4 protocol.

The engine's must-show: wall times before/after <= 1.1x (``--limit``). The "before" is a git ref
(default: the last commit with two run loops) checked out in a temporary worktree, or a tree
already on disk (``--tree``), run with the same Python; the two alternate run by run so that the
machine's load falls on both, and each figure is the median of N runs after one warm-up run
(numba's cache).

    python bench/bench_engine.py [--ref 9023648 | --tree DIR] [--runs 5] [--limit 1.1] [--quick]

``--quick``: this tree against itself, one run each after the warm-up: a smoke run of the bench
(the ratio printed, not judged; it compiles no other build).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

REGULATION = """
from artmouth.regulate import controller_preset
from artmouth.regulate import targets as tg
try:  # before: a loop of its own
    from artmouth.engine.regulation import run_regulation
    from artmouth.rig import SimulatedRig
    rig = SimulatedRig(seed=1); rig.configure(controller_preset("adaptive-dither"))
    wall = run_regulation(rig, tg.up_down_ramp(0.0, 300.0, 60.0, 60.0)).wall_s  # the loop
except ImportError:  # after: a plan through the engine
    from artmouth.engine import HalfStats, run
    from artmouth.experiments.plans import protocol_for
    from artmouth.plant.parameters import RigParameters
    from artmouth.protocol.plan import make_plan
    from artmouth.rig import SimulatedRig
    plan = make_plan(protocol_for(RigParameters(), controller_preset("adaptive-dither"),
                                  tg.up_down_ramp(0.0, 300.0, 60.0, 60.0), seed=1))
    rig = SimulatedRig(seed=1)
    wall = run(plan, rig, [HalfStats()]).wall_s  # the loop (start-up: configure, cache load, not counted)
print(wall)
"""


def _time_regulation(src: Path) -> float:
    out = subprocess.run([sys.executable, "-c", REGULATION], capture_output=True, text=True, check=True,
                         env={"PYTHONPATH": str(src), "PATH": "/usr/bin:/bin"}, cwd=src)
    return float(out.stdout.split()[-1])


def _time_protocol(src: Path, out_dir: Path) -> float:
    out = out_dir / f"r{time.monotonic_ns()}.mcap"
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "artmouth.cli", "protocol", "run", str(src / "protocols" / "ramp_G4.yaml"),
                    "-o", str(out), "--quiet"], capture_output=True, text=True, check=True,
                   env={"PYTHONPATH": str(src), "PATH": "/usr/bin:/bin"}, cwd=out_dir)
    wall = time.perf_counter() - t0
    out.unlink()
    return wall


def _paired(before: Path, runs: int, work: Path) -> dict[str, dict[str, list[float]]]:
    """Wall times (s) of each figure, before and after, alternating run by run after one warm-up each."""
    results: dict[str, dict[str, list[float]]] = {label: {"regulation": [], "protocol": []}
                                                  for label in ("before", "after")}
    for src in dict.fromkeys((before, REPO)):  # one tree (--quick) warms up once
        _time_regulation(src), _time_protocol(src, work)  # warm-up: numba's cache
    for _ in range(runs):  # interleaved, so that the machine's load falls on both
        for label, src in (("before", before), ("after", REPO)):
            results[label]["regulation"].append(_time_regulation(src))
            results[label]["protocol"].append(_time_protocol(src, work))
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref", default="9023648", help="git ref of the code before (default: %(default)s)")
    ap.add_argument("--tree", type=Path, help="the code before in this directory (instead of --ref)")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--limit", type=float, default=1.1, help="highest after/before ratio (default: %(default)s)")
    ap.add_argument("--quick", action="store_true", help="this tree against itself, one run each (not judged)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        if args.quick or args.tree:
            before = REPO if args.quick else args.tree.resolve()
            results = _paired(before, 1 if args.quick else args.runs, Path(d))
        else:
            before = Path(d) / "before"
            subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(before), args.ref],
                           check=True, capture_output=True)
            try:
                results = _paired(before, args.runs, Path(d))
            finally:
                subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(before)],
                               capture_output=True)
    ok = True
    n = len(results["after"]["protocol"])
    print(f"before: {'this tree (--quick)' if args.quick else before if args.tree else args.ref}; "
          f"after: {REPO}; median of {n} alternating runs")
    print(f"{'median wall (s)':<44}{'before':>10}{'after':>10}{'ratio':>8}  target")
    for key, what in (("regulation", "120 s of regulation (adaptive-dither)"),
                      ("protocol", "protocol run ramp_G4.yaml (whole command)")):
        b, a = statistics.median(results["before"][key]), statistics.median(results["after"][key])
        verdict = "not judged (--quick)" if args.quick else "PASS" if a / b <= args.limit else "FAIL"
        ok &= args.quick or a / b <= args.limit
        print(f"{what:<44}{b:>10.3f}{a:>10.3f}{a / b:>8.2f}  <= {args.limit:.2f} {verdict}")
        print(f"{'':<4}runs before {' '.join(f'{v:.3f}' for v in results['before'][key])}; "
              f"after {' '.join(f'{v:.3f}' for v in results['after'][key])}")
    return 0 if ok else 1

if __name__ == "__main__":
    sys.exit(main())
