"""Figures from analysis results (no computation here, no pyplot, no show()).

Figures are :class:`matplotlib.figure.Figure` objects rendered by the Agg canvas;
every function accepts ``ax=`` and returns the axes it drew on.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from artmouth.errors import InputFileError

from .analysis import AnalysisResult
from .recording import Recording

_UP, _DOWN = "tab:red", "tab:blue"


def _axes(ax, size=(7.0, 4.5)):
    if ax is not None:
        return ax
    fig = Figure(figsize=size, layout="constrained")
    return fig.add_subplot()


def plot_transition_diagram(result: AnalysisResult, ax=None, modes: tuple[int, ...] = (1, 2)):
    """Figs. 18-19: amplitude (dB re 20 uPa) of the first mode components against
    theta, increasing (up, filled) and decreasing (down, open) pressure marked,
    hysteresis thresholds annotated and whistle-tone islands shaded."""
    ax = _axes(ax)
    amps, theta = result.amplitudes, result.amplitude_jet.theta
    direction = result.frame_directions(amps.t_s)
    level = amps.level_db()
    mode_colours = ("tab:blue", "tab:orange", "tab:green", "tab:purple")
    for i, mode in enumerate(modes):
        if mode - 1 >= level.shape[1]:
            continue
        colour = mode_colours[i % len(mode_colours)]
        for d, marker in (("up", "o"), ("down", "v")):
            sel = direction == d
            if sel.any():
                ax.plot(theta[sel], level[sel, mode - 1], ls="none", marker=marker, ms=1.5,
                        mfc=colour if d == "up" else "none", mec=colour, alpha=0.45 if d == "up" else 0.3,
                        label=f"mode {mode}, {'increasing (filled)' if d == 'up' else 'decreasing (open)'}")
    for h in result.hysteresis:
        for value, colour, word in ((h.theta_up, _UP, "up"), (h.theta_down, _DOWN, "down")):
            if value is not None:
                ax.axvline(value, color=colour, lw=0.8, ls="--")
                ax.annotate(f"{h.from_regime}\u2192{h.to_regime} " if word == "up" else
                            f"{h.to_regime}\u2192{h.from_regime} ", (value, 1),
                            xycoords=("data", "axes fraction"), rotation=90, va="top", ha="right",
                            fontsize=7, color=colour)
                ax.annotate(f"{word} {value:.2f}", (value, 0.75), xycoords=("data", "axes fraction"),
                            rotation=90, va="top", ha="right", fontsize=7, color=colour)
    for k, w in enumerate(result.whistle_tones):
        ax.axvspan(w.theta_min, w.theta_max, color="0.85", alpha=0.6, lw=0, zorder=0)
        ax.annotate(f"whistle m{w.mode} {w.level_db_re_main:.0f} dB", (w.theta_min, 0.03 + 0.05 * (k % 4)),
                    xycoords=("data", "axes fraction"), fontsize=6)
    finite = level[:, [m - 1 for m in modes if m - 1 < level.shape[1]]]
    finite = finite[np.isfinite(finite)]
    if finite.size:
        top = float(finite.max())
        ax.set_ylim(top - 100.0, top + 8.0)
    ax.set_xlabel(r"dimensionless jet velocity $\theta = U_j/(f_1 W)$")
    ax.set_ylabel("component amplitude (dB re 20 \u00b5Pa)")
    ax.legend(fontsize=7, markerscale=4, loc="lower right")
    return ax


def plot_spectrogram(result: AnalysisResult, ax=None, dynamic_range_db: float = 80.0):
    """Fig. 20: spectrogram of the acoustic pressure (dB re 20 uPa), mode
    frequencies marked on the right."""
    ax = _axes(ax)
    spec = result.spec
    level = spec.level_db()
    top = float(np.max(level)) if level.size else 0.0
    extent = (spec.t_s[0] - spec.hop_s / 2, spec.t_s[-1] + spec.hop_s / 2,
              spec.f_hz[0] - spec.df_hz / 2, spec.f_hz[-1] + spec.df_hz / 2)
    im = ax.imshow(level.T, origin="lower", aspect="auto", extent=extent, cmap="magma",
                   vmin=top - dynamic_range_db, vmax=top, interpolation="nearest")
    for k, f in enumerate(result.modes_hz, 1):
        ax.annotate(f"{k}", (1.0, f), xycoords=("axes fraction", "data"), fontsize=7,
                    xytext=(2, 0), textcoords="offset points", va="center")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("frequency (Hz)")
    ax.figure.colorbar(im, ax=ax, label="dB re 20 \u00b5Pa")
    return ax


def plot_pressure(recording: Recording, ax=None, max_points: int = 20_000):
    """Target and measured mouth pressure (Pa) against time."""
    ax = _axes(ax)
    n = len(recording.mouth_pa)
    step = max(1, n // max_points)
    rate = getattr(recording, "plot_rate_hz", 0.0) or recording.mouth_rate_hz  # a streamed one: decimated
    t = np.arange(0, n, step) / rate
    ax.plot(t, recording.mouth_pa[::step], lw=0.8, label="measured")
    if recording.target_pa is not None:
        ax.plot(t, recording.target_pa[::step], lw=0.8, ls="--", label="target")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("mouth pressure (Pa)")
    ax.legend(fontsize=8)
    return ax


def save_figures(result: AnalysisResult, directory: str | Path, fmt: str = "png") -> list[Path]:
    """Write transition_diagram, spectrogram and pressure figures; returns the paths."""
    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise InputFileError(f"cannot create figure directory {out}: {e.strerror or e}") from None
    paths = []
    for name, draw in (("transition_diagram", lambda ax: plot_transition_diagram(result, ax)),
                       ("spectrogram", lambda ax: plot_spectrogram(result, ax)),
                       ("pressure", lambda ax: plot_pressure(result.recording, ax))):
        ax = _axes(None)
        draw(ax)
        path = out / f"{name}.{fmt}"
        try:
            ax.figure.savefig(path, dpi=120)
        except OSError as e:
            raise InputFileError(f"cannot write {path}: {e.strerror or e}") from None
        paths.append(path)
    return paths
