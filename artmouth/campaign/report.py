"""``artmouth campaign report``: one page that reads at a glance, and the table of all points beside it.

Self-contained HTML in the compare report's style (:mod:`artmouth.report.html`), in this order:

1. the summary table (:mod:`.summary`): per group (a combination of the axes other than
   ``seed``), each quantity's mean over the seeds with the uncertainty one point states, and
   the seed scatter (standard deviation over the seeds), flagged where the scatter exceeds
   the stated uncertainty;
2. the few maps that matter (:mod:`.figures`): the thresholds and widths of every regime
   change per group, and the headline quantities against the main axis (the one with the
   most values), one series per value of the next axis; seeds are error bars;
3. the extrapolation to ramp rate 0 when the campaign asks for it (tables and figure), with
   the paper's ramp (``reference_duration_s``) marked;
4. the failed points with their reasons.

Beside the page: the table of all points (one row per point) as CSV and Parquet, the summary
table as CSV, and every figure as PNG (no wider than 1600 px).
"""

from __future__ import annotations

import datetime as _dt
import html as _html
import math
from collections.abc import Sequence
from pathlib import Path

from matplotlib.figure import Figure

import artmouth
from artmouth.errors import ArtmouthError, OutputFileError
from artmouth.report.figures import png_base64
from artmouth.report.html import CSS, _e, _num, _pm, _table

from . import store
from .extrapolate import MODELS, RateFit, extrapolate_table, measured_shift, span_of
from .figures import DPI, axis_figure, extrapolation_figure, pair_order, thresholds_figure
from .labels import axis_label, entry_label, ordered, quantity_label, split_quantity, value_text
from .summary import (
    Cell,
    Spread,
    group_axes,
    points_table,
    population_axis,
    population_spread,
    seed_summary,
    summary_frame,
)

#: quantities drawn first, in this order (the rest follow alphabetically)
ORDER = ("theta_up", "theta_down", "width", "pressure_up_pa", "pressure_down_pa", "whistle", "rms_error_pa")
#: quantities of the summary table (all are in its CSV)
SUMMARY = ("theta_up", "theta_down", "width", "whistle_tones", "whistle_theta_min", "whistle_level_db",
           "rms_error_pa", "max_abs_error_pa", "true_rms_error_pa")
#: quantities drawn against the main axis: the main regime change's, then the regulation's
HEADLINE = ("theta_up", "theta_down", "width", "whistle_tones", "rms_error_pa", "max_abs_error_pa")
#: groups up to this many are the summary's columns (quantities its rows); more groups are its rows
WIDE_GROUPS = 4
#: decimals by unit
DIGITS = {"": 3, "Pa": 2, "dB re main": 1, "count": 1}

CAMPAIGN_CSS = """
td.flag { background: #f8d7da; font-weight: 600; } td.scatter { color: #333; }
td.na { color: #888; } td.failed { color: #a00; }
table#summary td { white-space: nowrap; } table#summary th { vertical-align: bottom; }
"""


def _sort_key(q: str):
    base, key = split_quantity(q)
    rank = next((k for k, o in enumerate(ORDER) if base.startswith(o)), len(ORDER))
    nums = [int(s) for s in key.split("<->") if s.isdigit()]
    return (rank, key != "1<->2", max(nums, default=0), min(nums, default=0), q)  # the first regime change first


def main_pair(quantities) -> str | None:
    """The regime change the maps show: ``1<->2`` when present, else the one most points have."""
    keys = [split_quantity(q)[1] for q in quantities if split_quantity(q)[0] in ("theta_up", "theta_down")]
    if not keys:
        return None
    return "1<->2" if "1<->2" in keys else max(pair_order(keys), key=keys.count)


def reference_marks(manifest: dict) -> dict:
    """Axis path -> (value, label) of the paper's reference condition: the extrapolation's reference
    duration on the varied segment's legs (ramp_G4's 60 s legs)."""
    spec = manifest.get("extrapolate") or {}
    ref = spec.get("reference_duration_s")
    if not ref:
        return {}
    seg = spec.get("segment")
    label = f"paper: {ref:g} s leg"
    return {f"trajectory[{seg}].{k}": (float(ref), label) for k in ("up_s", "down_s", "duration_s")}


