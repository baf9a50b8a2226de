"""Figures from analysis results (no analysis here, no pyplot, no show()).

Figures are :class:`matplotlib.figure.Figure` objects rendered by the Agg canvas;
every function accepts ``ax=`` and returns the axes it drew on.
"""

from __future__ import annotations

from pathlib import Path
from typing import Protocol

import numpy as np
from matplotlib.artist import Artist
from matplotlib.figure import Figure
from matplotlib.text import Annotation
from matplotlib.ticker import NullFormatter, NullLocator, ScalarFormatter

from artmouth.errors import InputFileError

from .analysis import AnalysisResult, level_reference
from .calibration import UNCALIBRATED
from .stft import P_REF_PA

#: Minimum width of a saved figure (px).
PUBLICATION_PX = 1600

#: Colour of each pipe mode's amplitude in the transition diagram (mode 1, 2, ...).
MODE_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple")
MODE_COLOUR_NAMES = ("blue", "orange", "green", "purple")
DIRECTION_TITLES = {"up": "increasing pressure (up sweeps)", "down": "decreasing pressure (down sweeps)"}
_WHISTLE = "0.82"


def _axes(ax, size=(7.0, 4.5)):
    if ax is not None:
        return ax
    fig = Figure(figsize=size, layout="constrained")
    return fig.add_subplot()


def level_axis(result: AnalysisResult) -> tuple[str, float]:
    """``(unit label, dB to add to a level in dB re 20 uPa)`` of a result's recording: a calibrated one
    in dB re 20 uPa, an uncalibrated one (``level_reference`` "dB FS") in dB re full scale (1 unit)."""
    if level_reference(result.recording) == UNCALIBRATED:
        return "dB FS", float(20 * np.log10(20e-6))
    return "dB re 20 \u00b5Pa", 0.0


#: Colour of the points and lines left out of the thresholds (attacks, releases, start ramp, fail-safe tail).
EXCLUDED_COLOUR = "0.6"
#: Combination-tone marks (f2 +- f1) on the spectrogram.
COMBINATION_COLOUR = "tab:cyan"

#: A stretch of a run left out of the thresholds: ``(name, t_start_s, t_stop_s)``, recording time (s),
#: e.g. ``("start ramp", 0.0, 1.0)`` or ``("fail-safe tail", 121.0, 121.1)``.
Span = tuple[str, float, float]


def transition_caption(modes: tuple[int, ...] = (1, 2), unit: str = "dB re 20 \u00b5Pa") -> str:
    """The caption of :func:`plot_transition_diagram` (what it draws, colours included)."""
    names = ", ".join(f"{m} ({MODE_COLOUR_NAMES[i % len(MODE_COLOUR_NAMES)]})" for i, m in enumerate(modes))
    return (f"Amplitude ({unit}; 4-period Blackman-Harris frames, so a neighbour 1 f1 or more away "
            "leaks below -90 dB) of pipe modes " + names + " (every regime present); pale points are below "
            "the noise floor (grey: the floor plus its margin)" +
            " against the dimensionless jet velocity \u03b8 = Uj/(f1 W): increasing pressure in the "
            "upper panel, decreasing pressure in the lower one. Light grey points: attacks, releases, the "
            "start ramp and the fail-safe tail, left out of the thresholds. Dashed lines: every regime "
            "change the analysis found in that direction, labelled with the change and its \u03b8 (grey "
            "when inside a left-out stretch); grey bands: whistle-tone islands (mode, level re the main regime).")


def present_regimes(result: AnalysisResult, at_least: tuple[int, ...] = (1, 2)) -> tuple[int, ...]:
    """The regimes (pipe modes) a diagram must draw: ``at_least``, every regime of a regime change,
    and every regime (paper's amplitude definition) held for ``settings.min_run_s`` in total; only
    modes the amplitudes have."""
    fr = result.frames
    reg = fr.regime_amplitude if fr.regime_amplitude is not None else fr.regime
    held = {int(r) for r, n in zip(*np.unique(reg[reg > 0], return_counts=True), strict=True)
            if n * result.spec.hop_s >= result.settings.min_run_s}
    changed = {r for tr in result.transitions for r in (tr.from_regime, tr.to_regime) if r > 0}
    n_modes = result.amplitudes.amplitude_pa.shape[1]
    return tuple(sorted(m for m in set(at_least) | held | changed if 1 <= m <= n_modes))


