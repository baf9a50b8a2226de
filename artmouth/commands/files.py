"""Click commands ``inspect``, ``export`` and ``recover``.

Registered by ``artmouth/cli.py`` with ``main.add_command(...)`` (see
:data:`COMMANDS`).  Every user error -- usage errors included -- is reported as
exactly one line ``error: ...`` on stderr with exit code 2, never a traceback.
"""

from __future__ import annotations

import json

import click

from artmouth.commands.oneline import OneLineCommand
from artmouth.io.export import FORMATS, WAV_FORMATS, export
from artmouth.io.gaps import gap_text
from artmouth.io.reader import open_run
from artmouth.io.recover import recover


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    raise AssertionError("unreachable: the loop returns at GB")


def _short(value, width: int = 100) -> str:
    text = json.dumps(value, ensure_ascii=False) if not isinstance(value, str) else value
    return text if len(text) <= width else text[: width - 1] + "…"


@click.command("inspect", cls=OneLineCommand)
@click.argument("run", metavar="RUN.mcap")
@click.option("--json", "as_json", is_flag=True, help="Print everything as one JSON object.")
def inspect_command(run: str, as_json: bool):
    """Show channels, message counts, sample rates, duration, metadata and run status.

    Every chunk is read and checked (decompression, CRC): a corrupt one is flagged.
    """
    r = open_run(run)
    d = r.describe()
    d["corrupt_chunks"] = bad = r.corrupt_chunks()
    if d["integrity"]:
        click.echo(f"warning: {r.path}: damaged summary section ({'; '.join(d['integrity'])}); its counts may be "
                   f"wrong: `artmouth recover {r.path} FIXED.mcap` rebuilds it from the data", err=True)
    if bad:
        where = "; ".join(f"corrupt chunk at offset {c['offset']} ({c['start_s']:.3f}-{c['end_s']:.3f} s: "
                          f"{c['error']})" for c in bad[:3]) + (f"; and {len(bad) - 3} more" if len(bad) > 3 else "")
        click.echo(f"warning: {r.path}: {where}; its data cannot be read: `artmouth recover {r.path} FIXED.mcap` "
                   "keeps the rest and marks the gap", err=True)
    if as_json:
        click.echo(json.dumps(d, indent=2, ensure_ascii=False))
        return
    status = d["status"]
    if d["run_end"] and d["run_end"].get("reason"):
        status += f" ({d['run_end']['reason']})"
    if d["run_end"] and d["run_end"].get("recovered") and d["status"] != "recovered":
        status += " [recovered]"
    if d["integrity"]:
        status += " [summary damaged]"
    if bad:
        status += f" [{len(bad)} corrupt chunk{'s' if len(bad) > 1 else ''}]"
    click.echo(f"file      {d['path']} ({_size(d['size_bytes'])})")
    click.echo(f"status    {status}")
    for g in d["gaps"][:10]:
        click.echo(f"gaps      {g['start_s']:.3f}-{g['end_s']:.3f} s ({g['duration_s']:.3f} s, "
                   f"{g['control_samples']} control samples; {g['cause']})")
    if len(d["gaps"]) > 10:
        click.echo(f"gaps      ... and {len(d['gaps']) - 10} more (--json lists them all)")
    click.echo(f"duration  {d['duration_s']:.3f} s")
    if d["start_time_utc"]:
        click.echo(f"start     {d['start_time_utc']}")
    click.echo("channels")
    rows = [("topic", "schema", "messages", "rate")]
    for c in d["channels"]:
        rate = f"{c['sample_rate_hz']:g} Hz" if c["sample_rate_hz"] else "-"
        rows.append((c["topic"], c["schema"], str(c["messages"]), rate))
    widths = [max(len(row[i]) for row in rows) for i in range(4)]
    for row in rows:
        cells = (v.ljust(w) if i < 2 else v.rjust(w) for i, (v, w) in enumerate(zip(row, widths, strict=False)))
        click.echo("  " + "  ".join(cells).rstrip())
    if d["attachments"]:
        click.echo("attachments  " + ", ".join(d["attachments"]))
    click.echo("metadata")
    for k, v in d["metadata"].items():
        click.echo(f"  {k}: {_short(v)}")
    if d["run_end"]:
        end = {k: v for k, v in d["run_end"].items() if k not in ("status", "reason")}
        click.echo("run_end   " + _short(end, 200))
    else:
        click.echo("run_end   none")


@click.command("export", cls=OneLineCommand)
@click.argument("run", metavar="RUN.mcap")
@click.option("--to", "to", required=True, type=click.Choice(FORMATS), help="Output format.")
@click.option("--signals", default=None,
              help="Comma-separated signal names (default: all control signals; WAV: p_acoustic_pa).")
@click.option("--start", "start_s", type=float, default=None, help="Window start (s since run start).")
@click.option("--end", "end_s", type=float, default=None, help="Window end (s since run start, exclusive).")
@click.option("-o", "--output", "out", required=True, help="Output file.")
@click.option("--wav-format", type=click.Choice(WAV_FORMATS), default="pcm16", show_default=True,
              help="pcm16: normalised 16-bit; float32: pressure in Pa, unscaled.")
@click.option("--force", is_flag=True, help="Replace an existing output file.")
def export_command(run, to, signals, start_s, end_s, out, wav_format, force):
    """Export a run (or a time window of it) to parquet, CSV or WAV."""
    res = export(run, to=to, signals=signals, start_s=start_s, end_s=end_s, out=out, wav_format=wav_format,
                 force=force)
    line = (f"wrote {res['output']} ({res['format']}, {res['rows']} rows of {','.join(res['signals'])} "
            f"at {res['rate_hz']:g} Hz, {_size(res['size_bytes'])})")
    if res.get("pa_full_scale"):
        line += f"; full scale = {res['pa_full_scale']:.4g} Pa"
    click.echo(line)
    if res["gaps"]:
        how = "filled with silence in the WAV" if to == "wav" else "t_s jumps there"
        click.echo(f"warning: {run}: the exported data have {gap_text(res['gaps'])}: {how}", err=True)


@click.command("recover", cls=OneLineCommand)
@click.argument("broken", metavar="BROKEN.mcap")
@click.argument("fixed", metavar="FIXED.mcap")
@click.option("--force", is_flag=True, help="Replace an existing FIXED.mcap.")
def recover_command(broken, fixed, force):
    """Rewrite the readable part of an unfinished run file (e.g. RUN.mcap.partial) as a normal file."""
    res = recover(broken, fixed, force=force)
    msgs = ", ".join(f"{t} {n}" for t, n in res["messages"].items()) or "no messages"
    how = "file was complete" if res["complete"] else (
        f"cut at byte {res['truncated_at']}" if res["truncated_at"] is not None else "no footer"
    )
    gaps = f", {gap_text(res['gaps'])}" if res["gaps"] else ""
    click.echo(
        f"recovered {res['chunks']} chunks ({res['chunks_corrupt']} corrupt skipped; {how}): {msgs}; "
        f"status {res['status']}{gaps} -> {res['fixed']} ({_size(res['size_bytes'])})"
    )
    if res["gaps"]:
        click.echo(f"warning: {broken}: the recovered data have {gap_text(res['gaps'])}; each is a data_gap "
                   f"event in {res['fixed']}", err=True)


#: The commands to register on the main group.
COMMANDS = (inspect_command, export_command, recover_command)
