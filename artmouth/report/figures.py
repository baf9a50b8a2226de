"""Report figures: compositions of :mod:`artmouth.acoustics.plotting` (no analysis here).

Figures are :class:`matplotlib.figure.Figure` objects (Agg canvas, no pyplot).
"""

from __future__ import annotations

import base64
import io
from pathlib import Path
from typing import cast

import numpy as np
from matplotlib.figure import Figure

from artmouth.acoustics.plotting import (
    EXCLUDED_COLOUR,
    PUBLICATION_PX,
    plot_pressure,
    plot_transition_diagram,
    present_regimes,
    spectrogram_panels,
    transition_caption,
)
from artmouth.errors import ArtmouthError, InputFileError, ParameterError

from .loaded_run import RunAnalysis

#: Figure file formats by suffix.
FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}


def _title(run: RunAnalysis) -> str:
    d = run.describe()
    bits = [b for b in (d["fingering"], d["geometry"], d["controller"]) if b]
    return f"{run.label}" + (f" ({', '.join(map(str, bits))})" if bits else "")


def transition_figure(runs: list[RunAnalysis]) -> Figure:
    """Transition diagrams (figs. 18-19): one column per run, increasing pressure on
    the upper row and decreasing pressure on the lower one, same axes throughout
    (caption: :func:`transition_figure_caption`)."""
    n = len(runs)
    fig = Figure(figsize=(max(8.0, 6.5 * n), 7.5), layout="constrained")
    grid = fig.subplots(2, n, squeeze=False, sharex=True, sharey=True)
    for k, run in enumerate(runs):
        for row, direction in enumerate(("up", "down")):
            ax = grid[row][k]
            plot_transition_diagram(run.result, ax=ax, direction=direction, spans=run.spans)
            if row == 0:
                ax.set_xlabel("")
                ax.set_title(f"{_title(run)}\n{ax.get_title(loc='left')}", fontsize=9, loc="left")
            if k:
                ax.set_ylabel("")
    return fig


def transition_figure_caption(n_runs: int = 1, modes: tuple[int, ...] = (1, 2)) -> str:
    """What :func:`transition_figure` draws, in words (the HTML caption)."""
    cols = " One column per run." if n_runs > 1 else ""
    return transition_caption(modes) + cols


def diagram_modes(runs: list[RunAnalysis]) -> tuple[int, ...]:
    """The modes the transition figure draws for ``runs`` (the union of each run's regimes)."""
    return tuple(sorted({m for r in runs for m in present_regimes(r.result)}))


SPECTROGRAM_CAPTION = ("Spectrogram of the acoustic pressure (top; log frequency, bins f1/200, 80 dB colour range) "
                       "with the pipe modes numbered on the right-hand axis, cyan marks at both edges at the "
                       "sum and difference frequencies f2 ± f1 of the first two pipe modes (where a "
                       "bi-periodic regime would put its cross products: fig. 20), every regime change dashed "
                       "and labelled; below, on the same time axis, the mouth pressure Pm (black) and θ "
                       "(red). Grey: the start ramp and the fail-safe tail.")


def spectrogram_figure(runs: list[RunAnalysis]) -> Figure:
    """Spectrograms (fig. 20) side by side, each over its Pm/theta panel on a shared time axis
    (caption: :data:`SPECTROGRAM_CAPTION`)."""
    n = len(runs)
    fig = Figure(figsize=(max(9.0, 6.5 * n), 7.0), layout="constrained")
    grid = fig.subplots(2, n, squeeze=False, sharex="col", height_ratios=(3, 1))
    for k, run in enumerate(runs):
        spectrogram_panels(run.result, [grid[0][k], grid[1][k]], spans=run.spans,
                           spec=run.display_spectrogram(), pressure=run.recording)
        grid[0][k].set_title(_title(run), fontsize=9)
    return fig


