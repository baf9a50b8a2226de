"""Robustness of the paper's section IV claims over drawn plants, each identified, tuned and regulated.

For each variation seed: the simulated plant is drawn around the default rig
(artmouth.plant.variation), the four shipped identification protocols are run on
it exactly as ``artmouth protocol run identify_*.yaml --plant-variation SEED`` does
(MCAP files in a temporary directory), ``artmouth identify all``'s fit turns them
into a calibration, and every controller is the preset resolved from that
calibration (V0, K(Pm), tau/K) and tuned from it by the paper's rules
(:func:`artmouth.regulate.tuning.tune_from_identification`: the dither from the
identified play and armature, beta from the margins at the claim's highest target
on the identified linear model). The section IV rows of ``artmouth reproduce``
that are predictions are then measured on the drawn plant as reproduce measures
them on the declared one (:mod:`artmouth.experiments.regulation`):

- ``step_disparity_fixed``: fixed PI, paper steps (+10 %) at 10 Pa and 3 kPa, rise ratio >= 10x;
- ``step_homogenised_adaptive``: adaptive PI, the same steps, rise ratio <= 2x and both settled (2 % band);
- ``ramp_max_error_ratio``: ramp 0 -> 3 kPa in 10 s, max |error| fixed / adaptive >= 5x (clean rig);
- ``dither_hysteresis_reduction``: open-loop quasi-static sweep, hysteresis width without / with the
  adaptive-dither preset's dither >= 10x (full plant);
- ``fig17_windway_regulation``: the adaptive-dither loop with the recorder's windway (linear, 20 us delay)
  stable at 10 Pa, 300 Pa and 3 kPa.

Identity rows are left out (:data:`EXCLUDED`); ``ramp_late_error_same`` is an identity only at
beta = 1, so with the tuned beta it is measured and shown apart. The claims' highest targets
(the beta rule's operating point): steps 3300 Pa (3 kPa + 10 %), ramp and windway 3000 Pa.

Prints the identification error table, each row's pass count with median and worst value,
and for each failing row the drawn parameters of the failing plants against the others
(rank-biserial correlation of each parameter with failing, the three strongest with |r| >= 0.5).
Every row is measured twice for the beta rule: the paper's (margins at the claim's highest
target, the default of the tuning) and, pre-registered with it, its all-points variant
(margins at every point from the K_hat floor's 10 Pa up), shown apart. ``--json FILE`` writes every
plant's record (drawn values, tuning, row values) for reuse. ``--margins`` prints the loop
margins of the paper's gains on an isothermal and an adiabatic cavity instead.

    nice -n 5 /work/venv/bin/python bench/bench_robustness.py --first-seed 1000 --plants 20 --json out.json
    /work/venv/bin/python bench/bench_robustness.py --margins
    /work/venv/bin/python bench/bench_robustness.py --quick

``--quick``: one drawn plant (``--plants 1 --no-declared --no-variant``): every row measured once, a smoke run
(one plant's pass counts say nothing about the population).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from artmouth.defaults import DEFAULT_FINGERING, DEFAULT_GEOMETRY
from artmouth.errors import ArtmouthError, ParameterError
from artmouth.experiments import identification as ex
from artmouth.experiments import regulation as reg
from artmouth.experiments.calibrate import KINDS, calibrate, calibration_values, true_calibration_values
from artmouth.plant.parameters import RigParameters
from artmouth.plant.variation import TOLERANCES, draw_plant
from artmouth.protocol.loader import load_protocol
from artmouth.regulate import linear as lin
from artmouth.regulate.calibration import Calibration
from artmouth.regulate.resolve import resolve_settings
from artmouth.regulate.settings import ControllerSettings, controller_preset
from artmouth.regulate.tuning import tune_from_identification
from artmouth.report.reproduce import WINDWAY_POINTS
from artmouth.runner import run_protocol, with_options

#: row -> (what is measured, pass test, worst case of the values)
ROWS: dict[str, tuple[str, Callable[[float], bool], Callable[[list[float]], float]]] = {
    "step_disparity_fixed": ("rise ratio 10 Pa / 3 kPa, fixed PI (>= 10x)", lambda r: r >= 10.0, min),
    "step_homogenised_adaptive": ("rise ratio 10 Pa / 3 kPa, adaptive PI (<= 2x, both settled)",
                                  lambda r: r <= 2.0, max),
    "ramp_max_error_ratio": ("ramp max error fixed / adaptive (>= 5x)", lambda r: r >= 5.0, min),
    "dither_hysteresis_reduction": ("hysteresis width open loop / with the dither (>= 10x)",
                                    lambda r: r >= 10.0, min),
    "fig17_windway_regulation": ("worst gain margin (dB) of the stable windway loop at 10/300/3000 Pa "
                                 "(stable at all)", lambda g: g > -math.inf, min),
}
#: rows that are identities at the paper's beta = 1 and not with a tuned beta: measured, shown apart
BETA_IDENTITY = {"ramp_late_error_same": ("ramp late mean error adaptive vs fixed: relative difference "
                                          "(<= 20 %)", lambda d: d <= 0.2, max)}
#: shown for information, not section IV predictions: the dither row on the plant as drawn (its supply drift
#: shifts the sweep's branches), the 500 Pa hold of the tuned adaptive PI + dither (mean: an identity; ripple)
INFO = {
    "dither_reduction_with_drift": ("the dither row with the drawn supply drift on (>= 10x)", lambda r: r >= 10.0,
                                    min),
    "hold_500pa_rms_ripple": ("500 Pa hold, adaptive PI + dither, full plant: rms of measured - target (Pa); "
                              "passes when the run completes", lambda r: math.isfinite(r), max),
}
#: the reproduce rows left out, and why
EXCLUDED = {
    "eq19_gain_difference": "identity (10 log10(3000/10) for any rig), and section III-C",
    "steady_error_500Pa": "identity (integral action), section VI",
    "steady_error_20Pa": "identity (integral action), section VI",
    "ramp_late_error_same": "identity at beta = 1 (both PIs are one controller at 3 kPa); measured apart, "
                            "since a tuned beta is not 1",
}
#: the beta rule's operating point of each claim: its highest target (Pa)
HIGHEST_PA = {"steps": 3300.0, "ramp": 3000.0, "windway": max(WINDWAY_POINTS), "hold": 500.0}
RATE_HZ = reg.RATE_HZ


def identify(seed: int | None, work: Path) -> Calibration:
    """Run the shipped identification protocols on plant ``seed`` (None: the declared rig) and fit them."""
    paths = []
    for kind in KINDS:
        loaded = load_protocol(f"identify_{kind}.yaml")
        if seed is not None:
            loaded = with_options(loaded, plant_variation=seed)
        out = work / f"{kind}-{seed}.mcap"
        res = run_protocol(loaded, output=out, seed=seed or 0, force=True)
        if res.status != "complete":
            raise RuntimeError(f"identify_{kind} on plant {seed}: {res.status} ({res.reason})")
        paths.append(out)
    cal = calibrate([ex.load_run(p) for p in paths], [p.name for p in paths])
    for p in paths:
        p.unlink()
    return cal


#: the rows that do not depend on beta (measured once, not again for the all-points variant)
BETA_FREE = ("step_disparity_fixed", "dither_hysteresis_reduction", "dither_reduction_with_drift")


def tuned(name: str, cal: Calibration, highest_pa: float, plant: RigParameters,
          all_points: bool = False) -> ControllerSettings:
    """Preset ``name`` resolved from the calibration and tuned from it (what a protocol with it runs)."""
    s = resolve_settings(controller_preset(name), cal)
    return tune_from_identification(s, cal, highest_pa, RATE_HZ, max_pressure_pa=plant.safety.max_pressure_pa,
                                    all_points=all_points).settings


def paper_conditions(plant: RigParameters) -> RigParameters:
    """The drawn plant as the paper's simulations (figs. 12-14) and reproduce's declared rig see it: no sensor
    calibration error and no supply drift (the declared rig has neither; a 1 % gain error moves 3 kPa by 30 Pa
    whatever the control, and the drift alone keeps a 1 Pa step at 10 Pa out of its 2 % band)."""
    return plant.with_overrides({"sensor": {"gain_error": 0.0, "offset_pa": 0.0}, "supply": {"drift_rms_bar": 0.0}})


def _step_ratio(pair) -> tuple[float, bool, bool]:
    """Rise-time ratio of two steps, both settled, both responded (reproduce's 'no step response' fails)."""
    a, b = (s.rise_time_s for s in pair)
    if not all(s.rise_time_s > 0 and abs(float(s.response[-1])) > 0.5 for s in pair):
        return math.inf, False, False
    return max(a, b) / min(a, b), all(s.settled for s in pair), True


def rows(plant: RigParameters, cal: Calibration, all_points: bool = False) -> dict:
    """The section IV rows on ``plant`` with the presets tuned from ``cal``: row -> {value, pass, note}.
    ``all_points``: the beta rule's variant, and only the rows that depend on beta."""
    out: dict[str, dict] = {}
    tuning: dict[str, dict] = {}

    def get(name: str, claim: str) -> ControllerSettings | None:
        try:
            s = tuned(name, cal, HIGHEST_PA[claim], plant, all_points)
        except ParameterError as exc:
            tuning[f"{name}@{claim}"] = {"error": str(exc)}
            return None
        tuning[f"{name}@{claim}"] = {"beta": s.beta, "dither_amplitude_v": s.dither_amplitude_v,
                                     "dither_frequency_hz": s.dither_frequency_hz}
        return s

    def put(key: str, value: float, ok: bool, note: str = "") -> None:
        out[key] = {"value": value, "pass": bool(ok), "note": note}

    def guarded(keys: tuple[str, ...]):
        """Run one row's measurement; a run that does not complete fails its rows, with the reason."""
        def wrap(fn):
            if all_points and set(keys) <= set(BETA_FREE):
                return fn
            try:
                fn()
            except ArtmouthError as exc:
                for k in keys:
                    put(k, math.nan, False, str(exc))
            return fn
        return wrap

    fixed = resolve_settings(controller_preset("fixed"), cal)  # no rule tunes the fixed PI (no beta, no dither)
    quiet = paper_conditions(plant)  # paper_step switches friction, noise and quantisation off itself

    @guarded(("step_disparity_fixed",))
    def _fixed_steps():
        r, _, responded = _step_ratio([reg.paper_step(quiet, fixed, p) for p in (10.0, 3000.0)])
        put("step_disparity_fixed", r, r >= 10.0 and responded, "" if responded else "no step response")

    @guarded(("step_homogenised_adaptive",))
    def _adaptive_steps():
        adaptive = get("adaptive", "steps")
        if adaptive is None:
            put("step_homogenised_adaptive", math.nan, False, "no beta meets the margins")
            return
        r, settled, responded = _step_ratio([reg.paper_step(quiet, adaptive, p) for p in (10.0, 3000.0)])
        put("step_homogenised_adaptive", r, r <= 2.0 and settled,
            "" if settled else "not settled" if responded else "no step response")

    clean = quiet.with_overrides({"valve": {"friction": False}, "sensor": {"noise": False}})  # reproduce's clean rig

    @guarded(("ramp_max_error_ratio", "ramp_late_error_same"))
    def _ramp():
        adaptive = get("adaptive", "ramp")
        if adaptive is None:
            put("ramp_max_error_ratio", math.nan, False, "no beta meets the margins")
            put("ramp_late_error_same", math.nan, False, "no beta meets the margins")
            return
        f_ramp = reg.ramp_tracking(clean, fixed)
        a_ramp = reg.ramp_tracking(clean, adaptive)
        r = f_ramp["max_abs_error_pa"] / a_ramp["max_abs_error_pa"]
        put("ramp_max_error_ratio", r, r >= 5.0)
        lf, la = f_ramp["late_mean_error_pa"], a_ramp["late_mean_error_pa"]
        d = abs(lf - la) / max(abs(lf), abs(la), 1e-12)
        put("ramp_late_error_same", d, d <= 0.2, f"{lf:+.3f} / {la:+.3f} Pa")

    @guarded(("dither_hysteresis_reduction",))
    def _dither():
        # the open-loop sweep: only the dither rule applies (highest target 0: no beta)
        dither = tune_from_identification(resolve_settings(controller_preset("adaptive-dither"), cal), cal, 0.0,
                                          RATE_HZ).settings
        tuning["dither"] = {"dither_amplitude_v": dither.dither_amplitude_v,
                            "dither_frequency_hz": dither.dither_frequency_hz}
        for key, rig in (("dither_hysteresis_reduction", quiet), ("dither_reduction_with_drift", plant)):
            plain = reg.valve_hysteresis(rig, controller_preset("open-loop"))["width_v"]
            with_d = reg.valve_hysteresis(rig, dither)["width_v"]
            r = plain / with_d if with_d > 0 else math.inf
            put(key, r, r >= 10.0, f"{plain:.4f} -> {with_d:.4f} V")

    @guarded(("hold_500pa_rms_ripple",))
    def _hold():
        hold = get("adaptive-dither", "hold")
        if hold is None:
            put("hold_500pa_rms_ripple", math.nan, False, "no beta meets the margins")
            return
        e = reg.steady_error(plant, hold, 500.0)
        put("hold_500pa_rms_ripple", e["rms_error_pa"], True, f"mean error {e['mean_error_pa']:+.3f} Pa")

    dither = get("adaptive-dither", "windway")
    if dither is None:
        put("fig17_windway_regulation", math.nan, False, "no beta meets the margins")
    else:
        from artmouth.instruments import RecorderModel

        windway, wrig = lin.with_windway(RecorderModel(DEFAULT_FINGERING, DEFAULT_GEOMETRY), plant)
        table = lin.margins_table(wrig, WINDWAY_POINTS, dither, 20e-6, windway)
        stable = all(m.closed_loop_stable for m in table)
        worst = min(m.gain_margin_db for m in table) if stable else -math.inf
        put("fig17_windway_regulation", worst, stable, "; ".join(
            f"{m.pm0_pa:g} Pa {'stable' if m.closed_loop_stable else 'UNSTABLE'}" for m in table))
    return {"rows": out, "tuning": tuning}


def margins() -> None:
    """Loop margins of the paper's gains (tuned on the isothermal model) on isothermal and adiabatic cavities."""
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


def rank_biserial(values: list[float], failing: list[bool]) -> float:
    """Rank-biserial correlation of ``values`` with failing (+1: every failing plant above every passing one)."""
    bad = [v for v, f in zip(values, failing, strict=True) if f]
    good = [v for v, f in zip(values, failing, strict=True) if not f]
    if not bad or not good:
        return math.nan
    wins = sum((b > g) - (b < g) for b in bad for g in good)
    return wins / (len(bad) * len(good))


def _part(part: str | None, what: str) -> Callable[[dict], dict]:
    """Reads ``what`` (rows, tuning) of a plant's record: of the paper's rule, or of the variant ``part``."""
    return (lambda r: r[part][what]) if part else (lambda r: r[what])


def report(records: list[dict]) -> None:
    """Print the tables of the module docstring from the plants' records."""
    drawn = [r for r in records if r["seed"] is not None]
    if not drawn:
        return
    print(f"\nidentification error over {len(drawn)} drawn plants (error = fit - drawn plant; z = error / stderr)")
    print("| quantity | median abs error | worst abs error | median abs z | within 2 stderr |")
    print("|---|---|---|---|---|")
    for k in drawn[0]["identification"]:
        e = [abs(r["identification"][k][0]) * 100 for r in drawn]
        z = [abs(r["identification"][k][1]) for r in drawn]
        print(f"| {k} | {statistics.median(e):.3g} % | {max(e):.3g} % | {statistics.median(z):.3g} | "
              f"{sum(x <= 2 for x in z)}/{len(z)} |")
    declared = next((r for r in records if r["seed"] is None), None)
    for title, part in (("the paper's beta rule (margins at the highest target)", None),
                        ("the beta rule's all-points variant (margins at every point; beta rows only)", "variant")):
        if part and not all(part in r for r in drawn):
            continue
        pick = _part(part, "rows")
        print(f"\nsection IV predicted rows over {len(drawn)} drawn plants, identification-tuned presets: {title}")
        print("| row | measured | declared plant | median | worst | plants passing | failing plants |")
        print("|---|---|---|---|---|---|---|")
        for table in (ROWS, BETA_IDENTITY, INFO):
            for key, (what, _ok, worst) in table.items():
                if key not in pick(drawn[0]):
                    continue
                vals = [pick(r)[key]["value"] for r in drawn]
                finite = [v for v in vals if not math.isnan(v)]
                passed = [pick(r)[key]["pass"] for r in drawn]
                dec = (f"{pick(declared)[key]['value']:.3g} ({'pass' if pick(declared)[key]['pass'] else 'FAIL'})"
                       if declared else "")
                fails = ", ".join(str(r["seed"]) for r in drawn if not pick(r)[key]["pass"]) or "-"
                med = f"{statistics.median(finite):.3g}" if finite else "n/a"
                wst = f"{worst(finite):.3g}" if finite else "n/a"
                label = {id(BETA_IDENTITY): " (identity at beta = 1)", id(INFO): " (information)"}.get(id(table), "")
                print(f"| {key}{label} | {what} | {dec} | "
                      f"{med} | {wst} | {sum(passed)}/{len(drawn)} | {fails} |")
    print("\nexcluded rows: " + "; ".join(f"{k}: {v}" for k, v in EXCLUDED.items()))
    print("\ntuned beta (median, range; plants with no admissible beta):")
    for part in (None, "variant"):
        if part and not all(part in r for r in drawn):
            continue
        tun = _part(part, "tuning")
        for k in tun(drawn[0]):
            if k == "dither":
                continue
            b = [tun(r)[k]["beta"] for r in drawn if "beta" in tun(r).get(k, {})]
            no = [str(r["seed"]) for r in drawn if "error" in tun(r).get(k, {})]
            rng = f"{statistics.median(b):.3g} ({min(b):.3g}..{max(b):.3g})" if b else "n/a"
            print(f"  {k}{' [all points]' if part else ''}: {rng}; no beta on {len(no)} ({', '.join(no) or '-'})")
    amp = [r["tuning"]["dither"]["dither_amplitude_v"] for r in drawn if "dither" in r["tuning"]]
    if amp:
        print(f"tuned dither amplitude (V): median {statistics.median(amp):.3g}, range {min(amp):.3g}..{max(amp):.3g}")
    print("\nfailing rows against the drawn parameters (rank-biserial correlation with failing, |r| >= 0.5 shown; "
          "failing plants' values)")
    for part in (None, "variant"):
        if part and not all(part in r for r in drawn):
            continue
        pick = _part(part, "rows")
        for key in (*ROWS, *BETA_IDENTITY, *INFO):
            if key not in pick(drawn[0]):
                continue
            failing = [not pick(r)[key]["pass"] for r in drawn]
            if not any(failing) or all(failing):
                continue
            found = []
            for tol in TOLERANCES:
                vals = [r["drawn"][tol.key] for r in drawn]
                c = rank_biserial(vals, failing)
                if abs(c) >= 0.5:
                    bad = ", ".join(f"{v:.4g}" for v, f in zip(vals, failing, strict=True) if f)
                    found.append((abs(c), f"{tol.key} r = {c:+.2f} (failing: {bad}; all {min(vals):.4g}.."
                                          f"{max(vals):.4g})"))
            cells = [text for _c, text in sorted(found, reverse=True)[:3]]  # the three strongest
            print(f"  {key}{' [all points]' if part else ''} ({sum(failing)} failing): "
                  + ("; ".join(cells) if cells else "no parameter with |r| >= 0.5"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=1000)
    ap.add_argument("--no-declared", action="store_true", help="skip the declared (undrawn) plant")
    ap.add_argument("--json", type=Path, default=None, help="write every plant's record here")
    ap.add_argument("--report", type=Path, default=None, help="print the tables of a --json file and exit")
    ap.add_argument("--no-variant", action="store_true",
                    help="skip the beta rule's all-points variant (margins at every operating point)")
    ap.add_argument("--margins", action="store_true")
    ap.add_argument("--quick", action="store_true", help="one drawn plant, no declared plant, no all-points variant")
    args = ap.parse_args()
    if args.quick:
        args.plants, args.no_declared, args.no_variant = 1, True, True
    if args.margins:
        margins()
        return
    if args.report:
        report(json.loads(args.report.read_text())["plants"])
        return
    nominal = RigParameters()
    seeds: list[int | None] = ([] if args.no_declared else [None])
    seeds += list(range(args.first_seed, args.first_seed + args.plants))
    records = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            t1 = time.perf_counter()
            plant = nominal if seed is None else draw_plant(nominal, seed).params
            cal = identify(seed, Path(tmp))
            truth, fit = true_calibration_values(plant), calibration_values(cal)
            ident = {k: ((fit[k][0] - t) / t, (fit[k][0] - t) / fit[k][1] if fit[k][1] > 0 else math.inf)
                     for k, t in truth.items()}
            rec = rows(plant, cal)
            if not args.no_variant:
                rec["variant"] = rows(plant, cal, all_points=True)
            d = plant.to_dict()
            rec.update(seed=seed, identification=ident, seconds=time.perf_counter() - t1,
                       drawn={t.key: float(d[t.section][t.name]) for t in TOLERANCES})
            records.append(rec)
            cells = " ".join(f"{k}={v['value']:.3g}{'' if v['pass'] else '(FAIL)'}" for k, v in rec["rows"].items())
            print(f"plant {seed}: {rec['seconds']:.0f} s  {cells}", flush=True)
            if args.json:
                args.json.write_text(json.dumps({"first_seed": args.first_seed, "plants": records}, indent=1))
    report(records)
    times = [r["seconds"] for r in records]
    print(f"\nwall {time.perf_counter() - t0:.0f} s, median {statistics.median(times):.0f} s per plant")


if __name__ == "__main__":
    main()
