"""Regenerate data/fingerings/<name>_bore.yaml from a recorder bore (openwind, build time only).

For each fingering of the bore file (default data/bores/alto_recorder.yaml):

1. openwind's frequency-domain solver (``ImpedanceComputation``: 1-D FEM with
   visco-thermal losses, tone holes, unflanged radiation at the foot and the open
   holes) gives the input impedance Z_in(f) of the bore at the window;
2. the window's impedance Z_w (inertance j*omega*rho*l_w/S_w and radiation
   resistance rho*omega^2/(4 pi c)) is added in series (the jet drives the pipe
   through the window: Q = dp / (Z_w + Z_in));
3. the admittance Y = 1/(Z_w + Z_in) is fitted, by complex least squares over
   FIT_BAND_HZ, with the modal sum the time-domain model uses:
   Y(s) = sum_n A_n s / (s^2 + s w_n/Q_n + w_n^2);
4. the fingering file is written with its modes, the openwind peaks of |Y| (the
   reference the tests check the fit against) and its provenance.

openwind (GPL, ``pip install openwind``) is an optional, build-time dependency:
the package never imports it; the shipped YAML files are what the model reads.

Usage: python tools/fit_bore_modes.py [--bore FILE] [--geometry jetdrive_chamfered] [--out data/fingerings]
                                      [--tune-scale]  (re-tune the axial scale to F4 = nominal first)
"""

from __future__ import annotations

import argparse
import datetime as dt
import math
import sys
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import least_squares

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from artmouth.constants import air_density  # noqa: E402
from artmouth.defaults import DEFAULT_GEOMETRY  # noqa: E402
from artmouth.instruments.recorder import SPEED_OF_SOUND, load_geometry  # noqa: E402

FIT_BAND_HZ = (150.0, 2600.0)   #: modes whose peaks fall here are fitted (as many as before, <= 2.5 kHz)
DF_HZ = 1.0                     #: frequency step of the openwind computation
MAX_MODES = 8
MIC_POSITION = 0.2              #: microphone position (fraction of the effective length), as before


def load_bore(path: Path) -> dict:
    with open(path) as f:
        return yaml.safe_load(f)


def openwind_geometry(bore: dict, scale: float | None = None):
    """(main_bore, holes) in openwind's list format (metres, radii); every axial position
    (profile, holes, foot end) multiplied by ``scale`` (default: the file's bore.axial_scale)."""
    k = float(scale if scale is not None else bore["bore"].get("axial_scale", 1.0))
    prof = [[float(x) * k, float(d)] for x, d in bore["bore"]["profile"]]
    prof.append([float(bore["bore"]["length_m"]) * k, float(bore["bore"]["end_diameter_m"])])
    main = [[x0, x1, d0 / 2, d1 / 2, "linear"] for (x0, d0), (x1, d1) in zip(prof[:-1], prof[1:], strict=False)]
    holes: list[list[str | float]] = [["label", "position", "radius", "length"]]
    for h in bore["holes"]:
        holes.append([h["label"], float(h["position_m"]) * k, float(h["diameter_m"]) / 2, float(h["chimney_m"])])
    return main, holes


def chart(bore: dict):
    labels = [h["label"] for h in bore["holes"]]
    names = list(bore["fingerings"])
    rows = [["label"] + names]
    for i, lab in enumerate(labels):
        rows.append([lab] + [bore["fingerings"][n]["holes"][i] for n in names])
    return rows


def window_inertance(bore: dict, geo, rho: float) -> tuple[float, float]:
    """(rho*l_w/S_w in kg/m^4, l_w in m) of the window of flue geometry ``geo``."""
    sw = geo.W_m * geo.window_width_m
    r_eq = math.sqrt(sw / math.pi)
    w = bore.get("window", {})
    l_w = float(w.get("labium_wall_m", 0.0015)) + 2.0 * float(w.get("end_correction_factor", 0.8)) * r_eq
    return rho * l_w / sw, l_w


def input_impedance(bore: dict, note: str, freqs, scale=None):
    from openwind import ImpedanceComputation

    main, holes = openwind_geometry(bore, scale)
    res = ImpedanceComputation(freqs, main, holes, chart(bore), note=note,
                               temperature=float(bore.get("temperature_c", 20.0)),
                               radiation_category="unflanged", l_ele=0.01, order=4)
    return np.asarray(res.impedance)


