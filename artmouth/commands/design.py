"""``artmouth design ...`` and ``artmouth identify ...``: thin click commands over the design library.

User errors raise :class:`~artmouth.errors.ArtmouthError` or ``click.ClickException``;
the main group turns them into one line ``error: ...`` on stderr and exit code 2.
When these groups are run on their own (``standalone_mode``), :class:`~artmouth.commands.oneline.OneLineGroup`
does the same.
"""

from __future__ import annotations

import functools
import json
import math
from pathlib import Path

import click

from artmouth.commands.oneline import OneLineGroup
from artmouth.errors import ArtmouthError, ParameterError

FIGURES = ("4", "5", "7", "8", "10", "11", "12", "13")


# ------------------------------------------------------------------ option parsing
def parse_points(text: str) -> tuple[float, ...]:
    """``"10,3000"`` -> (10.0, 3000.0); every point must be a finite pressure > 0 Pa."""
    from artmouth.regulate.linear import check_points

    values = []
    for item in (s.strip() for s in str(text).split(",")):
        if not item:
            continue
        try:
            values.append(float(item))
        except ValueError:
            raise ParameterError("--points", item, "comma-separated pressures in Pa, e.g. 10,3000") from None
    try:
        return check_points(values)
    except ParameterError as exc:
        raise ParameterError("--points", exc.value, exc.allowed) from None


_ALIASES = {"kp": "kp_v_per_kpa", "ki": "ki_v_per_kpa_s"}


def parse_controller(text: str):
    """A preset name, optionally with overrides, or plain gains.

    ``fixed`` | ``adaptive`` | ``adaptive-dither,beta=0.8`` | ``kp=3,ki=700`` |
    ``kp=3,ki=700,kd=1e-4,tf=1e-5`` (PID, for the linear models only).
    Returns ControllerSettings, or PIGains when a derivative is asked for.
    """
    from artmouth.regulate.linear import PIGains
    from artmouth.regulate.settings import PRESETS, controller_preset

    parts = [p.strip() for p in str(text).split(",") if p.strip()]
    name = "fixed"
    if parts and "=" not in parts[0]:
        name = parts.pop(0)
    if name not in PRESETS:
        raise ParameterError("--controller", name, "one of " + ", ".join(PRESETS) + " or kp=...,ki=...")
    overrides, kd, tf = {}, None, None
    for p in parts:
        key, _, value = p.partition("=")
        key = key.strip()
        try:
            num = float(value)
        except ValueError:
            raise ParameterError(f"--controller {key}", value, "a number") from None
        if key == "kd":
            kd = num
        elif key == "tf":
            tf = num
        else:
            overrides[_ALIASES.get(key, key)] = num
    settings = controller_preset(name, **overrides)
    if kd is not None or tf is not None:
        if settings.gain_schedule != "fixed":
            raise ParameterError("--controller kd", kd, "only with fixed gains (kp=...,ki=...,kd=...)")
        return PIGains(settings.kp_v_per_kpa, settings.ki_v_per_kpa_s, kd or 0.0, tf or 0.0)
    return settings


def _rig(rig_file):
    from artmouth.plant.parameters import RigParameters, load_rig_parameters

    return load_rig_parameters(rig_file) if rig_file else RigParameters()


def _fmt(x, spec=".3g"):
    return "inf" if isinstance(x, float) and math.isinf(x) else (
        "nan" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec))


def _output_context() -> tuple[bool, tuple]:
    """``(--force, input files)`` of the running command (outputs must not overwrite its inputs)."""
    ctx = click.get_current_context(silent=True)
    if ctx is None:
        return False, ()
    inputs = [ctx.params.get("run")] + list(ctx.params.get("runs") or ()) + [ctx.params.get("rig_file")]
    return bool(ctx.meta.get("artmouth.force")), tuple(i for i in inputs if i)


