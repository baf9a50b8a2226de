"""``artmouth campaign report``: maps of each quantity against each axis, the table as CSV.

Self-contained HTML in the compare report's style (:mod:`artmouth.report.html`):
one figure per quantity with a panel per axis (mean over the points sharing a value,
with uncertainty bars: the points' own uncertainties combined with their scatter, as
the compare report does for sweeps), a 2-D map over the first two axes when there
are two or more, the extrapolation to rate 0 when the campaign asks for it (table
and figure, the figure also as a PNG next to the report), and the failed points with
their reasons.
"""

from __future__ import annotations

import datetime as _dt
import math
import numbers
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

import artmouth
from artmouth.errors import ArtmouthError, OutputFileError
from artmouth.report.html import CSS, _e, _figure, _pm, _table

from . import store
from .extrapolate import MODELS, RateFit, extrapolate_table, measured_shift, span_of

#: quantities drawn first, in this order (the rest follow alphabetically)
ORDER = ("theta_up", "theta_down", "width", "pressure_up_pa", "pressure_down_pa", "whistle", "rms_error_pa")


def _mean_u(values: np.ndarray, uncs: np.ndarray) -> tuple[float, float]:
    """Mean of n values and its uncertainty: rms of the own uncertainties / sqrt(n) combined with the
    standard error of the scatter (n > 1), as :func:`artmouth.report.compare._threshold`."""
    v = values[np.isfinite(values)]
    if v.size == 0:
        return math.nan, math.nan
    u = uncs[np.isfinite(values)]
    own = float(np.sqrt(np.nanmean(np.square(u))) / math.sqrt(v.size)) if np.isfinite(u).any() else 0.0
    scatter = float(np.std(v, ddof=1) / math.sqrt(v.size)) if v.size > 1 else 0.0
    return float(v.mean()), math.hypot(own, scatter)


def _numeric(values) -> bool:
    # numbers.Real: numpy's integers too (a table's int64 axis values are no ``int``); bool is no number here
    return all(isinstance(v, numbers.Real) and not isinstance(v, bool) for v in values)


def _axis_key(v):
    """Numbers first, in numeric order, then the rest as text."""
    return (False, v, "") if _numeric([v]) else (True, 0, str(v))


def _sort_key(q: str):
    base = q.split("[")[0]
    rank = next((k for k, o in enumerate(ORDER) if base.startswith(o)), len(ORDER))
    return (rank, "[1<->2]" not in q, q)  # the first regime change first


def quantity_figure(df, quantity: str, axes: list[str]) -> Figure:
    """``quantity`` against each axis (one panel each), one line per value of the first other axis."""
    sub = df[df["quantity"] == quantity]
    fig = Figure(figsize=(4.6 * len(axes), 3.4), layout="constrained")
    panels = fig.subplots(1, len(axes), squeeze=False)[0]
    unit = next((u for u in sub["unit"] if u), "")
    for ax, axis in zip(panels, axes, strict=False):
        others = [a for a in axes if a != axis]
        series = sub.groupby(others[0], dropna=False) if others else [(None, sub)]
        xs_all = sorted(sub[axis].unique(), key=str) if not _numeric(sub[axis].unique()) else None
        for label, part in series:
            means = part.groupby(axis, dropna=False).apply(
                lambda g: _mean_u(g["value"].to_numpy(float), g["uncertainty"].to_numpy(float)),
                include_groups=False)
            keys = list(means.index)
            x: list[float]
            if xs_all is not None:
                x = [xs_all.index(k) for k in keys]
            else:
                x = [float(k) for k in keys]
            y = [m[0] for m in means]
            e = [m[1] if math.isfinite(m[1]) else 0.0 for m in means]
            ax.errorbar(x, y, yerr=e, marker="o", ms=4, capsize=3,
                        label=None if label is None else f"{others[0]}={label}")
        if xs_all is not None:
            ax.set_xticks(range(len(xs_all)), [str(v) for v in xs_all])
        else:
            vals = np.sort(np.asarray(sub[axis].unique(), float))
            if vals.min() > 0 and vals.max() / vals.min() >= 10:
                ax.set_xscale("log")
                ax.minorticks_off()
            if len(vals) <= 12:
                ax.set_xticks(vals, [f"{v:g}" for v in vals])
        ax.set_xlabel(axis)
        ax.set_ylabel(quantity + (f" ({unit})" if unit else ""))
        ax.grid(alpha=0.3)
        if others:
            ax.legend(fontsize=7)
    return fig


