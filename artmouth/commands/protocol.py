"""``artmouth protocol``: list, validate, dry-run and run experiment files."""

from __future__ import annotations

import json
import sys

import click

from artmouth.commands.oneline import OneLineGroup
from artmouth.errors import ArtmouthError


@click.group(cls=OneLineGroup)
def protocol() -> None:
    """Experiment protocols (YAML): list, validate, run."""


@protocol.command("list")
def list_protocols() -> None:
    """Show the shipped protocols with their one-line descriptions."""
    from artmouth.protocol.loader import shipped_protocols

    for name, desc in shipped_protocols():
        click.echo(f"{name:<28} {desc}")


SHIPPED_HELP = "A bare protocol name runs the installed (shipped) copy, even where ./protocols/ holds one."


def protocol_file(file: str, shipped: bool = False):
    """Where the protocol ``file`` is: an existing path as given; a bare name (no directory, with or without
    ``.yaml``) is ``./protocols/NAME[.yaml]`` when the current directory holds one (a clone's edited copy),
    else the shipped protocol of that name; ``shipped``: always the shipped one (a bare name only)."""
    from pathlib import Path

    from artmouth.errors import ParameterError

    p = Path(file)
    bare = p.parent == Path(".") and not file.startswith(".")
    if shipped:
        if not bare:
            raise ParameterError("--shipped", file, "a bare protocol name (e.g. ramp_G4), not a path")
        return _shipped_protocol(p.name)
    if p.is_file() or not bare:
        return p
    for candidate in (Path("protocols") / p.name, Path("protocols") / f"{p.name}.yaml"):
        if candidate.is_file():
            return candidate.resolve()
    return _shipped_protocol(p.name)


def _shipped_protocol(name: str):
    from artmouth.errors import InputFileError
    from artmouth.paths import protocols_dir

    shipped = protocols_dir()
    for candidate in (shipped / name, shipped / f"{name}.yaml"):
        if candidate.is_file():
            return candidate
    known = ", ".join(sorted(f.name for f in shipped.glob("*.yaml"))) or "none"
    raise InputFileError(f"{name}: no shipped protocol of that name (shipped protocols: {known})")


def _where(path) -> str:
    """``path`` and which copy it is (shipped, or a local one), for the line a run prints."""
    from artmouth.paths import protocols_dir

    try:
        path.resolve().relative_to(protocols_dir().resolve())
        return f"{path} (shipped)"
    except ValueError:
        return str(path)


@protocol.command()
@click.argument("file")
@click.option("--shipped", is_flag=True, help=SHIPPED_HELP)
def validate(file: str, shipped: bool) -> None:
    """Check a protocol file without running it.

    FILE is a path or a bare protocol name: ./protocols/NAME.yaml when the current
    directory holds one, else the shipped protocol (--shipped: always the shipped one)."""
    from artmouth.protocol.loader import load_protocol
    from artmouth.protocol.plan import make_plan, plan_warnings

    loaded = load_protocol(protocol_file(file, shipped))
    plan = make_plan(loaded.protocol)
    for w in plan_warnings(plan):
        click.echo(f"warning: {w}", err=True)
    click.echo(f"{loaded.path}: valid ({len(plan.segments)} segments, up to {plan.duration_s:g} s)")


def _human_size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{n} B"
        n /= 1000
    return f"{n} B"


@protocol.command()
@click.argument("file")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="Output MCAP file.")
@click.option("--seed", type=int, default=None, help="Seed (overrides the protocol's).")
@click.option("--json-summary", "json_summary", type=click.Path(dir_okay=False), default=None,
              help="Write the run summary as JSON to this file.")
@click.option("--dry-run", is_flag=True, help="Validate and describe the run without running it.")
@click.option("--quiet", is_flag=True, help="No progress bar.")
@click.option("--force", is_flag=True, help="Replace existing output files (-o, --json-summary).")
@click.option("--target", default="sim", show_default=True,
              help="Rig: sim (simulated), pil (the firmware in QEMU against the simulated plant; pil:uart over UART0), "
              "serial:PORT (a board running the firmware, e.g. serial:/dev/ttyACM0).")
@click.option("--live", is_flag=True, help="Serve the run live to Foxglove over a WebSocket "
              "(open layouts/artmouth.json in Foxglove).")
@click.option("--port", type=int, default=8765, show_default=True, help="--live: WebSocket port.")
@click.option("--host", default="127.0.0.1", show_default=True,
              help="--live: address to bind (loopback by default; 0.0.0.0 serves every interface).")
