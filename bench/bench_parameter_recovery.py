"""Bench: does ``artmouth calibrate`` recover its truth, with a standard error that covers its scatter?

For each of the two fitted recorder parameters (the ``free`` list of the chamfered head's calibration record,
``data/geometries/jetdrive_chamfered.yaml``: ``chamfer_m`` and ``half_width_over_h``), ``--truths`` values are
drawn uniformly (numpy seed 29) inside the part of the parameter's physical range
(:data:`artmouth.instruments.parameter_table.RANGES`) where the model shows both 1 <-> 2 thresholds on the
shipped ramp (:data:`DRAW`; outside it a truth run has nothing to calibrate on, see below). For each truth:

1. a truth run: the shipped ``ramp_G4`` protocol (the kind ``calibrate`` is made for: an up/down ramp covering
   the thresholds) with legs shortened to ``--leg-s`` seconds, the head with the truth value, the run's own
   seed (:data:`TRUTH_SEED` + index), on the coupled simulated rig;
2. ``calibrate`` of that one parameter from the shipped value, on the run's own thresholds;
3. z = (fit - truth) / SE.

Goals: mean z within +-0.5, rms z in 0.7-1.4, at most one |z| > 2 per parameter; and, at one
truth (:data:`SCATTER_TRUTH`), the stated SE within x1.5 of the fits' standard deviation over 5 truth runs
of different noise seeds (the sampling scatter the SE claims to describe).

Where a drawn truth run shows no 1 <-> 2 threshold the row says so and the truth is not counted.

Usage: ``nice -n 5 python bench/bench_parameter_recovery.py [--truths 10] [--out docs/parameter-recovery.md]``
(about 1.5 min per truth on a loaded core); ``--json FILE`` keeps every row, and an existing FILE is resumed.

``--quick``: one drawn truth of ``chamfer_m`` only, no scatter runs; the page is printed, and written only to an
``--out`` given (a smoke run: one z says nothing about the goals, which need ``--truths`` of them).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

PARAMETERS = ("half_width_over_h", "chamfer_m")
#: where truths are drawn: inside the physical range, where the model shows both thresholds on the shipped ramp
#: (half-width < 0.42 h: the 2 -> 1 change going down is lost or read at a whistle tone; < 0.25 h the jet needs
#: more taps than the model has; chamfer > 1.1 mm: the 2 -> 1 change going down is lost on a 320 Pa ramp)
DRAW = {"half_width_over_h": (0.42, 0.60), "chamfer_m": (0.0, 0.0011)}
TRUTH_SEED = 2000  #: the truth runs' seeds: TRUTH_SEED + index (the scatter runs: TRUTH_SEED + 100 + k)
SCATTER_TRUTH = ("chamfer_m", 0.0006)  #: the truth of the SE-against-scatter check
MEAN_Z = 0.5  #: goal: |mean z| <= this
RMS_Z = (0.7, 1.4)  #: goal: rms z within
BEYOND_2 = 1  #: goal: at most this many |z| > 2
SE_RATIO = 1.5  #: goal: stated SE / fits' scatter within x this


def truth_run(name: str, value: float, seed: int, leg_s: float, workdir: Path) -> Path:
    """A shortened ramp_G4 run of the chamfered head with ``name`` = ``value`` (its own ``seed``)."""
    from artmouth.defaults import DEFAULT_GEOMETRY
    from artmouth.experiments.recorder_calibration import YAML_PATH
    from artmouth.instruments.datafiles import find
    from artmouth.paths import protocols_dir
    from artmouth.protocol.loader import load_protocol_text
    from artmouth.runner import run_protocol

    geo = yaml.safe_load(find("geometries", DEFAULT_GEOMETRY, "geometry").read_text())
    geo.pop("calibration", None)
    d = geo
    for key in YAML_PATH[name][:-1]:
        d = d[key]
    d[YAML_PATH[name][-1]] = float(value)
    gfile = workdir / f"truth_{name}_{seed}.yaml"
    gfile.write_text(yaml.safe_dump(geo))
    p = yaml.safe_load((protocols_dir() / "ramp_G4.yaml").read_text())
    p["instrument"]["geometry"] = str(gfile)
    p["trajectory"][1].update(up_s=leg_s, down_s=leg_s)
    p["safety"]["max_rate_pa_s"] = 1000.0
    p["seed"] = int(seed)
    out = workdir / f"truth_{name}_{seed}.mcap"
    r = run_protocol(load_protocol_text(yaml.safe_dump(p), out.stem), output=out)
    if r.status != "complete":
        raise RuntimeError(f"truth run {out.name}: {r.status} ({r.reason})")
    return out


def fit(name: str, run: Path, seed: int, max_evaluations: int) -> dict:
    """``calibrate`` of ``name`` alone on the run's own thresholds, from the shipped head's value."""
    from artmouth.defaults import DEFAULT_FINGERING, DEFAULT_GEOMETRY
    from artmouth.experiments.recorder_calibration import CalibrationError, calibrate
    from artmouth.instruments.datafiles import find
    from artmouth.io import open_run
    from artmouth.io.acoustic_input import recording_from_run

    rec = recording_from_run(open_run(run), source=str(run))
    t0 = time.perf_counter()
    try:
        res = calibrate(rec, DEFAULT_FINGERING, str(find("geometries", DEFAULT_GEOMETRY, "geometry")), [name],
                        run_seed=seed, max_evaluations=max_evaluations)
    except CalibrationError as e:
        return {"error": str(e)}
    return {"fit": res.fitted[name], "se": res.standard_error[name], "evaluations": res.evaluations,
            "cache_hits": res.cache_hits, "targets": res.targets, "achieved": res.achieved,
            "scatter": res.identifiability["scatter"], "sensitivity": res.sensitivity[name],
            "wall_s": time.perf_counter() - t0}


def one(name: str, truth: float, seed: int, leg_s: float, max_evaluations: int, workdir: Path) -> dict:
    """Truth run, fit and z of one drawn truth."""
    t0 = time.perf_counter()
    run = truth_run(name, truth, seed, leg_s, workdir)
    row = {"parameter": name, "truth": float(truth), "seed": int(seed), **fit(name, run, seed, max_evaluations)}
    run.unlink()
    if "fit" in row:
        row["z"] = (row["fit"] - truth) / row["se"] if math.isfinite(row["se"]) and row["se"] > 0 else None
    row["total_s"] = time.perf_counter() - t0
    return row


def z_statistics(rows: list[dict]) -> dict:
    """mean z, rms z, count |z| > 2 over the rows with a z, and whether each goal holds."""
    z = np.array([r["z"] for r in rows if r.get("z") is not None], dtype=float)
    if not z.size:
        return {"n": 0, "mean_z": None, "rms_z": None, "beyond_2": None, "pass": False}
    out = {"n": int(z.size), "mean_z": float(z.mean()), "rms_z": float(np.sqrt(np.mean(z ** 2))),
           "beyond_2": int(np.sum(np.abs(z) > 2))}
    lo, hi = RMS_Z
    out["pass_mean"] = abs(out["mean_z"]) <= MEAN_Z
    out["pass_rms"] = lo <= out["rms_z"] <= hi
    out["pass_beyond"] = out["beyond_2"] <= BEYOND_2
    out["pass"] = out["pass_mean"] and out["pass_rms"] and out["pass_beyond"]
    return out


def se_against_scatter(rows: list[dict]) -> dict:
    """The stated SE (median over the fits) against the fits' standard deviation over the runs' seeds."""
    fits = np.array([r["fit"] for r in rows if "fit" in r], dtype=float)
    ses = np.array([r["se"] for r in rows if "fit" in r], dtype=float)
    if fits.size < 2:
        return {"n": int(fits.size), "pass": False}
    sd = float(np.std(fits, ddof=1))
    se = float(np.median(ses))
    ratio = se / sd if sd > 0 else math.inf
    return {"n": int(fits.size), "fit_sd": sd, "stated_se_median": se, "ratio": ratio,
            "pass": 1 / SE_RATIO <= ratio <= SE_RATIO}


def _fmt(v: float | None, name: str) -> str:
    if v is None or not math.isfinite(v):
        return "-"
    return f"{v * 1e3:.4f}" if name == "chamfer_m" else f"{v:.4f}"


def markdown(rows: list[dict], scatter_rows: list[dict], args, wall_s: float,
             parameters: tuple[str, ...] = PARAMETERS) -> str:
    """The recovery table, its z statistics and the SE check, as a markdown page."""
    lines = ["# Parameter recovery of `artmouth calibrate`", "",
             "Made by `nice -n 5 python bench/bench_parameter_recovery.py`: for each fitted "
             "recorder parameter, truths drawn inside its physical range; a truth run (shipped `ramp_G4`, legs "
             f"of {args.leg_s:g} s, its own seed) and `calibrate` of that parameter alone, from the shipped "
             "value, on the run's own thresholds. z = (fit - truth) / SE. chamfer_m is in mm. The SE is the "
             "calibration's statistical one: the thresholds' scatter over noise seeds at the fit through "
             "the Jacobian (`artmouth/experiments/recorder_calibration.py`).", ""]
    for name in parameters:
        mine = [r for r in rows if r["parameter"] == name]
        lo, hi = DRAW[name]
        lines += [f"## {name} (truths drawn in {_fmt(lo, name)}-{_fmt(hi, name)})", "",
                  "| truth | seed | fit | SE | z | model runs | note |", "|---|---|---|---|---|---|---|"]
        for r in mine:
            note = r.get("error", "")
            z = r.get("z")
            lines.append(f"| {_fmt(r['truth'], name)} | {r['seed']} | {_fmt(r.get('fit'), name)} | "
                         f"{_fmt(r.get('se'), name)} | {'-' if z is None else format(z, '+.2f')} | "
                         f"{r.get('evaluations', '-')} | {note} |")
        st = z_statistics(mine)
        if st["n"]:
            lines += ["", f"n = {st['n']}: mean z {st['mean_z']:+.2f} (goal within +-0.5: "
                      f"{'PASS' if st['pass_mean'] else 'FAIL'}), rms z {st['rms_z']:.2f} (goal 0.7-1.4: "
                      f"{'PASS' if st['pass_rms'] else 'FAIL'}), |z| > 2: {st['beyond_2']} (goal <= 1: "
                      f"{'PASS' if st['pass_beyond'] else 'FAIL'})", ""]
        else:
            lines += ["", "no truth gave a fit", ""]
    sc = se_against_scatter(scatter_rows)
    name, truth = SCATTER_TRUTH
    if scatter_rows:
        lines += [f"## SE against the fits' scatter ({name} = {_fmt(truth, name)}, {len(scatter_rows)} truth runs of "
                  "different seeds)", "", "| seed | fit | SE |", "|---|---|---|"]
        lines += [f"| {r['seed']} | {_fmt(r.get('fit'), name)} | {_fmt(r.get('se'), name)} |" for r in scatter_rows]
    if sc["n"] >= 2:
        lines += ["", f"fits' standard deviation {_fmt(sc['fit_sd'], name)}, median stated SE "
                  f"{_fmt(sc['stated_se_median'], name)}: ratio {sc['ratio']:.2f} (goal within x1.5: "
                  f"{'PASS' if sc['pass'] else 'FAIL'})", ""]
    compute = sum(r.get("total_s", 0.0) for r in rows + scatter_rows)
    lines += [f"Compute: {compute / 60:.1f} min over the {len(rows) + len(scatter_rows)} truth runs and fits "
              f"(this invocation: {wall_s / 60:.1f} min; rows already in --json are reused).", ""]
    return "\n".join(lines)


def shipped_section(res: dict) -> str:
    """The fit on the shipped ramp_G4 run (120 s, seed 1) against the head's own values (its truth)."""
    from artmouth.defaults import DEFAULT_GEOMETRY
    from artmouth.instruments.recorder import load_geometry

    geo = load_geometry(DEFAULT_GEOMETRY)
    lines = [f"## The shipped ramp_G4 run, {', '.join(res['free'])} free (full 120 s protocol, seed 1)", "",
             "`artmouth protocol run ramp_G4 -o ramp_G4.mcap`, then `artmouth calibrate ramp_G4.mcap --free "
             + ",".join(res["free"]) + " -o fitted.yaml --json`:", "",
             "| parameter | truth (the head's) | start | fit | SE | z |", "|---|---|---|---|---|---|"]
    for k in res["free"]:
        truth, fit_, se = float(getattr(geo, k)), res["fitted"][k], res["standard_error"][k]
        z = (fit_ - truth) / se if se else None
        lines.append(f"| {k} | {_fmt(truth, k)} | {_fmt(res['start'][k], k)} | {_fmt(fit_, k)} | {_fmt(se, k)} | "
                     f"{'-' if z is None else format(z, '+.2f')} |")
    ident = res["identifiability"]
    lines += ["", "Sensitivity matrix (theta per unit of the parameter; chamfer_m per m) and seed scatter at the fit:",
              "", "| threshold | target | model | scatter | " + " | ".join(f"d/d {k}" for k in res["free"]) + " |",
              "|---|---|---|---|" + "---|" * len(res["free"])]
    for t in ("theta_up", "theta_down"):
        lines.append(f"| {t} | {res['targets'][t]:.3f} | {res['achieved'][t]:.3f} | {ident['scatter'][t]:.4f} | "
                     + " | ".join(f"{ident['matrix'][t][k]:.4g}" for k in res["free"]) + " |")
    lines += ["", f"{res['evaluations']} model runs, {res['cache_hits']} repeats answered by the cache, objective "
              f"seed {res['objective_seed']}; correlation of the fitted values "
              + ("-" if ident["correlation"] is None else
                 "; ".join(f"{a}/{b} {ident['correlation'][i][j]:+.2f}" for i, a in enumerate(res["free"])
                           for j, b in enumerate(res["free"]) if j > i) or "- (one parameter)") + ".", ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--truths", type=int, default=10, help="drawn truths per parameter")
    ap.add_argument("--leg-s", type=float, default=15.0, help="up and down legs of the truth ramp (s)")
    ap.add_argument("--max-evaluations", type=int, default=20)
    ap.add_argument("--scatter-runs", type=int, default=5)
    ap.add_argument("--out", type=Path, default=None, help="the page (default docs/parameter-recovery.md; with "
                    "--quick: not written unless given)")
    ap.add_argument("--json", type=Path, default=None, help="rows file (resumed when it exists)")
    ap.add_argument("--shipped-fit", type=Path, action="append", default=[],
                    help="`artmouth calibrate --json` output on the shipped ramp_G4 run: shown with its truth")
    ap.add_argument("--quick", action="store_true", help="one truth of chamfer_m, no scatter runs (a smoke run)")
    args = ap.parse_args(argv)
    parameters: tuple[str, ...] = PARAMETERS
    if args.quick:
        parameters, args.truths, args.scatter_runs = ("chamfer_m",), 1, 0
    elif args.out is None:
        args.out = Path("docs/parameter-recovery.md")
    rng = np.random.default_rng(29)
    plan = [(name, float(rng.uniform(*DRAW[name])), TRUTH_SEED + i) for name in PARAMETERS
            for i in range(args.truths)]
    plan = [p for p in plan if p[0] in parameters]
    plan += [("scatter", SCATTER_TRUTH[1], TRUTH_SEED + 100 + k) for k in range(args.scatter_runs)]
    done: list[dict] = []
    if args.json is not None and args.json.exists():
        done = [json.loads(line) for line in args.json.read_text().splitlines() if line.strip()]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for kind, truth, seed in plan:
            if any(r.get("kind", r["parameter"]) == kind and r["seed"] == seed for r in done):
                continue
            name = SCATTER_TRUTH[0] if kind == "scatter" else kind
            row = {"kind": kind, **one(name, truth, seed, args.leg_s, args.max_evaluations, Path(tmp))}
            done.append(row)
            print(json.dumps(row), file=sys.stderr, flush=True)
            if args.json is not None:
                with args.json.open("a") as f:
                    f.write(json.dumps(row) + "\n")
    rows = [r for r in done if r.get("kind") != "scatter"]
    page = markdown(rows, [r for r in done if r.get("kind") == "scatter"], args, time.perf_counter() - t0,
                    parameters)
    for f in args.shipped_fit:
        page += shipped_section(json.loads(f.read_text()))
    print(page)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(page)
    return 0


if __name__ == "__main__":
    sys.exit(main())