def map_figure(df, quantity: str, ax_x: str, ax_y: str) -> Figure:
    """2-D map of ``quantity`` over two axes (the mean over the other axes in each cell)."""
    sub = df[df["quantity"] == quantity]
    xs = sorted(sub[ax_x].unique(), key=_axis_key)
    ys = sorted(sub[ax_y].unique(), key=_axis_key)
    grid = np.full((len(ys), len(xs)), np.nan)
    for (vx, vy), part in sub.groupby([ax_x, ax_y]):
        grid[ys.index(vy), xs.index(vx)] = np.nanmean(part["value"].to_numpy(float))
    fig = Figure(figsize=(6.0, 3.8), layout="constrained")
    ax = fig.subplots()
    im = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    for j in range(len(ys)):
        for i in range(len(xs)):
            if np.isfinite(grid[j, i]):
                ax.text(i, j, f"{grid[j, i]:.3g}", ha="center", va="center", fontsize=7, color="w")
    ax.set_xticks(range(len(xs)), [f"{v:g}" if isinstance(v, float) else str(v) for v in xs], fontsize=7)
    ax.set_yticks(range(len(ys)), [f"{v:g}" if isinstance(v, float) else str(v) for v in ys], fontsize=7)
    ax.set_xlabel(ax_x)
    ax.set_ylabel(ax_y)
    fig.colorbar(im, ax=ax, label=quantity)
    return fig


def extrapolation_figure(df, fits: list[RateFit], group_by: list[str]) -> Figure:
    """Each threshold against the ramp rate with its fit down to rate 0, one panel per regime pair."""
    pairs = sorted({f.quantity.split("[")[1].rstrip("]") for f in fits}, key=lambda k: (k.startswith("0"), k))
    fig = Figure(figsize=(6.0 * len(pairs), 4.4), layout="constrained")
    panels = fig.subplots(1, len(pairs), squeeze=False)[0]
    colors: dict[str, str] = {}
    for f in fits:
        pair = f.quantity.split("[")[1].rstrip("]")
        ax = panels[pairs.index(pair)]
        direction = "up" if f.quantity.startswith("theta_up") else "down"
        sub = df[(df["quantity"] == f.quantity) & (df["status"] == "done")]
        for g, v in zip(group_by, [s.split("=", 1)[1] for s in f.group.split(", ")] if group_by else [], strict=False):
            sub = sub[sub[g].astype(str) == v]
        color = colors.setdefault(f.group, f"C{len(colors)}")
        r = sub[f"ramp_rate_{direction}_pa_s"].to_numpy(float)
        ax.errorbar(r, sub["value"], yerr=sub["uncertainty"].fillna(0.0), fmt="o" if direction == "up" else "s",
                    ms=4, capsize=2, color=color, mfc=color if direction == "up" else "none",
                    label=f"{f.group}: {direction}")
        rr = np.linspace(0.0, r.max() * 1.05, 200)
        ax.plot(rr, f.theta_0 + f.slope * rr ** f.exponent, color=color, lw=1,
                ls="-" if direction == "up" else "--")
        ax.errorbar([0.0], [f.theta_0], yerr=[f.theta_0_uncertainty], fmt="*", ms=9, color=color, capsize=3)
        ax.set_title(f"regimes {pair}", fontsize=9, loc="left")
        ax.set_xlabel("ramp rate (Pa/s)")
        ax.set_ylabel("threshold θ")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return fig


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