@click.option("--plant-variation", "plant_variation", type=int, default=None,
              help="Simulated rig: draw the plant around its declared parameters from the declared tolerances "
                   "with this seed (overrides the protocol's rig.plant_variation); the drawn values are logged.")
@click.option("--calibration", type=click.Path(dir_okay=False), default=None,
              help="Rig calibration file (artmouth identify all): the controller's V0, K(Pm) and tau/K come "
                   "from it (overrides the protocol's controller.calibration); without one, the nominal model.")
@click.option("--shipped", is_flag=True, help=SHIPPED_HELP)
@click.option("--realtime", is_flag=True, help="Pace the run at the rig's real speed (1 s of run per second).")
@click.option("--speed", type=float, default=None,
              help="Pace the run at this multiple of real time (e.g. 0.5, 4); implies pacing.")
@click.option("--wait-for-viewer", "wait_for_viewer", is_flag=True,
              help="--live: hold the start until a Foxglove client subscribes (valve in its fail-safe state).")
@click.option("--viewer-timeout", "viewer_timeout_s", type=float, default=None,
              help="--wait-for-viewer: give up after this many seconds without a subscriber (error, exit 2).")
def run(file, output, seed, json_summary, dry_run, quiet, force, live, port, host, target, plant_variation,
        calibration, shipped, realtime, speed, wait_for_viewer, viewer_timeout_s):
    """Run a protocol on the simulated rig, logging everything to MCAP.

    FILE is a path, or a bare protocol name: ./protocols/NAME.yaml when the current
    directory holds one (a clone's edited copy), else the shipped protocol (see
    `artmouth protocol list`; --shipped: always the shipped one). The run prints the
    file it used. SIGINT/SIGTERM at any moment end it with the valve in its fail-safe
    state and the file finished (exit 130/143); during start-up nothing is written.

    --realtime / --speed X pace a simulated run at (X times) the rig's speed;
    --live --wait-for-viewer holds the start until a Foxglove client subscribes.
    """
    from artmouth.engine.interrupts import STOP

    STOP.guard()  # first: a signal from here on is a flag, never an exception mid-clean-up
    from artmouth.commands.jit_notice import compile_notice
    from artmouth.engine.progress import ProgressBar, RunProgress
    from artmouth.protocol.loader import load_protocol
    from artmouth.protocol.plan import make_plan, plan_warnings
    from artmouth.runner import dry_run as describe
    from artmouth.runner import run_protocol, with_options

    loaded = with_options(load_protocol(protocol_file(file, shipped)), plant_variation=plant_variation,
                          calibration=calibration)
    _check_outputs(loaded, output, json_summary, force)
    plan = make_plan(loaded.protocol)
    pace = _pace(realtime, speed, plan)
    _check_viewer_options(live, wait_for_viewer, viewer_timeout_s)
    for w in plan_warnings(plan, safety=dry_run):  # a run gives the safety warnings itself, at its start
        click.echo(f"warning: {w}", err=True)
    if dry_run:
        d = describe(loaded, plan)
        click.echo(f"{d['file']}: {d['description'] or d['protocol']}")
        click.echo(f"  duration        {d['duration_s']:g} s" +
                   (f" (at least {d['min_duration_s']:g} s)" if d["min_duration_s"] != d["duration_s"] else ""))
        click.echo(f"  pressure range  {d['pressure_range_pa'][0]:g} .. {d['pressure_range_pa'][1]:g} Pa")
        if d["theta_range"]:
            click.echo(f"  theta range     {d['theta_range'][0]:.2f} .. {d['theta_range'][1]:.2f} "
                       f"(f1 {d['instrument'].get('f1_hz')} Hz, W {d['instrument'].get('W_m')} m)")
        click.echo(f"  controller      {d['controller']}")
        click.echo("  segments        " + ", ".join(f"{s['type']} {s['duration_s']:g} s" for s in d["segments"]))
        click.echo(f"  expected output ~{_human_size(d['expected_size_bytes'])}")
        if json_summary:
            _write_json(json_summary, d, force)
        return
    server = None
    if live:
        from artmouth.engine.live import SUBPROTOCOL, LiveServer

        server = LiveServer(host=host, port=port, pace=pace, wait_for_viewer=wait_for_viewer,
                            viewer_timeout_s=viewer_timeout_s)
        click.echo(f"live: {server.url} (Foxglove: open connection, Foxglove WebSocket; subprotocol "
                   f"{SUBPROTOCOL})", err=True)
        if wait_for_viewer:
            limit = f", at most {viewer_timeout_s:g} s" if viewer_timeout_s is not None else ""
            click.echo(f"live: waiting for a viewer to subscribe{limit} (valve in its fail-safe state; "
                       "Ctrl-C ends the run)", err=True)
    bar = None if quiet else ProgressBar(loaded.name)
    end = _run_end()
    subs = [RunProgress(bar)] if bar is not None else []
    if pace is not None:
        from artmouth.engine.pacing import Pacer

        subs.append(Pacer(pace))
    if server is not None:
        subs.append(server)
    subs.append(end)
    if not quiet:
        compile_notice(target, sys.stderr)
    try:
        result = run_protocol(loaded, output=output, seed=seed, force=force, target=target,
                              on_warning=lambda m: click.echo(f"warning: {m}", err=True),
                              subscribers=tuple(subs), plan=plan)
    except ArtmouthError as exc:
        if end.doc is not None and end.doc.end_s == 0.0:  # refused before its first block (no viewer in time)
            refused = ArtmouthError(f"{exc} ({output or 'the run file'} records it, status aborted)")
            refused.exit_code = exc.exit_code
            raise refused from None
        if end.doc is None or end.doc.status != "aborted":
            raise
        if bar is not None:
            bar.close()
            bar = None
        # the engine ended the run (valve in its fail-safe state, file finished) and re-raised: a run that
        # ended aborted, as its file says, not a bad input
        click.echo(f"aborted: {' '.join(str(exc).split())}")
        sys.exit(end.doc.exit_code)
    finally:
        if bar is not None:
            bar.close()
        if server is not None:
            server.close()
    click.echo(f"{result.status}: {result.duration_s:g} s simulated in {result.wall_s:.2f} s"
               + (f" ({result.reason})" if result.reason else ""))
    click.echo(f"  protocol: {_where(loaded.path)}")
    if not plan.controller.open_loop:
        click.echo(f"  {_model_line(plan)}")
    measured = None
    if plan.controller.open_loop:  # no target is tracked: "measured - target" would mean nothing
        lines, measured = _open_loop_lines(loaded, result)
        for line in lines:
            click.echo(f"  {line}")
    else:
        click.echo(f"  {'segment':<22}{'mean err':>10}{'rms err':>10}{'max |err|':>11}  (Pa, measured - target)")
        for s in result.segments:
            d = s.to_dict()
            extra = "" if s.settled is None else ("  settled" if s.settled else "  NOT settled")
            click.echo(f"  {f'{s.index}:{s.kind}':<22}{d['mean_error_pa']:>10.3f}{d['rms_error_pa']:>10.3f}"
                       f"{d['max_abs_error_pa']:>11.3f}{extra}")
    click.echo(f"output: {result.output} ({_human_size(result.size_bytes)})")
    if json_summary:
        _write_json(json_summary, _summary(result, loaded, measured), force, inputs=(loaded.path, result.output))
    if result.status != "interrupted" and STOP.set:
        click.echo(f"note: a signal arrived after the run's file was finished ({result.status}); "
                   f"exit code {result.exit_code} as the file says", err=True)
    if result.exit_code:
        sys.exit(result.exit_code)


