"""``artmouth report compare|transition|spectrogram`` and ``artmouth reproduce``.

The click objects ``report`` (group) and ``reproduce`` (command) are registered by
artmouth/cli.py. Used alone too, every user error prints one line ``error: ...`` on
stderr and exits with code 2.
"""

from __future__ import annotations

from pathlib import Path

import click

from artmouth.commands.oneline import OneLineCommand, OneLineGroup

_RUN = click.Path(dir_okay=False, path_type=Path)


@click.group("report", cls=OneLineGroup)
def report() -> None:
    """Figures and comparison reports from MCAP runs (paper section V)."""


_FORCE = click.option("--force", is_flag=True, help="Replace existing output files.")


def _check_outputs(*paths: Path | None, inputs=(), force: bool = False) -> None:
    """Refuse, before any work, outputs that are inputs, exist (without --force) or cannot be written."""
    from artmouth.outputs import check_output

    named = [p for p in paths if p is not None]
    for k, p in enumerate(named):
        check_output(p, inputs=tuple(inputs) + tuple(named[:k]), force=force)


@report.command("compare")
@click.argument("runs", nargs=-1, required=True, type=_RUN)
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), required=True,
              help="HTML report to write (self-contained, figures embedded).")
@click.option("--pdf", "pdf_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Also write the report as a PDF.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Also write the comparison numbers as JSON.")
@click.option("--allow-mixed", is_flag=True, help="Compare runs of different fingerings.")
@click.option("--title", default="artmouth comparison report", show_default=True, help="Report title.")
@_FORCE
def compare_command(runs, output, pdf_path, json_path, allow_mixed, title, force):
    """Compare RUNS (.mcap; the first is the reference): transition diagrams, thresholds
    and hysteresis widths with differences and uncertainties, whistle tones,
    spectrograms, regulation quality and metadata."""
    import json

    from artmouth.errors import InputFileError
    from artmouth.report.compare import compare
    from artmouth.report.html import write_html
    from artmouth.report.loaded_run import load_runs, precheck

    if output.suffix.lower() not in (".html", ".htm"):
        raise InputFileError(f"{output}: the report must be an .html file (use --pdf for a PDF)")
    from artmouth.outputs import atomic_output

    _check_outputs(output, pdf_path, json_path, inputs=runs, force=force)
    precheck(runs, allow_mixed)  # before the analysis: metadata and channel counts only
    loaded = load_runs(list(runs))
    cmp = compare(loaded, allow_mixed=allow_mixed)
    with atomic_output(output, inputs=runs, force=force) as tmp:
        write_html(cmp, tmp, title=title)
    click.echo(_summary(cmp))
    click.echo(f"wrote {output}")
    if pdf_path is not None:
        from artmouth.report.pdf import write_pdf

        with atomic_output(pdf_path, inputs=runs, force=force, what="--pdf") as tmp:
            write_pdf(cmp, tmp)
        click.echo(f"wrote {pdf_path}")
    if json_path is not None:
        with atomic_output(json_path, inputs=runs, force=force, what="--json") as tmp:
            tmp.write_text(json.dumps(cmp.to_dict(), indent=2) + "\n")
        click.echo(f"wrote {json_path}")


def _summary(cmp) -> str:
    lines = []
    for s in cmp.runs:
        d = s.run.describe()
        lines.append(f"{s.label}: {d['fingering']} {d['geometry']}, {d['controller']}, seed {d['seed']}; "
                     f"tracking rms {s.run.regulation.rms_error_pa:.2f} Pa")
        for p in s.pairs:
            parts = []
            for t in (p.up, p.down):
                if t is not None:
                    full = "" if t.combined_uncertainty is None else f", ± {t.combined_uncertainty:.3f} all terms"
                    parts.append(f"{t.direction} θ {t.theta:.3f} ± {t.theta_uncertainty:.3f} stat.{full} "
                                 f"({t.pressure_pa:.1f} ± {t.pressure_uncertainty_pa:.1f} Pa)")
            if p.width is not None:
                full = "" if p.width_budget is None else f", ± {p.width_budget['combined_uncertainty']:.3f} all terms"
                parts.append(f"width {p.width:.3f} ± {p.width_uncertainty:.3f} stat.{full}")
            lines.append(f"  {p.key}{' *' if p is s.regime_change else ''}: " + "; ".join(parts))
    from artmouth.report.compare import budget_rows

    for r in budget_rows(cmp):
        lines.append(f"budget {r[0]} {r[1]} {r[2]} = {r[3]}: statistical {r[4]}, W {r[5]}, air density {r[6]}, "
                     f"sensor {r[7]}, ramp-rate bias {r[8]}; combined {r[9]}")
    for d in cmp.regime_change_differences():
        if d.quantity in ("theta_up", "theta_down", "width"):
            lines.append(f"{d.run} - {d.reference} {d.pair} {d.quantity}: {d.difference:+.3f} ± "
                         f"{d.uncertainty:.3f} ({d.sigma:.1f} u)")
    for w in cmp.warnings:
        lines.append(f"warning: {w}")
    lines.append("(regimes: 0 silent, n oscillating on pipe mode n; * marks each run's main regime change; "
                 "(x u) is the difference in units of its statistical standard uncertainty; 'all terms': the "
                 "threshold's full uncertainty budget, k = 1)")
    return "\n".join(lines)


