"""Robustness of the paper's section IV claims over drawn plants, each identified and then regulated.

For each variation seed: the simulated plant is drawn around the default rig
(artmouth.plant.variation), the four shipped identification protocols are run on
it exactly as ``artmouth protocol run identify_*.yaml --plant-variation SEED`` does
(MCAP files in a temporary directory), ``artmouth identify all``'s fit turns them
into a calibration, and the section IV experiments (artmouth.experiments.regulation,
the functions ``reproduce`` uses) are run on the drawn plant with the controller's
plant numbers (V0, K0, the K_hat floor, tau/K) taken from

- ``calibration``: the plant's identification (what a lab has);
- ``nominal``: the declared rig's nominal model (no identification);
- ``truth``: the drawn plant's own static model (an oracle: what the code did
  before the controller was cut off from the simulator's internals).

Prints two tables: the identification error of each calibrated quantity (median
and worst |error|, and how often the error is within 2 stated standard errors),
and each claim's median and worst case per controller and model source.
``--margins`` prints the loop margins of the paper's gains on an isothermal and
an adiabatic cavity instead.

    /work/venv/bin/python bench/bench_robustness.py [--plants 20] [--sources calibration,nominal,truth]
    /work/venv/bin/python bench/bench_robustness.py --margins
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from artmouth.experiments import identification as ex
from artmouth.experiments import regulation as reg
from artmouth.experiments.calibrate import KINDS, calibrate, calibration_values, true_calibration_values
from artmouth.plant.parameters import RigParameters
from artmouth.plant.variation import draw_plant
from artmouth.protocol.loader import load_protocol
from artmouth.regulate.calibration import NominalModel
from artmouth.regulate.resolve import resolve_settings
from artmouth.regulate.settings import controller_preset
from artmouth.runner import run_protocol, with_options

#: claim -> (threshold text, pass test, which value is the worst case: min or max)
CLAIMS: dict[str, tuple[Callable[[float], bool], Callable[[list[float]], float]]] = {
    "ramp max error ratio fixed/ctrl (>= 5x)": (lambda r: r >= 5.0, min),
    "step rise ratio 10 Pa vs 3 kPa (<= 2x)": (lambda r: r <= 2.0, max),
    "steady mean error 500 Pa, + dither (abs <= 1 Pa)": (lambda e: abs(e) <= 1.0, lambda v: max(v, key=abs)),
    "steady mean error 20 Pa, + dither (abs <= 1 Pa)": (lambda e: abs(e) <= 1.0, lambda v: max(v, key=abs)),
    "dither hysteresis reduction (>= 10x)": (lambda r: r >= 10.0, min),
}
FAMILIES = {"adaptive": ("adaptive", "adaptive-dither"),
            "pole-compensating": ("pole-compensating", "pole-compensating-dither")}


def identify(seed: int, work: Path):
    """Run the shipped identification protocols on plant ``seed`` (MCAP files) and fit them."""
    paths = []
    for kind in KINDS:
        loaded = with_options(load_protocol(f"identify_{kind}.yaml"), plant_variation=seed)
        out = work / f"{kind}-{seed}.mcap"
        res = run_protocol(loaded, output=out, seed=seed, force=True)
        if res.status != "complete":
            raise RuntimeError(f"identify_{kind} on plant {seed}: {res.status} ({res.reason})")
        paths.append(out)
    cal = calibrate([ex.load_run(p) for p in paths], [p.name for p in paths])
    for p in paths:
        p.unlink()
    return cal


def claims(plant: RigParameters, model, family: str) -> dict[str, float]:
    """The section IV claims on ``plant`` with the controllers of ``family`` resolved from ``model``."""
    ctrl, dith = FAMILIES[family]
    # reproduce's clean rig (no friction, no noise), and here no sensor calibration error either: the ramp and
    # step claims read the true pressure, which a 1 % gain error moves by 30 Pa at 3 kPa whatever the control
    clean = plant.with_overrides({"valve": {"friction": False},
                                  "sensor": {"noise": False, "gain_error": 0.0, "offset_pa": 0.0}})
    r = lambda name: resolve_settings(controller_preset(name), model)  # noqa: E731
    fixed = reg.ramp_tracking(clean, r("fixed"))["max_abs_error_pa"]
    other = reg.ramp_tracking(clean, r(ctrl))["max_abs_error_pa"]
    rise = [reg.step_response(clean, r(ctrl), p).rise_time_s for p in (10.0, 3000.0)]
    out = {"ramp max error ratio fixed/ctrl (>= 5x)": fixed / other,
           "step rise ratio 10 Pa vs 3 kPa (<= 2x)": max(rise) / min(rise) if min(rise) > 0 else math.inf}
    for p in (500.0, 20.0):
        steady = reg.steady_error(plant, r(dith), p)["mean_error_pa"]
        out[f"steady mean error {p:g} Pa, + dither (abs <= 1 Pa)"] = steady
    if family == "adaptive":  # the dither's effect does not depend on the feedback (an open-loop sweep)
        plain = reg.valve_hysteresis(plant, controller_preset("open-loop"))["width_v"]
        tuned = reg.valve_hysteresis(plant, controller_preset("adaptive-dither"))["width_v"]
        out["dither hysteresis reduction (>= 10x)"] = plain / tuned if tuned > 0 else math.inf
    return out


def margins() -> None:
    """Loop margins of the paper's gains (tuned on the isothermal model) on isothermal and adiabatic cavities."""
    from artmouth.regulate import linear as lin

    iso = RigParameters()
    adi = iso.with_overrides({"cavity": {"polytropic_index": 1.4}})
    print("loop margins of the controllers resolved on the isothermal model (the paper's), on each cavity:")
    print(f"{'controller':<26}{'Pm0 (Pa)':>9}  {'isothermal n = 1':>30}  {'adiabatic n = 1.4':>30}")
    for name in ("fixed", "adaptive", "adaptive-dither", "pole-compensating"):
        s = resolve_settings(controller_preset(name), iso)
        for p in (10.0, 3000.0):
            cells = []
            for rig in (iso, adi):
                m = lin.loop_margins(rig, p, s)
                cells.append(f"GM {m.gain_margin_db:6.2f} dB PM {m.phase_margin_deg:6.1f} deg")
            print(f"{name:<26}{p:>9g}  {cells[0]:>30}  {cells[1]:>30}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--sources", default="calibration,nominal,truth")
    ap.add_argument("--margins", action="store_true")
    args = ap.parse_args()
    if args.margins:
        margins()
        return
    sources = args.sources.split(",")
    nominal = RigParameters()
    ident: dict[str, list[tuple[float, float]]] = {}
    results: dict[tuple[str, str], dict[str, list[float]]] = {}
    t0 = time.perf_counter()
    for family in FAMILIES:  # the declared plant itself, for reference (what reproduce measures)
        for claim, value in claims(nominal, NominalModel(nominal), family).items():
            results.setdefault((family, "declared plant, nominal"), {}).setdefault(claim, []).append(value)
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.first_seed, args.first_seed + args.plants):
            drawn = draw_plant(nominal, seed)
            cal = identify(seed, Path(tmp))
            truth, fit = true_calibration_values(drawn.params), calibration_values(cal)
            for k, t in truth.items():
                v, se = fit[k]
                ident.setdefault(k, []).append(((v - t) / t, (v - t) / se if se > 0 else math.inf))
            models = {"calibration": cal, "nominal": NominalModel(nominal), "truth": NominalModel(drawn.params)}
            for family in FAMILIES:
                for src in sources:
                    for claim, value in claims(drawn.params, models[src], family).items():
                        results.setdefault((family, src), {}).setdefault(claim, []).append(value)
            print(f"plant {seed}: identified and regulated ({time.perf_counter() - t0:.0f} s)", flush=True)

    print(f"\nidentification error over {args.plants} drawn plants "
          "(error = fit - drawn plant; z = error / stated stderr)")
    print("| quantity | median abs error | worst abs error | median abs z | within 2 stderr |")
    print("|---|---|---|---|---|")
    for k, rows in ident.items():
        e = [abs(r[0]) * 100 for r in rows]
        z = [abs(r[1]) for r in rows]
        print(f"| {k} | {statistics.median(e):.3g} % | {max(e):.3g} % | {statistics.median(z):.3g} | "
              f"{sum(x <= 2 for x in z)}/{len(z)} |")
    print(f"\nsection IV claims over {args.plants} drawn plants (median, worst case, plants passing)")
    print("| claim | controller | controller's plant numbers | median | worst | pass |")
    print("|---|---|---|---|---|---|")
    for claim, (ok, worst) in CLAIMS.items():
        for (family, src), values in results.items():
            vals = values.get(claim)
            if not vals:
                continue
            print(f"| {claim} | {family} | {src} | {statistics.median(vals):.3g} | {worst(vals):.3g} | "
                  f"{sum(bool(ok(x)) for x in vals)}/{len(vals)} |")
    print(f"\nwall {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
