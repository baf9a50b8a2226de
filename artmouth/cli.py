"""The ``artmouth`` command line: thin click commands over the library.

Every user error ends with one line ``error: ...`` on stderr and exit code 2.
"""

from __future__ import annotations

import json
import sys

import click

from artmouth import __version__
from artmouth.commands.oneline import CommandList
from artmouth.errors import ArtmouthError

#: Sub-commands defined in other modules, imported only when used (fast start-up).
LAZY_COMMANDS = {
    "protocol": "artmouth.commands.protocol:protocol",
    "inspect": "artmouth.commands.files:inspect_command",
    "export": "artmouth.commands.files:export_command",
    "recover": "artmouth.commands.files:recover_command",
    "analyze": "artmouth.commands.analyze:analyze",
    "align": "artmouth.commands.align:align_command",
    "report": "artmouth.commands.report:report",
    "reproduce": "artmouth.commands.report:reproduce",
    "design": "artmouth.commands.design:design",
    "identify": "artmouth.commands.identify:identify",
    "firmware": "artmouth.commands.firmware:firmware",
    "campaign": "artmouth.commands.campaign:campaign",
    "calibrate": "artmouth.commands.calibrate:calibrate_command",
    "instrument": "artmouth.commands.instrument:instrument",
}


class ArtmouthGroup(CommandList, click.Group):
    """A click group that turns user errors into one line and exit code 2.

    Sub-commands of :data:`LAZY_COMMANDS` are imported on first use.
    """

    def list_commands(self, ctx):
        return sorted(set(super().list_commands(ctx)) | set(LAZY_COMMANDS))

    def resolve_command(self, ctx, args):
        """An unknown command is one error naming the closest commands (click suggests only among the
        commands already imported, and older versions not at all): ``analyse`` -> ``analyze``."""
        name = click.utils.make_str(args[0]) if args else ""
        if name and not name.startswith("-") and self.get_command(ctx, name) is None:
            import difflib

            close = difflib.get_close_matches(name, self.list_commands(ctx), n=3, cutoff=0.6)
            hint = (" Did you mean " + " or ".join(repr(c) for c in close) + "?") if close else ""
            raise click.UsageError(f"No such command {name!r}.{hint}", ctx)
        return super().resolve_command(ctx, args)

    def get_command(self, ctx, cmd_name):
        if cmd_name in LAZY_COMMANDS and cmd_name not in self.commands:
            import importlib

            module, attr = LAZY_COMMANDS[cmd_name].split(":")
            self.add_command(getattr(importlib.import_module(module), attr), cmd_name)
        return super().get_command(ctx, cmd_name)

    def main(self, args=None, prog_name=None, **kwargs):  # noqa: D401 - click API
        from artmouth.engine.interrupts import STOP, Interrupted

        installed = STOP.install()  # SIGTERM ends a command like SIGINT; run commands switch to guarded mode
        try:
            rv = super().main(args=args, prog_name=prog_name, standalone_mode=False, **kwargs)
        except Interrupted as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(exc.exit_code)
        except click.exceptions.Exit as exc:
            sys.exit(exc.exit_code)
        except click.exceptions.Abort:
            click.echo("error: aborted", err=True)
            sys.exit(130)
        except click.ClickException as exc:
            click.echo(f"error: {exc.format_message()}", err=True)
            sys.exit(2)
        except ArtmouthError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(exc.exit_code)
        finally:
            # a program (args from sys.argv) stays guarded until it exits; in-process callers (tests,
            # scripts passing args) get their own handlers back
            if installed and (args is not None or not STOP.guarded):
                STOP.uninstall()
                STOP.reset()
            elif STOP.guarded:  # the program is done: a late signal must not kill it mid-exit with
                STOP.ignore()   # Python's default action (which interpreter teardown restores)
        sys.exit(rv if isinstance(rv, int) else 0)


@click.group(cls=ArtmouthGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="artmouth")
def main() -> None:
    """Regulated-pressure artificial mouth: simulated rig, controllers, protocols, analysis."""


@main.command()
@click.option("--target", "target_pa", type=float, required=True, help="Mouth-pressure target (Pa).")
@click.option("--duration", "duration_s", type=float, default=10.0, show_default=True, help="Run length (s).")
@click.option("--ramp-from", "ramp_from_pa", type=float, default=None,
              help="Ramp linearly from this pressure (Pa) to the target over the run, instead of holding.")