def _save(fig, out):
    from artmouth.outputs import atomic_output
    from artmouth.report import paper_figures as figures

    force, inputs = _output_context()
    with atomic_output(out, inputs=inputs, force=force, keep_suffix=True) as tmp:
        try:
            figures.save(fig, tmp)
        except ValueError as exc:
            raise ArtmouthError(f"cannot write the figure {str(out)!r}: {exc}") from None
    ctx = click.get_current_context(silent=True)
    # with --json, stdout holds exactly one JSON object: the note goes to stderr
    click.echo(f"figure written to {out}", err=bool(ctx is not None and ctx.params.get("as_json")))


def _save_run(run, path: Path) -> None:
    """Write an experiment run as MCAP (never over a file unless --force; never onto an input)."""
    from artmouth.outputs import check_output, commit

    force, inputs = _output_context()
    check_output(path, inputs=inputs, force=force)
    if not (force and path.exists()):
        run.save(path)
        return
    fresh = path.with_name(f".{path.name}.forced")  # RunWriter never replaces: write aside, then swap
    run.save(fresh)
    commit(fresh, path, force=True, label=f"-o {str(path)!r}")


def _remember_force(ctx, param, value):
    ctx.meta["artmouth.force"] = value


_force_opt = click.option("--force", is_flag=True, expose_value=False, callback=_remember_force,
                          help="Replace existing output files.")


_points_opt = click.option("--points", default="10,3000", show_default=True,
                           help="Operating points: comma-separated mouth pressures (Pa).")
_controller_opt = click.option("--controller", default=None,
                               help="Preset (fixed, adaptive, adaptive-dither, pole-compensating, ...), "
                                    "preset,key=value,... or kp=...,ki=...[,kd=...,tf=...].")
_rig_opt = click.option("--rig", "rig_file", type=click.Path(dir_okay=False), default=None,
                        help="YAML file of rig parameter overrides.")
def _checked_out(f):
    """Check ``-o`` (and --force) before the command computes anything."""
    @functools.wraps(f)
    def command(*args, **kwargs):
        if kwargs.get("out"):
            from artmouth.outputs import check_output

            force, inputs = _output_context()
            check_output(kwargs["out"], inputs=inputs, force=force)
        return f(*args, **kwargs)

    return command


def _out_opt(f):
    f = _force_opt(_checked_out(f))
    return click.option("-o", "--output", "out", type=click.Path(dir_okay=False), default=None,
                        help="Write the figure to this file (png, pdf, svg).")(f)
_json_opt = click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")


# ------------------------------------------------------------------ design
@click.group("design", cls=OneLineGroup)
def design() -> None:
    """Linear models, margins, friction limit cycles and tuning on the rig model (paper IV)."""


def _windway(geometry, rig):
    """The windway of a flue geometry (preset or file), and the rig loaded by that flue."""
    from artmouth.instruments import RecorderModel
    from artmouth.regulate import linear as lin

    return lin.with_windway(RecorderModel(geometry=geometry), rig)


@design.command("bode")
@_points_opt
@_controller_opt
@_rig_opt
@click.option("--windway", "windway_geometry", default=None, metavar="GEOMETRY",
              help="Attach the windway of this flue geometry (jetdrive_chamfered, jetdrive_straight or a file): the "
                   "load becomes jet + windway inertance and friction (docs/windway.md).")
