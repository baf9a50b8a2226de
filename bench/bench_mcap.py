"""Benchmark of the run-file layer: a 120 s run (25 kHz control, 9 signals; 50 kHz
acoustic; 20 ms blocks) written from synthetic blocks through RunWriter and read
back through open_run.  Prints the median of 3 and the ratio to real time.

    python bench/bench_mcap.py [--duration 120] [--repeat 3] [--out DIR] [--quick]

``--quick``: a 2 s run, once (the slow tier's smoke run; its ratios are not the bench's numbers).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from artmouth.io import RunWriter, open_run

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from fixtures.synthetic_blocks import synthetic_blocks  # noqa: E402  (the tests' synthetic run blocks)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=120.0)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=None)
    ap.add_argument("--quick", action="store_true", help="a 2 s run, once (smoke run)")
    args = ap.parse_args()
    if args.quick:
        args.duration, args.repeat = 2.0, 1
    blocks = list(synthetic_blocks(args.duration, block_s=0.02, acoustic_rate_hz=50_000.0, seed=1))
    out_dir = Path(args.out or tempfile.mkdtemp(prefix="bench_mcap_"))
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "bench.mcap"
    rows: dict[str, list[float]] = {k: [] for k in ("write", "max_put", "size", "control", "acoustic", "telemetry")}
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        max_put = 0.0
        w = RunWriter(path, {"bench": True}, force=True)
        for b in blocks:
            t = time.perf_counter()
            w.write_block(b)
            max_put = max(max_put, time.perf_counter() - t)
        summary = w.finish()
        rows["write"].append(time.perf_counter() - t0)
        rows["max_put"].append(max_put)
        rows["size"].append(summary["size_bytes"])
        run = open_run(path)
        for what, fn in (("control", run.control_arrays), ("acoustic", run.acoustic_arrays),
                         ("telemetry", run.telemetry_arrays)):
            t = time.perf_counter()
            fn()
            rows[what].append(time.perf_counter() - t)
    med = {k: statistics.median(v) for k, v in rows.items()}
    d = args.duration
    raw_mb = sum(b.n * 9 * 4 + len(b.acoustic.get("p_acoustic_pa", ())) * 4 for b in blocks) / 1e6
    print(f"run: {d:g} s, {len(blocks)} blocks, 25 kHz x 9 control + 50 kHz acoustic ({raw_mb:.0f} MB as float32), "
          f"median of {args.repeat}")
    print(f"write (RunWriter, to finish()): {med['write']:.2f} s  = {d / med['write']:.0f}x real time")
    print(f"  longest write_block call: {med['max_put'] * 1e3:.1f} ms "
          "(queue put; blocks only when the writer falls behind)")
    print(f"file size: {med['size'] / 1e6:.1f} MB ({med['size'] / 1e6 / raw_mb:.2f} of float32 size)")
    total_read = med["control"] + med["acoustic"] + med["telemetry"]
    print(
        f"read back: control {med['control']:.2f} s, acoustic {med['acoustic']:.2f} s, "
        f"telemetry {med['telemetry']:.2f} s"
        f"  (total {total_read:.2f} s = {d / total_read:.0f}x real time)"
    )
    print("design note bar (mcap-logging.md, 5 signals, no telemetry): write 0.7 s, read 0.4 s, 51 MB")


if __name__ == "__main__":
    main()
