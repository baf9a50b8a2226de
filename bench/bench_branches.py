"""Wall time of one full branch diagram: goal under 60 s on one core.

Run: python bench/bench_branches.py [--repeats N] [--quick]

For each shipped predictive head (``jetdrive_straight``, ``jetdrive_chamfered``; G4_bore) it times
:func:`artmouth.instruments.branches.compute_branches` over theta 3-14, regimes 1 and 2, with Hill
stability at every point (the kernel's compile is warmed first, so its cache load is not counted), and
prints the median wall time, the number of points and the time per point, and the ratio to the 60 s goal.

``--quick`` (the slow tier's check that the bench still runs, well under 60 s): one run of the straight
head's regime 1 over theta 5-9.5 with stability, and of the end of that regime
(:func:`artmouth.instruments.branches.diagnose.nominal_end`); the ratio is printed, not judged.
"""

from __future__ import annotations

import argparse
import statistics
import time

from artmouth.instruments.branches import compute_branches

GOAL_S = 60.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="one short diagram and one regime end (under 60 s)")
    args = ap.parse_args()
    compute_branches("G4_bore", "jetdrive_straight", theta_range=(11.0, 12.5), regimes=(2,), stability=False)
    if args.quick:
        from artmouth.instruments.branches.diagnose import nominal_end

        t0 = time.perf_counter()
        res = compute_branches("G4_bore", "jetdrive_straight", theta_range=(5.0, 9.5), regimes=(1,))
        wall = time.perf_counter() - t0
        n = len(res.branches[0].theta)
        t0 = time.perf_counter()
        _, end = nominal_end("G4_bore", "jetdrive_straight", 1)
        print(f"quick: jetdrive_straight regime 1, theta 5-9.5: {wall:.2f} s, {n} points, "
              f"{1e3 * wall / n:.0f} ms/point; its end ({end.kind} at theta {end.theta:.4f}) in "
              f"{time.perf_counter() - t0:.2f} s")
        return
    for geometry in ("jetdrive_straight", "jetdrive_chamfered"):
        walls = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            res = compute_branches("G4_bore", geometry, theta_range=(3.0, 14.0))
            walls.append(time.perf_counter() - t0)
        med = statistics.median(walls)
        n = sum(len(b.theta) for b in res.branches)
        print(f"{geometry:20s} median {med:6.2f} s over {args.repeats} (min {min(walls):.2f}, max {max(walls):.2f}), "
              f"{n} points, {1e3 * med / n:.0f} ms/point, {med / GOAL_S:.2f} x the {GOAL_S:.0f} s goal")


if __name__ == "__main__":
    main()
