"""Mode-1 level in regime 2 against the sound's own power near f1 (the analysis's must-show).

In regime 2 the pipe's mode 1 holds no line, only a noise-driven resonance; the mode-1 amplitude
the analysis reports there must equal (within 3 dB) the power of the exported sound in the
estimator's equivalent noise bandwidth around f1, or be reported "below floor". The band power
is measured independently of the estimator: a Welch periodogram of the acoustic signal over each
regime-2 stretch, integrated over the ENBW-wide band centred on f1. Levels are of the rms (a sinusoid of
amplitude A has rms A / sqrt(2)), dB re 20 uPa.

    python bench/bench_mode_leakage.py RUN.mcap [--figure out.png] [--json out.json]
    python bench/bench_mode_leakage.py --quick   # records protocols/ramp_G4.yaml first (121 s simulated)

With ``--quick`` (and no RUN) the run is recorded into a temporary directory; the table is printed and the
verdicts are not judged (exit 0).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from artmouth.acoustics.analysis import analyze  # noqa: E402
from artmouth.acoustics.analysis_settings import AnalysisSettings  # noqa: E402
from artmouth.acoustics.label_runs import runs  # noqa: E402
from artmouth.acoustics.regimes import PERIODIC  # noqa: E402
from artmouth.acoustics.stft import P_REF_PA  # noqa: E402
from artmouth.io.acoustic_input import close_run, open_mcap, recording_from_run  # noqa: E402


def band_power(x: np.ndarray, fs: float, f_lo: float, f_hi: float) -> float:
    """Mean square (Pa^2) of ``x`` in the band [f_lo, f_hi]: a Welch periodogram (Blackman-Harris
    segments of 0.25 s, half overlapping, so a 140 dB line 1 f1 away leaks nothing into the band and
    every part of a stretch whose level changes weighs the same), integrated over the band."""
    from scipy.signal import welch

    f, pxx = welch(x - np.mean(x), fs, window="blackmanharris", nperseg=int(0.25 * fs), scaling="density")
    sel = (f >= f_lo) & (f <= f_hi)
    return float(np.sum(pxx[sel]) * (f[1] - f[0]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, nargs="?", help="the run (.mcap); with --quick: recorded here")
    ap.add_argument("--quick", action="store_true", help="record ramp_G4.yaml first; print, do not judge")
    ap.add_argument("--figure", type=Path)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--min-stretch-s", type=float, default=1.0)
    ap.add_argument("--window", default=None, help="amplitude window (default: the analysis default)")
    ap.add_argument("--window-periods", type=float, default=None)
    a = ap.parse_args(argv)
    if a.run is None and not a.quick:
        ap.error("RUN is required (or --quick)")
    with tempfile.TemporaryDirectory(prefix="artmouth-bench-leakage-") as tmp:
        if a.run is None:
            from artmouth.protocol.loader import load_protocol
            from artmouth.runner import run_protocol

            a.run = run_protocol(load_protocol("ramp_G4"), output=Path(tmp) / "ramp_G4.mcap").output
        code = _bench(a)
    return 0 if a.quick else code


def _bench(a) -> int:
    run = open_mcap(a.run)
    try:
        rec = recording_from_run(run, source=str(a.run))
    finally:
        close_run(run)
    over = {k: v for k, v in (("window", a.window), ("window_periods", a.window_periods)) if v is not None}
    res = analyze(rec, AnalysisSettings(**over))
    fr, amps = res.frames, res.amplitudes
    f1, fs, enbw = float(res.modes_hz[0]), rec.acoustic_rate_hz, amps.enbw_hz
    in2 = (fr.kind == PERIODIC) & (fr.regime == 2)
    rows = []
    start, stop, val = runs(in2)
    for s0, s1, v in zip(start, stop, val, strict=True):
        t0, t1 = fr.t_s[s0], fr.t_s[s1 - 1]
        if not v or t1 - t0 < a.min_stretch_s:
            continue
        t0, t1 = t0 + 0.2, t1 - 0.2  # clear of the regime change's transient
        i = (amps.t_s >= t0) & (amps.t_s <= t1)
        A = np.asarray(amps.amplitude_pa)[i, 0]
        floor = np.asarray(amps.floor_pa)[i]
        below = amps.below_floor()[i, 0]
        est = 10 * np.log10(np.mean(A**2) / 2 / P_REF_PA**2)
        x = rec.acoustic_pa[int(t0 * fs):int(t1 * fs)]
        band = 10 * np.log10(band_power(x, fs, f1 - enbw / 2, f1 + enbw / 2) / P_REF_PA**2)
        rows.append({"t_start_s": float(t0), "t_stop_s": float(t1), "mode1_level_db": float(est),
                     "band_power_db": float(band), "difference_db": float(est - band),
                     "below_floor_fraction": float(np.mean(below)),
                     "floor_db": float(10 * np.log10(np.mean(floor**2) / 2 / P_REF_PA**2)),
                     "mode2_level_db": float(10 * np.log10(np.mean(np.asarray(amps.amplitude_pa)[i, 1] ** 2) / 2
                                                           / P_REF_PA**2)),
                     "verdict": "PASS" if abs(est - band) <= 3.0 or np.mean(below) > 0.5 else "FAIL"})
    print(f"f1 {f1:.1f} Hz, estimator ENBW {enbw:.1f} Hz ({enbw / f1:.3f} f1), window {amps.window_s * 1e3:.2f} ms")
    print("regime-2 stretch        mode-1 level  band power  diff   below floor  mode 2   verdict")
    for r in rows:
        print(f"{r['t_start_s']:7.2f}-{r['t_stop_s']:7.2f} s   {r['mode1_level_db']:8.1f} dB  "
              f"{r['band_power_db']:8.1f} dB"
              f"  {r['difference_db']:+5.1f}  {100 * r['below_floor_fraction']:6.1f} %   {r['mode2_level_db']:6.1f}"
              f"   {r['verdict']}")
    if a.json:
        a.json.write_text(json.dumps({"run": str(a.run), "f1_hz": f1, "enbw_hz": enbw, "stretches": rows}, indent=2))
    if a.figure:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(9, 4))
        lv = 20 * np.log10(np.maximum(np.asarray(amps.amplitude_pa), 1e-9) / np.sqrt(2) / P_REF_PA)
        ax.plot(amps.t_s, lv[:, 1], lw=0.5, color="C1", label="mode 2")
        ax.plot(amps.t_s, lv[:, 0], lw=0.5, color="C0", label="mode 1")
        fl = 20 * np.log10(np.asarray(amps.floor_pa) / np.sqrt(2) / P_REF_PA)
        ax.plot(amps.t_s, fl + amps.floor_margin_db, lw=0.8, color="0.5", label="floor + margin")
        for r in rows:
            ax.hlines(r["band_power_db"], r["t_start_s"], r["t_stop_s"], color="k", lw=2,
                      label="band power near f1 (periodogram)" if r is rows[0] else "_")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("rms level (dB re 20 uPa)")
        ax.set_title(f"{a.run.name}: mode amplitudes (window {amps.window_s * 1e3:.1f} ms), regime-2 check")
        ax.legend(loc="lower right", fontsize=8)
        fig.tight_layout()
        fig.savefig(a.figure, dpi=120)
    return 0 if all(r["verdict"] == "PASS" for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
