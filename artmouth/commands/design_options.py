"""Shared parsing, options and output helpers of ``artmouth design ...`` and ``artmouth identify ...``.

``--points`` and ``--controller`` parsing, the rig overrides file, and the writing of figures and runs (never over
a file unless ``--force``, never onto an input). User errors raise :class:`~artmouth.errors.ArtmouthError`
(:class:`~artmouth.errors.ParameterError` for an option's value).
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import click

from artmouth.errors import ArtmouthError, ParameterError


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


def load_rig(rig_file):
    """The rig parameters: the defaults, with the overrides of the YAML file ``rig_file`` if given."""
    from artmouth.plant.parameters import RigParameters, load_rig_parameters

    return load_rig_parameters(rig_file) if rig_file else RigParameters()


def fmt(x, spec=".3g"):
    """``x`` formatted with ``spec``; ``inf`` and ``nan`` (``None`` too) spelled out."""
    return "inf" if isinstance(x, float) and math.isinf(x) else (
        "nan" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, spec))


def output_context() -> tuple[bool, tuple]:
    """``(--force, input files)`` of the running command (outputs must not overwrite its inputs)."""
    ctx = click.get_current_context(silent=True)
    if ctx is None:
        return False, ()
    inputs = [ctx.params.get("run")] + list(ctx.params.get("runs") or ()) + [ctx.params.get("rig_file")]
    return bool(ctx.meta.get("artmouth.force")), tuple(i for i in inputs if i)


def save_figure(fig, out):
    """Write ``fig`` to ``out`` (its format from the suffix) atomically, never over a file unless --force."""
    from artmouth.outputs import atomic_output
    from artmouth.report import paper_figures as figures

    force, inputs = output_context()
    with atomic_output(out, inputs=inputs, force=force, keep_suffix=True) as tmp:
        try:
            figures.save(fig, tmp)
        except ValueError as exc:
            raise ArtmouthError(f"cannot write the figure {str(out)!r}: {exc}") from None
    ctx = click.get_current_context(silent=True)
    # with --json, stdout holds exactly one JSON object: the note goes to stderr
    click.echo(f"figure written to {out}", err=bool(ctx is not None and ctx.params.get("as_json")))


def save_run(run, path: Path) -> None:
    """Write an experiment run as MCAP (never over a file unless --force; never onto an input)."""
    from artmouth.outputs import check_output, commit

    force, inputs = output_context()
    check_output(path, inputs=inputs, force=force)
    if not (force and path.exists()):
        run.save(path)
        return
    fresh = path.with_name(f".{path.name}.forced")  # RunWriter never replaces: write aside, then swap
    run.save(fresh)
    commit(fresh, path, force=True, label=f"-o {str(path)!r}")


def _remember_force(ctx, param, value):
    ctx.meta["artmouth.force"] = value


force_opt = click.option("--force", is_flag=True, expose_value=False, callback=_remember_force,
                          help="Replace existing output files.")


points_opt = click.option("--points", default="10,3000", show_default=True,
                           help="Operating points: comma-separated mouth pressures (Pa).")
controller_opt = click.option("--controller", default=None,
                               help="Preset (fixed, adaptive, adaptive-dither, pole-compensating, ...), "
                                    "preset,key=value,... or kp=...,ki=...[,kd=...,tf=...].")
rig_opt = click.option("--rig", "rig_file", type=click.Path(dir_okay=False), default=None,
                        help="YAML file of rig parameter overrides.")


def checked_out(f):
    """Check ``-o`` (and --force) before the command computes anything."""
    @functools.wraps(f)
    def command(*args, **kwargs):
        if kwargs.get("out"):
            from artmouth.outputs import check_output

            force, inputs = output_context()
            check_output(kwargs["out"], inputs=inputs, force=force)
        return f(*args, **kwargs)

    return command


def out_opt(f):
    """``-o/--output`` FIGURE and ``--force``, checked before the command runs."""
    f = force_opt(checked_out(f))
    return click.option("-o", "--output", "out", type=click.Path(dir_okay=False), default=None,
                        help="Write the figure to this file (png, pdf, svg).")(f)


json_opt = click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")




__all__ = ["checked_out", "controller_opt", "fmt", "force_opt", "json_opt", "load_rig", "out_opt", "output_context",
           "parse_controller", "parse_points", "points_opt", "rig_opt", "save_figure", "save_run"]
