"""Static thresholds from a staircase run: the regime of each hold, and each change bracketed between two holds.

A staircase (the protocol's ``staircase`` segment) holds the mouth pressure at evenly spaced levels, each for
a settle time and then a measurement window. :func:`hold_regimes` reads the analysis's frame regimes
(``FrameClasses.regime``: the pipe mode nearest the playing frequency, 0 silent or broadband) and theta
over each measurement window: the hold's regime is the most frequent one there, with the fraction of
frames in it. :func:`static_thresholds` walks the holds in the order they were played and brackets every
change of regime between the last hold before it and the first hold after it: the static threshold lies
between their theta, the step is its resolution. A hold whose regime holds fewer than ``min_fraction`` of
its frames is ``mixed`` (it changed during the measurement, or beats): it is reported and a change through
it is bracketed by the holds on either side of it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

MIN_FRACTION = 0.8  #: least fraction of a hold's frames in its regime for the hold to count as steady


@dataclass(frozen=True)
class HoldRegime:
    """One hold: its level, the regime over its measurement window, and theta there."""

    index: int
    level_pa: float
    t_start_s: float  #: start of the measurement window (s)
    t_end_s: float
    theta: float  #: median theta over the window (NaN without frames)
    regime: int  #: most frequent frame regime (0: silent or broadband; -1: no frame)
    fraction: float  #: fraction of the window's frames in that regime
    steady: bool  #: fraction >= MIN_FRACTION

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class StaticThreshold:
    """A change of regime between two steady holds: the threshold lies in [theta_low, theta_high]."""

    direction: str  #: "up" (level rising) or "down"
    from_regime: int
    to_regime: int
    theta_before: float  #: theta of the last steady hold in from_regime
    theta_after: float  #: theta of the first steady hold in to_regime
    level_before_pa: float
    level_after_pa: float

    @property
    def theta(self) -> float:
        """Midpoint of the bracket."""
        return 0.5 * (self.theta_before + self.theta_after)

    @property
    def resolution(self) -> float:
        """Width of the bracket in theta (one step, more when mixed holds lie between)."""
        return abs(self.theta_after - self.theta_before)

    def to_dict(self) -> dict:
        return {**asdict(self), "theta": self.theta, "resolution": self.resolution}


def hold_regimes(t_s: np.ndarray, regime: np.ndarray, theta: np.ndarray, holds, min_fraction: float = MIN_FRACTION
                 ) -> list[HoldRegime]:
    """The regime of each hold ``(t_start_s, t_end_s, level_pa)`` from frames at ``t_s`` (s) with their
    ``regime`` and ``theta``."""
    t_s, regime, theta = np.asarray(t_s, float), np.asarray(regime, int), np.asarray(theta, float)
    out = []
    for k, (t0, t1, level) in enumerate(holds):
        sel = (t_s >= t0) & (t_s < t1)
        if not sel.any():
            out.append(HoldRegime(k, float(level), float(t0), float(t1), float("nan"), -1, 0.0, False))
            continue
        values, counts = np.unique(regime[sel], return_counts=True)
        best = int(np.argmax(counts))
        frac = float(counts[best] / sel.sum())
        out.append(HoldRegime(k, float(level), float(t0), float(t1), float(np.nanmedian(theta[sel])),
                              int(values[best]), frac, frac >= min_fraction))
    return out


def static_thresholds(holds: list[HoldRegime]) -> list[StaticThreshold]:
    """Every change of regime between consecutive steady holds, in playing order (mixed holds skipped)."""
    steady = [h for h in holds if h.steady]
    out = []
    for a, b in zip(steady[:-1], steady[1:], strict=True):
        if a.regime == b.regime:
            continue
        out.append(StaticThreshold("up" if b.level_pa > a.level_pa else "down", a.regime, b.regime, a.theta,
                                   b.theta, a.level_pa, b.level_pa))
    return out


__all__ = ["MIN_FRACTION", "HoldRegime", "StaticThreshold", "hold_regimes", "static_thresholds"]