# --- the summary table ---------------------------------------------------------------------------------------

def _digits(unit: str) -> int:
    return DIGITS.get(unit, 3)


def _value_cell(c: Cell | None) -> str:
    if c is None or c.n == 0:
        return '<td class="na">&ndash;</td>'
    text = _pm(c.mean, c.stated, _digits(c.unit)) + ("" if c.n == c.of else f" ({c.n}/{c.of} seeds)")
    return f"<td>{text}</td>"


def _scatter_cell(c: Cell | None) -> str:
    if c is None or c.n == 0:
        return '<td class="na">&ndash;</td>'
    if not math.isfinite(c.scatter):
        return f'<td class="na" data-scatter="nan">not estimated ({c.n} seed)</td>'
    d = _digits(c.unit)
    attrs = f'data-scatter="{c.scatter:.6g}" data-stated="{c.stated:.6g}"'
    if c.flag:
        ratio = "&infin;" if math.isinf(c.ratio) else f"{c.ratio:.1f}"
        return (f'<td class="scatter flag" {attrs} title="the seed scatter exceeds the stated uncertainty">'
                f"{c.scatter:.{d}f} &#9650; &times;{ratio}</td>")
    return f'<td class="scatter" {attrs}>{c.scatter:.{d}f}</td>'


def summary_html(cells: list[Cell], axes: list[str], entries: list[list[str]],
                 failed_groups: Sequence[tuple] = ()) -> tuple[str, list[Cell]]:
    """The summary table: groups as column pairs (value &plusmn; stated, seed scatter) when there are at
    most :data:`WIDE_GROUPS`, else groups as rows and the headline quantities as column pairs (with two group
    axes, one of few values: the other's values as rows, a column pair per quantity and value of the first,
    when that makes at most 12 columns);
    no scatter column when no group has two seeds; ``failed_groups``: groups whose every point failed, shown
    as such. Returns the table and the cells it shows."""
    groups = _groups(cells, axes, failed_groups)
    lost = set(failed_groups) - {c.group for c in cells}
    gaxes = group_axes(axes)
    by = {(c.group, c.quantity): c for c in cells}
    shown = sorted({c.quantity for c in cells if split_quantity(c.quantity)[0] in SUMMARY}, key=_sort_key)
    group_head = ", ".join(entry_label(e) for e in entries if e[0] in gaxes) or "all points"
    seeds = any(c.n > 1 for c in cells)
    sub = "<th>mean &plusmn; stated</th><th>seed scatter</th>" if seeds else "<th>value &plusmn; stated</th>"
    span = ' colspan="2"' if seeds else ""

    def gname(g: tuple) -> str:
        return _e(", ".join(value_text(v) for v in g)) or "all points"

    def pair(g: tuple, q: str) -> str:
        if g in lost:
            return '<td class="na failed">failed</td>' + ('<td class="na failed">failed</td>' if seeds else "")
        c = by.get((g, q))
        return _value_cell(c) + (_scatter_cell(c) if seeds else "")

    if len(groups) <= WIDE_GROUPS:
        head = ('<tr><th class="text" rowspan="2">quantity</th>'
                + "".join(f"<th{span}>{gname(g)}</th>" for g in groups) + "</tr><tr>" + sub * len(groups) + "</tr>")
        body = ["<tr>" + f'<td class="text">{_e(quantity_label(q))}</td>' + "".join(pair(g, q) for g in groups)
                + "</tr>" for q in shown]
    else:
        key = main_pair(shown)
        shown = [q for q in shown if split_quantity(q)[1] in ("", key, "up", "down")
                 and split_quantity(q)[0] in HEADLINE]
        small = _column_axis(groups, len(gaxes))
        if small is not None and len(shown) * len(ordered([g[small] for g in groups])) * (2 if seeds else 1) > 12:
            small = None  # too wide as blocks: a row per group
        if small is None:
            head = (f'<tr><th class="text" rowspan="2">{_e(group_head)}</th>'
                    + "".join(f"<th{span}>{_e(quantity_label(q))}</th>" for q in shown) + "</tr><tr>"
                    + sub * len(shown) + "</tr>")
            body = ["<tr>" + f'<td class="text">{gname(g)}</td>' + "".join(pair(g, q) for q in shown) + "</tr>"
                    for g in groups]
        else:  # two group axes, one with few values: its values as column blocks under each quantity
            big = 1 - small
            rows_v, cols_v = ordered([g[big] for g in groups]), ordered([g[small] for g in groups])

            def at(rv, cv) -> tuple:
                return (rv, cv) if big == 0 else (cv, rv)

            width = len(cols_v) * (2 if seeds else 1)
            head = (f'<tr><th class="text" rowspan="3">{_e(entry_label(entries_of(entries, gaxes[big])))}</th>'
                    + "".join(f'<th colspan="{width}">{_e(quantity_label(q))}</th>' for q in shown) + "</tr><tr>"
                    + "".join(f"<th{span}>{_e(value_text(cv))}</th>" for _ in shown for cv in cols_v)
                    + "</tr><tr>" + sub * (len(shown) * len(cols_v)) + "</tr>")
            body = ["<tr>" + f'<td class="text">{_e(value_text(rv))}</td>'
                    + "".join(pair(at(rv, cv), q) for q in shown for cv in cols_v) + "</tr>" for rv in rows_v]
    table = f'<table id="summary"><thead>{head}</thead><tbody>{"".join(body)}</tbody></table>'
    return table, [c for c in cells if c.quantity in shown]