@click.option("--controller", default="adaptive-dither", show_default=True,
              help="Controller preset: fixed, adaptive, adaptive-dither, pole-compensating, "
                   "pole-compensating-dither.")
@click.option("--dither-amplitude", "dither_amplitude_v", type=float, default=None, help="Dither amplitude (V).")
@click.option("--dither-frequency", "dither_frequency_hz", type=float, default=None, help="Dither frequency (Hz).")
@click.option("--dither-shape", type=click.Choice(["square", "sine", "none"]), default=None,
              help="Dither waveform (default square when an amplitude is given).")
@click.option("--load", type=click.Choice(["recorder", "leak"]), default="recorder", show_default=True,
              help="What the mouth blows into.")
@click.option("--rig", "rig_file", type=click.Path(dir_okay=False), default=None,
              help="YAML file of rig parameter overrides.")
@click.option("--no-friction", is_flag=True, help="Switch the valve friction off.")
@click.option("--no-noise", is_flag=True, help="Switch the sensor noise off.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the rig's noise.")
@click.option("--plant-variation", "plant_variation", type=int, default=None,
              help="Draw the simulated plant around its declared parameters from the declared tolerances "
                   "with this seed (the controller does not see it).")
@click.option("--calibration", type=click.Path(dir_okay=False), default=None,
              help="Rig calibration file (artmouth identify all): the controller's V0, K(Pm) and tau/K come "
                   "from it; without one, the nominal model of the declared rig.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object instead of text.")