def _nearest(t_ref: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """Index of the nearest ``t_ref`` (sorted) to each ``t_s``."""
    i = np.clip(np.searchsorted(t_ref, t_s), 0, max(len(t_ref) - 1, 0))
    j = np.clip(i - 1, 0, max(len(t_ref) - 1, 0))
    return np.where(np.abs(t_ref[j] - t_s) < np.abs(t_ref[i] - t_s), j, i)


def in_spans(t_s: np.ndarray, spans=()) -> np.ndarray:
    """Times (s) inside one of ``spans`` (:data:`Span`)."""
    t = np.asarray(t_s, float)
    out = np.zeros(t.shape, bool)
    for _, a, b in spans:
        out |= (t >= a) & (t <= b)
    return out


def excluded_frames(result: AnalysisResult, t_s: np.ndarray, spans=()) -> np.ndarray:
    """Times ``t_s`` (s) left out of the thresholds: the nearest detection frame is an attack or a
    release (:mod:`.attacks`), or the time lies in one of ``spans``."""
    from .regimes import ATTACK, RELEASE

    t = np.asarray(t_s, float)
    fr = result.frames
    out = in_spans(t, spans)
    if len(fr.t_s):
        out |= np.isin(fr.kind[_nearest(fr.t_s, t)], (ATTACK, RELEASE))
    return out


def _change_name(a: int, b: int) -> str:
    return {(0, 1): "onset", (1, 0): "offset"}.get((a, b), f"{a}\u2192{b}")


def transition_labels(result: AnalysisResult, direction: str, spans=()) -> list[tuple[float, str, bool]]:
    """``(theta, label, excluded)`` of every regime change of ``result.transitions`` drawn in the
    ``direction`` panel (sorted by theta): the up panel also takes the changes of sweeps that are
    neither up nor down, named by their sweep; ``excluded`` when the change lies in one of ``spans``."""
    marks = []
    for tr in result.transitions:
        d = tr.direction if tr.direction in ("up", "down") else "up"
        if d != direction:
            continue
        out = bool(in_spans(np.array([tr.time_s]), spans)[0])
        where = next((name for name, a, b in spans if a <= tr.time_s <= b), "")
        text = f"{_change_name(tr.from_regime, tr.to_regime)} \u03b8={tr.theta:.2f}"
        if tr.direction not in ("up", "down"):
            text += f" ({tr.direction})"
        if where:
            text += f" ({where})"
        marks.append((float(tr.theta), text, out))
    return sorted(marks, key=lambda m: m[0])


class PressureSignal(Protocol):
    """What :func:`plot_pressure` draws: a mouth pressure with its target (a :class:`.Recording`, a
    streamed one, or a report's full-rate trace)."""

    @property
    def target_pa(self) -> np.ndarray | None: ...

    def pressure(self) -> tuple[np.ndarray, float]: ...


class LabelLayout(Artist):
    """Places its annotations when the axes is drawn, after the layout engine fixed the axes'
    size, so that no two label boxes intersect whatever the figure's layout: each label keeps
    its anchor x (its line) and takes the first row, counted from the top (``from_top``) or
    the bottom of the axes, where its box (plus ``gap_px``) meets no box placed before it;
    a label that would leave the axes on the right is drawn to the left of its line; the
    ``fixed`` texts and the axes' legend stay where they are and are avoided. Add it with ``ax.add_artist``; it draws
    nothing itself."""

    def __init__(self, labels: list[tuple[Annotation, bool]], gap_px: float = 2.0, row_pt: float = 12.0,
                 fixed: list | None = None):
        super().__init__()
        self.labels = labels  # (annotation, from_top)
        self.fixed = list(fixed or [])
        self.gap_px = gap_px
        self.row_pt = row_pt
        self.set_zorder(3.9)  # before the labels (zorder 4): they are drawn where it put them

    def draw(self, renderer) -> None:
        if not self.labels:
            return
        ax = self.labels[0][0].axes
        if ax is None:
            return
        right = ax.get_window_extent(renderer).x1
        placed: list = [t.get_window_extent(renderer) for t in self.fixed]
        legend = ax.get_legend()
        if legend is not None:  # its box is an obstacle too
            placed.append(legend.get_window_extent(renderer))
        g = self.gap_px
        for ann, from_top in sorted(self.labels, key=lambda la: la[0].xy[0]):
            dx0 = abs(ann.xyann[0]) or 3.0
            dy0 = -4.0 if from_top else 3.0
            for row in range(200):
                dy = dy0 - self.row_pt * row if from_top else dy0 + self.row_pt * row
                ann.set_horizontalalignment("left")
                ann.xyann = (dx0, dy)
                box = ann.get_window_extent(renderer)
                if box.x1 > right:
                    ann.set_horizontalalignment("right")
                    ann.xyann = (-dx0, dy)
                    box = ann.get_window_extent(renderer)
                if not any(box.x0 - g < b.x1 and b.x0 < box.x1 + g and box.y0 - g < b.y1 and b.y0 < box.y1 + g
                           for b in placed):
                    break
            placed.append(box)
        self.stale = False


def _label(ax, x: float, text: str, from_top: bool, colour: str = "0.1", fontsize: float = 8):
    """An annotation anchored at ``x`` (data) on the top or bottom edge of ``ax``."""
    return ax.annotate(text, (x, 1.0 if from_top else 0.0), xycoords=("data", "axes fraction"),
                       xytext=(3, -4 if from_top else 3), textcoords="offset points",
                       va="top" if from_top else "bottom", ha="left", fontsize=fontsize, color=colour, zorder=4,
                       bbox=dict(boxstyle="square,pad=0.1", fc="white", ec="none", alpha=0.85))


def plot_transition_diagram(result: AnalysisResult, ax=None, modes: tuple[int, ...] | None = None,
                            direction: str = "up", spans=()):
    """Figs. 18-19 for one sweep direction ("up" or "down"): amplitude (dB re 20 uPa, or dB FS uncalibrated)
    of the mode components (default: :func:`present_regimes`) against theta on the frames of that direction,
    one colour per mode (:data:`MODE_COLOURS`); attacks, releases and ``spans`` (:data:`Span`: start ramp,
    fail-safe tail) light grey; every regime change of that direction dashed and labelled (grey inside a
    span), labels placed by :class:`LabelLayout`; whistle-tone islands of that direction shaded and
    labelled. :func:`transition_diagram` draws both directions."""
    if direction not in DIRECTION_TITLES:
        raise ValueError(f"direction must be 'up' or 'down', not {direction!r}")
    ax = _axes(ax)
    modes = present_regimes(result) if modes is None else modes
    amps, theta = result.amplitudes, np.asarray(result.amplitude_jet.theta)
    sel = result.frame_directions(amps.t_s) == direction
    out = excluded_frames(result, amps.t_s, spans)
    unit, shift = level_axis(result)
    level = amps.level_db() + shift
    below = amps.below_floor()
    used = [m for m in modes if m - 1 < level.shape[1]]
    for i, mode in enumerate(used):
        if sel.any():
            colour = MODE_COLOURS[i % len(MODE_COLOURS)]
            above = sel & ~out & ~below[:, mode - 1]
            ax.plot(theta[above], level[above, mode - 1], ls="none", marker="o", ms=1.6, mew=0,
                    color=colour, alpha=0.5, rasterized=True, label=f"mode {mode}")
            pale = sel & ~out & below[:, mode - 1]
            if pale.any():
                ax.plot(theta[pale], level[pale, mode - 1], ls="none", marker="o", ms=1.2, mew=0,
                        color=colour, alpha=0.08, rasterized=True)
    grey = sel & out
    if grey.any() and used:
        idx = [m - 1 for m in used]
        ax.plot(np.repeat(theta[grey], len(idx)), level[grey][:, idx].ravel(), ls="none", marker="o", ms=1.2,
                mew=0, color=EXCLUDED_COLOUR, alpha=0.35, rasterized=True, gid="excluded",
                label="attack, release, " + (", ".join(n for n, _, _ in spans) if spans else "") + " (not used)")
    if amps.floor_pa is not None and sel.any():
        floor_db = (20 * np.log10(np.maximum(np.asarray(amps.floor_pa), 1e-12) / P_REF_PA) + amps.floor_margin_db
                    + shift)
        ax.plot(theta[sel], floor_db[sel], ls="none", marker="o", ms=0.8, mew=0, color="0.55",
                rasterized=True, label="noise floor + margin")
    finite = level[:, [m - 1 for m in used]]
    finite = finite[np.isfinite(finite)]
    top = float(finite.max()) if finite.size else 100.0
    ax.set_ylim(top - 100.0, top + 22.0)
    lo_x = float(np.nanmin(theta)) if theta.size else 0.0
    hi_x = float(np.nanmax(theta)) if theta.size else 1.0
    ax.set_xlim(lo_x, hi_x + 0.02 * (hi_x - lo_x))
    labels = []
    for value, text, excluded in transition_labels(result, direction, spans):
        ax.axvline(value, color=EXCLUDED_COLOUR if excluded else "0.15", lw=0.9, ls="--", zorder=3)
        labels.append((_label(ax, value, text, True, EXCLUDED_COLOUR if excluded else "0.1"), True))
    for w in (w for w in result.whistle_tones if w.direction == direction):
        ax.axvspan(w.theta_min, w.theta_max, color=_WHISTLE, alpha=0.7, lw=0, zorder=0)
        labels.append((_label(ax, w.theta_min, f"whistle m{w.mode}\n{w.level_db_re_main:.0f} dB", False,
                              "0.2", 7), False))
    ax.add_artist(LabelLayout(labels))
    ax.set_title(DIRECTION_TITLES[direction], fontsize=9, loc="left")
    ax.set_xlabel(r"dimensionless jet velocity $\theta = U_j/(f_1 W)$")
    ax.set_ylabel(f"amplitude ({unit})")
    if used:
        ax.legend(fontsize=7, markerscale=4, loc="lower right", framealpha=0.9, ncols=2)
    return ax


def transition_diagram(result: AnalysisResult, axes=None, modes: tuple[int, ...] | None = None, spans=(),
                       title: str | None = None):
    """Both directions: up sweeps on ``axes[0]``, down sweeps on ``axes[1]`` (a new
    two-panel figure, 8 x 7 in, titled ``title`` (default: the recording's source), when ``axes``
    is None); returns the axes."""
    if axes is None:
        fig = Figure(figsize=(8.0, 7.0), layout="constrained")
        axes = list(fig.subplots(2, 1, sharex=True, sharey=True))
        fig.suptitle(title if title is not None else run_title(result), fontsize=10)
    for d, ax in zip(("up", "down"), axes, strict=False):
        plot_transition_diagram(result, ax, modes, d, spans)
    axes[0].set_xlabel("")
    return axes


def run_title(result: AnalysisResult) -> str:
    """A figure title naming the run: its file's stem and its fingering."""
    rec = result.recording
    name = Path(str(rec.source)).stem if rec.source else "recording"
    fing = (rec.meta or {}).get("fingering")
    return f"{name}" + (f" ({fing})" if fing else "")


def combination_frequencies(result: AnalysisResult) -> dict[str, float]:
    """The sum and difference frequencies f2 + f1 and f2 - f1 (Hz) of the first two pipe modes: where a
    bi-periodic regime (both modes sounding at their own, inharmonic, frequencies) would put its
    cross-product lines (paper, fig. 20); empty with fewer than two modes."""
    m = np.asarray(result.modes_hz, float)
    if len(m) < 2:
        return {}
    return {"f2\u2212f1": float(m[1] - m[0]), "f2+f1": float(m[1] + m[0])}


def spectrogram_band(result: AnalysisResult, top_mode: int = 4) -> tuple[float, float]:
    """The frequency range (Hz) of the spectrogram view: from 0.7 x min(f1, f2 - f1) to 1.12 x the
    highest of pipe mode ``top_mode`` and f2 + f1 (under the Nyquist frequency)."""
    m = np.asarray(result.modes_hz, float)
    comb = combination_frequencies(result)
    lo = 0.7 * min([m[0], *comb.values()])
    hi = 1.12 * max([m[min(top_mode, len(m)) - 1], *comb.values()])
    return lo, min(hi, 0.5 * result.recording.acoustic_rate_hz)


def plot_spectrogram(result: AnalysisResult, ax=None, dynamic_range_db: float = 80.0, spans=(),
                     spec=None, max_columns: int = 800):
    """Fig. 20: spectrogram of the acoustic pressure (dB re 20 uPa, or dB FS uncalibrated) on a
    log-frequency axis over :func:`spectrogram_band`, from :func:`.spectrogram.display_spectrogram`
    (bin spacing f1/200, given as ``spec`` or computed here; a streamed recording, which keeps no signal,
    shows its detection spectrogram, bins f1/16), ``dynamic_range_db`` of colour range
    under its maximum, at most ``max_columns`` time columns (each the loudest of the frames it covers: a
    column narrower than a pixel shows nothing more); the pipe modes numbered on a right-hand axis
    "pipe mode"; short cyan marks at both edges at f2 +- f1 (:func:`combination_frequencies`); every
    regime change a dashed vertical line labelled with its regimes (grey inside one of ``spans``); the spans shaded."""
    from .spectrogram import display_spectrogram

    ax = _axes(ax)
    rec = result.recording
    lo, hi = spectrogram_band(result)
    if spec is None:  # a streamed recording keeps no signal: its detection spectrogram, coarser
        x = getattr(rec, "acoustic_pa", None)
        spec = result.spec if x is None else display_spectrogram(x, rec.acoustic_rate_hz, rec.f1_hz, hi)
    unit, shift = level_axis(result)
    keep = (spec.f_hz >= lo) & (spec.f_hz <= hi)
    level = spec.level_db()[:, keep] + shift
    f = spec.f_hz[keep]
    top = float(np.max(level)) if level.size else 0.0
    k = max(1, int(np.ceil(len(spec.t_s) / max_columns)))  # frames per column: the loudest of them shown
    m = len(spec.t_s) // k * k
    if k > 1 and m:
        level = level[:m].reshape(m // k, k, -1).max(axis=1)
    t_start = spec.t_s[0] - spec.hop_s / 2
    t_edges = t_start + k * spec.hop_s * np.arange(len(level) + 1)
    f_edges = np.concatenate([f - spec.df_hz / 2, [f[-1] + spec.df_hz / 2]])
    im = ax.pcolormesh(t_edges, f_edges, level.T, cmap="magma", vmin=top - dynamic_range_db, vmax=top,
                       shading="flat", rasterized=True)
    ax.set_yscale("log")
    ax.set_ylim(lo, hi)
    ax.set_xlim(0.0, rec.duration_s)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"frequency (Hz; bins {spec.df_hz:.1f} Hz)")
    ax.yaxis.set_major_formatter(ScalarFormatter())
    ax.yaxis.set_minor_formatter(NullFormatter())
    ax.set_yticks([t for t in (200, 300, 400, 500, 700, 1000, 1500, 2000, 3000, 4000, 5000, 7000)
                   if lo <= t <= hi])
    modes = ax.secondary_yaxis("right")  # the pipe modes' numbers at their frequencies
    shown = [(k, fm) for k, fm in enumerate(result.modes_hz, start=1) if lo <= fm <= hi]
    modes.set_yticks([fm for _, fm in shown], [str(k) for k, _ in shown], fontsize=7)
    modes.yaxis.set_minor_locator(NullLocator())
    modes.set_ylabel("pipe mode", fontsize=8)
    fixed = []
    for name, fc in combination_frequencies(result).items():
        for x0, x1 in ((0.0, 0.025), (0.975, 1.0)):
            ax.axhline(fc, xmin=x0, xmax=x1, color=COMBINATION_COLOUR, lw=2.2, gid="combination")
        fixed.append(ax.annotate(name, (0.028, fc), xycoords=("axes fraction", "data"), va="center", fontsize=7,
                                 color=COMBINATION_COLOUR, gid="combination-label"))
    _mark_spans(ax, spans)
    labels = []
    for tr in result.transitions:
        excluded = bool(in_spans(np.array([tr.time_s]), spans)[0])
        ax.axvline(tr.time_s, color=EXCLUDED_COLOUR if excluded else "white", lw=0.7, ls="--", alpha=0.8,
                   gid="regime-change")
        labels.append((_label(ax, tr.time_s, _change_name(tr.from_regime, tr.to_regime), True,
                              EXCLUDED_COLOUR if excluded else "0.1", 7), True))
    ax.add_artist(LabelLayout(labels, fixed=fixed))
    ax.figure.colorbar(im, ax=ax, label=unit, pad=0.02)
    return ax


def _mark_spans(ax, spans=()) -> None:
    for _, a, b in spans:
        ax.axvspan(a, b, color=EXCLUDED_COLOUR, alpha=0.35, lw=0, zorder=2.5, gid="excluded-span")


def plot_blowing(result: AnalysisResult, ax=None, spans=(), max_points: int = 20_000, pressure=None):
    """Mouth pressure Pm (Pa, left axis, black; of ``pressure``, a recording at the full control rate,
    when given, else the result's) and theta (right axis, red) against time, ``spans`` shaded, regime
    changes dashed: the blowing under a spectrogram (shares its time axis when ``ax`` does). Without a
    mouth pressure, a note saying so."""
    ax = _axes(ax, (9.0, 2.5))
    rec = result.recording
    ax.set_xlabel("time (s)")
    if not rec.has_pressure:
        ax.text(0.5, 0.5, "no mouth pressure recorded", transform=ax.transAxes, ha="center", va="center")
        return ax
    pm, rate = (pressure or rec).pressure()
    step = max(1, len(pm) // max_points)
    ax.plot(np.arange(0, len(pm), step) / rate, pm[::step], lw=0.8, color="0.1", label="Pm")
    ax.set_ylabel("Pm (Pa)")
    _mark_spans(ax, spans)
    for tr in result.transitions:
        ax.axvline(tr.time_s, color="0.4", lw=0.6, ls="--")
    if rec.has_theta:
        tw = ax.twinx()
        tw.plot(result.jet.t_s, result.jet.theta, lw=0.8, color="tab:red", label="\u03b8")
        tw.set_ylabel("\u03b8 = Uj/(f1 W)", color="tab:red")
        tw.tick_params(axis="y", colors="tab:red")
    return ax


def spectrogram_panels(result: AnalysisResult, axes=None, spans=(), title: str | None = None,
                       spec=None, pressure=None):
    """Fig. 20 with the blowing: :func:`plot_spectrogram` (of ``spec`` when given) on ``axes[0]`` over
    :func:`plot_blowing` (of ``pressure`` when given) on ``axes[1]``, sharing the time axis (a new 9 x 7
    in figure titled ``title``, default :func:`run_title`, when ``axes`` is None); returns the two axes."""
    if axes is None:
        fig = Figure(figsize=(9.0, 7.0), layout="constrained")
        axes = list(fig.subplots(2, 1, sharex=True, height_ratios=(3, 1)))
        fig.suptitle(title if title is not None else run_title(result), fontsize=10)
    plot_spectrogram(result, axes[0], spans=spans, spec=spec)
    axes[0].set_xlabel("")
    plot_blowing(result, axes[1], spans, pressure=pressure)
    return axes


def plot_pressure(recording: PressureSignal, ax=None, max_points: int = 20_000):
    """Target and measured mouth pressure (Pa) against time."""
    ax = _axes(ax)
    pm, pm_rate = recording.pressure()
    n = len(pm)
    step = max(1, n // max_points)
    rate = getattr(recording, "plot_rate_hz", 0.0) or pm_rate  # a streamed one: decimated
    t = np.arange(0, n, step) / rate
    ax.plot(t, pm[::step], lw=0.8, label="measured")
    if recording.target_pa is not None:
        ax.plot(t, recording.target_pa[::step], lw=0.8, ls="--", label="target")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("mouth pressure (Pa)")
    ax.legend(fontsize=8)
    return ax


def plot_mode_levels(result: AnalysisResult, ax=None, modes: tuple[int, ...] = (1, 2)):
    """Without theta (no Pm or no W): mode amplitudes (dB re 20 uPa, or dB FS uncalibrated) against time,
    below-floor frames pale, register changes dashed and labelled."""
    ax = _axes(ax, (9.0, 4.5))
    amps = result.amplitudes
    unit, shift = level_axis(result)
    level, below = amps.level_db() + shift, amps.below_floor()
    for i, mode in enumerate(m for m in modes if m - 1 < level.shape[1]):
        colour = MODE_COLOURS[i % len(MODE_COLOURS)]
        keep = ~below[:, mode - 1]
        ax.plot(amps.t_s[keep], level[keep, mode - 1], ls="none", marker="o", ms=1.2, mew=0, color=colour,
                alpha=0.5, rasterized=True, label=f"mode {mode}")
    for tr in result.transitions:
        ax.axvline(tr.time_s, color="0.15", lw=0.8, ls="--")
        ax.annotate(f"{tr.from_regime}\u2192{tr.to_regime}", (tr.time_s, 1.0), xycoords=("data", "axes fraction"),
                    xytext=(2, -4), textcoords="offset points", va="top", fontsize=7)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"amplitude ({unit})")
    ax.legend(fontsize=8, markerscale=5, loc="lower right", framealpha=0.9)
    return ax


def plot_pitch(result: AnalysisResult, ax=None):
    """Pitch against pressure: each register's playing frequency (cents re its pipe mode) against
    theta (Pm without W, time without Pm), one colour per register, filled circles up and open squares
    down (points, not lines: a register can sound on disjoint stretches)."""
    ax = _axes(ax)
    rec = result.recording
    xname = "theta" if rec.has_theta else "pm_pa" if rec.has_pressure else "time_s"
    for c in result.pitch:
        x = {"theta": c.theta, "pm_pa": c.pm_pa, "time_s": c.time_s}[xname]
        ax.plot(x, c.cents, marker="o" if c.direction != "down" else "s", ms=3.0, ls="none",
                mfc="none" if c.direction == "down" else None,
                color=MODE_COLOURS[(c.register - 1) % len(MODE_COLOURS)],
                label=f"register {c.register} ({c.direction}, mode {c.mode_hz:.0f} Hz)")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel({"theta": r"dimensionless jet velocity $\theta = U_j/(f_1 W)$", "pm_pa": "mouth pressure (Pa)",
                   "time_s": "time (s)"}[xname])
    ax.set_ylabel("playing frequency (cents re the pipe mode)")
    if result.pitch:
        ax.legend(fontsize=7, loc="best")
    return ax


def save_figures(result: AnalysisResult, directory: str | Path, fmt: str = "png") -> list[Path]:
    """Write transition_diagram (mode_levels against time without theta), spectrogram, pitch and
    pressure (with a mouth pressure) figures; returns the paths."""
    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputFileError(f"cannot create figure directory {out}: {e.strerror or e}") from None
    paths = []
    rec = result.recording
    figures = [("transition_diagram", lambda: transition_diagram(result)[0].figure) if rec.has_theta
               else ("mode_levels", lambda: plot_mode_levels(result).figure),
               ("spectrogram", lambda: spectrogram_panels(result)[0].figure),
               ("pitch", lambda: plot_pitch(result).figure)]
    if rec.has_pressure:
        figures.append(("pressure", lambda: plot_pressure(rec).figure))
    for name, draw in figures:
        fig = draw()
        path = out / f"{name}.{fmt}"
        try:
            # publication size: at least 1600 px wide
            fig.savefig(path, dpi=max(120, int(np.ceil(PUBLICATION_PX / fig.get_figwidth()))))
        except OSError as e:
            raise InputFileError(f"cannot write {path}: {e.strerror or e}") from None
        paths.append(path)
    return paths
