"""Regulation benchmarks: the paper's section IV claims and the loop's speed.

Run: python bench/bench_regulation.py [--quick]

Prints, each against its target:
- steady 500 Pa and 20 Pa, noise and friction on: mean error over the last 5 s of 10 s;
- ramp 0 -> 3 kPa in 10 s into the recorder: max error fixed / adaptive PI (no friction,
  no noise: fig. 14) and with friction + dither + noise; the pole-compensating PI;
- steps at 10 Pa and 3 kPa: rise-time disparity, settling and overshoot for each controller (figs. 12-13),
  measured like the paper (experiments.regulation.paper_step, the numbers reproduce prints);
- start-up from rest to 500 Pa: peak pressure of each controller against the fixed PI's;
- dither: quasi-static hysteresis width without / with the tuned dither (fig. 15);
- speed: 120 s of closed loop (median of 5, after compilation) vs real time, and vs
  the same closed loop through python-control's input_output_response on a short window;
  the same with the recorder model coupled in the loop (<= 2 s);
- memory: peak RSS of a 1 h run vs a 10 s run (separate processes).
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import time

import numpy as np

from artmouth.engine import HalfStats, run
from artmouth.experiments import regulation as ex
from artmouth.experiments.plans import protocol_for
from artmouth.plant import static_model as sm
from artmouth.protocol.plan import make_plan
from artmouth.regulate import controller_preset
from artmouth.regulate import targets as tg
from artmouth.regulate.resolve import resolve_settings
from artmouth.rig import RigParameters, SimulatedRig

FULL = RigParameters()
CLEAN = FULL.with_overrides({"valve": {"friction": False}, "sensor": {"noise": False}})


def line(name: str, value: str, target: str, ok: bool | None) -> None:
    mark = "" if ok is None else ("PASS" if ok else "FAIL")
    print(f"  {name:<58} {value:>22}   target {target:<14} {mark}")


def steady() -> None:
    print("steady targets, noise and friction on (10 s run, last 5 s)")
    for name in ("fixed", "adaptive-dither", "pole-compensating-dither"):
        for p in (500.0, 20.0):
            r = ex.steady_error(FULL, controller_preset(name), p)
            line(f"{name} @ {p:g} Pa: mean error (rms ripple)",
                 f"{r['mean_error_pa']:+.3f} Pa ({r['true_rms_error_pa']:.2f})", "|mean| <= 1 Pa",
                 abs(r["mean_error_pa"]) <= 1.0)


def ramps() -> None:
    print("ramp 0 -> 3 kPa in 10 s, recorder load (fig. 14)")
    fixed = ex.ramp_tracking(CLEAN, controller_preset("fixed"))
    adapt = ex.ramp_tracking(CLEAN, controller_preset("adaptive"))
    pole = ex.ramp_tracking(CLEAN, controller_preset("pole-compensating"))
    line("no friction/noise: max error fixed / adaptive",
         f"{fixed['max_abs_error_pa']:.2f}/{adapt['max_abs_error_pa']:.2f} = "
         f"{fixed['max_abs_error_pa'] / adapt['max_abs_error_pa']:.1f}x", ">= 5x",
         fixed["max_abs_error_pa"] / adapt["max_abs_error_pa"] >= 5)
    line("no friction/noise: max error pole-compensating",
         f"{pole['max_abs_error_pa']:.2f} Pa", "(beyond paper)", None)
    line("no friction/noise: late mean error fixed / adaptive",
         f"{fixed['late_mean_error_pa']:+.2f}/{adapt['late_mean_error_pa']:+.2f} Pa", "paper ~30 Pa*", None)
    f2 = ex.ramp_tracking(FULL, controller_preset("fixed"))
    a2 = ex.ramp_tracking(FULL, controller_preset("adaptive-dither"))
    p2 = ex.ramp_tracking(FULL, controller_preset("pole-compensating-dither"))
    line("friction+dither+noise: max error fixed / adaptive-dither",
         f"{f2['max_abs_error_pa']:.1f}/{a2['max_abs_error_pa']:.1f} = "
         f"{f2['max_abs_error_pa'] / a2['max_abs_error_pa']:.1f}x", "(print)", None)
    line("friction+dither+noise: max error fixed / pole-comp-dither",
         f"{f2['max_abs_error_pa']:.1f}/{p2['max_abs_error_pa']:.1f} = "
         f"{f2['max_abs_error_pa'] / p2['max_abs_error_pa']:.1f}x", "(print)", None)
    print("  * the paper's 0.03 kPa late error is a measured rig figure (noise), not a model target")


def steps() -> None:
    print("closed-loop steps (+10 %) at 10 Pa and 3 kPa, measured like the paper (figs. 12-13: "
          "experiments.regulation.paper_step, as reproduce and design figure 12/13)")
    for name, want, ok in (("fixed", ">= 10x", lambda r, s: r >= 10),
                           ("adaptive", "<= 2x, settled", lambda r, s: r <= 2 and s),
                           ("pole-compensating", "(beyond paper)", None)):
        low, high = (ex.paper_step(FULL, controller_preset(name), p) for p in (10.0, 3000.0))
        ratio = max(low.rise_time_s, high.rise_time_s) / min(low.rise_time_s, high.rise_time_s)
        settled = low.settled and high.settled
        line(f"{name}: rise time 10 Pa / 3 kPa (overshoot)",
             f"{low.rise_time_s * 1e3:.2f}/{high.rise_time_s * 1e3:.2f} ms={ratio:.1f}x "
             f"({low.overshoot:.0%}/{high.overshoot:.0%})", want, None if ok is None else ok(ratio, settled))
        for s in (low, high):
            print(f"      {s.summary()}")


def startup() -> None:
    print("start-up from rest to 500 Pa, friction and noise on (the adaptive start no longer overshoots)")
    peaks = {}
    for name in ("fixed", "adaptive", "adaptive-dither", "pole-compensating", "pole-compensating-dither"):
        d = ex.run_experiment(FULL, controller_preset(name), tg.constant(500.0, 0.3), signals=["pm_true_pa"],
                              what="start-up")
        peaks[name] = float(d["pm_true_pa"].max())
    for name, peak in peaks.items():
        line(f"{name}: peak true Pm (overshoot)", f"{peak:.1f} Pa ({100 * (peak / 500.0 - 1):+.1f} %)",
             "<= fixed + 1.5 %", None if name == "fixed" else peak <= peaks["fixed"] + 7.5)


def dither() -> None:
    print("quasi-static hysteresis of flow vs command, open loop into a leak (fig. 15)")
    plain = ex.valve_hysteresis(FULL, controller_preset("open-loop"))["width_v"]
    tuned = ex.valve_hysteresis(FULL, controller_preset("adaptive-dither"))["width_v"]
    paper_rule = ex.valve_hysteresis(FULL, controller_preset("adaptive-dither", dither_amplitude_v=0.15))["width_v"]
    at60 = ex.valve_hysteresis(FULL, controller_preset("adaptive-dither", dither_frequency_hz=60.0))["width_v"]
    line("width without / with tuned dither (0.08 V, 240 Hz)",
         f"{plain:.3f}/{tuned:.4f} V = {plain / tuned:.0f}x", ">= 10x", plain / tuned >= 10)
    line("reduction with 0.15 V (paper's rule) / with 60 Hz",
         f"{plain / paper_rule:.0f}x / {plain / at60:.0f}x", "(print)", None)


def _python_control_closed_loop(window_s: float) -> float:
    """Wall time of the same closed loop (no friction) through python-control (s)."""
    import control as ct

    p = CLEAN
    w = 2 * math.pi * p.valve.armature_frequency_hz
    xi = p.valve.armature_damping
    i_open = p.valve.opening_current_ma(p.supply.p1_rel_bar)
    qmax = p.max_flow_m3s()
    nu, alpha = p.nu_m3_per_pa, p.load_alpha
    kp, ki = 3.0, 700.0
    gain, offset = p.amplifier.gain_ma_per_v, p.amplifier.offset_ma

    def updfcn(t, x, u, params):
        y, ydot, pm, integ = x
        err = (u[0] - pm) * 1e-3
        v = min(max(kp * err + integ, 0.0), 10.0)
        i = min(max(offset + gain * v, 0.0), 400.0)
        opening = min(max((y - i_open) / (p.valve.i_full_ma - i_open), 0.0), 1.0)
        q_out = alpha * math.sqrt(max(pm, 0.0))
        return [ydot, w * w * (i - y) - 2 * xi * w * ydot, (qmax * opening - q_out) / nu, ki * err]

    sys_ = ct.nlsys(updfcn, None, inputs=1, states=4, outputs=4, name="rig")
    t = np.arange(0.0, window_s, 1.0 / p.loop.control_rate_hz)
    x0 = [i_open, 0.0, 0.0, sm.opening_command_v(p)]
    t0 = time.perf_counter()
    ct.input_output_response(sys_, t, np.full((1, t.size), 500.0), x0, solve_ivp_method="RK45")
    return time.perf_counter() - t0


def _regulate(rig, params, settings, target) -> float:
    """Wall time (s) of ``target`` on ``rig`` through the engine (statistics only, no log)."""
    plan = make_plan(protocol_for(params, settings, target, seed=1))
    return run(plan, rig, [HalfStats()]).wall_s


def speed(quick: bool) -> None:
    print("speed: 120 s up/down ramp, adaptive-dither, friction and noise on, one core")
    target = tg.up_down_ramp(0.0, 300.0, 60.0, 60.0)
    walls = []
    for _ in range(2 if quick else 5):
        walls.append(_regulate(SimulatedRig(FULL, seed=1), FULL, controller_preset("adaptive-dither"), target))
    wall = float(np.median(walls[1:] if len(walls) > 1 else walls))
    line("120 s of regulation: wall (median)", f"{wall:.3f} s = {120 / wall:.0f}x RT", "<= 0.6 s", wall <= 0.6)
    window = 0.05
    peer = _python_control_closed_loop(window)
    ours = _regulate(SimulatedRig(CLEAN), CLEAN, controller_preset("fixed"), tg.constant(500.0, 10.0)) / 10.0 * window
    line(f"python-control input_output_response, {window * 1e3:g} ms window",
         f"{peer:.2f} s = {peer / window:.0f} s/s", "(peer)", None)
    line("speed ratio artmouth / python-control (same loop)", f"{peer / ours:.0f}x", "(print)", None)


def coupled(quick: bool) -> None:
    """The coupled loop's speed: rig at 25 kHz + recorder at 50 kHz in the same compiled loop."""
    from artmouth.rig.instrument import make_instrument, with_instrument_load

    print("speed: 120 s of rig + recorder (25 kHz control, 50 kHz acoustic), G4 ramp, one core")
    target = tg.up_down_ramp(10.0, 320.0, 60.0, 60.0)
    walls = []
    for _ in range(2 if quick else 4):
        recorder = make_instrument("G4", "chamfered", seed=1)
        rig = SimulatedRig(with_instrument_load(FULL, recorder), seed=1, instrument=recorder)
        walls.append(_regulate(rig, rig.params, controller_preset("adaptive-dither"), target))
    wall = float(np.median(walls[1:]))
    line("120 s of coupled rig + recorder: wall (median)", f"{wall:.3f} s = {120 / wall:.0f}x RT", "<= 2 s",
         wall <= 2.0)


