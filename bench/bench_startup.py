"""Start-up from rest: peak of each controller against the fixed PI's (docs/startup.md).

Run: python bench/bench_startup.py [--seeds N] [--quick]   (``--quick``: the 500 Pa target, seed 0: a smoke run)

For each target (10 Pa, 500 Pa, 3 kPa; 0.3 s from rest, friction and noise on, as ``regulate --target``)
prints the true Pm's peak, its peak over a dither period's mean (dithered controllers: without the
dither's own ripple), when it first reaches the target, and the verdict: the peak (the mean peak with
dither) <= the fixed PI's peak + 2 x the reading's noise rms at that target (measured in the fixed PI's
run: white, turbulent and ADC noise; 2 x 0.5 Pa = 1 Pa where only the white noise counts).
The fixed PI with the dithered presets' dither is printed as a reference for their raw peaks.
"""

from __future__ import annotations

import argparse

from artmouth.experiments import regulation as ex
from artmouth.regulate import controller_preset
from artmouth.regulate.settings import PRESETS
from artmouth.rig import RigParameters

FULL = RigParameters()
NAMES = ("adaptive", "adaptive-dither", "pole-compensating", "pole-compensating-dither")
TARGETS = (500.0, 10.0, 3000.0)


def fixed_dither():
    """The fixed PI with the dither (and notch) of the dithered presets."""
    kw = {k: v for k, v in PRESETS["adaptive-dither"].items() if k not in ("gain_schedule", "beta")}
    return controller_preset("fixed", **kw)


def table(targets=TARGETS, seeds=(0,)) -> bool:
    ok_all = True
    for target in targets:
        for seed in seeds:
            fixed = ex.start_from_rest(FULL, controller_preset("fixed"), target, seed=seed)
            allow = 2.0 * fixed["reading_noise_pa"]
            fd = ex.start_from_rest(FULL, fixed_dither(), target, seed=seed)
            print(f"{target:g} Pa, seed {seed}: fixed PI peak {fixed['peak_pa']:.2f} Pa (reaches at "
                  f"{fixed['reach_s'] * 1e3:.1f} ms); reading noise {fixed['reading_noise_pa']:.2f} Pa rms -> "
                  f"allowance {allow:.2f} Pa; fixed PI + dither: peak {fd['peak_pa']:.2f}, mean peak "
                  f"{fd['mean_peak_pa']:.2f} Pa")
            for name in NAMES:
                r = ex.start_from_rest(FULL, controller_preset(name), target, seed=seed)
                dithered = "dither" in name
                peak = r["mean_peak_pa"] if dithered else r["peak_pa"]
                ok = peak <= fixed["peak_pa"] + allow
                ok_all &= ok
                print(f"  {name:<26} peak {r['peak_pa']:8.2f}  mean peak {r['mean_peak_pa']:8.2f}  "
                      f"({100 * (peak / target - 1):+.2f} %, {peak - fixed['peak_pa']:+.2f} Pa vs fixed)  "
                      f"reaches {r['reach_s'] * 1e3:6.1f} ms   {'PASS' if ok else 'FAIL'}")
    return ok_all


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=1, help="seeds 0..N-1 (default 1)")
    ap.add_argument("--quick", action="store_true", help="the 500 Pa target, seed 0 (a smoke run)")
    args = ap.parse_args()
    ok = table(targets=TARGETS[:1], seeds=(0,)) if args.quick else table(seeds=range(args.seeds))
    print("all within the allowance" if ok else "some start-ups overshoot more than the fixed PI (FAIL above)")


if __name__ == "__main__":
    main()