def build_html(df, manifest: dict, fits: list[RateFit], dpi: int = 100) -> str:
    """The report as one HTML string."""
    entries = manifest.get("axis_entries") or [[a] for a in manifest["axes"]]
    axes = [e[0] for e in entries]
    done = df[df["status"] == "done"]
    failed = df[df["status"] == "failed"].drop_duplicates("point")
    missing = df[df["status"] == "missing"].drop_duplicates("point")
    n_points = df["point"].nunique()
    now = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    title = f"campaign {manifest['name']}"
    parts = [f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{_e(title)}</title>"
             f"<style>{CSS}</style></head><body>", f"<h1>{_e(title)}</h1>",
             f'<p class="meta">{n_points} point(s): {done["point"].nunique()} done, {len(failed)} failed, '
             f"{len(missing)} not run; base protocol {_e(manifest.get('base_protocol'))}; axes "
             f"{_e(', '.join(' = '.join(e) for e in entries))}; generated {now} by artmouth "
             f"{_e(artmouth.__version__)}. Uncertainties are one standard uncertainty.</p>"]
    if len(failed) or len(missing):
        parts.append(f'<p class="warning">{len(failed)} point(s) failed and {len(missing)} were not run: '
                     "the maps show the others only.</p>")
    if fits:
        spec = manifest["extrapolate"]
        ref = spec.get("reference_duration_s")
        parts.append("<h2>Quasi-static thresholds (extrapolated to ramp rate 0)</h2>")
        parts.append(_table("extrapolation", ["group", "threshold", "&theta;<sub>0</sub> (fitted)",
                                              "slope a", "exponent p", "&chi;&sup2;/dof", "points",
                                              f"bias of a {ref:g} s ramp" if ref else "bias"],
                            fit_rows(fits), text_cols=2))
        parts.append(f"<p>Weighted least squares of &theta;(r) = &theta;<sub>0</sub> + a&middot;r<sup>p</sup> "
                     f"over the ramp rate r of trajectory segment {spec['segment']} (exponent: "
                     f"{_e(spec.get('exponent'))}); uncertainties scaled by &radic;(&chi;&sup2;/dof) when it "
                     "exceeds 1; bias = a&middot;(span/D)<sup>p</sup>.</p>")
        parts.append("<h3>How much the quasi-static threshold depends on the model</h3>")
        parts.append(_table("extrapolation-models", ["group", "threshold"] +
                            [f"&theta;<sub>0</sub>, {_model_name(m)}" for m in MODELS] +
                            [f"measured &theta;({ref:g} s) &minus; &theta;(slowest)" if ref else "measured"],
                            model_rows(df, manifest, fits), text_cols=2))
        parts.append("<p>The same points fitted with the rate exponent fixed at 1, 2/3 (the slow passage "
                     "through a fold) and 1/2, or fitted; the last column needs no model: the mean threshold "
                     "of the reference ramp minus that of the slowest one (a lower bound of the bias when "
                     "the slowest ramp is not yet quasi-static).</p>")
        parts.append(_figure("fig-extrapolation", extrapolation_figure(df, fits, spec.get("group_by") or []),
                             "Thresholds against the ramp rate (filled: up, open: down), the fits (lines) and "
                             "the extrapolated quasi-static thresholds (stars).", dpi))
    parts.append("<h2>Maps</h2>")
    quantities = sorted(done["quantity"].dropna().unique(), key=_sort_key)
    for k, q in enumerate(quantities):
        parts.append(_figure(f"fig-q{k}", quantity_figure(done, q, axes),
                             f"{q} against each axis (mean over the points sharing the value).", dpi))
    if len(axes) >= 2:
        parts.append("<h2>2-D maps</h2>")
        for k, q in enumerate(q for q in quantities if q.split("[")[0] in ("theta_up", "theta_down", "width")):
            parts.append(_figure(f"fig-map{k}", map_figure(done, q, axes[0], axes[1]),
                                 f"{q} over {axes[0]} and {axes[1]}"
                                 + (" (mean over the other axes)." if len(axes) > 2 else "."), dpi))
    if len(failed):
        parts.append("<h2>Failed points</h2>")
        rows = [([str(int(r["point"])), _e(", ".join(f"{a}={r[a]}" for a in axes)), _e(r["reason"])], "")
                for _, r in failed.iterrows()]
        parts.append(_table("failed", ["point", "values", "reason"], rows, text_cols=3))
    parts.append("</body></html>\n")
    return "".join(parts)


def write_report(directory: str | Path, output: str | Path, *, force: bool = False, dpi: int = 100):
    """Write the HTML report, the table as CSV next to it, and the extrapolation figure as PNG;
    returns (html, csv, [figure paths])."""
    from artmouth.outputs import atomic_output

    out_dir = Path(directory)
    manifest = store.read_manifest(out_dir)
    df = store.table(out_dir, manifest)
    if not (df["status"] == "done").any():
        raise ArtmouthError(f"{out_dir}: no point of campaign {manifest['name']!r} is done yet: nothing to report")
    fits = extrapolate_table(df, manifest)
    html_path = Path(output)
    csv_path = html_path.with_suffix(".csv")
    own = store.own_files(out_dir)  # refused as outputs, --force or not
    for path in (html_path, csv_path):
        if path.resolve().parent == (out_dir / "points").resolve():
            raise OutputFileError(f"cannot write -o {str(output)!r}: {out_dir / 'points'} holds the campaign's "
                                  "point files only (write the report elsewhere)")
    figures = []
    with atomic_output(html_path, inputs=own, force=force, what="-o") as tmp:
        tmp.write_text(build_html(df, manifest, fits, dpi), encoding="utf-8")
    with atomic_output(csv_path, inputs=own, force=force, what="the CSV table") as tmp:
        df.to_csv(tmp, index=False)
    if fits:
        png = html_path.with_name(html_path.stem + "_extrapolation.png")
        fig = extrapolation_figure(df, fits, manifest["extrapolate"].get("group_by") or [])
        with atomic_output(png, inputs=own, force=force, what="the extrapolation figure", keep_suffix=True) as tmp:
            fig.savefig(tmp, dpi=120)
        figures.append(png)
        csv_fits = html_path.with_name(html_path.stem + "_extrapolation.csv")
        import pandas as pd

        with atomic_output(csv_fits, inputs=own, force=force, what="the extrapolation table") as tmp:
            pd.DataFrame([f.to_dict() for f in fits]).to_csv(tmp, index=False)
        figures.append(csv_fits)
    return html_path, csv_path, figures
