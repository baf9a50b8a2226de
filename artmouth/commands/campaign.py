"""``artmouth campaign``: parameter sweeps of protocols on Dask (list, validate, run, report)."""

from __future__ import annotations

import sys

import click

from artmouth.commands.oneline import OneLineGroup


@click.group(cls=OneLineGroup)
def campaign() -> None:
    """Campaigns (YAML): sweeps of protocol fields run on Dask, their tidy table and report."""


@campaign.command("list")
def list_campaigns() -> None:
    """Show the shipped campaigns with their one-line descriptions."""
    from artmouth.campaign.points import shipped_campaigns

    for name, desc in shipped_campaigns():
        click.echo(f"{name:<22} {desc}")


@campaign.command()
@click.argument("file")
def validate(file: str) -> None:
    """Check a campaign file and every one of its points without running them."""
    from artmouth.campaign.points import load_campaign

    loaded = load_campaign(file)
    for w in loaded.warnings:
        click.echo(f"warning: {w}", err=True)
    total = sum(p.duration_s for p in loaded.points)
    click.echo(f"{loaded.path}: valid ({len(loaded.points)} points over {', '.join(loaded.campaign.axis_paths())}; "
               f"up to {total:g} s simulated in all)")


def _default_dir(name: str) -> str:
    return f"runs/campaign_{name}"


@campaign.command()
@click.argument("file")
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False), default=None,
              help="Output directory (default runs/campaign_NAME); a rerun into it resumes.")
@click.option("--workers", type=click.IntRange(1, 256), default=None,
              help="Worker processes of the local cluster (default: one per core).")
@click.option("--scheduler", default=None, help="Address of an existing Dask scheduler (tcp://HOST:8786), "
              "used unchanged; the workers must see the output directory.")
@click.option("--dashboard", default=None, metavar="HOST:PORT",
              help="Open the local cluster's Dask dashboard there (default: none; 127.0.0.1:8787 keeps it local).")
@click.option("--force", is_flag=True, help="Run into a directory that holds another campaign (its files stay).")
@click.option("--break-lock", is_flag=True,
              help="Take the directory's lock from another run (one on another host that is gone).")
@click.option("--quiet", is_flag=True, help="No progress line.")
def run(file, out_dir, workers, scheduler, dashboard, force, break_lock, quiet):
    """Run every point of a campaign on Dask and write its tidy table (results.parquet).

    FILE is a path or the name of a shipped campaign (`artmouth campaign list`). Points
    already done in the output directory are skipped, damaged or failed ones redone, and
    those whose input files (geometry, fingering, rig, calibration) or artmouth version
    changed are run again. One run at a time per directory. Ctrl-C cancels the pending
    points; the finished ones stay. Exit code: 0 when every point is done, 10 + the
    number of failed points (at most 110) when some failed, 2 for bad input (or a
    directory another run holds), 130/143 when interrupted.
    """
    from artmouth.engine.interrupts import STOP, exit_code

    STOP.guard()  # a signal is a flag from here on: the loop cancels the pending points and writes the table
    from pathlib import Path

    from artmouth.campaign.driver import run_campaign
    from artmouth.campaign.points import load_campaign
    from artmouth.errors import ParameterError

    if workers is not None and scheduler is not None:
        raise ParameterError("--workers", workers, "no --workers with --scheduler (the cluster has its own)")
    loaded = load_campaign(file)
    for w in loaded.warnings:
        click.echo(f"warning: {w}", err=True)
    out = Path(out_dir or _default_dir(loaded.name))
    bar = _Progress(loaded.name, quiet)

    def started(pending, n_workers, dashboard):
        click.echo(f"campaign {loaded.name}: {pending} of {len(loaded.points)} points to run on {n_workers} "
                   f"worker(s)" + (f"; dashboard {dashboard}" if dashboard else ""), err=True)

    summary = run_campaign(loaded, out, workers=workers, scheduler=scheduler, stop=STOP, force=force,
                           break_lock=break_lock, dashboard=dashboard, on_start=started, on_point=bar,
                           on_warning=lambda line: click.echo(f"warning: {line}", err=True))
    bar.close()
    for index, reason in summary.failures:
        click.echo(f"failed: point {index}: {reason}", err=True)
    if summary.status == "interrupted":
        click.echo(f"interrupted: {summary.total - summary.remaining} of {summary.total} points done and kept in "
                   f"{out}; {summary.remaining} remain (rerun the same command to do them)", err=True)
        sys.exit(exit_code(STOP.signum or 2))
    line = (f"{summary.total} points: {summary.skipped} already done, {summary.done} run, {summary.failed} failed "
            f"in {summary.wall_s:.1f} s")
    if summary.task_wall_s:
        line += f" (cluster {summary.cluster_s:.1f} s; overhead {summary.overhead_per_point_s:.2f} s per point)"
    click.echo(line)
    click.echo(f"table: {out / 'results.parquet'}")
    if summary.failed:
        sys.exit(FAILED_EXIT_BASE + min(summary.failed, 100))