@_out_opt
@_json_opt
def bode_command(points, controller, rig_file, windway_geometry, out, as_json):
    """Bode diagram of H(s) (eq. 19, fig. 10), or with --controller of C(s)H(s) (eq. 22, fig. 11) and margins."""
    from artmouth.regulate import linear as lin

    rig = _rig(rig_file)
    windway = None
    if windway_geometry:
        windway, rig = _windway(windway_geometry, rig)
    pts = parse_points(points)
    ops = [lin.operating_point(rig, p) for p in pts]
    result: dict = {"points": [{"pm0_pa": o.pm0_pa, "ri_pa_s_per_m3": o.ri_pa_s_per_m3, "tau_s": o.tau_s,
                                "dc_gain_db": 20 * math.log10(o.dc_gain_kpa_per_v)} for o in ops]}
    if len(pts) >= 2:
        result["gain_difference"] = lin.low_frequency_gain_difference_db(rig, min(pts), max(pts))
    ctrl = parse_controller(controller) if controller else None
    if ctrl is not None:
        result["margins"] = [m.to_dict() for m in lin.margins_table(rig, pts, ctrl, windway=windway)]
    if windway is not None:
        result["windway"] = {**windway.__dict__, "helmholtz_hz": windway.helmholtz_hz(rig)}
    if as_json:
        click.echo(json.dumps(result))
    else:
        click.echo("H(s) = ri Ksv A(s) / (1 + nu ri s)  [kPa/V], eq. 19")
        for o in result["points"]:
            click.echo(f"  {o['pm0_pa']:>8g} Pa: |H(0)| {o['dc_gain_db']:+7.2f} dB"
                       f"   ri {o['ri_pa_s_per_m3']:.4g} Pa s/m^3"
                       f"   tau {o['tau_s'] * 1e3:.3f} ms")
        if "gain_difference" in result:
            g = result["gain_difference"]
            click.echo(f"  low-frequency gain difference {g['low_pa']:g} Pa -> {g['high_pa']:g} Pa: "
                       f"{g['formula_db']:.2f} dB (eq. 17), {g['dcgain_db']:.2f} dB (python-control dcgain)")
        if windway is not None:
            w = result["windway"]
            click.echo(f"with the windway of {windway_geometry}: L {w['inertance_pa_s2_per_m3']:.4g} Pa s^2/m^3, "
                       f"R_v {w['resistance_pa_s_per_m3']:.4g} Pa s/m^3, cavity-windway resonance "
                       f"{w['helmholtz_hz']:.1f} Hz (the gains above are those of eq. 19 without it)")
        if ctrl is not None:
            click.echo("open loop C(s)H(s), eq. 22:")
            for m in result["margins"]:
                click.echo(f"  {m['pm0_pa']:>8g} Pa: kp {m['kp']:.3g} ki {m['ki']:.4g}"
                           f"  GM {_fmt(m['gain_margin_db'], '.2f')} dB"
                           f"  PM {_fmt(m['phase_margin_deg'], '.1f')} deg"
                           f"  bandwidth {_fmt(m['bandwidth_hz'], '.1f')} Hz"
                           f"  {'stable' if m['closed_loop_stable'] else 'UNSTABLE'}")
    if out:
        from artmouth.report import paper_figures as figures

        fig = (figures.fig11_loop_bode(rig, pts, ctrl, windway=windway) if ctrl is not None
               else figures.fig10_plant_bode(rig, pts, windway=windway))
        _save(fig, out)


@design.command("nichols")
@_points_opt
@_controller_opt
@_rig_opt
@click.option("--simulate", is_flag=True, help="Also run the loop on the simulated rig (noise off) and measure.")
@_out_opt
@_json_opt
def nichols_command(points, controller, rig_file, simulate, out, as_json):
    """Describing-function analysis of the friction play in the loop: predicted limit cycles (Nichols plane)."""
    from artmouth.regulate import describing as dsc

    rig = _rig(rig_file)
    pts = parse_points(points)
    ctrl = parse_controller(controller or "fixed")
    analyses = [dsc.predict_limit_cycles(rig, p, ctrl) for p in pts]
    result = {"analyses": [a.to_dict() for a in analyses]}
    if simulate:
        from artmouth.experiments.regulation import limit_cycle_run
        from artmouth.regulate.settings import ControllerSettings

        settings = ctrl if isinstance(ctrl, ControllerSettings) else None
        if settings is None:
            raise ParameterError("--simulate", "a PID", "a controller the rig runs (no kd)")
        quiet = rig.with_overrides({"sensor": {"noise": False}})
        result["simulated"] = [limit_cycle_run(quiet, p, settings).to_dict() for p in pts]
    if as_json:
        click.echo(json.dumps(result))
    else:
        click.echo("friction play in the loop (first-harmonic describing function), L(jw) = -1/N(a):")
        for k, a in enumerate(analyses):
            p = a.predicted
            line = (f"  {a.pm0_pa:>8g} Pa: limit cycle {p.frequency_hz:.1f} Hz, "
                    f"pressure {p.pressure_amplitude_pa:.3g} Pa, "
                    f"current {p.current_amplitude_ma:.3g} mA" if p else f"  {a.pm0_pa:>8g} Pa: no stable limit cycle")
            if simulate:
                s = result["simulated"][k]
                line += (f"   | simulated: {s['pressure']['frequency_hz']:.1f} Hz, {s['pressure']['amplitude']:.3g} Pa"
                         if s["oscillates"] else "   | simulated: no oscillation "
                         f"(residual {s['pressure']['amplitude']:.2g} Pa)")
            click.echo(line)
            for note in a.notes:
                click.echo(f"      note: {note}")
    if out:
        from artmouth.report import paper_figures as figures

        _save(figures.nichols_figure(analyses), out)


