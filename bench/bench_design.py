"""Bench of the control-design and identification issue: the must-show numbers against their targets.

    /work/venv/bin/python bench/bench_design.py [--seeds 3] [--quick]

1. Low-frequency gain difference of eq. 19 between 10 Pa and 3 kPa (target 25 ± 1 dB), from the
   formula and from python-control on the same objects.
2. Identification on simulated noisy experiments (flow-meter, position-sensor and pressure-sensor
   noise): kv, Ksv, opening onset, hysteresis width (±5 %), omega_r (±5 %), xi (±20 %), the
   square-root exponent (0.5 ± 0.05); worst case over the seeds, median wall time.
3. Describing function of the friction play vs the time simulation (noise off): the fixed PI of the
   paper at four points (predicted: no cycle), and fixed-PI tunings that do oscillate (target:
   amplitude and frequency within 30 %).
"""

from __future__ import annotations

import argparse
import statistics
import time

from artmouth.experiments import identification as ex
from artmouth.experiments.regulation import limit_cycle_run
from artmouth.plant.parameters import RigParameters
from artmouth.regulate import describing as dsc
from artmouth.regulate import linear as lin
from artmouth.regulate.settings import controller_preset


def timed(fn, *a, **k):
    t = time.perf_counter()
    out = fn(*a, **k)
    return out, time.perf_counter() - t


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="one seed, fewer limit-cycle cases")
    args = ap.parse_args()
    seeds = range(1 if args.quick else args.seeds)
    rig = RigParameters()
    ok_all = True

    print("1. gain difference of H(s), eq. 19, 10 Pa -> 3 kPa (target 25 ± 1 dB)")
    g = lin.low_frequency_gain_difference_db(rig, 10.0, 3000.0)
    ok = abs(g["formula_db"] - 25) <= 1 and abs(g["dcgain_db"] - g["formula_db"]) < 1e-6
    ok_all &= ok
    print(f"   formula {g['formula_db']:.3f} dB | python-control dcgain {g['dcgain_db']:.3f} dB | "
          f"frequency_response(0.1 Hz) {g['frequency_response_db']:.3f} dB   {'PASS' if ok else 'FAIL'}")
    m = lin.loop_margins(rig, 3000.0, controller_preset("fixed"))
    print(f"   fixed PI at 3 kPa: GM {m.gain_margin_db:.2f} dB, PM {m.phase_margin_deg:.1f} deg (notes: about +2 dB)")

    print("\n2. identification on simulated noisy experiments (worst relative error over seeds)")
    for kind, fn in ex.IDENTIFY.items():
        exps = ex.EXPERIMENTS[kind](rig)
        worst: dict[str, float] = {}
        times = []
        for e in exps:
            for seed in seeds:
                t0 = time.perf_counter()
                run = e.run(rig, seed=seed)
                fit = fn(run)
                times.append(time.perf_counter() - t0)
                truth = ex.true_values(kind, ex.rig_from_metadata(run.metadata))
                d = fit.to_dict()
                for key, true in truth.items():
                    if kind == "process" and key == "exponent":
                        err = abs(d[key]["value"] - true)  # absolute, target ± 0.05
                    else:
                        err = abs(d[key]["value"] / true - 1)
                    worst[key] = max(worst.get(key, 0.0), err)
        targets = {"kv": 0.05, "onset_ma": 0.05, "hysteresis_ma": 0.05, "ksv": 0.05, "frequency_hz": 0.05,
                   "damping": 0.20, "exponent": 0.05, "alpha": 0.05, "nu": 0.10}
        for key, err in worst.items():
            tgt = targets[key]
            ok = err <= tgt
            ok_all &= ok
            val = f"{err:.4f}" if key == "exponent" else f"{100 * err:.2f} %"
            tv = f"± {tgt}" if key == "exponent" else f"± {100 * tgt:.0f} %"
            print(f"   {kind:<9}{key:<15} worst error {val:>10}   target {tv:<8} {'PASS' if ok else 'FAIL'}"
                  f"   (median {statistics.median(times):.2f} s per experiment + fit, {len(times)} runs)")

    print("\n3. friction play: describing function vs time simulation (noise off; cycle = first harmonic > 1 Pa)")
    quiet = rig.with_overrides({"sensor": {"noise": False}})
    cases = [((3.0, 700.0), p) for p in (10.0, 100.0, 1000.0, 3000.0)]
    cases += [((0.3, 700.0), 3000.0), ((0.5, 1000.0), 3000.0), ((2.0, 2000.0), 3000.0), ((1.0, 2000.0), 3000.0)]
    if not args.quick:
        cases += [((1.0, 2000.0), 1000.0)]
    t_df = []
    for (kp, ki), pm in cases:
        s = controller_preset("fixed", kp_v_per_kpa=kp, ki_v_per_kpa_s=ki)
        an, dt = timed(dsc.predict_limit_cycles, rig, pm, s)
        t_df.append(dt)
        sim = limit_cycle_run(quiet, pm, s)
        p = an.predicted
        agree = an.oscillates == sim.oscillates()
        line = f"   kp {kp:<4g} ki {ki:<5g} {pm:>5g} Pa: "
        if p is None:
            line += f"predicted none        | simulated {'cycle' if sim.oscillates() else 'none'} " \
                    f"(first harmonic {sim.pressure.amplitude:.2g} Pa)"
            ok = agree
        else:
            ef = sim.pressure.frequency_hz / p.frequency_hz - 1
            ea = sim.pressure.amplitude / p.pressure_amplitude_pa - 1
            line += (f"predicted {p.frequency_hz:6.1f} Hz {p.pressure_amplitude_pa:6.1f} Pa | simulated "
                     f"{sim.pressure.frequency_hz:6.1f} Hz {sim.pressure.amplitude:6.1f} Pa | "
                     f"errors {100 * ef:+.0f} % / {100 * ea:+.0f} %")
            ok = agree and abs(ef) < 0.3 and abs(ea) < 0.3
        ok_all &= ok
        print(line + f"   {'PASS' if ok else 'FAIL'}")
    print(f"   median describing-function analysis time {statistics.median(t_df):.2f} s")
    print(f"\n{'ALL PASS' if ok_all else 'SOME FAIL'}")
    return 0 if ok_all else 1


if __name__ == "__main__":
    raise SystemExit(main())
