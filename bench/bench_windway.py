"""The two-way windway: loop margins with the instrument attached, and the dithered ramp.

Run: python bench/bench_windway.py [--no-runs] [--quick]

1. The linear loop (eq. 22 with the load's windway branch, :class:`artmouth.regulate.linear.Windway`;
   20 us sampling delay as a Pade term) at 10 Pa, 300 Pa and 3 kPa, for the paper's controllers and for the
   retuned dithered PI of ``protocols/ramp_G4_windway.yaml``; without the windway for comparison.
2. What was tried to find damping the paper's regulation implies (docs/windway.md): the cavity adiabatic
   (n = 1.4), a tapered channel (entry 2 mm), a 30 mm channel: margins of the paper's adaptive-dither.
3. Time domain (unless --no-runs): ``ramp_G4`` with the dynamic windway and the paper's adaptive-dither
   (how it ends); ``ramp_G4`` one-way with the paper's adaptive-dither; ``protocols/ramp_G4_windway.yaml``:
   tracking error below 20 Hz (the regulation proper), the dither band and the acoustic band, the
   transitions, and the exported sound's steady segments (``bench_aliasing``'s measure: the dither's
   sidebands k f0 +- 240 Hz against the 60 dB criterion of item 1).

``--quick``: 1 and 2, then of 3 only ``protocols/ramp_G4_windway.yaml`` with its up and down legs shortened to
:data:`QUICK_LEG_S` each (a 41 s run instead of 121 s; the tracking error, the transitions and the sound's
lines of that shorter ramp, which are not those of the paper's).
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import numpy as np
import yaml
from scipy import signal

from artmouth.instruments import RecorderModel
from artmouth.plant.parameters import RigParameters
from artmouth.regulate import linear as L
from artmouth.regulate.settings import controller_preset

POINTS = (10.0, 300.0, 3000.0)
DELAY_S = 20e-6
ROOT = Path(__file__).resolve().parent.parent
RETUNED = {"kp_v_per_kpa": 1.0, "beta": 0.05}
QUICK_LEG_S = 20.0  #: --quick: the up and the down leg of the windway ramp (s; the protocol's: 60 s)


def rig_for(model, **cavity):
    _, rig = L.with_windway(model, RigParameters())
    return rig.with_overrides({"cavity": cavity}) if cavity else rig


def row(label, rig, ctrl, windway):
    cells = []
    for m in L.margins_table(rig, POINTS, ctrl, DELAY_S, windway):
        cells.append(f"{m.pm0_pa:>5g} Pa GM {m.gain_margin_db:6.1f} dB PM {m.phase_margin_deg:7.1f} deg "
                     f"{'stable' if m.closed_loop_stable else 'UNSTABLE'}")
    print(f"  {label:34s} " + " | ".join(cells))


def margins():
    model = RecorderModel()  # the shipped head (artmouth.defaults): jetdrive_chamfered, G4_bore
    ww = L.Windway.of(model)
    rig = rig_for(model)
    print(f"windway of the chamfered head: L {ww.inertance_pa_s2_per_m3:.0f} Pa s^2/m^3, R_v "
          f"{ww.resistance_pa_s_per_m3:.3g} Pa s/m^3, T_v {ww.viscous_time_s * 1e3:.1f} ms; "
          f"cavity-windway resonance {ww.helmholtz_hz(rig):.1f} Hz")
    print("1. loop margins (eq. 22, 20 us delay)")
    for name in ("fixed", "adaptive", "adaptive-dither"):
        row(f"{name}, no windway", rig, controller_preset(name), None)
        row(f"{name}, windway", rig, controller_preset(name), ww)
    row("retuned adaptive-dither, windway", rig, controller_preset("adaptive-dither", **RETUNED), ww)
    print("2. what was tried (paper's adaptive-dither, windway)")
    paper = controller_preset("adaptive-dither")
    row("adiabatic cavity n = 1.4", rig_for(model, polytropic_index=1.4), paper, ww)
    g = model.geometry
    for label, lc, h_in in (("tapered channel, entry 2 mm", g.channel_length_m, 2e-3),
                            ("30 mm channel", 0.03, g.h_m)):
        inert = model.rho * lc * (math.log(h_in / g.h_m) / ((h_in - g.h_m) * g.width_m) if h_in != g.h_m
                                  else 1.0 / (g.h_m * g.width_m))
        w2 = L.Windway(inert, ww.resistance_pa_s_per_m3 * lc / g.channel_length_m, ww.viscous_time_s)
        row(f"{label} (f_H {w2.helmholtz_hz(rig):.0f} Hz)", rig, paper, w2)


def error_bands(run):
    """Tracking error (Pa): mean, rms, rms below 20 Hz; and the mouth's ripple in the dither's band (200-280 Hz)."""
    c = run.control_arrays()
    t = np.asarray(c["t_s"], float)
    e = np.asarray(c["pm_measured_pa"], float) - np.asarray(c["target_pa"], float)
    fs = 1.0 / np.median(np.diff(t))
    low = signal.sosfiltfilt(signal.butter(4, 20.0, fs=fs, output="sos"), e)
    band = signal.sosfiltfilt(signal.butter(4, [200.0, 280.0], btype="band", fs=fs, output="sos"), e)
    m = t > 1.5
    return {"rms": float(np.std(e[m])), "rms_below_20hz": float(np.sqrt(np.mean(low[m] ** 2))),
            "mean": float(np.mean(e[m])), "rms_dither_band": float(np.sqrt(np.mean(band[m] ** 2)))}


def sound_lines(path):
    """The exported sound's steady segments (bench_aliasing's measure): the dither's sidebands k f0 +- f_d."""
    from bench_aliasing import purity, summary

    res, t0 = purity(path)
    return summary(res, t0)


