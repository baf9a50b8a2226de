"""``artmouth identify ...``: rig parameters from runs (MCAP, or .npz arrays), with uncertainties (paper III).

Thin click commands over :mod:`artmouth.experiments.identification` and :mod:`artmouth.experiments.calibrate`.
User errors raise :class:`~artmouth.errors.ArtmouthError` (:class:`~artmouth.errors.InputFileError` for a run
file of another shape); the main group, or :class:`~artmouth.commands.oneline.OneLineGroup` when this group is
run on its own, turns them into one line ``error: ...`` on stderr and exit code 2.
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from artmouth.commands.design_options import json_opt, out_opt, save_figure
from artmouth.commands.oneline import OneLineGroup
from artmouth.errors import ArtmouthError


# ------------------------------------------------------------------ identify
@click.group("identify", cls=OneLineGroup)
def identify() -> None:
    """Identify rig parameters from runs (MCAP, or .npz arrays), with uncertainties (paper III)."""


def _identification_run(path):
    """An identification run (an MCAP run or an ``.npz`` of arrays, :func:`~artmouth.experiments.identification.
    load_run`) checked before any fit: metadata a JSON object, and signals that are 1-D numeric arrays of one
    length (t_s's), with samples."""
    import numpy as np

    from artmouth.errors import InputFileError
    from artmouth.experiments import identification as ex

    name = Path(path).name
    try:
        run = ex.load_run(path)
    except ArtmouthError:
        raise
    except (KeyError, TypeError, ValueError, AttributeError) as e:  # a run file or metadata of another shape
        raise InputFileError(f"{name}: not an artmouth run or an .npz of signals ({type(e).__name__}: {e})") from None
    if not isinstance(run.metadata, dict):
        raise InputFileError(f"{name}: its metadata is a JSON {type(run.metadata).__name__}; allowed a JSON object")
    for k, v in run.arrays.items():
        if v.ndim != 1 or v.dtype == bool or not np.issubdtype(v.dtype, np.integer) and \
                not np.issubdtype(v.dtype, np.floating):
            what = "a scalar" if v.ndim == 0 else f"an array of shape {v.shape} and type {v.dtype}"
            raise InputFileError(f"{name}: signal {k!r} is {what}; allowed a 1-D array of numbers, one per "
                                 "control period")
    n = run.arrays["t_s"].size if "t_s" in run.arrays else max((v.size for v in run.arrays.values()), default=0)
    for k, v in run.arrays.items():
        if v.size != n:
            raise InputFileError(f"{name}: signal {k!r} has {v.size} samples, t_s {n}; allowed signals of one "
                                 "length")
    if n == 0:
        raise InputFileError(f"{name}: holds no control samples (no artmouth /control data: another program's "
                             "file?); allowed an artmouth run or an .npz of its signals (t_s, command_v, ...)")
    run.arrays = {k: np.asarray(v, dtype=float) for k, v in run.arrays.items()}
    return run


def _print_estimates(title: str, d: dict, keys, as_json: bool, extra: dict | None = None):
    if as_json:
        click.echo(json.dumps({**d, **(extra or {})}))
        return
    click.echo(title)
    for k in keys:
        e = d[k]
        click.echo(f"  {k:<16} {e['value']:.6g} ± {e['stderr']:.2g} {e['unit']}".rstrip())


@identify.command("kv")
@click.argument("run", type=click.Path(dir_okay=False))
@json_opt
@out_opt
def identify_kv_command(run, as_json, out):
    """kv from the flow at full opening against the supply pressure (fig. 4)."""
    from artmouth.experiments import identification as ex

    fit = ex.identify_kv(_identification_run(run))
    _print_estimates(f"kv from {fit.p1_rel_bar.size} supply pressures "
                     f"({fit.p1_rel_bar.min():.2f}-{fit.p1_rel_bar.max():.2f} bar):", fit.to_dict(), ["kv"], as_json)
    if out:
        from artmouth.report import paper_figures as figures

        save_figure(figures.fig4_kv(fit), out)


@identify.command("valve")
@click.argument("runs", nargs=-1, required=True, type=click.Path(dir_okay=False))
@json_opt
@out_opt
def identify_valve_command(runs, as_json, out):
    """Opening onset, Ksv and hysteresis width from slow command sweeps, one run per supply pressure (fig. 5)."""
    from artmouth.experiments import identification as ex

    fits = [ex.identify_valve(_identification_run(r)) for r in runs]
    if as_json:
        click.echo(json.dumps({"supplies": [f.to_dict() for f in fits]}))
    else:
        for r, f in zip(runs, fits, strict=False):
            d = f.to_dict()
            click.echo(f"{Path(r).name}: P1 = {f.p1_rel_bar:g} bar")
            for k in ("onset_ma", "hysteresis_ma", "ksv"):
                click.echo(f"  {k:<14} {d[k]['value']:.6g} ± {d[k]['stderr']:.2g} {d[k]['unit']}")
    if out:
        from artmouth.report import paper_figures as figures

        save_figure(figures.fig5_valve(fits), out)


@identify.command("armature")
@click.argument("run", type=click.Path(dir_okay=False))
@json_opt
@out_opt
def identify_armature_command(run, as_json, out):
    """Armature resonance omega_r and damping xi (eq. 5) from a chirp of the command."""
    from artmouth.experiments import identification as ex

    fit = ex.identify_armature(_identification_run(run))
    _print_estimates("armature (chirp, output-error fit with the play):", fit.to_dict(),
                     ["frequency_hz", "damping", "play_ma", "onset_ma", "span_ma"], as_json)
    if out:
        from artmouth.report import paper_figures as figures

        save_figure(figures.armature_figure(fit), out)


@identify.command("process")
@click.argument("run", type=click.Path(dir_okay=False))
@json_opt
@out_opt
def identify_process_command(run, as_json, out):
    """Process gain ri vs Pm0 (square-root law) and tau proportional to ri from a step series (figs. 6-8)."""
    from artmouth.experiments import identification as ex

    fit = ex.identify_process(_identification_run(run))
    _print_estimates(f"process from {len(fit.steps)} steps "
                     f"({fit.steps[0].pm_mid_pa:.3g}-{fit.steps[-1].pm_mid_pa:.4g} Pa): "
                     "ri = c Pm0^n, tau = nu ri^m", fit.to_dict(),
                     ["exponent", "coefficient", "alpha", "nu", "tau_ri_exponent"],
                     as_json)
    if out:
        from artmouth.report import paper_figures as figures

        name = Path(out)
        save_figure(figures.fig7_process_gain(fit), name)
        fig8 = name.with_name(name.stem + "-fig8" + (name.suffix or ".png"))
        save_figure(figures.fig8_process_steps(fit), fig8)


@identify.command("all")
@click.argument("runs", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Rig calibration file to write (YAML), for --calibration of protocol run and regulate.")
@click.option("--force", is_flag=True, help="Replace an existing output file.")
@json_opt
def identify_all_command(runs, output, force, as_json):
    """Fit the four identification runs (identify_kv, _valve, _armature, _process) and write a rig calibration.

    The calibration holds what the controller takes from it (V0, K(Pm), tau/K) and the
    fits it came from (kv, valve onset, hysteresis and Ksv, armature, process exponent),
    each with its standard error.
    """
    from artmouth.experiments.calibrate import calibrate
    from artmouth.outputs import atomic_output

    cal = calibrate([_identification_run(r) for r in runs], [str(r) for r in runs])
    with atomic_output(output, inputs=runs, force=force, what="-o") as tmp:
        tmp.write_text(cal.to_yaml())
    c = cal.data["controller"]
    if as_json:
        click.echo(json.dumps({"output": str(output), "controller": c, "k_table": cal.data["k_table"]}))
        return
    click.echo(f"calibration written to {output}")
    for k in ("opening_command_v", "k_at_1pa_kpa_per_v", "k_exponent", "tau_per_k_s_v_per_kpa"):
        click.echo(f"  {k:<24} {c[k]['value']:.6g} ± {c[k]['stderr']:.2g} {c[k]['unit']}".rstrip())
    for p in ("10", "3000"):
        e = cal.data["k_table"][p]
        click.echo(f"  K at {p + ' Pa':<19} {e['value']:.6g} ± {e['stderr']:.2g} kPa/V")


__all__ = ["identify"]
