"""The sample steps of a stream of consecutive indexes, counted without forming the times.

A run's block samples have times ``t_k = k / rate`` (float64, :func:`artmouth.io._common.block_times`).
The analysis takes a stream's rate as ``1 / median(diff(t))`` over every sample (the steps are not
all the same float: ``t_k`` is rounded). :func:`index_step_counts` gives how often each step value
occurs in ``diff(arange(first, first + n) / rate)``, exactly, in O(number of binades of t) instead of
O(n): inside one binade of width ``2**e`` every ``t_k`` is an integer multiple ``R_k`` of its ulp
``u = 2**(e - 52)``, and ``R_{k+1} - R_k`` is ``round(x + c) - round(x)`` with ``c = 1 / (rate u)``,
so it is ``floor(c)`` or ``floor(c) + 1``; their counts follow from ``R`` at the binade's two ends.
Steps that cross a binade boundary (and the step from 0) are computed one by one.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np


def _t(k: int, rate: float) -> float:
    """``t_k`` as numpy computes it: float64(k) / rate, correctly rounded."""
    return float(k) / rate


def _brute(first: int, n: int, rate: float) -> dict[float, int]:
    d = np.diff(np.arange(first, first + n) / rate)
    vals, counts = np.unique(d, return_counts=True)
    return {float(v): int(c) for v, c in zip(vals.tolist(), counts.tolist(), strict=False)}


def index_step_counts(first: int, n: int, rate: float) -> dict[float, int]:
    """``{step: count}`` of ``np.diff(np.arange(first, first + n) / rate)`` (n - 1 steps; s).

    ``first >= 0``, ``rate > 0`` and finite, ``first + n < 2**53`` (indexes exact in float64)."""
    if n < 2:
        return {}
    if first < 0 or not (math.isfinite(rate) and rate > 0) or first + n >= 1 << 53:
        raise ValueError(f"index_step_counts: first {first}, n {n}, rate {rate}")
    counts: dict[float, int] = {}

    def add(v: float, c: int) -> None:
        if c:
            counts[v] = counts.get(v, 0) + c

    fr = Fraction(rate)
    last = first + n - 1  # steps are k -> k + 1 for k in [first, last)
    k = first
    while k < last:
        tk = _t(k, rate)
        if tk == 0.0:
            add(_t(k + 1, rate) - tk, 1)
            k += 1
            continue
        e = math.frexp(tk)[1]  # tk in [2**(e-1), 2**e)
        top = math.ldexp(1.0, e)
        # K: the last index whose time is still below 2**e (at most `last`)
        kk = min(last, max(k, math.ceil(top * rate) - 1))
        while kk + 1 <= last and _t(kk + 1, rate) < top:
            kk += 1
        while kk > k and _t(kk, rate) >= top:
            kk -= 1
        m = kk - k  # steps inside the binade
        if m:
            u = math.ldexp(1.0, e - 53)
            r0, r1 = int(tk / u), int(_t(kk, rate) / u)
            q = math.floor(1 / (fr * Fraction(u)))
            hi = (r1 - r0) - m * q
            if not 0 <= hi <= m:  # cannot happen for a correctly rounded division; counted instead
                for v, c in _brute(k, m + 1, rate).items():
                    add(v, c)
            else:
                add(float(q) * u, m - hi)
                add(float(q + 1) * u, hi)
        if kk < last:  # the step across the boundary
            add(_t(kk + 1, rate) - _t(kk, rate), 1)
        k = kk + 1
    return counts