def _figure_command(kind: str):
    def command(run, output, force):
        from artmouth.outputs import atomic_output
        from artmouth.report.figures import figure_format, save_figure, single_figure
        from artmouth.report.loaded_run import load_run

        figure_format(output)
        _check_outputs(output, inputs=(run,), force=force)
        fig = single_figure(kind, load_run(run))
        with atomic_output(output, inputs=(run,), force=force, keep_suffix=True) as tmp:
            save_figure(fig, tmp)
        click.echo(f"wrote {output}")

    return command


_TRANSITION_HELP = "Transition diagram (figs. 18-19) of RUN (.mcap), written to the -o file (.png, .pdf or .svg)."
_SPECTROGRAM_HELP = ("Spectrogram of the acoustic pressure (fig. 20) of RUN (.mcap), "
                     "written to the -o file (.png, .pdf or .svg).")
for _kind, _help in (("transition", _TRANSITION_HELP), ("spectrogram", _SPECTROGRAM_HELP)):
    report.command(_kind, help=_help)(
        click.argument("run", type=_RUN)(
            click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), required=True,
                         help="Figure file (.png, .pdf or .svg).")(_FORCE(_figure_command(_kind)))))


@click.command("reproduce", cls=OneLineCommand)
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("reproduce"), show_default=True, help="Directory for the figures and the table.")
@click.option("--keep-runs", is_flag=True, help="Keep the protocol runs (MCAP, ~70 MB each) in DIR/runs.")
@click.option("--strict", is_flag=True, help="Exit with code 1 also when a row is pending (a part that cannot "
              "be imported).")
@click.option("--json", "as_json", is_flag=True, help="Print claims.json's object (rows with their kind, the "
              "fitted parameters, counts) on stdout instead of the table.")
@click.option("--force", is_flag=True, help="Write into DIR even if it already holds files (they are replaced).")
@click.option("--bore-samples", type=click.IntRange(min=0), default=None,
              help="Bore samples for the straight head's bore uncertainty (default: all the shipped ones; 0: not "
              "computed, the rows say so). Each costs one continuation (~6-10 s).")
def reproduce(out_dir, keep_runs, strict, as_json, force, bore_samples):
    """Run the paper's experiments on the simulated rig; write every figure and the
    table of the paper's claims (markdown, JSON, HTML) to DIR.

    Each row is an identity (true for any rig), fitted (a model parameter was tuned
    to it) or predicted. Exit code 1 when any row fails or errs, whatever its kind.
    """
    import json

    from artmouth.outputs import check_directory_output
    from artmouth.report.reproduce import parameter_line, summary_line, text_table
    from artmouth.report.reproduce import reproduce as run_all

    check_directory_output(out_dir, force=force)
    res = run_all(out_dir, keep_runs=keep_runs, force=force, log=lambda m: click.echo(m, err=True),
                  bore_samples=bore_samples)
    status = res.exit_status(strict)
    if as_json:
        click.echo(json.dumps(res.to_dict(out_dir)))
    else:
        click.echo(text_table(res.rows))
        click.echo(f"{summary_line(res)} in {res.wall_s:.0f} s")
        click.echo(parameter_line(res))
        click.echo(f"wrote {out_dir}/claims.md, claims.json, claims.html and {len(res.figures)} figures")
    if status:
        raise click.exceptions.Exit(status)