def _rss_child(duration: float) -> int:
    code = ("import resource, json; from artmouth.rig import SimulatedRig, RigParameters; "
            "from artmouth.regulate import controller_preset; from artmouth.regulate import targets as tg; "
            "from artmouth.engine import HalfStats, run; from artmouth.experiments.plans import protocol_for; "
            "from artmouth.protocol.plan import make_plan; "
            "plan = make_plan(protocol_for(RigParameters(), controller_preset('adaptive-dither'), "
            f"tg.constant(300.0, {duration}))); run(plan, SimulatedRig(seed=1), [HalfStats()]); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)")
    return int(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)


def memory() -> None:
    print("memory: peak RSS of a run (separate processes)")
    short, long_ = _rss_child(10.0), _rss_child(3600.0)
    line("peak RSS 10 s / 1 h run", f"{short / 1024:.1f}/{long_ / 1024:.1f} MB", "+ few MB",
         (long_ - short) / 1024 < 5.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="skip the 1 h memory run, fewer repetitions")
    args = ap.parse_args()
    rig = SimulatedRig()
    rig.configure(resolve_settings(controller_preset("adaptive-dither"), rig.model))
    rig.run_block(np.zeros(100))  # compile (or load from cache) outside the timings
    steady()
    ramps()
    steps()
    startup()
    dither()
    speed(args.quick)
    coupled(args.quick)
    if not args.quick:
        memory()


if __name__ == "__main__":
    main()
