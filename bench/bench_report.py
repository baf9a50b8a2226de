"""Report benchmarks: the paper reproduction's wall time, and the chamfered
vs straight comparison of ramp_G4.yaml and ramp_G4_straight.yaml against the paper.

Run: python bench/bench_report.py [--skip-reproduce] [-o DIR] [--quick]

``--quick``: the comparison only, of two 20 s runs (the first 20 s of each protocol's ramp: no regime
change is expected in them, the timings and the report's path are what it measures).

Prints:
- ``artmouth reproduce`` wall time (target <= 5 min) and its claims table;
- the comparison of the two 120 s G4 runs: thresholds (theta and Pa) and hysteresis
  widths with their uncertainties next to the paper's (up 10.6 vs 8.9, down 8.6 vs
  8.4, widths 2.0 vs 0.5), the differences with uncertainties, the regulation quality,
  and the wall time of ``report compare`` (load + analyse + HTML + PDF).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path
from typing import cast

PAPER = {"chamfered": {"up": 10.6, "down": 8.6, "width": 2.0},
         "straight": {"up": 8.9, "down": 8.4, "width": 0.5}}


def bench_reproduce(out: Path) -> None:
    from artmouth.report.reproduce import reproduce, text_table

    print("artmouth reproduce (section IV experiments, 3 x 120 s protocol runs, analysis, figures)")
    t0 = time.perf_counter()
    res = reproduce(out / "reproduce", log=lambda m: print(f"  {m}", file=sys.stderr))
    wall = time.perf_counter() - t0
    print(text_table(res.rows))
    c = res.counts()
    print(f"  {c['pass']} pass, {c['fail']} fail, {c['pending']} pending")
    print("  stages: " + ", ".join(f"{k} {v:.1f} s" for k, v in res.timings.items()))
    print(f"  {'reproduce wall time':<40} {wall:8.1f} s   target <= 300 s   {'PASS' if wall <= 300 else 'FAIL'}")


def _shortened(name: str, duration_s: float):
    """Protocol ``name`` with its trajectory cut to the first ``duration_s`` seconds (a quick bench)."""
    import yaml

    from artmouth.protocol.loader import load_protocol_text

    text = (Path(__file__).resolve().parents[1] / "protocols" / f"{name}.yaml").read_text()
    doc = yaml.safe_load(text)
    doc["trajectory"] = [{"type": "ramp", "from_pa": 0.0, "to_pa": 60.0, "duration_s": duration_s}]
    return load_protocol_text(yaml.safe_dump(doc), name)


def bench_compare(out: Path, quick: bool = False) -> None:
    from artmouth.protocol.loader import load_protocol
    from artmouth.report import compare, load_runs
    from artmouth.report.compare import Threshold
    from artmouth.report.html import write_html
    from artmouth.report.pdf import write_pdf
    from artmouth.runner import run_protocol

    print("\nramp_G4.yaml (chamfered) vs ramp_G4_straight.yaml (straight), 120 s up/down ramps")
    paths = []
    for name in ("ramp_G4", "ramp_G4_straight"):
        t0 = time.perf_counter()
        r = run_protocol(_shortened(name, 20.0) if quick else load_protocol(name), output=out / f"{name}.mcap")
        print(f"  run {name}: {r.duration_s:.0f} s simulated in {time.perf_counter() - t0:.1f} s")
        paths.append(r.output)
    t0 = time.perf_counter()
    cmp = compare(load_runs(paths))
    write_html(cmp, out / "compare.html")
    write_pdf(cmp, out / "compare.pdf")
    wall = time.perf_counter() - t0
    print(f"  {'geometry':<10} {'':<6} {'artmouth (theta)':>22} {'Pa':>16} {'paper':>7}")
    for s, geom in zip(cmp.runs, ("chamfered", "straight"), strict=False):
        rc = s.regime_change
        if rc is None:
            print(f"  {geom:<10} no regime change found")
            continue
        # the full G4 runs' regime change has both thresholds (a --quick run's may have one)
        for what, t in (("up", rc.up), ("down", rc.down)):
            if t is None:
                print(f"  {geom:<10} {what:<6} {'not found':>22} {'':>16} {PAPER[geom][what]:>7}")
                continue
            print(f"  {geom:<10} {what:<6} {t.theta:>12.3f} ± {t.theta_uncertainty:.3f}   "
                  f"{t.pressure_pa:>7.1f} ± {t.pressure_uncertainty_pa:.1f} {PAPER[geom][what]:>7}")
        if rc.width is not None:
            print(f"  {geom:<10} {'width':<6} {rc.width:>12.3f} ± {rc.width_uncertainty:.3f}   {'':>15} "
                  f"{PAPER[geom]['width']:>7}")
    for d in cmp.regime_change_differences():
        if d.quantity in ("theta_up", "theta_down", "width"):
            paper = {"theta_up": 8.9 - 10.6, "theta_down": 8.4 - 8.6, "width": 0.5 - 2.0}[d.quantity]
            print(f"  straight - chamfered {d.quantity:<10} {d.difference:+8.3f} ± {d.uncertainty:.3f} "
                  f"({d.sigma:.0f} u)   paper {paper:+.1f}")
    a, b = (s.regime_change for s in cmp.runs)
    if a is not None and b is not None and None not in (a.up, b.up, a.width, b.width):
        # the G4 runs' regime changes have both thresholds (so a width and its uncertainty)
        a_up, b_up = cast(Threshold, a.up), cast(Threshold, b.up)
        a_wu, b_wu = cast(float, a.width_uncertainty), cast(float, b.width_uncertainty)
        wider = cast(float, a.width) - cast(float, b.width)
        higher = a_up.theta - b_up.theta
        print(f"  chamfered wider hysteresis:  {'yes' if wider > 2 * (a_wu ** 2 + b_wu ** 2) ** 0.5 else 'NO'}"
              f" ({wider:+.3f});  higher up-threshold: "
              f"{'yes' if higher > 2 * (a_up.theta_uncertainty ** 2 + b_up.theta_uncertainty ** 2) ** 0.5 else 'NO'}"
              f" ({higher:+.3f})")
    for s in cmp.runs:
        q = s.run.regulation
        print(f"  regulation {s.label:<18} mean {q.mean_error_pa:+.3f} Pa, rms {q.rms_error_pa:.2f} Pa, "
              f"max {q.max_abs_error_pa:.1f} Pa, theta scatter at transitions <= {q.max_theta_jitter:.3f}")
    for w in cmp.warnings:
        print(f"  warning: {w}")
    print(f"  {'report compare (load, analyse, HTML + PDF)':<44} {wall:6.1f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--skip-reproduce", action="store_true", help="only the G4 comparison")
    ap.add_argument("-o", "--output", type=Path, help="keep the outputs here (default: a temporary directory)")
    ap.add_argument("--quick", action="store_true", help="the comparison only, of two 20 s runs (under a minute)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="artmouth-bench-report-") as tmp:
        out = args.output or Path(tmp)
        out.mkdir(parents=True, exist_ok=True)
        if not (args.skip_reproduce or args.quick):
            bench_reproduce(out)
        bench_compare(out, args.quick)


if __name__ == "__main__":
    main()
