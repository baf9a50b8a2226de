"""The campaign report's figures: thresholds by regime change, the headline quantities against the main
axis, and the extrapolation to ramp rate 0.

Rules every figure keeps: categorical axes (geometry, controller names) are categories,
evenly spaced and never joined by lines; numeric axes sit at their values, sorted as
numbers; seeds are never an axis: each marker is the mean over the seeds of a group, its
thin capped bar the seed scatter (one standard deviation) and the wide pale bar the
uncertainty the points state; labels are :mod:`labels`' readable names with units; the
paper's reference condition (the 60 s leg of the ramp-rate campaign) is a dashed line;
the legend sits outside the axes, below them; no figure is wider than
:data:`MAX_WIDTH_PX` at :data:`DPI`.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .extrapolate import RateFit, grid_shape
from .labels import entry_label, is_integer_axis, is_numeric, ordered, quantity_label, split_quantity, value_text
from .summary import Cell, seed_cell

DPI = 100  #: dots per inch of every figure, embedded or written as PNG
MAX_WIDTH_PX = 1600  #: no figure wider than this at DPI
PANEL_W, PANEL_H = 4.6, 3.3  #: inches per panel
MAX_COLS = 3  #: panels per row
FAILED_LABEL = "failed point"  #: legend entry of the failed points' crosses
MAX_SERIES = 8  #: more series than this: no legend of them is drawn (the figure is not made)


def figure_for(n_panels: int, cols: int = MAX_COLS, panel_w: float = PANEL_W,
               legend_rows: int = 0) -> tuple[Figure, list]:
    """A constrained-layout figure of ``n_panels`` in a grid of at most ``cols`` columns, never wider than
    :data:`MAX_WIDTH_PX` at :data:`DPI`; room below for ``legend_rows`` rows of legend."""
    rows, cols = grid_shape(n_panels, cols)
    width = min(panel_w * cols, MAX_WIDTH_PX / DPI)
    fig = Figure(figsize=(width, PANEL_H * rows + 0.25 * legend_rows + 0.3), layout="constrained")
    axs = list(fig.subplots(rows, cols, squeeze=False).ravel())
    for ax in axs[n_panels:]:
        ax.set_visible(False)
    return fig, axs[:n_panels]


def legend_below(fig: Figure, handles, labels, title: str | None = None) -> None:
    """The figure's legend outside the axes, centred below them."""
    if handles:
        ncol = min(len(labels), 4 if max(len(str(x)) for x in labels) <= 24 else 2)  # long labels: 2 a row
        fig.legend(handles, labels, loc="outside lower center", ncol=ncol, fontsize=8,
                   title=title, title_fontsize=8, frameon=False)


def _bars(ax, x, cells: list[Cell], color: str, label: str | None, join: bool):
    """Means with the stated uncertainty (wide pale bar) and the seed scatter (thin capped bar)."""
    y = np.array([c.mean for c in cells])
    stated = np.array([c.stated if math.isfinite(c.stated) else 0.0 for c in cells])
    scatter = np.array([c.scatter if math.isfinite(c.scatter) else 0.0 for c in cells])
    ax.errorbar(x, y, yerr=stated, fmt="none", ecolor=color, elinewidth=6, alpha=0.3)
    return ax.errorbar(x, y, yerr=scatter, fmt="o-" if join else "o", ms=4, capsize=3, color=color,
                       lw=1, label=label)


def _x_positions(values: list, numeric: bool) -> dict:
    return {v: float(v) for v in values} if numeric else {v: float(i) for i, v in enumerate(values)}


def _dodge(k: int, m: int, joined: bool, span: float) -> float:
    """Offset of series k of m so that their markers do not hide each other (``span``: the spacing of the
    x values; none along a joined line, whose x is a measured parameter)."""
    return 0.0 if joined or m == 1 else (k - (m - 1) / 2) * min(0.15, 0.6 / m) * span


def _format_x(ax, values: list, numeric: bool, label: str) -> None:
    if numeric:
        vals = np.array(values, float)
        integers = is_integer_axis(values)
        if not integers and vals.min() > 0 and vals.max() / vals.min() >= 10:
            ax.set_xscale("log")
            ax.minorticks_off()
        if len(vals) <= 24:
            ax.set_xticks(vals, [value_text(v) for v in values], fontsize=7 if len(vals) > 12 else 8)
    else:
        ax.set_xticks(range(len(values)), [value_text(v) for v in values], fontsize=8)
        ax.set_xlim(-0.5, len(values) - 0.5)
    ax.set_xlabel(label)