def regulate(target_pa, duration_s, ramp_from_pa, controller, dither_amplitude_v, dither_frequency_hz,
             dither_shape, load, rig_file, no_friction, no_noise, seed, plant_variation, calibration, as_json):
    """Regulate the mouth pressure on the simulated rig and print the tracking error.

    Errors are measured minus target over the second half of the run. The run lasts
    at least two control periods and at most 86 400 s (24 h) of simulated time.
    """
    import math

    from artmouth.engine.interrupts import STOP

    STOP.guard()  # first: a signal is a flag from here on; the valve is closed at every end
    from artmouth.engine import HalfStats, run
    from artmouth.errors import ParameterError
    from artmouth.experiments.plans import protocol_for
    from artmouth.protocol.plan import make_plan
    from artmouth.protocol.schema import MAX_DURATION_S
    from artmouth.regulate import controller_preset
    from artmouth.regulate import targets as tg
    from artmouth.rig import RigParameters, load_rig_parameters
    from artmouth.rig.factory import make_rig
    from artmouth.rng import check_seed

    _finite_option("--target", target_pa, 0.0, math.inf, "Pa")
    _finite_option("--duration", duration_s, 0.0, MAX_DURATION_S, "s (24 h)", strict_lo=True)
    _finite_option("--ramp-from", ramp_from_pa, 0.0, math.inf, "Pa")
    # --dither-amplitude / --dither-frequency: checked (NaN too) by ControllerSettings.validate
    seed = check_seed("--seed", seed)
    if plant_variation is not None:
        plant_variation = check_seed("--plant-variation", plant_variation)

    params = load_rig_parameters(rig_file) if rig_file else RigParameters()
    period = 1.0 / params.loop.control_rate_hz
    if duration_s < 2 * period * (1 - 1e-9):  # the statistics need a second half
        raise ParameterError("--duration", duration_s,
                             f">= two control periods ({2 * period:g} s at {params.loop.control_rate_hz:g} Hz)")
    overrides: dict = {"load": {"kind": load}}
    if load == "leak" and params.load.leak_area_m2 == 0.0:
        overrides["load"]["leak_area_m2"] = params.load.recorder_area_m2
    if no_friction:
        overrides["valve"] = {"friction": False}
    if no_noise:
        overrides["sensor"] = {"noise": False}
    params = params.with_overrides(overrides)

    ctrl_overrides = {}
    if dither_amplitude_v is not None:
        ctrl_overrides["dither_amplitude_v"] = dither_amplitude_v
        ctrl_overrides["dither_shape"] = dither_shape or "square"
    elif dither_shape is not None:
        ctrl_overrides["dither_shape"] = dither_shape
    if dither_frequency_hz is not None:
        ctrl_overrides["dither_frequency_hz"] = dither_frequency_hz
    settings = controller_preset(controller, **ctrl_overrides)

    if ramp_from_pa is None:
        target = tg.constant(target_pa, duration_s)
    else:
        target = tg.ramp(ramp_from_pa, target_pa, duration_s)
    plan = make_plan(protocol_for(params, settings, target, seed=seed, description="artmouth regulate",
                                  plant_variation=plant_variation, calibration=calibration,
                                  preset=(controller, ctrl_overrides)))
    stats = HalfStats()
    from artmouth.commands.jit_notice import compile_notice

    compile_notice("sim", sys.stderr)
    ended = run(plan, make_rig(plan, seed), [stats], stop=STOP)
    if ended.status == "interrupted":
        click.echo(f"{ended.reason}: stopped, valve in its fail-safe state", err=True)
        sys.exit(ended.exit_code)
    if ended.status != "complete":
        click.echo(f"error: {ended.reason}", err=True)
        sys.exit(ended.exit_code)
    result = {"target_pa": target_pa, "controller": controller, "load": load, "seed": seed,
              "controller_model": plan.model.source,
              "calibration": calibration, "plant_variation": plant_variation,
              **stats.to_dict(ended.duration_s, ended.wall_s)}
    # the mouth pressure over the second half, from the error statistics: mean target + mean error;
    # about its mean, its spread is the error's (exact for a hold, where the target is constant)
    start = target_pa if ramp_from_pa is None else ramp_from_pa
    pm_mean = start + 0.75 * (target_pa - start) + result["mean_error_pa"]
    pm_std = math.sqrt(max(result["rms_error_pa"] ** 2 - result["mean_error_pa"] ** 2, 0.0))
    if settings.open_loop:
        result.update({"open_loop": True, "command_v": settings.feedforward_static_v,
                       "pm_second_half_mean_pa": pm_mean})
    if as_json:
        click.echo(json.dumps(result))
        return
    what = (f"{target.duration_s:g} s at {target_pa:g} Pa" if ramp_from_pa is None
            else f"ramp {ramp_from_pa:g} -> {target_pa:g} Pa over {target.duration_s:g} s")
    if settings.open_loop:  # no feedback: an error to the target would mean nothing
        dither = (f" + {settings.dither_shape} dither {settings.dither_amplitude_v:g} V at "
                  f"{settings.dither_frequency_hz:g} Hz" if settings.dither_amplitude_v and
                  settings.dither_shape != "none" else "")
        click.echo(f"open loop {target.duration_s:g} s ({load} load, seed {seed}): command "
                   f"{settings.feedforward_static_v:g} V{dither}, no feedback (the target is not tracked)")
        click.echo(f"  second half: mouth pressure {pm_mean:.2f} Pa" +
                   (f" ± {pm_std:.2f} Pa (std)" if ramp_from_pa is None else " (mean)") + " measured")
    else:
        click.echo(f"regulated {what} ({controller} controller, {load} load, seed {seed})")
        click.echo("  controller model: " + (f"calibration {calibration}" if calibration else
                                             "nominal model (declared rig parameters, no calibration)") +
                   (f"; plant drawn by variation seed {plant_variation}" if plant_variation is not None else ""))
        click.echo(f"  second half: mean error {result['mean_error_pa']:+.3f} Pa, rms {result['rms_error_pa']:.3f} "
                   f"Pa, max |error| {result['max_abs_error_pa']:.3f} Pa")
    click.echo(f"  wall {result['wall_s']:.3f} s ({result['real_time_factor']:.0f}x real time)")


def _finite_option(name: str, value: float | None, lo: float, hi: float, unit: str, strict_lo: bool = False) -> None:
    """Refuse a NaN, infinite or out-of-range numeric option of ``regulate`` (None: not given)."""
    import math

    from artmouth.errors import ParameterError

    if value is None:
        return
    if not (lo < value if strict_lo else lo <= value) or not value <= hi or not math.isfinite(value):
        bound = f"{'>' if strict_lo else '>='} {lo:g}" + (f" and <= {hi:g}" if math.isfinite(hi) else "")
        raise ParameterError(name, value, f"a finite number {bound} {unit}")


if __name__ == "__main__":  # pragma: no cover
    main()