def _column_axis(groups: list[tuple], n_axes: int) -> int | None:
    """Of two group axes, the one whose few values (at most :data:`WIDE_GROUPS`) become column blocks of
    the summary (the other's values its rows); None otherwise."""
    if n_axes != 2:
        return None
    counts = [len(ordered([g[k] for g in groups])) for k in (0, 1)]
    small = counts.index(min(counts))
    return small if counts[small] <= WIDE_GROUPS and counts[1 - small] > 1 else None


def entries_of(entries: list[list[str]], path: str) -> list[str]:
    """The axis entry whose first path is ``path``."""
    return next(e for e in entries if e[0] == path)


def population_html(spreads: list[Spread], over_entry: list[str], by_axes: list[str]) -> str:
    """The spread of the headline quantities over a population axis (drawn plants), per value of the other
    group axes."""
    head = ['<th class="text">' + _e(", ".join(axis_label(a) for a in by_axes) or "all points") + "</th>",
            '<th class="text">quantity</th>', "<th>members</th>", "<th>mean</th>", "<th>sd</th>", "<th>min</th>",
            "<th>median</th>", "<th>max</th>"]
    body = []
    for sp in spreads:
        d = _digits(sp.unit)
        members = f"{sp.done}" + (f" (+{sp.failed} failed)" if sp.failed else "")
        cells = [_e(", ".join(value_text(v) for v in sp.by)) or "all points", _e(quantity_label(sp.quantity)),
                 members] + [_num(x, d) for x in (sp.mean, sp.sd, sp.minimum, sp.median, sp.maximum)]
        body.append("<tr>" + "".join(f'<td class="text">{c}</td>' if i < 2 else f"<td>{c}</td>"
                                     for i, c in enumerate(cells)) + "</tr>")
    return (f'<table id="population"><thead><tr>{"".join(head)}</tr></thead><tbody>{"".join(body)}</tbody>'
            f"</table><p>Over the {_e(entry_label(over_entry))} values: each member's mean over its seeds, "
            "then their mean, standard deviation, minimum, median and maximum; failed members are "
            "counted, not averaged.</p>")


def _groups(cells: list[Cell], axes: list[str], extra: Sequence[tuple] = ()) -> list[tuple]:
    """The groups of the cells (and ``extra``) in axis order (numbers as numbers, names as the campaign
    lists them)."""
    gaxes = group_axes(axes)
    seen = list(dict.fromkeys([c.group for c in cells] + list(extra)))
    orders = [ordered([g[k] for g in seen]) for k in range(len(gaxes))]
    return sorted(seen, key=lambda g: tuple(orders[k].index(v) for k, v in enumerate(g)))