def _envelope(err: np.ndarray, step: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(first sample index, min, max)`` of ``err`` over consecutive buckets of ``step`` samples: a
    decimated trace that keeps every extreme."""
    n = len(err)
    starts = np.arange(0, n, step)
    return starts, np.minimum.reduceat(err, starts), np.maximum.reduceat(err, starts)


def regulation_figure(runs: list[RunAnalysis], max_points: int = 20_000) -> Figure:
    """Per run: mouth pressure and target (top); tracking error (bottom) as its min-max envelope over
    buckets of samples (so no extreme is decimated away), the statistics' window in dark grey and the
    left-out start and fail-safe tail light grey, the largest |error| of the window marked and quoted as
    the regulation table quotes it, the regime transitions dashed."""
    n = len(runs)
    fig = Figure(figsize=(6.0 * n, 5.5), layout="constrained")
    axes = fig.subplots(2, n, squeeze=False, sharex="col")
    for k, run in enumerate(runs):
        rec = run.recording
        plot_pressure(rec, ax=axes[0][k], max_points=max_points)
        axes[0][k].set_title(_title(run), fontsize=9)
        axes[0][k].set_xlabel("")
        ax = axes[1][k]
        target_pa = cast(np.ndarray, rec.target_pa)  # the runs with a regulation analysis have a target
        pm, pm_rate = rec.pressure()
        m = min(len(pm), len(target_pa))
        err = pm[:m] - target_pa[:m]
        q = run.regulation
        a, b = q.window_s
        i0, i1 = int(round(a * pm_rate)), int(round(b * pm_rate)) + 1
        for lo, hi, colour in ((0, i0, EXCLUDED_COLOUR), (i0, i1, "0.3"), (i1, m, EXCLUDED_COLOUR)):
            if hi > lo:
                starts, e_lo, e_hi = _envelope(err[lo:hi], max(1, (hi - lo) // max_points))
                ax.fill_between((lo + starts) / pm_rate, e_lo, e_hi, color=colour, lw=0.5, step="post")
        for t_lo, t_hi in ((0.0, a), (b, m / pm_rate)):
            if t_hi > t_lo:
                ax.axvspan(t_lo, t_hi, color=EXCLUDED_COLOUR, alpha=0.3, lw=0)
        for tr in q.transitions:
            ax.axvline(tr.time_s, color="tab:red" if tr.direction == "up" else "tab:blue", lw=0.8, ls="--")
        if i1 > i0:
            worst = i0 + int(np.argmax(np.abs(err[i0:i1])))
            ax.plot([worst / pm_rate], [err[worst]], marker="v" if err[worst] < 0 else "^", color="tab:red", ms=6,
                    ls="none", gid="max-error")
            ax.annotate(f"max |error| {q.max_abs_error_pa:.2f} Pa at {worst / pm_rate:.1f} s",
                        (worst / pm_rate, err[worst]), xytext=(4, 0), textcoords="offset points", fontsize=7,
                        color="tab:red", va="center")
        lim = 1.2 * max(float(np.max(np.abs(err[i0:i1]), initial=0.0)), 1e-3)
        ax.set_ylim(-lim, lim)
        ax.set_title(f"error over {a:.2f}-{b:.2f} s: mean {q.mean_error_pa:+.2f} Pa, rms {q.rms_error_pa:.2f} Pa, "
                     f"max |error| {q.max_abs_error_pa:.2f} Pa", fontsize=8)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("measured - target (Pa)")
    return fig


def single_figure(kind: str, run: RunAnalysis) -> Figure:
    """One run's transition diagram (``kind="transition"``) or spectrogram."""
    if kind == "transition":
        fig = transition_figure([run])
    elif kind == "spectrogram":
        fig = spectrogram_figure([run])
    else:
        raise ParameterError("figure kind", kind, "'transition' or 'spectrogram'")
    return fig


def figure_format(path: Path) -> str:
    """The format of a figure file from its suffix (png, pdf, svg)."""
    fmt = FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise ParameterError("figure file", str(path), "a name ending in .png, .pdf or .svg")
    return fmt


def save_figure(fig: Figure, path: Path, dpi: int = 120) -> Path:
    """Write ``fig`` to ``path`` in the format given by its suffix (PNG at least
    :data:`PUBLICATION_PX` wide; PDF and SVG are vector, dense point clouds rasterised)."""
    p = Path(path)
    fmt = figure_format(p)
    dpi = max(dpi, int(np.ceil(PUBLICATION_PX / fig.get_figwidth())))
    try:
        fig.savefig(p, format=fmt, dpi=dpi)
    except OSError as e:
        raise InputFileError(f"cannot write {p}: {e.strerror or e}") from None
    return p


def png_base64(fig: Figure, dpi: int = 100) -> str:
    """The figure as a base64 PNG (for ``<img src="data:image/png;base64,...">``)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    data = buf.getvalue()
    if not data.startswith(b"\x89PNG"):
        raise ArtmouthError("matplotlib did not produce a PNG image")
    return base64.b64encode(data).decode("ascii")