def windway_ramp(tmp: Path, leg_s: float | None = None) -> None:
    """``protocols/ramp_G4_windway.yaml`` (legs of ``leg_s`` each, else the protocol's): tracking error by band,
    the sound's lines, the transitions."""
    from artmouth.io.reader import open_run
    from artmouth.protocol.loader import load_protocol_text
    from artmouth.report.loaded_run import analyse_run
    from artmouth.runner import run_protocol

    data = yaml.safe_load((ROOT / "protocols" / "ramp_G4_windway.yaml").read_text())
    label = "protocols/ramp_G4_windway.yaml"
    if leg_s is not None:
        data["trajectory"][1].update(up_s=leg_s, down_s=leg_s)
        label += f" (legs of {leg_s:g} s)"
    path = tmp / "ww.mcap"
    r2 = run_protocol(load_protocol_text(yaml.safe_dump(data), "ramp_G4_windway"), output=path)
    run = open_run(path)
    e = error_bands(run)
    print(f"   {label}: {r2.status}; tracking error mean {e['mean']:+.2f} Pa, rms below "
          f"20 Hz {e['rms_below_20hz']:.2f} Pa, rms in all {e['rms']:.2f} Pa (the dither's 240 Hz and the "
          f"recorder's sound, which the mouth sensor now reads), 200-280 Hz {e['rms_dither_band']:.2f} Pa; "
          f"sound: {sound_lines(path)}")
    a = analyse_run(run, path).result
    print("   " + "; ".join(f"{tr.direction} {tr.from_regime}->{tr.to_regime} theta {tr.theta:.3f}"
                            f" +- {tr.theta_uncertainty:.3f}" for tr in a.transitions)
          + f"; non-periodic fraction {a.nonperiodic_fraction:.3f}")


def time_domain():
    from artmouth.io.reader import open_run
    from artmouth.protocol.loader import load_protocol_text
    from artmouth.report.loaded_run import analyse_run
    from artmouth.runner import run_protocol

    paper = yaml.safe_load((ROOT / "protocols" / "ramp_G4.yaml").read_text())
    paper["instrument"]["windway"] = "dynamic"
    paper["controller"] = {"type": "adaptive-dither"}
    with tempfile.TemporaryDirectory() as tmp:
        r = run_protocol(load_protocol_text(yaml.safe_dump(paper), "ramp_G4_windway_paper_gains"),
                         output=Path(tmp) / "paper.mcap")
        print(f"3. ramp_G4, dynamic windway, paper's adaptive-dither: {r.status} at t = {r.duration_s:.2f} s "
              f"({r.reason})")
        # one way (no windway), the paper's gains and dither: stable, but its ripple drives the jet
        oneway = yaml.safe_load((ROOT / "protocols" / "ramp_G4.yaml").read_text())
        oneway["controller"] = {"type": "adaptive-dither"}
        path1 = Path(tmp) / "oneway.mcap"
        r1 = run_protocol(load_protocol_text(yaml.safe_dump(oneway), "ramp_G4_paper_dither"), output=path1)
        e1 = error_bands(open_run(path1))
        print(f"   ramp_G4, one-way, paper's adaptive-dither: {r1.status}; mouth ripple 200-280 Hz "
              f"{e1['rms_dither_band']:.2f} Pa rms; sound: {sound_lines(path1)}")
        windway_ramp(Path(tmp))
        # the other two paper ramps, coupled the same way (windway, the retuned dithered PI)
        ww = yaml.safe_load((ROOT / "protocols" / "ramp_G4_windway.yaml").read_text())
        for name in ("ramp_G4_straight", "ramp_Eb"):
            data = yaml.safe_load((ROOT / "protocols" / f"{name}.yaml").read_text())
            data["instrument"]["windway"] = "dynamic"
            data["controller"] = ww["controller"]
            path = Path(tmp) / f"{name}.mcap"
            r3 = run_protocol(load_protocol_text(yaml.safe_dump(data), f"{name}_windway"), output=path)
            run3 = open_run(path)
            e3 = error_bands(run3)
            a3 = analyse_run(run3, path).result
            print(f"   {name} (windway, retuned dithered PI): {r3.status}; error rms below 20 Hz "
                  f"{e3['rms_below_20hz']:.2f} Pa, all {e3['rms']:.2f} Pa; "
                  + "; ".join(f"{tr.direction} {tr.from_regime}->{tr.to_regime} theta {tr.theta:.3f}"
                              for tr in a3.transitions)
                  + f"; non-periodic fraction {a3.nonperiodic_fraction:.3f}; sound: {sound_lines(path)}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-runs", action="store_true", help="margins only")
    ap.add_argument("--quick", action="store_true",
                    help=f"margins, and only the windway ramp with legs of {QUICK_LEG_S:g} s")
    args = ap.parse_args()
    margins()
    if args.no_runs:
        return
    if args.quick:
        print(f"3. (--quick) the retuned windway ramp only, legs of {QUICK_LEG_S:g} s")
        with tempfile.TemporaryDirectory() as tmp:
            windway_ramp(Path(tmp), QUICK_LEG_S)
        return
    time_domain()


if __name__ == "__main__":
    main()