@design.command("step")
@_points_opt
@_controller_opt
@_rig_opt
@click.option("--simulate", is_flag=True, help="Overlay +10 % steps on the simulated rig, measured like the paper "
              "(friction and noise off, 24-bit ADC and DAC, true pressure; the steps reproduce uses).")
@_out_opt
@_json_opt
def step_command(points, controller, rig_file, simulate, out, as_json):
    """Predicted closed-loop steps (eq. 23): fixed PI, fig. 12; adaptive ki, fig. 13."""
    from artmouth.regulate import tuning

    rig = _rig(rig_file)
    pts = parse_points(points)
    ctrl = parse_controller(controller or "fixed")
    preds = tuning.predict_steps(rig, pts, ctrl)
    sims = _simulated_steps(rig, pts, ctrl) if simulate else None
    result = {"steps": [p.to_dict() for p in preds]}
    if sims:
        result["simulated"] = [s.to_dict() for s in sims]
    if as_json:
        click.echo(json.dumps(result))
    else:
        for k, p in enumerate(preds):
            line = (f"  {p.pm0_pa:>8g} Pa: rise {p.rise_time_s * 1e3:.3g} ms, "
                    f"settling {p.settling_time_s * 1e3:.3g} ms, "
                    f"overshoot {100 * p.overshoot:.1f} %")
            if sims:
                sk = sims[k]
                settle = f"settling {sk.settling_time_s * 1e3:.3g} ms" if sk.settled else "not settled"
                line += (f"   | simulated rise {sk.rise_time_s * 1e3:.3g} ms, {settle}, "
                         f"overshoot {100 * sk.overshoot:.1f} %")
            click.echo(line)
    if out:
        from artmouth.report import paper_figures as figures

        gs = getattr(ctrl, "gain_schedule", "fixed")
        fig = (figures.fig12_steps if gs == "fixed" else figures.fig13_steps)(preds, sims)
        _save(fig, out)


def _simulated_steps(rig, pts, ctrl):
    """The +10 % steps measured like the paper (experiments.regulation.paper_step, as reproduce and the bench)."""
    from artmouth.experiments.regulation import paper_step
    from artmouth.regulate.settings import ControllerSettings

    if not isinstance(ctrl, ControllerSettings):
        raise ParameterError("--simulate", "a PID", "a controller the rig runs (no kd)")
    return [paper_step(rig, ctrl, p) for p in pts]


@design.command("tune")
@click.option("--reference", "reference_pa", type=float, default=3000.0, show_default=True,
              help="Operating point of the margin spec (Pa).")
@click.option("--gain-margin", "gm_db", type=float, default=2.0, show_default=True,
              help="Minimum gain margin (dB).")
@click.option("--phase-margin", "pm_deg", type=float, default=45.0, show_default=True,
              help="Minimum phase margin (deg).")
