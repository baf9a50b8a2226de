"""The branch diagram as a result: JSON, a pandas table and a figure (stable solid, unstable dashed).

Levels are amplitudes in dB re 20 uPa of the microphone pressure, per pipe mode: the strongest
harmonic within 6 % of the mode's frequency, as the analysis measures mode amplitudes
(:func:`artmouth.acoustics.stft.mode_amplitudes`); NaN when no harmonic falls near the mode (pipe
mode 1 on the regime-2 branch).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from artmouth.errors import InputFileError, OutputFileError

SCHEMA = "artmouth.branches/1"


def _none(v):
    return None if isinstance(v, float) and not math.isfinite(v) else v


@dataclass
class Branch:
    """One periodic branch: per point theta, frequency (Hz), per-mode levels, stability, events."""

    regime: int
    theta: np.ndarray
    f_hz: np.ndarray
    mode_db: np.ndarray  #: points x pipe modes (dB re 20 uPa, amplitude)
    harmonic_db: np.ndarray  #: points x first 8 harmonics (dB re 20 uPa, amplitude)
    stable: list  #: per point True/False (None: not computed)
    max_real_exponent: np.ndarray  #: largest real part of the non-trivial Floquet exponents (1/s)
    flow_amplitude_m3_s: np.ndarray  #: amplitude of the fundamental of the window flow
    mode_hz: list[float] = field(default_factory=list)
    #: the stability changes located by bisection (diagram._refine_change); empty: not refined
    refined_changes: list[dict] = field(default_factory=list)

    @classmethod
    def from_rows(cls, regime, rows, mode_hz) -> Branch:
        th, f, modes, lev, stable, worst, qa = zip(*rows, strict=False)
        return cls(regime, np.array(th), np.array(f), np.array(modes), np.array(lev), list(stable),
                   np.array(worst, dtype=float), np.array(qa), list(mode_hz))

    def folds(self) -> list[float]:
        """Theta where the branch turns back (dtheta changes sign along the branch)."""
        d = np.diff(self.theta)
        i = np.where(np.sign(d[1:]) * np.sign(d[:-1]) < 0)[0] + 1
        return [float(self.theta[k]) for k in i]

    def stability_changes(self) -> list[dict]:
        """Points where the stability flips: theta midway between the two points on each side (by
        bisection when :attr:`refined_changes` holds them)."""
        if self.refined_changes:
            return self.refined_changes
        out = []
        for k in range(1, len(self.stable)):
            a, b = self.stable[k - 1], self.stable[k]
            if a is not None and b is not None and a != b:
                out.append({"theta": float(0.5 * (self.theta[k - 1] + self.theta[k])),
                            "between": [float(self.theta[k - 1]), float(self.theta[k])],
                            "to": "stable" if b else "unstable"})
        return out

    def stable_range(self) -> tuple[float, float] | None:
        """(min, max) theta of the stable points (None if none)."""
        s = np.array([bool(v) for v in self.stable])
        return (float(self.theta[s].min()), float(self.theta[s].max())) if s.any() else None

    def to_dict(self) -> dict:
        return {"regime": self.regime, "mode_hz": self.mode_hz,
                "theta": self.theta.tolist(), "f_hz": self.f_hz.tolist(),
                "mode_db": [[_none(float(v)) for v in row] for row in self.mode_db],
                "harmonic_db": [[_none(float(v)) for v in row] for row in self.harmonic_db],
                "stable": self.stable, "max_real_exponent": [_none(float(v)) for v in self.max_real_exponent],
                "flow_amplitude_m3_s": self.flow_amplitude_m3_s.tolist(),
                "folds": self.folds(), "stability_changes": self.stability_changes(),
                "refined_changes": self.refined_changes}

    @classmethod
    def from_dict(cls, d: dict) -> Branch:
        f = lambda rows: np.array([[np.nan if v is None else v for v in r] for r in rows], dtype=float)  # noqa
        return cls(int(d["regime"]), np.array(d["theta"], float), np.array(d["f_hz"], float), f(d["mode_db"]),
                   f(d["harmonic_db"]), list(d["stable"]),
                   np.array([np.nan if v is None else v for v in d["max_real_exponent"]], float),
                   np.array(d["flow_amplitude_m3_s"], float), list(d.get("mode_hz", [])),
                   list(d.get("refined_changes", [])))


@dataclass
class Branches:
    """The diagram: its branches and what it was computed on (``meta``)."""

    branches: list[Branch]
    meta: dict

    def branch(self, regime: int) -> Branch:
        for b in self.branches:
            if b.regime == regime:
                return b
        raise KeyError(regime)

    def to_dict(self) -> dict:
        return {"schema": SCHEMA, **self.meta, "branches": [b.to_dict() for b in self.branches]}

    def write_json(self, path) -> None:
        try:
            Path(path).write_text(json.dumps(self.to_dict(), indent=1))
        except OSError as exc:
            raise OutputFileError(f"cannot write {path}: {exc.strerror}") from None

    @classmethod
    def read_json(cls, path) -> Branches:
        try:
            d = json.loads(Path(path).read_text())
        except (OSError, ValueError) as exc:
            raise InputFileError(f"{path}: not a readable branches JSON ({exc})") from None
        if d.get("schema") != SCHEMA:
            raise InputFileError(f"{path}: schema {d.get('schema')!r} is not {SCHEMA}")
        meta = {k: v for k, v in d.items() if k not in ("schema", "branches")}
        return cls([Branch.from_dict(b) for b in d["branches"]], meta)

    def to_pandas(self):
        """One row per branch point: regime, point, theta, f_hz, mode_<n>_db, stable, max_real_exponent."""
        import pandas as pd

        rows = []
        for b in self.branches:
            for k in range(len(b.theta)):
                row = {"regime": b.regime, "point": k, "theta": float(b.theta[k]), "f_hz": float(b.f_hz[k])}
                row.update({f"mode_{n + 1}_db": float(v) for n, v in enumerate(b.mode_db[k])})
                row.update({"stable": b.stable[k], "max_real_exponent": float(b.max_real_exponent[k])})
                rows.append(row)
        return pd.DataFrame(rows)

    def plot(self, ax=None, modes: tuple[int, ...] = (1, 2), over: dict | None = None):
        """Mode amplitudes against theta: one colour per pipe mode, a marker style per regime, stable
        solid, unstable dashed (stability not computed: dotted). ``over``: an analysis JSON (a ramp's,
        :meth:`AnalysisResult.to_dict`) whose regime changes are drawn as labelled vertical lines."""
        if ax is None:  # a Figure on the Agg canvas, no pyplot (as the analysis figures)
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            fig = Figure(figsize=(7.0, 4.2))
            FigureCanvasAgg(fig)
            ax = fig.add_subplot()
        colours = ("tab:blue", "tab:red", "tab:green", "tab:purple")
        widths = {1: 1.8, 2: 1.1}
        top = -np.inf
        for b in self.branches:
            st = np.array([-1 if v is None else int(bool(v)) for v in b.stable])
            for mode in modes:
                y = b.mode_db[:, mode - 1]
                # one line per run of points of the same stability (dashes must not restart per segment)
                start = 0
                for k in range(1, len(b.theta) + 1):
                    if k < len(b.theta) and st[k] == st[start]:
                        continue
                    seg = slice(start, min(k + 1, len(b.theta)))
                    ls = "-" if st[start] == 1 else ("--" if st[start] == 0 else ":")
                    ax.plot(b.theta[seg], y[seg], ls=ls, color=colours[(mode - 1) % 4], lw=widths.get(b.regime, 1.0))
                    start = k
                if np.isfinite(y).any():
                    ax.plot([], [], color=colours[(mode - 1) % 4], lw=widths.get(b.regime, 1.0),
                            label=f"regime {b.regime}: mode {mode}")
                    top = max(top, float(np.nanmax(y)))
        ax.plot([], [], "k-", label="stable")
        ax.plot([], [], "k--", label="unstable")
        if over is not None:
            for tr in over.get("transitions", []):
                th = tr.get("theta")
                if th is None:
                    continue
                up = tr.get("direction") == "up"
                ax.axvline(th, color="0.3" if up else "0.6", lw=0.8, ls="-." if up else ":")
                ax.annotate(f"ramp {tr.get('direction')} {tr.get('from_regime')}\u2192{tr.get('to_regime')}",
                            (th, 1.0), xycoords=("data", "axes fraction"), rotation=90, va="top", ha="right",
                            fontsize=6, color="0.3")
        if np.isfinite(top):
            ax.set_ylim(top - 60.0, top + 8.0)
        ax.set_xlabel(r"dimensionless jet velocity $\theta = U_j/(f_1 W)$")
        ax.set_ylabel("amplitude (dB re 20 \u00b5Pa)")
        ax.set_title(f"periodic branches: {self.meta.get('geometry')}, {self.meta.get('fingering')}", fontsize=9,
                     loc="left")
        ax.legend(fontsize=7, loc="lower right", ncols=2)
        return ax
