"""``artmouth report compare|transition|spectrogram`` and ``artmouth reproduce``.

The click objects ``report`` (group) and ``reproduce`` (command) are registered by
artmouth/cli.py. Used alone too, every user error prints one line ``error: ...`` on
stderr and exits with code 2.
"""

from __future__ import annotations

from pathlib import Path

import click

from artmouth.clitools import OneLineCommand, OneLineGroup



_RUN = click.Path(dir_okay=False, path_type=Path)


@click.group("report", cls=OneLineGroup)
def report() -> None:
    """Figures and comparison reports from MCAP runs (paper section V)."""


def _check_outputs(*paths: Path | None) -> None:
    from .figures import check_writable

    for p in paths:
        if p is not None:
            check_writable(p)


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
def compare_command(runs, output, pdf_path, json_path, allow_mixed, title):
    """Compare RUNS (.mcap; the first is the reference): transition diagrams, thresholds
    and hysteresis widths with differences and uncertainties, whistle tones,
    spectrograms, regulation quality and metadata."""
    import json

    from .compare import compare
    from .html import write_html
    from .runs import load_runs, precheck

    from artmouth.errors import InputFileError

    if output.suffix.lower() not in (".html", ".htm"):
        raise InputFileError(f"{output}: the report must be an .html file (use --pdf for a PDF)")
    _check_outputs(output, pdf_path, json_path)
    precheck(runs, allow_mixed)  # before the analysis: metadata and channel counts only
    loaded = load_runs(list(runs))
    cmp = compare(loaded, allow_mixed=allow_mixed)
    write_html(cmp, output, title=title)
    click.echo(_summary(cmp))
    click.echo(f"wrote {output}")
    if pdf_path is not None:
        from .pdf import write_pdf

        write_pdf(cmp, pdf_path)
        click.echo(f"wrote {pdf_path}")
    if json_path is not None:
        try:
            json_path.write_text(json.dumps(cmp.to_dict(), indent=2) + "\n")
        except OSError as e:
            raise InputFileError(f"cannot write {json_path}: {e.strerror or e}") from None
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
                    parts.append(f"{t.direction} θ {t.theta:.3f} ± {t.theta_uncertainty:.3f} "
                                 f"({t.pressure_pa:.1f} ± {t.pressure_uncertainty_pa:.1f} Pa)")
            if p.width is not None:
                parts.append(f"width {p.width:.3f} ± {p.width_uncertainty:.3f}")
            lines.append(f"  {p.key}{' *' if p is s.regime_change else ''}: " + "; ".join(parts))
    for d in cmp.regime_change_differences():
        if d.quantity in ("theta_up", "theta_down", "width"):
            lines.append(f"{d.run} - {d.reference} {d.pair} {d.quantity}: {d.difference:+.3f} ± "
                         f"{d.uncertainty:.3f} ({d.sigma:.1f} u)")
    for w in cmp.warnings:
        lines.append(f"warning: {w}")
    return "\n".join(lines)


def _figure_command(kind: str):
    def command(run, output):
        from .figures import check_writable, figure_format, save_figure, single_figure
        from .runs import load_run

        figure_format(output)
        check_writable(output)
        fig = single_figure(kind, load_run(run))
        save_figure(fig, output)
        click.echo(f"wrote {output}")

    return command


_TRANSITION_HELP = "Transition diagram (figs. 18-19) of RUN (.mcap) to FIG (.png, .pdf or .svg)."
_SPECTROGRAM_HELP = "Spectrogram of the acoustic pressure (fig. 20) of RUN (.mcap) to FIG (.png, .pdf or .svg)."
for _kind, _help in (("transition", _TRANSITION_HELP), ("spectrogram", _SPECTROGRAM_HELP)):
    report.command(_kind, help=_help)(
        click.argument("run", type=_RUN)(
            click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path), required=True,
                         help="Figure file (.png, .pdf or .svg).")(_figure_command(_kind))))


@click.command("reproduce", cls=OneLineCommand)
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("reproduce"), show_default=True, help="Directory for the figures and the table.")
@click.option("--keep-runs", is_flag=True, help="Keep the protocol runs (MCAP, ~70 MB each) in DIR/runs.")
@click.option("--strict", is_flag=True, help="Exit with code 1 also when a row is pending (a part that cannot "
              "be imported).")
@click.option("--json", "as_json", is_flag=True, help="Print claims.json's object (rows with their kind, the "
              "fitted parameters, counts) on stdout instead of the table.")
def reproduce(out_dir, keep_runs, strict, as_json):
    """Run the paper's experiments on the simulated rig; write every figure and the
    table of the paper's claims (markdown, JSON, HTML) to DIR.

    Each row is an identity (true for any rig), fitted (a model parameter was tuned
    to it) or predicted. Exit code 1 when any row fails or errs, whatever its kind.
    """
    import json

    from .reproduce import reproduce as run_all
    from .reproduce import summary_line, text_table

    res = run_all(out_dir, keep_runs=keep_runs, log=lambda m: click.echo(m, err=True))
    status = res.exit_status(strict)
    if as_json:
        click.echo(json.dumps(res.to_dict(out_dir)))
    else:
        click.echo(text_table(res.rows))
        click.echo(f"{summary_line(res)} in {res.wall_s:.0f} s")
        click.echo(f"wrote {out_dir}/claims.md, claims.json, claims.html and {len(res.figures)} figures")
    if status:
        raise click.exceptions.Exit(status)