@_points_opt
@click.option("--all-points", is_flag=True,
              help="Choose beta so that the spec holds at every point, not only the highest.")
@_rig_opt
@_json_opt
def tune_command(reference_pa, gm_db, pm_deg, points, all_points, rig_file, as_json):
    """kp, ki for a margin spec at a reference point; beta of eq. 27 at the highest of --points."""
    from artmouth.regulate import tuning
    from artmouth.regulate.settings import ControllerSettings

    rig = _rig(rig_file)
    pts = parse_points(points)
    (ref,) = parse_points(str(reference_pa))
    spec = tuning.MarginSpec(gm_db, pm_deg)
    pi = tuning.tune_pi(rig, ref, spec)
    base = ControllerSettings(kp_v_per_kpa=pi.kp, ki_v_per_kpa_s=pi.ki, reference_pressure_pa=ref)
    beta = tuning.choose_beta(rig, pts, base, spec, all_points=all_points)
    result = {"pi": pi.to_dict(), "beta": beta.to_dict()}
    if as_json:
        click.echo(json.dumps(result))
        return
    m = pi.margins
    click.echo(f"PI at {ref:g} Pa for GM >= {gm_db:g} dB, PM >= {pm_deg:g} deg: kp = {pi.kp:.4g} V/kPa, "
               f"ki = {pi.ki:.4g} V/(kPa s)  (GM {m.gain_margin_db:.2f} dB, PM {m.phase_margin_deg:.1f} deg)")
    where = "at every point" if all_points else f"at {beta.highest_pa:g} Pa"
    click.echo(f"beta (eq. 27) {where}: {beta.beta:.4g}; margins with it:")
    for m in beta.margins:
        click.echo(f"  {m.pm0_pa:>8g} Pa: ki {m.ki:.4g}  GM {_fmt(m.gain_margin_db, '.2f')} dB  "
                   f"PM {_fmt(m.phase_margin_deg, '.1f')} deg  {'stable' if m.closed_loop_stable else 'UNSTABLE'}")
    bad = [m.pm0_pa for m in beta.margins if not m.closed_loop_stable]
    if bad:
        click.echo(f"warning: with this beta the loop is unstable at {', '.join(f'{p:g}' for p in bad)} Pa "
                   "(eq. 27 over-compensates there); --all-points chooses a beta for every point")


@design.command("experiment")
@click.argument("kind", type=click.Choice(["kv", "valve", "armature", "process"]))
@click.option("-o", "--output", "out", type=click.Path(dir_okay=False), default=None,
              help="Write the run as MCAP (valve: one file per supply pressure, suffixed -<P1>bar).")
@click.option("--profile", is_flag=True, help="Print the experiment as a protocol file (protocol validate accepts it).")
@_force_opt
@_rig_opt
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the simulated rig's noise (the experiment's sensor, flow meter and turbulence).")
def experiment_command(kind, out, profile, rig_file, seed):
    """Run an identification experiment on the simulated rig (and/or print it as a protocol)."""
    from artmouth.experiments import identification as ex

    rig = _rig(rig_file)
    exps = ex.EXPERIMENTS[kind](rig)
    if profile:
        click.echo("---\n".join(ex.protocol_yaml(e, seed) for e in exps), nl=False)
    if not out:
        if not profile:
            raise click.UsageError("give -o RUN.mcap to run the experiment, or --profile to print it")
        return
    paths = []
    for e in exps:
        path = Path(out)
        if len(exps) > 1:
            path = path.with_name(f"{path.stem}-{e.name.split('-', 1)[1]}{path.suffix or '.mcap'}")
        paths.append(path)
    from artmouth.outputs import check_output

    force, inputs = _output_context()
    for path in paths:  # all of them before the first experiment runs
        check_output(path, inputs=inputs, force=force)
    for e, path in zip(exps, paths, strict=False):
        _save_run(e.run(rig, seed=seed), path)
        click.echo(f"{e.name}: {e.duration_s:g} s written to {path}")