def summary_note(cells: list[Cell], total: int) -> str:
    """What the summary table's columns are, and how many seed scatters exceed their stated uncertainty."""
    estimated = [c for c in cells if math.isfinite(c.scatter) and math.isfinite(c.stated)]
    flagged = [c for c in estimated if c.flag]
    if not any(c.n > 1 for c in cells):
        return ("<p>Each group's value &plusmn; the standard uncertainty its point states. No group has two "
                "seeds: the seed scatter is <b>not estimated</b> (a <code>seed</code> axis gives it). &ndash;: no "
                f"value. The summary CSV has all {total} (group, quantity) cells.</p>")
    return (f"<p>Mean over the seeds of each group &plusmn; the standard uncertainty one point states (the rms "
            f"of the points' own); <b>seed scatter</b>: the standard deviation of the seeds' values (one "
            f"point's scatter, so it compares with the stated uncertainty directly). "
            f"<b>{len(flagged)} of {len(estimated)}</b> scatters with a stated uncertainty exceed it "
            f"(&#9650;, &times; the ratio): there the stated uncertainty does not cover the run-to-run "
            f"scatter. &ndash;: no value; &ldquo;not estimated&rdquo;: a single seed. The summary CSV has "
            f"all {total} (group, quantity) cells.</p>")


def fit_rows(fits: list[RateFit]) -> list[tuple[list[str], str]]:
    rows = []
    for f in fits:
        rows.append(([_e(f.group), _e(f.quantity), _pm(f.theta_0, f.theta_0_uncertainty),
                      _pm(f.slope, f.slope_uncertainty, 4),
                      _pm(f.exponent, f.exponent_uncertainty, 2) if f.exponent_uncertainty else f"{f.exponent:g}",
                      "&ndash;" if not math.isfinite(f.chi2_dof) else f"{f.chi2_dof:.2f}",
                      f"{f.n} ({f.rates} rates)",
                      _pm(f.bias, f.bias_uncertainty) if f.bias is not None else "&ndash;"],
                     "regime-change" if "1<->2" in f.quantity else ""))
    return rows


def _model_name(p) -> str:
    return "p fitted" if p == "free" else f"p = {p:.3g}"


def model_rows(df, manifest: dict, fits: list[RateFit]) -> list[tuple[list[str], str]]:
    """theta_0 of each threshold under every model of :data:`MODELS`, and the model-free measured shift."""
    spec = manifest["extrapolate"]
    by_model = {m: {(f.group, f.quantity): f for f in extrapolate_table(df, manifest, exponent=m)} for m in MODELS}
    span = span_of(manifest)
    rows = []
    for f in fits:
        cells = [_e(f.group), _e(f.quantity)]
        for m in MODELS:
            g = by_model[m].get((f.group, f.quantity))
            if g is None:
                cells.append("&ndash;")
                continue
            chi = "" if not math.isfinite(g.chi2_dof) else f" (&chi;&sup2;/dof {g.chi2_dof:.1f})"
            extra = f", p = {g.exponent:.2f}" + (" at its bound" if g.at_bound else "") if m == "free" else ""
            cells.append(_pm(g.theta_0, g.theta_0_uncertainty) + chi + extra)
        shift = measured_shift(df, f, spec.get("group_by") or [], span)
        cells.append(_pm(*shift) if shift else "&ndash;")
        rows.append((cells, "regime-change" if "1<->2" in f.quantity else ""))
    return rows


#: the figures a report can have, in page order (each also written beside it as STEM_<id without fig->.png)
FIGURE_IDS = ("fig-thresholds", "fig-axis", "fig-extrapolation")


# --- the page ------------------------------------------------------------------------------------------------

def _first_paths(manifest: dict) -> list[str]:
    """The first path of each axis entry (a zip's members move together: the first names the group)."""
    return [e[0] for e in manifest.get("axis_entries") or [[a] for a in manifest["axes"]]]