def _pace(realtime: bool, speed: float | None, plan) -> float | None:
    """The run's pace (run s per wall s) from --realtime / --speed; None: unpaced."""
    from artmouth.engine.pacing import check_speed
    from artmouth.errors import ParameterError

    if realtime and speed is not None and speed != 1.0:
        raise ParameterError("--speed", speed, "1 with --realtime (--realtime is --speed 1), or --speed alone")
    if speed is None and not realtime:
        return None
    return check_speed(1.0 if speed is None else speed, plan.protocol.recording.block_ms,
                       plan.protocol.safety.watchdog_s)


def _check_viewer_options(live: bool, wait: bool, timeout_s: float | None) -> None:
    import math

    from artmouth.errors import ParameterError

    if wait and not live:
        raise ParameterError("--wait-for-viewer", True, "with --live (there is no viewer without it)")
    if timeout_s is not None:
        if not wait:
            raise ParameterError("--viewer-timeout", timeout_s, "with --wait-for-viewer")
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise ParameterError("--viewer-timeout", timeout_s, "a finite number of seconds > 0")


def _run_end():
    """A subscriber keeping the run's last document (``.doc``): how the engine ended the run, also when
    an error is re-raised after it."""
    from artmouth.engine.core import Stop, Subscriber

    class RunEnd(Subscriber):
        doc: Stop | None = None

        def stop(self, doc: Stop) -> None:
            self.doc = doc

    return RunEnd()