@design.command("figure")
@click.argument("number", type=click.Choice(FIGURES))
@click.option("-o", "--output", "out", type=click.Path(dir_okay=False), required=True, help="Figure file.")
@_force_opt
@_checked_out
@_rig_opt
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the simulated rig's noise (the experiment's sensor, flow meter and turbulence).")
def figure_command(number, out, rig_file, seed):
    """One of the paper's figures 4, 5, 7, 8, 10, 11, 12, 13 from the simulated rig, in one command."""
    from artmouth.experiments import identification as ex
    from artmouth.regulate import tuning
    from artmouth.regulate.settings import controller_preset
    from artmouth.report import paper_figures as figures

    rig = _rig(rig_file)
    pts = (10.0, 3000.0)
    if number == "4":
        fig = figures.fig4_kv(ex.identify_kv(ex.kv_experiment().run(rig, seed)), temperature_k=rig.supply.temperature_k)
    elif number == "5":
        fig = figures.fig5_valve([ex.identify_valve(e.run(rig, seed)) for e in ex.valve_experiments()])
    elif number in ("7", "8"):
        fit = ex.identify_process(ex.process_experiment(rig).run(rig, seed))
        fig = (figures.fig7_process_gain if number == "7" else figures.fig8_process_steps)(fit)
    elif number == "10":
        fig = figures.fig10_plant_bode(rig, pts)
    elif number == "11":
        fig = figures.fig11_loop_bode(rig, pts, controller_preset("fixed"))
    else:
        ctrl = controller_preset("fixed" if number == "12" else "adaptive")
        preds = tuning.predict_steps(rig, pts, ctrl)
        fig = (figures.fig12_steps if number == "12" else figures.fig13_steps)(preds, _simulated_steps(rig, pts, ctrl))
    _save(fig, out)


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
@_json_opt
@_out_opt
def identify_kv_command(run, as_json, out):
    """kv from the flow at full opening against the supply pressure (fig. 4)."""
    from artmouth.experiments import identification as ex

    fit = ex.identify_kv(_identification_run(run))
    _print_estimates(f"kv from {fit.p1_rel_bar.size} supply pressures "
                     f"({fit.p1_rel_bar.min():.2f}-{fit.p1_rel_bar.max():.2f} bar):", fit.to_dict(), ["kv"], as_json)
    if out:
        from artmouth.report import paper_figures as figures

        _save(figures.fig4_kv(fit), out)


@identify.command("valve")
@click.argument("runs", nargs=-1, required=True, type=click.Path(dir_okay=False))
@_json_opt
@_out_opt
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

        _save(figures.fig5_valve(fits), out)


@identify.command("armature")
@click.argument("run", type=click.Path(dir_okay=False))
@_json_opt
@_out_opt
def identify_armature_command(run, as_json, out):
    """Armature resonance omega_r and damping xi (eq. 5) from a chirp of the command."""
    from artmouth.experiments import identification as ex

    fit = ex.identify_armature(_identification_run(run))
    _print_estimates("armature (chirp, output-error fit with the play):", fit.to_dict(),
                     ["frequency_hz", "damping", "play_ma", "onset_ma", "span_ma"], as_json)
    if out:
        from artmouth.report import paper_figures as figures

        _save(figures.armature_figure(fit), out)


@identify.command("process")
@click.argument("run", type=click.Path(dir_okay=False))
@_json_opt
@_out_opt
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
        _save(figures.fig7_process_gain(fit), name)
        fig8 = name.with_name(name.stem + "-fig8" + (name.suffix or ".png"))
        _save(figures.fig8_process_steps(fit), fig8)


@identify.command("all")
@click.argument("runs", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Rig calibration file to write (YAML), for --calibration of protocol run and regulate.")
@click.option("--force", is_flag=True, help="Replace an existing output file.")
@_json_opt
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


__all__ = ["design", "identify", "parse_points", "parse_controller"]
