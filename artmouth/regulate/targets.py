"""Pressure targets: constant, ramp, up/down ramp, steps, piecewise-linear.

A target is a value: a function of time (s) -> pressure (Pa) with a duration.
It is evaluated from sample indices, so the blocks it produces do not depend on
the block size.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from artmouth.errors import ParameterError
from artmouth.kernels.targets import fill_piecewise as _fill_piecewise


def _check_pressure(name: str, value: float, max_pa: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
        raise ParameterError(name, value, "a finite pressure >= 0 Pa")
    if max_pa is not None and value > max_pa:
        raise ParameterError(name, value, f"<= the rig's safety limit {max_pa:g} Pa")
    return float(value)


def _check_duration(name: str, value: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise ParameterError(name, value, "a finite duration > 0 s")
    return float(value)


@dataclass(frozen=True)
class PiecewiseLinear:
    """Linear interpolation between (time s, pressure Pa) knots; the most general target."""

    times_s: tuple[float, ...]
    pressures_pa: tuple[float, ...]

    def __post_init__(self):
        if len(self.times_s) != len(self.pressures_pa) or len(self.times_s) < 2:
            raise ParameterError("target.points", len(self.times_s), "at least two (time, pressure) pairs")
        for k, p in enumerate(self.pressures_pa):
            _check_pressure(f"target.points[{k}].pressure_pa", p)
        t = np.asarray(self.times_s, dtype=float)
        if not np.all(np.isfinite(t)) or t[0] != 0.0 or np.any(np.diff(t) < 0) or t[-1] <= 0:
            raise ParameterError("target.points.time_s", list(self.times_s),
                                 "non-decreasing times starting at 0 s, ending after 0 s")

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1])

    @property
    def max_pa(self) -> float:
        return float(max(self.pressures_pa))

    def at(self, t_s: np.ndarray) -> np.ndarray:
        """Target pressure (Pa) at times t_s (s); held at the last value afterwards."""
        t = np.asarray(self.times_s)
        p = np.asarray(self.pressures_pa)
        # np.interp needs strictly increasing x for jumps; index the right side of equal times
        idx = np.searchsorted(t, t_s, side="right") - 1
        idx = np.clip(idx, 0, len(t) - 2)
        t0, t1 = t[idx], t[idx + 1]
        p0, p1 = p[idx], p[idx + 1]
        with np.errstate(invalid="ignore", divide="ignore"):
            frac = np.where(t1 > t0, (t_s - t0) / (t1 - t0), 1.0)
        return np.where(t_s >= t[-1], p[-1], p0 + np.clip(frac, 0.0, 1.0) * (p1 - p0))

    def check_limit(self, max_pa: float) -> PiecewiseLinear:
        """Raise :class:`ParameterError` when the target exceeds ``max_pa``."""
        for k, p in enumerate(self.pressures_pa):
            _check_pressure(f"target.points[{k}].pressure_pa", p, max_pa)
        return self

    def blocks(self, rate_hz: float, block_samples: int) -> Iterator[np.ndarray]:
        """Yield the target in blocks of ``block_samples`` samples at ``rate_hz``."""
        n_total = int(round(self.duration_s * rate_hz))
        times = np.asarray(self.times_s, dtype=np.float64)
        values = np.asarray(self.pressures_pa, dtype=np.float64)
        for start in range(0, n_total, block_samples):
            out = np.empty(min(block_samples, n_total - start))
            _fill_piecewise(times, values, start, rate_hz, out)
            yield out

    def n_samples(self, rate_hz: float) -> int:
        return int(round(self.duration_s * rate_hz))


def constant(pressure_pa: float, duration_s: float) -> PiecewiseLinear:
    """Hold a pressure."""
    p = _check_pressure("target.pressure_pa", pressure_pa)
    d = _check_duration("target.duration_s", duration_s)
    return PiecewiseLinear((0.0, d), (p, p))


def ramp(start_pa: float, end_pa: float, duration_s: float, hold_s: float = 0.0) -> PiecewiseLinear:
    """Linear ramp from start to end, then an optional hold at the end value."""
    a = _check_pressure("target.start_pa", start_pa)
    b = _check_pressure("target.end_pa", end_pa)
    d = _check_duration("target.duration_s", duration_s)
    if hold_s:
        h = _check_duration("target.hold_s", hold_s)
        return PiecewiseLinear((0.0, d, d + h), (a, b, b))
    return PiecewiseLinear((0.0, d), (a, b))


def up_down_ramp(low_pa: float, high_pa: float, up_s: float, down_s: float) -> PiecewiseLinear:
    """Ramp from low to high in up_s, then back to low in down_s (the paper's 120 s sweeps)."""
    a = _check_pressure("target.low_pa", low_pa)
    b = _check_pressure("target.high_pa", high_pa)
    if b <= a:
        raise ParameterError("target.high_pa", high_pa, f"> low_pa = {low_pa}")
    u = _check_duration("target.up_s", up_s)
    d = _check_duration("target.down_s", down_s)
    return PiecewiseLinear((0.0, u, u + d), (a, b, a))


def steps(levels_pa: Sequence[float], step_s: float) -> PiecewiseLinear:
    """Staircase: each level held for step_s."""
    if len(levels_pa) < 1:
        raise ParameterError("target.levels_pa", list(levels_pa), "at least one level")
    d = _check_duration("target.step_s", step_s)
    times, values = [], []
    for k, level in enumerate(levels_pa):
        p = _check_pressure(f"target.levels_pa[{k}]", level)
        times += [k * d, (k + 1) * d]
        values += [p, p]
    return PiecewiseLinear(tuple(times), tuple(values))


def concatenate(parts: Sequence[PiecewiseLinear]) -> PiecewiseLinear:
    """Play targets one after the other."""
    times, values, offset = [], [], 0.0
    for part in parts:
        times += [offset + t for t in part.times_s]
        values += list(part.pressures_pa)
        offset += part.duration_s
    return PiecewiseLinear(tuple(times), tuple(values))