def pair_order(pairs) -> list[str]:
    """Regime pairs by their higher then their lower regime number (``0<->1``, ``0<->2``, ``1<->2``,
    ``1<->3``, ``2<->3``, ...), numbers compared as numbers (10 after 9)."""
    def key(p: str):
        nums = [int(s) for s in p.split("<->") if s.strip().lstrip("-").isdigit()]
        return (max(nums, default=0), min(nums, default=0), p)
    return sorted(set(pairs), key=key)


def thresholds_figure(cells: list[Cell], groups: list[tuple], group_title: str) -> Figure | None:
    """θ up, θ down and the width of every regime pair (categories) for each group (a series, at most
    :data:`MAX_SERIES`); None without thresholds or with too many groups."""
    bases = [b for b in ("theta_up", "theta_down", "width") if any(split_quantity(c.quantity)[0] == b
                                                                   for c in cells)]
    if not bases or len(groups) > MAX_SERIES:
        return None
    pairs = pair_order(split_quantity(c.quantity)[1] for c in cells if split_quantity(c.quantity)[0] in bases)
    fig, axs = figure_for(len(bases), legend_rows=1 if len(groups) > 1 else 0)
    by = {(c.group, c.quantity): c for c in cells}
    handles = []
    for ax, base in zip(axs, bases, strict=True):
        for k, g in enumerate(groups):
            present = [(i, by[(g, f"{base}[{p}]")]) for i, p in enumerate(pairs) if (g, f"{base}[{p}]") in by]
            if not present:
                continue
            x = [i + _dodge(k, len(groups), False, 1.0) for i, _ in present]
            h = _bars(ax, x, [c for _, c in present], f"C{k}", ", ".join(value_text(v) for v in g) or None, False)
            if ax is axs[0]:
                handles.append(h)
        ax.set_xticks(range(len(pairs)), [p.replace("<->", "↔") for p in pairs], fontsize=8)
        ax.set_xlim(-0.5, len(pairs) - 0.5)
        ax.set_xlabel("regime change")
        ax.set_ylabel(quantity_label(base))
        ax.grid(alpha=0.3)
    if len(groups) > 1:
        legend_below(fig, handles, [h.get_label() for h in handles], group_title)
    return fig


def axis_figure(done, quantities: list[str], x_entry: list[str], series_entry: list[str] | None,
                references: dict | None = None, failed=None) -> Figure | None:
    """Each of ``quantities`` (a panel) against the first path of ``x_entry``, one series per value of
    ``series_entry``'s first path (at most :data:`MAX_SERIES`, else None). Seeds and any other axis are
    pooled into each marker's mean and scatter; markers are joined only along a numeric axis of floats
    (not along an integer index).
    ``references`` maps an axis path to (value, label), drawn as a dashed line; ``failed`` (rows of failed
    points) are crosses at the bottom of every panel, in their series' colour."""
    x_axis = x_entry[0]
    s_axis = series_entry[0] if series_entry else None
    failed = done.iloc[:0] if failed is None else failed
    xs = ordered(done[x_axis].tolist() + failed[x_axis].tolist())
    series = ordered(done[s_axis].tolist() + failed[s_axis].tolist()) if s_axis else [None]
    if not quantities or len(series) > MAX_SERIES:
        return None
    numeric = is_numeric(xs)
    join = numeric and not is_integer_axis(xs)  # a continuous parameter, not an index
    pos = _x_positions(xs, numeric)
    steps = np.diff(sorted(pos.values()))
    span = float(steps.min()) if steps.size else 1.0
    fig, axs = figure_for(len(quantities), legend_rows=1 if s_axis or len(failed) else 0)
    handles: dict[str, object] = {}
    failures = False
    for ax, q in zip(axs, quantities, strict=True):
        sub = done[done["quantity"] == q]
        for k, s in enumerate(series):
            part = sub if s is None else sub[sub[s_axis] == s]
            cells, x = [], []
            for v in xs:
                at = part[part[x_axis] == v]
                if at.empty:
                    continue
                cells.append(seed_cell((v,), q, "", at["value"], at["uncertainty"]))
                x.append(pos[v] + _dodge(k, len(series), join, span))
            lost = failed if s is None else failed[failed[s_axis] == s]
            if len(lost):
                fx = [pos[v] + _dodge(k, len(series), join, span) for v in ordered(lost[x_axis].tolist())]
                ax.plot(fx, [0.03 + 0.04 * k] * len(fx), "x", color=f"C{k}", ms=6, mew=1.5,
                        transform=ax.get_xaxis_transform(), clip_on=False)
                failures = True
            if not cells:
                continue
            h = _bars(ax, x, cells, f"C{k}", None if s is None else value_text(s), join)
            if s is not None:
                handles.setdefault(value_text(s), h)
        _format_x(ax, xs, numeric, entry_label(x_entry))
        for path in x_entry:
            ref = (references or {}).get(path)
            if ref is not None and numeric:
                ax.axvline(float(ref[0]), color="0.3", ls="--", lw=1)
                ax.annotate(ref[1], (float(ref[0]), 0.5), xycoords=("data", "axes fraction"), xytext=(-2, 0),
                            textcoords="offset points", fontsize=7, color="0.3", rotation=90, ha="right",
                            va="center")
                break
        ax.set_ylabel(quantity_label(q), fontsize=8)
        ax.grid(alpha=0.3)
    if failures:
        handles[FAILED_LABEL] = Line2D([], [], ls="none", marker="x", color="0.3", ms=6, mew=1.5)
    if handles:
        legend_below(fig, list(handles.values()), list(handles), entry_label(series_entry) if series_entry else None)
    return fig