def _model_line(plan) -> str:
    """Where the controller's plant numbers came from, and the plant it ran on."""
    m = plan.model
    where = (f"calibration {m.path}" if getattr(m, "source", "") == "calibration"
             else "nominal model (declared rig parameters, no calibration)")
    plant = (f"plant drawn by variation seed {plan.variation.seed}" if plan.variation is not None
             else "plant = the declared parameters")
    return f"controller model: {where}; {plant}"


def _command_text(seg) -> str:
    if seg.type == "hold":
        return f"hold {seg.command_v:g} V {seg.duration_s:g} s"
    if seg.type == "ramp":
        return f"ramp {seg.from_v:g} -> {seg.to_v:g} V {seg.duration_s:g} s"
    return f"chirp {seg.bias_v:g} ± {seg.amplitude_v:g} V {seg.f0_hz:g}-{seg.f1_hz:g} Hz {seg.duration_s:g} s"


ERROR_KEYS = ("mean_error_pa", "rms_error_pa", "max_abs_error_pa")  #: a segment's tracking statistics


def _summary(result, loaded, measured: dict | None) -> dict:
    """The run summary (--json-summary): the protocol file used; an open-loop run's segments without tracking
    statistics (no target is tracked) and with what it measured instead (``open_loop``)."""
    d = {**result.to_dict(), "protocol_file": str(loaded.path)}
    if measured is not None:
        d["segments"] = [{k: v for k, v in seg.items() if k not in ERROR_KEYS} for seg in d["segments"]]
        d["open_loop"] = measured
    return d


def _open_loop_lines(loaded, result) -> tuple[list[str], dict]:
    """What an open-loop run did: the command profile, and the command and mouth-pressure
    ranges measured in its file over the trajectory (the closing log excluded); the lines and
    the same as a dict (``command_v`` and ``pm_measured_pa`` ranges, ``pm_mean_pa``; None: not recorded)."""
    from artmouth.errors import ArtmouthError
    from artmouth.io import open_run

    profile = ", ".join(_command_text(c) for c in loaded.protocol.command) or "the controller's feed-forward only"
    lines = [f"open loop (no feedback, no target tracked); command: {profile}"]
    want = ("command_v", "pm_measured_pa")
    lo, hi, total, n = {k: float("inf") for k in want}, {k: -float("inf") for k in want}, 0.0, 0
    try:
        run = open_run(result.output)
        names = [k for k in want if k in run.signals()]
        window, t0 = 30.0, 0.0  # windows: a long run is never held in memory whole
        while names and t0 < result.duration_s:
            t1 = min(t0 + window, result.duration_s)
            for _t, arrays, _rate in run.iter_blocks(start_s=t0, end_s=t1, signals=names):
                for k in names:
                    lo[k], hi[k] = min(lo[k], float(arrays[k].min())), max(hi[k], float(arrays[k].max()))
                if "pm_measured_pa" in arrays:
                    total += float(arrays["pm_measured_pa"].sum())
                    n += arrays["pm_measured_pa"].size
            t0 = t1
    except (ArtmouthError, OSError, ValueError) as e:
        return lines + [f"(ranges not read back from {result.output}: {e})"], {"profile": profile, "error": str(e)}
    measured: dict = {"profile": profile, "pm_mean_pa": total / n if n else None}
    for k, label, unit, fmt in (("command_v", "command sent  ", "V", ".3f"),
                                ("pm_measured_pa", "mouth pressure", "Pa", ".1f")):
        if lo[k] <= hi[k]:
            mean = f" measured, mean {total / n:.1f} Pa" if k == "pm_measured_pa" and n else ""
            lines.append(f"{label}  {lo[k]:{fmt}} .. {hi[k]:{fmt}} {unit}{mean}")
            measured[k] = [lo[k], hi[k]]
        else:
            lines.append(f"{label}  not recorded")
            measured[k] = None
    return lines, measured


def _check_outputs(loaded, output, json_summary, force: bool) -> None:
    """Refuse, before the run, outputs that name the protocol file, each other, or existing files."""
    from artmouth.outputs import check_output

    if output is not None:
        check_output(output, inputs=(loaded.path,), force=force, missing_parent_ok=True)  # the run creates it
    if json_summary is not None:
        check_output(json_summary, inputs=(loaded.path, output), force=force, what="--json-summary")


def _write_json(path: str, data: dict, force: bool, inputs=()) -> None:
    from artmouth.outputs import atomic_output

    with atomic_output(path, inputs=inputs, force=force, what="--json-summary") as tmp:
        tmp.write_text(json.dumps(data, indent=2, default=float) + "\n")
