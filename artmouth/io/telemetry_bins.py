"""The 1 kHz telemetry's bins: means of the control signals over each millisecond of run time.

Millisecond ``k`` holds the control samples ``i`` with ``floor(i * 1000 / rate) == k`` (exact integer
arithmetic on the rate's fraction, so no drift over a run). :class:`artmouth.io.writer.RunWriter` pushes
every block through one :class:`MsBinner` in its writer thread and writes the means on ``/telemetry``.
"""

from __future__ import annotations

import numpy as np


class MsBinner:
    """Means of the control signals over each millisecond of run time.

    Millisecond ``k`` holds the samples ``i`` with ``floor(i * 1000 / rate) == k``.
    Samples of an incomplete millisecond wait for the next block; a gap in the
    sample indices (dropped block) or the end of the run closes it as it is.
    """

    def __init__(self, n_signals: int):
        self.n = n_signals
        self.rate: float | None = None
        self.pending = np.empty((n_signals, 0))
        self.pending_start = 0

    def _first(self, k: int) -> int:  # first sample index of millisecond k
        num, den = self._frac
        return -((-k * num) // (1000 * den))

    def _bin(self, i: int) -> int:
        num, den = self._frac
        return (i * 1000 * den) // num

    def push(self, start: int, rate: float, data: np.ndarray):
        out = []
        if self.rate is not None and (rate != self.rate or start != self.pending_start + self.pending.shape[1]):
            out.append(self.close())
        if self.rate is None:
            from fractions import Fraction

            f = Fraction(rate)
            self.rate, self._frac = rate, (f.numerator, f.denominator)
        if self.pending.shape[1]:
            data = np.concatenate([self.pending, data], axis=1)
            start = self.pending_start
        end = start + data.shape[1]
        k0, k_end = self._bin(start), self._bin(end)
        num, den = self._frac
        if (k_end + 1) * num < 1 << 62:  # the first sample of each millisecond, as _first, in one numpy pass
            ks = np.arange(k0, k_end + 1, dtype=np.int64)
            b = np.maximum(-((-ks * num) // (1000 * den)) - start, 0)
        else:  # a rate whose exact fraction would overflow int64
            b = np.asarray([max(self._first(k) - start, 0) for k in range(k0, k_end + 1)])
        last = int(b[-1])
        if k_end > k0:
            sums = np.add.reduceat(data[:, : b[-1]], b[:-1], axis=1)
            out.append((np.arange(k0, k_end), sums / np.diff(b)))
        self.pending = data[:, last:]
        self.pending_start = start + last
        return out

    def close(self):
        """Emit the incomplete millisecond, if any, and reset."""
        res = None
        if self.pending.shape[1]:
            k = self._bin(self.pending_start)
            res = (np.array([k]), self.pending.mean(axis=1, keepdims=True))
        self.pending = np.empty((self.n, 0))
        self.rate = None
        return res
