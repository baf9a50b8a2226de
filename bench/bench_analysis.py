"""Benchmark: analyse 120 s of a 50 kHz synthetic recording (target <= 2 s).

The recording is a slow up/down pressure ramp (60 s each way, as in the paper's
figs. 18-20) with a 1->2 regime jump at theta 10.6 going up and 2->1 at 8.6 going
down, a whistle tone at theta 3.2-3.6, noise and a slow amplitude drift. Prints the
median wall time of several runs and its ratio to the 2 s target.

    /work/venv/bin/python bench/bench_analysis.py [--runs 5] [--quick]   (``--quick``: one run, a smoke run)
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import cast

import numpy as np

from artmouth.acoustics import AnalysisResult, Recording, analyze

FS, FS_PM, DURATION, TARGET_S = 50_000.0, 25_000.0, 120.0, 2.0
F1, W, RHO = 392.0, 4.5e-3, 1.2


def synthetic_recording(seed: int = 0) -> Recording:
    rng = np.random.default_rng(seed)
    c = F1 * W

    def pm_of(t):
        tri = 1 - np.abs(2 * (t / DURATION) - 1)
        return 1.0 + (0.5 * RHO * (13 * c) ** 2 - 1.0) * tri, t < DURATION / 2

    t = np.arange(int(DURATION * FS)) / FS
    pm, up = pm_of(t)
    th = np.sqrt(2 * pm / RHO) / c
    reg = np.where(up, (th >= 5.0).astype(np.int8) + (th >= 10.6),
                   np.where(th >= 8.6, 2, (th >= 4.6).astype(np.int8)))
    ph1 = 2 * np.pi * np.cumsum(F1 * (1 + 0.003 * (th - 8))) / FS
    ph2 = 2 * np.pi * np.cumsum(2.02 * F1 * (1 + 0.002 * (th - 10))) / FS
    drift = (0.6 + 0.04 * th) * (1 + 0.15 * np.sin(2 * np.pi * t / 7))
    x = (0.5 + 0.01 * pm) * rng.standard_normal(len(t))
    x += 300 * drift * (reg == 1) * (np.sin(ph1) + 0.35 * np.sin(2 * ph1) + 0.1 * np.sin(3 * ph1))
    x += 250 * drift * (reg == 2) * (np.sin(ph2) + 0.25 * np.sin(2 * ph2))
    x += 17 * (up & (th >= 3.2) & (th <= 3.6)) * np.sin(ph1)
    tm = np.arange(int(DURATION * FS_PM)) / FS_PM
    pm_m, _ = pm_of(tm)
    return Recording(x, FS, pm_m + 0.5 * rng.standard_normal(len(tm)), FS_PM, F1, W, RHO,
                     target_pa=pm_m, source="bench synthetic 120 s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="one run (a smoke run)")
    args = ap.parse_args()
    if args.quick:
        args.runs = 1
    rec = synthetic_recording()
    times, result = [], None
    for _ in range(args.runs):
        t0 = time.perf_counter()
        result = analyze(rec)
        times.append(time.perf_counter() - t0)
    result = cast(AnalysisResult, result)  # set by the loop (--runs >= 1)
    med = statistics.median(times)
    print(f"analysis of {rec.duration_s:.0f} s at {rec.acoustic_rate_hz / 1e3:.0f} kHz: "
          f"median {med:.3f} s over {args.runs} runs (min {min(times):.3f}, max {max(times):.3f})")
    print(f"ratio to the {TARGET_S:.0f} s target: {med / TARGET_S:.3f}")
    for tr in result.transitions:
        print(f"  {tr.direction:>4} {tr.from_regime}->{tr.to_regime} theta {tr.theta:.3f}"
              f" +- {tr.theta_uncertainty:.3f}")
    for w in result.whistle_tones:
        print(f"  whistle tone mode {w.mode} theta {w.theta_min:.2f}..{w.theta_max:.2f} "
              f"{w.level_db_re_main:.1f} dB re main")
    print(f"  non-periodic fraction {result.nonperiodic_fraction:.4f}")


if __name__ == "__main__":
    main()