def window_impedance(bore, geo, rho, c, freqs):
    """Z_w = rho w^2/(4 pi c) + j w rho l_w/S_w: the window's radiation resistance
    (unflanged opening, low ka) and inertance (Pa s/m^3)."""
    mw, _ = window_inertance(bore, geo, rho)
    w = 2 * np.pi * np.asarray(freqs)
    return rho * w * w / (4 * np.pi * c) + 1j * w * mw


def admittance(bore, geo, note, freqs, rho, scale=None, c=SPEED_OF_SOUND):
    z = input_impedance(bore, note, freqs, scale)
    return 1.0 / (z + window_impedance(bore, geo, rho, c, freqs))


def peaks(freqs, y, band=FIT_BAND_HZ):
    """Local maxima of |Y| in ``band``: list of (f, |Y|, Q from the -3 dB width)."""
    a = np.abs(y)
    out = []
    for i in range(1, len(a) - 1):
        if not (band[0] <= freqs[i] <= band[1]) or not (a[i] > a[i - 1] and a[i] >= a[i + 1]):
            continue
        # parabolic refinement
        d = 0.5 * (a[i - 1] - a[i + 1]) / (a[i - 1] - 2 * a[i] + a[i + 1])
        fp = freqs[i] + d * (freqs[1] - freqs[0])
        half = a[i] / math.sqrt(2.0)
        lo = i
        while lo > 0 and a[lo] > half:
            lo -= 1
        hi = i
        while hi < len(a) - 1 and a[hi] > half:
            hi += 1
        q = fp / max(freqs[hi] - freqs[lo], freqs[1] - freqs[0])
        out.append((float(fp), float(a[i]), float(q)))
    return out[:MAX_MODES]


def modal_y(freqs, modes):
    s = 2j * np.pi * freqs
    y = np.zeros_like(s)
    for f, q, a in modes:
        w = 2 * np.pi * f
        y += a * s / (s * s + s * w / q + w * w)
    return y


def fit_modes(freqs, y, pk):
    """Complex least squares of the modal sum on Y over the fit band, from the peaks."""
    band = (freqs >= FIT_BAND_HZ[0] * 0.8) & (freqs <= FIT_BAND_HZ[1] * 1.05)
    f, yb = freqs[band], y[band]
    x0 = []
    for fp, ap, qp in pk:
        x0 += [math.log(fp), math.log(qp), math.log(ap * 2 * math.pi * fp / qp)]
    scale = np.abs(yb) + 0.05 * np.max(np.abs(yb))  # relative weight, floor off-resonance

    def resid(x):
        modes = [(math.exp(x[3 * i]), math.exp(x[3 * i + 1]), math.exp(x[3 * i + 2])) for i in range(len(pk))]
        r = (modal_y(f, modes) - yb) / scale
        return np.concatenate([r.real, r.imag])

    sol = least_squares(resid, np.array(x0), method="lm", max_nfev=4000)
    modes = [(math.exp(sol.x[3 * i]), math.exp(sol.x[3 * i + 1]), math.exp(sol.x[3 * i + 2]))
             for i in range(len(pk))]
    rms = float(np.sqrt(np.mean(np.abs(modal_y(f, modes) - yb) ** 2)) / np.sqrt(np.mean(np.abs(yb) ** 2)))
    return sorted(modes), rms


