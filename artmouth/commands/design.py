"""``artmouth design ...``: thin click commands over the design library (paper IV).

User errors raise :class:`~artmouth.errors.ArtmouthError` or ``click.ClickException``;
the main group turns them into one line ``error: ...`` on stderr and exit code 2.
When this group is run on its own (``standalone_mode``), :class:`~artmouth.commands.oneline.OneLineGroup`
does the same. The shared options are in :mod:`artmouth.commands.design_options`; ``artmouth identify ...`` is
:mod:`artmouth.commands.identify`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import click

from artmouth.commands.design_options import (
    checked_out,
    controller_opt,
    fmt,
    force_opt,
    json_opt,
    load_rig,
    out_opt,
    output_context,
    parse_controller,
    parse_points,
    points_opt,
    rig_opt,
    save_figure,
    save_run,
)
from artmouth.commands.oneline import OneLineGroup
from artmouth.errors import ParameterError

FIGURES = ("4", "5", "7", "8", "10", "11", "12", "13")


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
@points_opt
@controller_opt
@rig_opt
@click.option("--windway", "windway_geometry", default=None, metavar="GEOMETRY",
              help="Attach the windway of this flue geometry (jetdrive_chamfered, jetdrive_straight or a file): the "
                   "load becomes jet + windway inertance and friction (docs/windway.md).")
@out_opt
@json_opt
def bode_command(points, controller, rig_file, windway_geometry, out, as_json):
    """Bode diagram of H(s) (eq. 19, fig. 10), or with --controller of C(s)H(s) (eq. 22, fig. 11) and margins."""
    from artmouth.regulate import linear as lin

    rig = load_rig(rig_file)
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
                           f"  GM {fmt(m['gain_margin_db'], '.2f')} dB"
                           f"  PM {fmt(m['phase_margin_deg'], '.1f')} deg"
                           f"  bandwidth {fmt(m['bandwidth_hz'], '.1f')} Hz"
                           f"  {'stable' if m['closed_loop_stable'] else 'UNSTABLE'}")
    if out:
        from artmouth.report import paper_figures as figures

        fig = (figures.fig11_loop_bode(rig, pts, ctrl, windway=windway) if ctrl is not None
               else figures.fig10_plant_bode(rig, pts, windway=windway))
        save_figure(fig, out)


@design.command("nichols")
@points_opt
@controller_opt
@rig_opt
@click.option("--simulate", is_flag=True, help="Also run the loop on the simulated rig (noise off) and measure.")
@out_opt
@json_opt
def nichols_command(points, controller, rig_file, simulate, out, as_json):
    """Describing-function analysis of the friction play in the loop: predicted limit cycles (Nichols plane)."""
    from artmouth.regulate import describing as dsc

    rig = load_rig(rig_file)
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

        save_figure(figures.nichols_figure(analyses), out)


@design.command("step")
@points_opt
@controller_opt
@rig_opt
@click.option("--simulate", is_flag=True, help="Overlay +10 % steps on the simulated rig, measured like the paper "
              "(friction and noise off, 24-bit ADC and DAC, true pressure; the steps reproduce uses).")
@out_opt
@json_opt
def step_command(points, controller, rig_file, simulate, out, as_json):
    """Predicted closed-loop steps (eq. 23): fixed PI, fig. 12; adaptive ki, fig. 13."""
    from artmouth.regulate import tuning

    rig = load_rig(rig_file)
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
        save_figure(fig, out)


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
@points_opt
@click.option("--all-points", is_flag=True,
              help="Choose beta so that the spec holds at every point, not only the highest.")
@rig_opt
@json_opt
def tune_command(reference_pa, gm_db, pm_deg, points, all_points, rig_file, as_json):
    """kp, ki for a margin spec at a reference point; beta of eq. 27 at the highest of --points."""
    from artmouth.regulate import tuning
    from artmouth.regulate.settings import ControllerSettings

    rig = load_rig(rig_file)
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
        click.echo(f"  {m.pm0_pa:>8g} Pa: ki {m.ki:.4g}  GM {fmt(m.gain_margin_db, '.2f')} dB  "
                   f"PM {fmt(m.phase_margin_deg, '.1f')} deg  {'stable' if m.closed_loop_stable else 'UNSTABLE'}")
    bad = [m.pm0_pa for m in beta.margins if not m.closed_loop_stable]
    if bad:
        click.echo(f"warning: with this beta the loop is unstable at {', '.join(f'{p:g}' for p in bad)} Pa "
                   "(eq. 27 over-compensates there); --all-points chooses a beta for every point")


@design.command("experiment")
@click.argument("kind", type=click.Choice(["kv", "valve", "armature", "process"]))
@click.option("-o", "--output", "out", type=click.Path(dir_okay=False), default=None,
              help="Write the run as MCAP (valve: one file per supply pressure, suffixed -<P1>bar).")
@click.option("--profile", is_flag=True, help="Print the experiment as a protocol file (protocol validate accepts it).")
@force_opt
@rig_opt
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the simulated rig's noise (the experiment's sensor, flow meter and turbulence).")
def experiment_command(kind, out, profile, rig_file, seed):
    """Run an identification experiment on the simulated rig (and/or print it as a protocol)."""
    from artmouth.experiments import identification as ex

    rig = load_rig(rig_file)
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

    force, inputs = output_context()
    for path in paths:  # all of them before the first experiment runs
        check_output(path, inputs=inputs, force=force)
    for e, path in zip(exps, paths, strict=False):
        save_run(e.run(rig, seed=seed), path)
        click.echo(f"{e.name}: {e.duration_s:g} s written to {path}")


@design.command("figure")
@click.argument("number", type=click.Choice(FIGURES))
@click.option("-o", "--output", "out", type=click.Path(dir_okay=False), required=True, help="Figure file.")
@force_opt
@checked_out
@rig_opt
@click.option("--seed", type=int, default=0, show_default=True,
              help="Seed of the simulated rig's noise (the experiment's sensor, flow meter and turbulence).")
def figure_command(number, out, rig_file, seed):
    """One of the paper's figures 4, 5, 7, 8, 10, 11, 12, 13 from the simulated rig, in one command."""
    from artmouth.experiments import identification as ex
    from artmouth.regulate import tuning
    from artmouth.regulate.settings import controller_preset
    from artmouth.report import paper_figures as figures

    rig = load_rig(rig_file)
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
    save_figure(fig, out)


__all__ = ["FIGURES", "design"]
