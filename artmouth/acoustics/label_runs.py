"""Run-length helpers on per-frame label arrays."""

from __future__ import annotations

import numpy as np


def runs(labels: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maximal runs of equal values: ``(start, stop, value)`` with stop exclusive."""
    a = np.asarray(labels)
    if len(a) == 0:
        e = np.zeros(0, dtype=np.int64)
        return e, e, a[:0]
    change = np.flatnonzero(a[1:] != a[:-1]) + 1
    start = np.concatenate(([0], change))
    stop = np.concatenate((change, [len(a)]))
    return start, stop, a[start]


def fill_short_runs(mask: np.ndarray, min_len: int, value: bool) -> np.ndarray:
    """Copy of boolean ``mask`` where runs equal to ``value`` shorter than ``min_len``
    frames are flipped (e.g. close short gaps, or drop short bursts)."""
    out = np.asarray(mask, bool).copy()
    start, stop, val = runs(out)
    for s, e, v in zip(start, stop, val, strict=False):
        if v == value and e - s < min_len:
            out[s:e] = not value
    return out
