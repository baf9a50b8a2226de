"""`artmouth calibrate`: fit at most three recorder-model parameters on a ramp run (few: the model predicts)."""

from __future__ import annotations

import json
from typing import cast

import click

from artmouth.commands.oneline import OneLineCommand
from artmouth.defaults import DEFAULT_FINGERING, DEFAULT_GEOMETRY


def _stop_check() -> None:
    """Between model runs: a SIGINT/SIGTERM ends the search with its exit code, no file written."""
    import signal

    from artmouth.engine.interrupts import STOP, exit_code
    from artmouth.errors import ArtmouthError

    if STOP.set:
        signum = cast(int, STOP.signum)  # STOP.set: a signal came
        err = ArtmouthError(f"{signal.Signals(signum).name} received: calibration stopped after "
                            "its last model run, no file written")
        err.exit_code = exit_code(signum)
        raise err


@click.command("calibrate", cls=OneLineCommand)
@click.argument("run_path", metavar="RUN.mcap", type=click.Path(dir_okay=False))
@click.option("--free", required=True, help="One to three geometry fields to fit, comma-separated "
              "(e.g. half_width_over_h,y0_over_h); searched within their physical ranges.")
@click.option("--geometry", default=None, help="Geometry preset or file to start from (default: the run's).")
@click.option("--fingering", default=None, help="Fingering preset or file (default: the run's).")
@click.option("--theta-up", type=float, default=None, help="Target 1 -> 2 threshold going up (default: the run's).")
@click.option("--theta-down", type=float, default=None,
              help="Target 2 -> 1 threshold going down (default: the run's).")
@click.option("--tolerance", type=click.FloatRange(min=1e-4, max=5.0), default=0.05, show_default=True,
              help="Threshold difference (theta) that counts as one unit of residual in the search.")
@click.option("--scatter-seeds", type=click.IntRange(2, 20), default=4, show_default=True,
              help="Noise seeds re-run at the fit: the thresholds' scatter there gives the standard errors.")
@click.option("--max-evaluations", type=click.IntRange(2, 500), default=40, show_default=True,
              help="Model runs the search may take (each is the run's length of sound).")
@click.option("-o", "out", required=True, type=click.Path(dir_okay=False),
              help="Geometry file to write: the start file with the fitted values and a calibration record.")
@click.option("--force", is_flag=True, help="Replace an existing output file.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def calibrate_command(run_path, free, geometry, fingering, theta_up, theta_down, tolerance, scatter_seeds,
                      max_evaluations,
                      out, force, as_json):
    """Fit the recorder model's free parameters so that, driven by the run's own mouth pressure, it
    changes regime where the run does (1 -> 2 going up, 2 -> 1 going down).

    The objective uses one noise seed (never the run's own); each point is run once. The standard
    errors come from the thresholds' scatter over --scatter-seeds noise seeds at the fit, propagated
    through the sensitivity matrix, which is printed with the fitted values' correlation."""
    import yaml

    from artmouth.engine.interrupts import STOP

    STOP.guard()  # a signal is a flag from here on: the search stops before its next model run, nothing written
    from artmouth.errors import ParameterError
    from artmouth.experiments.recorder_calibration import (
        calibrate,
        check_free,
        check_targets,
        check_used,
        fitted_geometry_yaml,
    )
    from artmouth.instruments.datafiles import find
    from artmouth.instruments.recorder import load_geometry
    from artmouth.io.acoustic_input import recording_from_run
    from artmouth.io.reader import open_run
    from artmouth.outputs import atomic_output, check_output
    from artmouth.yamlio import load_yaml

    names = check_free([f.strip() for f in free.split(",") if f.strip()])
    if (theta_up is None) != (theta_down is None):
        raise ParameterError("--theta-up/--theta-down", theta_up if theta_down is None else theta_down,
                             "both targets, or neither (the run's own)")
    if theta_up is not None:
        check_targets(theta_up, theta_down, names=("--theta-up", "--theta-down"))
    check_output(out, inputs=(run_path,), force=force)
    run = open_run(run_path)
    inst = dict((run.metadata or {}).get("instrument") or {})
    geometry = geometry or inst.get("geometry_file") or inst.get("geometry") or DEFAULT_GEOMETRY
    fingering = fingering or inst.get("fingering_file") or inst.get("fingering") or DEFAULT_FINGERING
    geo_path = find("geometries", geometry, "geometry")
    check_used(names, load_geometry(str(geo_path)).jet_model)  # validated before the search starts
    recording = recording_from_run(run, source=str(run_path))
    targets = None if theta_up is None else {"theta_up": theta_up, "theta_down": theta_down}
    run_seed = inst.get("seed", (run.metadata or {}).get("seed"))  # the model's noise never shares it
    log = (lambda m: click.echo(m, err=True)) if not as_json else (lambda m: None)
    log(f"calibrating {', '.join(names)} of {geo_path} on {run_path}")
    res = calibrate(recording, fingering, str(geo_path), names, targets=targets, tolerance=tolerance,
                    run_seed=None if run_seed is None else int(run_seed),
                    windway=inst.get("windway", "quasi-static"), max_evaluations=max_evaluations,
                    scatter_seeds=scatter_seeds, log=log, checkpoint=_stop_check)
    data = fitted_geometry_yaml(load_yaml(geo_path), res, str(run_path))
    with atomic_output(out, inputs=(run_path,), force=force) as tmp:
        tmp.write_text(yaml.safe_dump(data, sort_keys=False))
    if as_json:
        d = res.to_dict()
        d["standard_error"] = {k: (None if v == float("inf") else v) for k, v in d["standard_error"].items()}
        click.echo(json.dumps({**d, "output": str(out)}))
        return
    ident = res.identifiability
    for k in names:
        lo, hi = res.bounds[k]
        se = res.standard_error[k]
        if se != float("inf"):
            text = f"+- {se:.2g} (1 SE, from the thresholds' seed scatter)"
        else:
            text = "standard error not defined (a threshold is lost at the sensitivity step, or has no scatter)"
        click.echo(f"{k}: {res.start[k]:.5g} -> {res.fitted[k]:.5g} {text} (range {lo:g}-{hi:g})")
        moved = ident["step_moves_over_scatter"][k]
        click.echo(f"  sensitivity step {ident['step'][k]:.3g} (a threshold moves "
                   f"{'-' if moved is None else format(moved, '.1f')} x its seed scatter over it: above the "
                   "objective's roughness)")
    for t in ("theta_up", "theta_down"):
        got, sd = res.achieved[t], ident["scatter"][t]
        sens = ", ".join(f"d/d{k} {'-' if v is None else format(v, '.4g')}" for k, v in ident["matrix"][t].items())
        click.echo(f"{t}: target {res.targets[t]:.3f}, model {'-' if got is None else format(got, '.3f')}, "
                   f"seed scatter {'-' if sd is None else format(sd, '.3f')}; sensitivity {sens}")
    if len(names) > 1 and ident["correlation"] is not None:
        corr = ident["correlation"]
        click.echo("correlation of the fitted values: " + ", ".join(
            f"{names[i]}/{names[j]} {corr[i][j]:+.2f}" for i in range(len(names)) for j in range(i + 1, len(names))))
    click.echo(f"{res.evaluations} model runs (each point once; {res.cache_hits} repeats answered by the cache; "
               f"objective seed {res.objective_seed}, scatter seeds {ident['scatter_seeds'][1:]}) "
               f"in {res.wall_s:.1f} s; wrote {out}")