#: exit code of a campaign with failed points: this + their number (clear of 2, bad input, and 3, an aborted run)
FAILED_EXIT_BASE = 10


class _Progress:
    """One line over points: finished / pending, failures counted (every point on a non-terminal)."""

    def __init__(self, label: str, quiet: bool):
        self.label, self.quiet, self.failed = label, quiet, 0
        self.tty = sys.stderr.isatty()

    def __call__(self, record: dict, finished: int, total: int) -> None:
        if record["status"] != "done":
            self.failed += 1
        if self.quiet:
            return
        width = 30
        filled = int(round(width * finished / total))
        text = (f"{self.label} [{'#' * filled}{'-' * (width - filled)}] {finished}/{total} points, "
                f"{self.failed} failed")
        click.echo(("\r" + text) if self.tty else text, err=True, nl=not self.tty)

    def close(self) -> None:
        if self.tty and not self.quiet:
            click.echo("", err=True)


@campaign.command()
@click.argument("directory", type=click.Path(file_okay=False))
@click.option("-o", "--output", default="report.html", show_default=True, type=click.Path(dir_okay=False),
              help="HTML report; beside it the table of all points (same name, .csv and .parquet), the "
              "summary (NAME_summary.csv) and the figures (NAME_*.png).")
@click.option("--force", is_flag=True, help="Replace existing output files.")
def report(directory, output, force):
    """One page: the summary table (seed scatter against the stated uncertainty), the maps that matter, the
    table of all points beside it (CSV, Parquet). A directory with no finished point is an error."""
    from pathlib import Path

    from artmouth.campaign import store
    from artmouth.campaign.report import write_report

    stale = store.stale_inputs(store.read_manifest(Path(directory)))
    if stale:
        shown = "; ".join(f"point {i}: {why}" for i, why in stale[:3]) + ("; ..." if len(stale) > 3 else "")
        click.echo(f"warning: {len(stale)} point(s) are stale, their inputs changed since the run ({shown}): "
                   f"`artmouth campaign run` into {directory} reruns them", err=True)
    html_path, csv_path, others = write_report(directory, output, force=force)
    click.echo(f"report: {html_path}")
    click.echo(f"table: {csv_path}")
    for f in others:
        click.echo(f"{'figure' if f.suffix == '.png' else 'table'}: {f}")


@campaign.command()
@click.argument("directory", type=click.Path(file_okay=False))
def repair(directory):
    """Rebuild a missing or damaged campaign.json from the point files (an intact one is left alone)."""
    from pathlib import Path

    from artmouth.campaign import store
    from artmouth.campaign.lock import acquire
    from artmouth.errors import ArtmouthError

    if not Path(directory).is_dir():
        raise ArtmouthError(f"{directory}: no such campaign directory")
    with acquire(Path(directory)):
        n, name = store.repair(Path(directory))
    if n == 0:
        click.echo(f"{directory}: {store.MANIFEST} is intact: nothing to repair")
    else:
        click.echo(f"{directory}: {store.MANIFEST} rebuilt from {n} point file(s) of campaign {name!r} "
                   "(points never run are listed again by the next run)")