def tune_scale(bore, geo, rho, note="F4"):
    """Axial scale giving the nominal pitch of ``note`` (first admittance peak), by damped steps."""
    target = float(bore["fingerings"][note]["nominal_hz"])
    freqs = np.arange(target * 0.8, target * 1.2, 0.25)
    k = float(bore["bore"].get("axial_scale", 1.0))
    for _ in range(8):
        f1 = peaks(freqs, admittance(bore, geo, note, freqs, rho, k), band=(freqs[0], freqs[-1]))[0][0]
        if abs(f1 - target) < 0.05:
            break
        k *= f1 / target * 0.9 + 0.1  # f1 ~ 1/(k L + corrections): damped step
    return k, f1


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bore", default=str(ROOT / "data" / "bores" / "alto_recorder.yaml"))
    ap.add_argument("--geometry", default=DEFAULT_GEOMETRY, help="flue geometry giving the window (W, width)")
    ap.add_argument("--out", default=str(ROOT / "data" / "fingerings"))
    ap.add_argument("--tune-scale", action="store_true",
                    help="re-tune the axial scale to F4 = nominal first (prints it; the files use the bore's)")
    ap.add_argument("--notes", default="G4,Eb")
    args = ap.parse_args(argv)
    import openwind

    bore_path = Path(args.bore)
    bore = load_bore(bore_path)
    geo = load_geometry(args.geometry)
    tk = 273.15 + float(bore.get("temperature_c", 20.0))
    rho = air_density(tk)
    c = SPEED_OF_SOUND * math.sqrt(tk / 293.15)
    if args.tune_scale:
        k, f1 = tune_scale(bore, geo, rho)
        print(f"axial scale for F4 = {bore['fingerings']['F4']['nominal_hz']} Hz: {k:.4f} (f1 {f1:.2f} Hz); "
              "write it into the bore file's bore.axial_scale")
        bore["bore"]["axial_scale"] = k
    mw, l_w = window_inertance(bore, geo, rho)
    freqs = np.arange(50.0, FIT_BAND_HZ[1] * 1.1, DF_HZ)
    for note in args.notes.split(","):
        y = admittance(bore, geo, note, freqs, rho, c=c)
        pk = peaks(freqs, y)
        modes, rms = fit_modes(freqs, y, pk)
        d0 = float(bore["bore"]["profile"][0][1])
        nominal = float(bore["fingerings"][note]["nominal_hz"])
        doc = {
            "name": f"{note}_bore",
            "pipe": {"bore_diameter_m": d0, "mic_position": MIC_POSITION},
            "modes": [{"f": round(f, 2), "Q": round(q, 2), "A": float(f"{a:.4e}")} for f, q, a in modes],
            "provenance": {
                "kind": "computed from a bore",
                "bore_file": str(bore_path.relative_to(ROOT) if bore_path.is_relative_to(ROOT) else bore_path),
                "bore_name": bore.get("name", bore_path.stem),
                "fingering_holes": bore["fingerings"][note]["holes"],
                "nominal_hz": nominal,
                "solver": f"openwind {openwind.__version__} ImpedanceComputation (FEM, l_ele 0.01 m, order 4, "
                          f"visco-thermal losses, unflanged radiation)",
                "temperature_c": float(bore.get("temperature_c", 20.0)),
                "window": {"geometry": geo.name, "l_w_m": round(l_w, 5), "inertance_kg_m4": float(f"{mw:.4e}"),
                           "radiation": "rho w^2/(4 pi c) (unflanged, low ka)"},
                "fit": f"complex least squares of sum A s/(s^2 + s w/Q + w^2) on 1/(Z_w + Z_in), "
                       f"{FIT_BAND_HZ[0]:.0f}-{FIT_BAND_HZ[1]:.0f} Hz, relative rms residual {rms:.3f}",
                "openwind_peaks": [{"f": round(f, 2), "abs_Y": float(f"{a:.4e}"), "Q": round(q, 1)}
                                   for f, a, q in pk],
                "generated_by": "tools/fit_bore_modes.py",
                "generated_utc": dt.datetime.now(dt.UTC).strftime("%Y-%m-%dT%H:%MZ"),
            },
        }
        out = Path(args.out) / f"{note}_bore.yaml"
        head = (f"# Alto recorder, fingering {note} ({bore['fingerings'][note]['holes']}, h0 = thumb; x closed, "
                f"o open):\n# modal input admittance seen by the jet at the window, FITTED to the impedance openwind\n"
                f"# computes for the bore {doc['provenance']['bore_file']} (see provenance). Generated by\n"
                f"# tools/fit_bore_modes.py: do not edit by hand, edit the bore and regenerate.\n"
                f"#   Y_n(s) = A s / (s^2 + s w_n/Q_n + w_n^2),  w_n = 2 pi f (f Hz, A m^3 Pa^-1 s^-2)\n"
                f"# pipe.mic_position: microphone at this fraction of the effective length from the window.\n")
        out.write_text(head + yaml.safe_dump(doc, sort_keys=False, width=110))
        print(f"{note}: nominal {nominal:.2f} Hz; f1 from the bore {modes[0][0]:.2f} Hz "
              f"({1200 * math.log2(modes[0][0] / nominal):+.0f} cents); modes "
              + ", ".join(f"{f:.1f}" for f, _, _ in modes) + f"; fit rms {rms:.3f} -> {out}")


if __name__ == "__main__":
    main()
