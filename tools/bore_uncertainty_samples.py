"""Monte Carlo of the bore's stated uncertainty through openwind: G4 modal quantities per sample (build time only).

The bore file (data/bores/alto_recorder.yaml) states its dimensions as estimates "uncertain by ~0.5 mm in
diameter and ~3 mm in position". This tool draws ``--samples`` bores with every diameter (profile, foot end,
holes) moved by a normal error of standard deviation ``--sigma-d-mm`` and every axial position (profile points,
foot end, holes) by one of ``--sigma-x-mm`` (the stated values taken as standard uncertainties, independent),
re-tunes each bore's axial scale to F4 = 349.23 Hz as the shipped one was (a maker sets the length for the
lowest note: an overall length error is absorbed by the one tuned number, the shape's is not), and fits the G4
modal admittance exactly as tools/fit_bore_modes.py does for the shipped G4_bore.yaml (same solver, grid, window
and fit). It writes data/bores/alto_recorder_G4_samples.yaml: per sample the seed, the axial scale and the modes
(f Hz, Q, A m^3 Pa^-1 s^-2). :mod:`artmouth.instruments.bore_uncertainty` reads that file (the package never
imports openwind) and propagates the samples to the straight head's thresholds by continuation.

Usage: PYTHONPATH=<openwind> python tools/bore_uncertainty_samples.py [--samples 24] [--seed 31]
       [--sigma-d-mm 0.5] [--sigma-x-mm 3] [--out data/bores/alto_recorder_G4_samples.yaml]
"""

from __future__ import annotations

import argparse
import copy
import datetime as dt
import math
import sys
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))
import fit_bore_modes as fb  # noqa: E402

from artmouth.constants import air_density  # noqa: E402
from artmouth.defaults import DEFAULT_GEOMETRY  # noqa: E402
from artmouth.instruments.recorder import SPEED_OF_SOUND, load_geometry  # noqa: E402

NOTE = "G4"


def perturbed_bore(bore: dict, rng: np.random.Generator, sigma_d_m: float, sigma_x_m: float) -> dict:
    """A copy of ``bore`` with every diameter and axial position moved by independent normal errors (m)."""
    b = copy.deepcopy(bore)
    prof = b["bore"]["profile"]
    # the window's own position (0) is the reference of every position: it does not move
    b["bore"]["profile"] = [[float(x) + (sigma_x_m * rng.standard_normal() if i else 0.0),
                             float(d) + sigma_d_m * rng.standard_normal()] for i, (x, d) in enumerate(prof)]
    b["bore"]["length_m"] = float(b["bore"]["length_m"]) + sigma_x_m * rng.standard_normal()
    b["bore"]["end_diameter_m"] = float(b["bore"]["end_diameter_m"]) + sigma_d_m * rng.standard_normal()
    for h in b["holes"]:
        h["position_m"] = float(h["position_m"]) + sigma_x_m * rng.standard_normal()
        h["diameter_m"] = float(h["diameter_m"]) + sigma_d_m * rng.standard_normal()
    xs = [x for x, _ in b["bore"]["profile"]] + [b["bore"]["length_m"]]
    if any(x1 <= x0 for x0, x1 in zip(xs[:-1], xs[1:], strict=False)):
        raise ValueError("a perturbed profile is not monotone; lower --sigma-x-mm")
    return b


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bore", default=str(ROOT / "data" / "bores" / "alto_recorder.yaml"))
    ap.add_argument("--samples", type=int, default=24)
    ap.add_argument("--seed", type=int, default=31)
    ap.add_argument("--sigma-d-mm", type=float, default=0.5)
    ap.add_argument("--sigma-x-mm", type=float, default=3.0)
    ap.add_argument("--out", default=str(ROOT / "data" / "bores" / "alto_recorder_G4_samples.yaml"))
    args = ap.parse_args(argv)
    import openwind

    bore = fb.load_bore(Path(args.bore))
    geo = load_geometry(DEFAULT_GEOMETRY)
    tk = 273.15 + float(bore.get("temperature_c", 20.0))
    rho = air_density(tk)
    c = SPEED_OF_SOUND * math.sqrt(tk / 293.15)
    freqs = np.arange(50.0, fb.FIT_BAND_HZ[1] * 1.1, fb.DF_HZ)
    samples = []
    for i in range(args.samples):
        rng = np.random.default_rng([args.seed, i])
        b = perturbed_bore(bore, rng, args.sigma_d_mm * 1e-3, args.sigma_x_mm * 1e-3)
        k, f_f4 = fb.tune_scale(b, geo, rho)
        b["bore"]["axial_scale"] = k
        y = fb.admittance(b, geo, NOTE, freqs, rho, c=c)
        modes, rms = fb.fit_modes(freqs, y, fb.peaks(freqs, y))
        samples.append({"sample": i, "axial_scale": round(float(k), 5), "f_F4_hz": round(float(f_f4), 2),
                        "fit_rms": round(rms, 3),
                        "modes": [{"f": round(f, 2), "Q": round(q, 2), "A": float(f"{a:.4e}")} for f, q, a in modes]})
        m = samples[-1]["modes"]
        print(f"sample {i:2d}: scale {k:.4f}, f1 {m[0]['f']:.2f} Hz, f2/f1 {m[1]['f'] / m[0]['f']:.4f}, "
              f"Q1 {m[0]['Q']:.1f}, Q2 {m[1]['Q']:.1f}", flush=True)
    doc = {"name": f"alto_recorder_{NOTE}_samples", "note": NOTE,
           "perturbation": {"sigma_diameter_m": args.sigma_d_mm * 1e-3, "sigma_position_m": args.sigma_x_mm * 1e-3,
                            "distribution": "independent normal errors on every diameter (profile, foot end, "
                                            "holes) and every axial position (profile points but the window's, "
                                            "foot end, holes); the axial scale re-tuned to F4 per sample",
                            "seed": args.seed},
           "bore_file": str(Path(args.bore).resolve().relative_to(ROOT)),
           "solver": f"openwind {openwind.__version__} via tools/fit_bore_modes.py (same grid, window and fit)",
           "generated_by": "tools/bore_uncertainty_samples.py",
           "generated_utc": dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%MZ"),
           "samples": samples}
    head = ("# Monte Carlo of the bore's stated uncertainty (G4 modal admittance per sample). Generated by\n"
            "# tools/bore_uncertainty_samples.py (openwind): do not edit by hand. Read by\n"
            "# artmouth/instruments/bore_uncertainty.py.\n")
    Path(args.out).write_text(head + yaml.safe_dump(doc, sort_keys=False, width=110))
    print(f"-> {args.out}")


if __name__ == "__main__":
    main()