def figures(df, manifest: dict, fits: list[RateFit], cells: list[Cell]) -> list[tuple[str, Figure, str]]:
    """The report's figures as (id, figure, caption), in page order."""
    entries = manifest.get("axis_entries") or [[a] for a in manifest["axes"]]
    axes = [e[0] for e in entries]
    done = df[df["status"] == "done"]
    gaxes = group_axes(axes)
    out = []
    groups = _groups(cells, axes)
    group_title = ", ".join(entry_label(e) for e in entries if e[0] in gaxes) or None
    fig = thresholds_figure(cells, groups, group_title or "")
    if fig is not None:
        out.append(("fig-thresholds", fig, "Thresholds and hysteresis widths of every regime change per group: "
                    "mean over the seeds (marker), seed scatter (capped bar, one standard deviation) and the "
                    "uncertainty the points state (wide pale bar)."))
    g_entries = [e for e in entries if e[0] in gaxes]
    if g_entries:
        counts = [len(ordered(done[e[0]].tolist())) for e in g_entries]
        x_entry = g_entries[counts.index(max(counts))]
        rest = [e for e in g_entries if e is not x_entry]
        series = max(rest, key=lambda e: len(ordered(done[e[0]].tolist()))) if rest else None
        qs = sorted(done["quantity"].dropna().unique(), key=_sort_key)
        pair = main_pair(qs)
        redundant = ("theta_up", "theta_down", "width") if out and len(g_entries) == 1 else ()
        headline = [q for b in HEADLINE if b not in redundant for q in qs if split_quantity(q)[0] == b
                    and split_quantity(q)[1] in ("", pair)]
        failed = df[df["status"] == "failed"].drop_duplicates("point")
        fig = axis_figure(done, headline, x_entry, series, reference_marks(manifest), failed)
        if fig is not None:
            pooled = [entry_label(e) for e in g_entries if e is not x_entry and e is not series]
            out.append(("fig-axis", fig, f"The headline quantities against {entry_label(x_entry)}"
                        + (f", one series per {entry_label(series)}" if series else "")
                        + ": mean over the seeds" + (f" and over {', '.join(pooled)}" if pooled else "")
                        + ", their scatter (capped bar) and the stated uncertainty (wide pale bar)"
                        + ("; × at the bottom: failed points." if len(failed) else ".")))
    if fits:
        spec = manifest["extrapolate"]
        out.append(("fig-extrapolation", extrapolation_figure(df, fits, spec.get("group_by") or [],
                                                              _reference_rate(manifest)),
                    "Thresholds against the ramp rate (filled: up, open: down), the fits (lines), the "
                    "extrapolated quasi-static thresholds (stars) and the paper's ramp (dashed)."))
    return out


def _reference_rate(manifest: dict) -> tuple[float, str] | None:
    spec = manifest.get("extrapolate") or {}
    span, ref = span_of(manifest), spec.get("reference_duration_s")
    return (span / ref, f"paper: {ref:g} s leg") if span and ref else None