def extrapolation_figure(df, fits: list[RateFit], group_by: list[str],
                         reference: tuple[float, str] | None = None) -> Figure:
    """Each threshold against the ramp rate with its fit down to rate 0, one panel per regime pair (at most
    two per row); ``reference`` (rate in Pa/s, label: the paper's ramp) a dashed line."""
    pairs = pair_order(split_quantity(f.quantity)[1] for f in fits)
    groups = list(dict.fromkeys(f.group for f in fits))
    fig, axs = figure_for(len(pairs), cols=2, panel_w=6.0, legend_rows=1 + len(groups) // 2)
    colors = {g: f"C{k}" for k, g in enumerate(groups)}
    handles: dict[str, object] = {}
    for f in fits:
        pair = split_quantity(f.quantity)[1]
        ax = axs[pairs.index(pair)]
        direction = "up" if f.quantity.startswith("theta_up") else "down"
        sub = df[(df["quantity"] == f.quantity) & (df["status"] == "done")]
        for g, v in zip(group_by, [s.split("=", 1)[1] for s in f.group.split(", ")] if group_by else [], strict=False):
            sub = sub[sub[g].astype(str) == v]
        color = colors[f.group]
        r = sub[f"ramp_rate_{direction}_pa_s"].to_numpy(float)
        label = f"{_group_text(f.group)}: {direction}"
        h = ax.errorbar(r, sub["value"], yerr=sub["uncertainty"].fillna(0.0), fmt="o" if direction == "up" else "s",
                        ms=4, capsize=2, color=color, mfc=color if direction == "up" else "none", label=label)
        handles.setdefault(label, h)
        rr = np.linspace(0.0, r.max() * 1.05, 200)
        ax.plot(rr, f.theta_0 + f.slope * rr ** f.exponent, color=color, lw=1,
                ls="-" if direction == "up" else "--")
        ax.errorbar([0.0], [f.theta_0], yerr=[f.theta_0_uncertainty], fmt="*", ms=9, color=color, capsize=3)
        ax.set_title(f"regimes {pair.replace('<->', '↔')}", fontsize=9, loc="left")
        ax.set_xlabel("ramp rate (Pa/s)")
        ax.set_ylabel("threshold θ")
        ax.grid(alpha=0.3)
    if reference:
        for ax in axs:
            ax.axvline(reference[0], color="0.3", ls="--", lw=1)
            ax.annotate(reference[1], (reference[0], 0.5), xycoords=("data", "axes fraction"), xytext=(-2, 0),
                        textcoords="offset points", fontsize=7, color="0.3", rotation=90, ha="right", va="center")
    order = sorted(handles)  # each group's up and down together
    legend_below(fig, [handles[k] for k in order], order, ", ".join(entry_label([g]) for g in group_by) or None)
    return fig


def _group_text(group: str) -> str:
    """``instrument.geometry=jetdrive_chamfered, seed=1`` -> ``jetdrive_chamfered, 1`` (the legend's title
    names the axes)."""
    return ", ".join(part.split("=", 1)[-1] for part in group.split(", "))

