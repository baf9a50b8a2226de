"""Campaign benchmark: scaling of a 16-point campaign from 1 to 2 Dask workers, in one run.

Run: python bench/bench_campaign.py [--repeats N] [--points 16] [--leg-s S] [--quick]

The same campaign (16 seeds of the paper's protocol, ``protocols/ramp_G4.yaml``: 1 s to 10 Pa, then a
60 s + 60 s up/down ramp, recorder sounding, analysis kept; or, with ``--leg-s S``, of a shorter
0.5 s + 2 x S up/down ramp) runs on a fresh LocalCluster with 1 worker, then with 2, alternately
``--repeats`` times,
each into a new directory. Prints per configuration the wall time (cluster start
included, and without it), the median over the repeats, the ratio 2 workers / 1 worker
(target <= 0.6), the overhead per point (worker time outside the points: scheduling,
serialisation, idle tail), the share of a core each point got (its thread's CPU time /
its wall time: 1.0 on free cores) and each worker's resident memory after its first and last
point (flat: no data kept between points). The load average before and after is
printed: on a shared machine the ratio is only as good as the cores are free.

``--quick``: 4 points of the short ramp with 0.5 s legs (``--points 4 --leg-s 0.5``), one repeat: a smoke run
whose numbers are real but whose ratio is dominated by the cluster start and the compilation in each worker
(it is printed against the target, which it is not expected to meet).
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from artmouth.campaign import load_campaign, run_campaign

PROTOCOL = """version: 1
description: bench, up/down ramp 10 -> 260 -> 10 Pa, G4 chamfered
instrument: {model: recorder, fingering: G4, geometry: chamfered, acoustic: true}
controller: {type: adaptive}
trajectory:
  - {type: ramp, from_pa: 0.0, to_pa: 10.0, duration_s: 0.5}
  - {type: up_down_ramp, low_pa: 10.0, high_pa: 260.0, up_s: LEG_S, down_s: LEG_S}
safety: {max_pressure_pa: 1000.0, max_rate_pa_s: 500.0}
"""


PAPER_PROTOCOL = Path(__file__).resolve().parents[1] / "protocols" / "ramp_G4.yaml"


def _campaign(folder: Path, points: int, leg_s: float | None) -> Path:
    """A campaign over ``points`` seeds of the paper's ramp (``leg_s`` None) or of the short ramp."""
    text = PAPER_PROTOCOL.read_text() if leg_s is None else PROTOCOL.replace("LEG_S", f"{leg_s:g}")
    (folder / "bench_ramp.yaml").write_text(text)
    f = folder / "bench.yaml"
    f.write_text(f"version: 1\nprotocol: bench_ramp.yaml\naxes:\n  - {{path: seed, range: {{start: 1, stop: {points}, "
                 "step: 1}}\nkeep: analysis\n")
    return f


def _one(campaign: Path, out: Path, workers: int) -> dict:
    loaded = load_campaign(campaign)
    records = []
    t0 = time.perf_counter()
    s = run_campaign(loaded, out, workers=workers, on_point=lambda rec, n, total: records.append(rec))
    wall = time.perf_counter() - t0
    assert s.done == len(loaded.points) and s.failed == 0, s
    by_pid: dict[int, list[float]] = {}
    for r in records:
        by_pid.setdefault(r["pid"], []).append(r["rss_mb"])
    share = sum(r["cpu_s"] for r in records) / sum(r["wall_s"] for r in records)
    return {"wall_s": wall, "cluster_s": s.cluster_s, "overhead_s": s.overhead_per_point_s,
            "task_s": statistics.median(s.task_wall_s), "rss": by_pid, "share": share}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--points", type=int, default=16)
    ap.add_argument("--leg-s", type=float, default=None,
                    help="a short up/down ramp with legs of this duration (s) instead of the paper's 60 s legs")
    ap.add_argument("--quick", action="store_true", help="4 points of a 1.5 s ramp, one repeat (a smoke run)")
    args = ap.parse_args()
    if args.quick:
        args.points, args.leg_s, args.repeats = 4, 0.5, 1
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())} on {os.cpu_count()} cores")
    results: dict[int, list[dict]] = {1: [], 2: []}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        campaign = _campaign(folder, args.points, args.leg_s)
        for k in range(args.repeats):
            for workers in (1, 2):
                r = _one(campaign, folder / f"out_{workers}_{k}", workers)
                results[workers].append(r)
                print(f"  {workers} worker(s), run {k + 1}: {r['wall_s']:.1f} s (cluster {r['cluster_s']:.1f} s), "
                      f"median point {r['task_s']:.2f} s, overhead {r['overhead_s']:.2f} s per point, "
                      f"CPU share of a core while in a point {r['share']:.2f}")
                for pid, rss in r["rss"].items():
                    print(f"      worker {pid}: {len(rss)} points, resident memory after the first "
                          f"{rss[0]:.0f} MB, after the last {rss[-1]:.0f} MB (max {max(rss):.0f} MB)")
    med = {w: statistics.median(x["wall_s"] for x in v) for w, v in results.items()}
    med_nc = {w: statistics.median(x["wall_s"] - x["cluster_s"] for x in v) for w, v in results.items()}
    over = {w: statistics.median(x["overhead_s"] for x in v) for w, v in results.items()}
    size = "the paper's 121 s ramp" if args.leg_s is None else f"{0.5 + 2 * args.leg_s:g} s"
    print(f"{args.points} points of {size}, median of {args.repeats}: 1 worker {med[1]:.1f} s, "
          f"2 workers {med[2]:.1f} s")
    print(f"ratio 2 workers / 1 worker: {med[2] / med[1]:.3f} (target <= 0.6); "
          f"without the cluster start: {med_nc[2] / med_nc[1]:.3f}")
    pairs = [b["wall_s"] / a["wall_s"] for a, b in zip(results[1], results[2], strict=False)]
    print("ratio within each repeat (1 worker, then 2, back to back): "
          + ", ".join(f"{r:.3f}" for r in pairs) + f"; median {statistics.median(pairs):.3f}")
    print(f"overhead per point: {over[1]:.2f} s (1 worker), {over[2]:.2f} s (2 workers)")
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