def build_html(df, manifest: dict, fits: list[RateFit], dpi: int = DPI,
               drawn: list[tuple[str, Figure, str]] | None = None, files: dict | None = None) -> str:
    """The report as one HTML string (``drawn``: the figures of :func:`figures`, drawn here when None;
    ``files``: what -> file name of the tables beside it, linked from the page)."""
    entries = manifest.get("axis_entries") or [[a] for a in manifest["axes"]]
    axes = [e[0] for e in entries]
    done = df[df["status"] == "done"]
    failed = df[df["status"] == "failed"].drop_duplicates("point")
    missing = df[df["status"] == "missing"].drop_duplicates("point")
    cells = seed_summary(done, axes)
    drawn = figures(df, manifest, fits, cells) if drawn is None else drawn
    n_points = df["point"].nunique()
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    title = f"campaign {manifest['name']}"
    parts = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{_e(title)}</title>"
             f"<style>{CSS}{CAMPAIGN_CSS}</style></head><body>", f"<h1>{_e(title)}</h1>",
             f'<p class="meta">{n_points} point(s): {done["point"].nunique()} done, {len(failed)} failed, '
             f"{len(missing)} not run; base protocol {_e(manifest.get('base_protocol'))}; axes "
             f"{_e(', '.join(' = '.join(e) for e in entries))}; generated {now} by artmouth "
             f"{_e(artmouth.__version__)}. Uncertainties are one standard uncertainty.</p>"]
    if len(failed) or len(missing):
        parts.append(f'<p class="warning">{len(failed)} point(s) failed and {len(missing)} were not run: '
                     "the tables and maps show the others only.</p>")
    parts.append("<h2>Summary</h2>")
    gaxes = group_axes(axes)
    done_groups = {c.group for c in cells}
    failed_groups = list(dict.fromkeys(tuple(r[a] for a in gaxes) for _, r in failed.iterrows()))
    failed_groups = [g for g in failed_groups if g not in done_groups]
    over = population_axis(df[df["status"] != "missing"], axes)
    if over is not None and len(done_groups) + len(failed_groups) > WIDE_GROUPS:
        qs = sorted(done["quantity"].dropna().unique(), key=_sort_key)
        key = main_pair(qs)
        head = [q for b in HEADLINE for q in qs if split_quantity(q)[0] == b and split_quantity(q)[1] in ("", key)]
        spreads = population_spread(df[df["status"].isin(["done", "failed"])], axes, over, head)
        parts.append(population_html(spreads, entries_of(entries, over),
                                     [a for a in gaxes if a != over]))
    table, shown = summary_html(cells, axes, entries, failed_groups)
    parts += [table, summary_note(shown, len(cells))]
    if files:
        links = ", ".join(f'<a href="{_html.escape(name, quote=True)}">{_e(what)}</a>' for what, name in files.items())
        parts.append(f"<p>Beside this page: {links}.</p>")
    maps = [d for d in drawn if d[0] != "fig-extrapolation"]
    if maps:
        parts.append("<h2>Maps</h2>")
        parts += [_embed(i, f, c, dpi) for i, f, c in maps]
    if fits:
        parts += _extrapolation_parts(df, manifest, fits, [d for d in drawn if d[0] == "fig-extrapolation"], dpi)
    if len(failed):
        parts.append("<h2>Failed points</h2>")
        rows = [([str(int(r["point"])), _e(", ".join(f"{a}={r[a]}" for a in axes)), _e(r["reason"])], "")
                for _, r in failed.iterrows()]
        parts.append(_table("failed", ["point", "values", "reason"], rows, text_cols=3))
    parts.append("</body></html>\n")
    return "".join(parts)


def _embed(fig_id: str, fig: Figure, caption: str, dpi: int) -> str:
    return (f'<figure id="{fig_id}"><img alt="{_e(caption)}" src="data:image/png;base64,{png_base64(fig, dpi)}">'
            f"<figcaption>{_e(caption)}</figcaption></figure>")


def _extrapolation_parts(df, manifest: dict, fits: list[RateFit], drawn, dpi: int) -> list[str]:
    spec = manifest["extrapolate"]
    ref = spec.get("reference_duration_s")
    parts = ["<h2>Quasi-static thresholds (extrapolated to ramp rate 0)</h2>",
             _table("extrapolation", ["group", "threshold", "&theta;<sub>0</sub> (fitted)", "slope a",
                                      "exponent p", "&chi;&sup2;/dof", "points",
                                      f"bias of a {ref:g} s ramp" if ref else "bias"], fit_rows(fits), text_cols=2),
             f"<p>Weighted least squares of &theta;(r) = &theta;<sub>0</sub> + a&middot;r<sup>p</sup> "
             f"over the ramp rate r of trajectory segment {spec['segment']} (exponent: "
             f"{_e(spec.get('exponent'))}); uncertainties scaled by &radic;(&chi;&sup2;/dof) when it "
             "exceeds 1; bias = a&middot;(span/D)<sup>p</sup>.</p>",
             "<h3>How much the quasi-static threshold depends on the model</h3>",
             _table("extrapolation-models", ["group", "threshold"]
                    + [f"&theta;<sub>0</sub>, {_model_name(m)}" for m in MODELS]
                    + [f"measured &theta;({ref:g} s) &minus; &theta;(slowest)" if ref else "measured"],
                    model_rows(df, manifest, fits), text_cols=2),
             "<p>The same points fitted with the rate exponent fixed at 1, 2/3 (the slow passage "
             "through a fold) and 1/2, or fitted; the last column needs no model: the mean threshold "
             "of the reference ramp minus that of the slowest one (a lower bound of the bias when "
             "the slowest ramp is not yet quasi-static).</p>"]
    parts += [_embed(i, f, c, dpi) for i, f, c in drawn]
    return parts


def _parquet_ready(df):
    """One type per column for Parquet: a column of mixed axis values becomes text."""
    df = df.copy()
    for col in df.columns:
        if df[col].dtype == object and df[col].map(type).nunique() > 1:
            df[col] = df[col].map(lambda v: None if v is None else str(v))
    return df


def write_report(directory: str | Path, output: str | Path, *, force: bool = False, dpi: int = DPI):
    """Write the HTML report and beside it the table of all points (CSV and Parquet, one row per point), the
    summary table (CSV), every figure (PNG) and, with an extrapolation, its table (CSV); returns
    (html, csv, [the other files])."""
    import pandas as pd

    from artmouth.outputs import atomic_output, check_output

    out_dir = Path(directory)
    manifest = store.read_manifest(out_dir)
    df = store.table(out_dir, manifest)
    if not (df["status"] == "done").any():
        raise ArtmouthError(f"{out_dir}: no point of campaign {manifest['name']!r} is done yet: nothing to report")
    axes = manifest["axes"]
    fits = extrapolate_table(df, manifest)
    html_path = Path(output)
    beside = {"csv": html_path.with_suffix(".csv"), "parquet": html_path.with_suffix(".parquet"),
              "summary": html_path.with_name(html_path.stem + "_summary.csv")}
    own = store.own_files(out_dir)  # refused as outputs, --force or not
    for path in (html_path, *beside.values()):
        if path.resolve().parent == (out_dir / "points").resolve():
            raise OutputFileError(f"cannot write -o {str(output)!r}: {out_dir / 'points'} holds the campaign's "
                                  "point files only (write the report elsewhere)")
    pngs = {i: html_path.with_name(f"{html_path.stem}_{i.removeprefix('fig-')}.png") for i in FIGURE_IDS}
    for path in (html_path, *beside.values(), *pngs.values()):  # refused before any figure is drawn
        check_output(path, inputs=own, force=force)
    done = df[df["status"] == "done"]
    first = _first_paths(manifest)
    cells = seed_summary(done, first)
    drawn = figures(df, manifest, fits, cells)
    files = {"all points (CSV)": beside["csv"].name, "all points (Parquet)": beside["parquet"].name,
             "summary (CSV)": beside["summary"].name}
    with atomic_output(html_path, inputs=own, force=force, what="-o") as tmp:
        tmp.write_text(build_html(df, manifest, fits, dpi, drawn, files), encoding="utf-8")
    points = points_table(df, axes)
    with atomic_output(beside["csv"], inputs=own, force=force, what="the CSV table") as tmp:
        points.to_csv(tmp, index=False)
    with atomic_output(beside["parquet"], inputs=own, force=force, what="the Parquet table",
                       keep_suffix=True) as tmp:
        _parquet_ready(points).to_parquet(tmp, index=False)
    with atomic_output(beside["summary"], inputs=own, force=force, what="the summary table") as tmp:
        summary_frame(cells, group_axes(first)).to_csv(tmp, index=False)
    others = [beside["parquet"], beside["summary"]]
    for fig_id, fig, _ in drawn:
        png = pngs[fig_id]
        with atomic_output(png, inputs=own, force=force, what=f"the figure {png.name}", keep_suffix=True) as tmp:
            fig.savefig(tmp, dpi=dpi, format="png")
        others.append(png)
    if fits:
        csv_fits = html_path.with_name(html_path.stem + "_extrapolation.csv")
        with atomic_output(csv_fits, inputs=own, force=force, what="the extrapolation table") as tmp:
            pd.DataFrame([f.to_dict() for f in fits]).to_csv(tmp, index=False)
        others.append(csv_fits)
    return html_path, beside["csv"], others
