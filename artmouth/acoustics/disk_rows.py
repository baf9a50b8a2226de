"""Per-frame numbers of a long stream kept out of the process's memory, or thinned.

:class:`_RowFile`: float64 rows appended to an anonymous temporary file; :class:`DiskRows`: a read-only
2-D array view of it (rows read on indexing); :class:`DiskJetFrames`: :class:`.jet.JetFrames` whose Pm
lives in such a file; :class:`_Decimated`: every ``step``-th item of a stream, at most ``2 * limit``
kept (for the figures).
"""

from __future__ import annotations

import numpy as np


class _RowFile:
    """Rows of float64 appended to an anonymous temporary file (page cache, not the
    process's memory), read back by row range."""

    def __init__(self, n_cols: int):
        import tempfile

        self.f = tempfile.TemporaryFile(prefix="artmouth-stream-")
        self.n_cols, self.rows = n_cols, 0

    def append(self, a: np.ndarray) -> None:
        a = np.ascontiguousarray(a, dtype=np.float64).reshape(-1, self.n_cols)
        self.f.seek(0, 2)
        self.f.write(a.tobytes())
        self.rows += len(a)

    def read(self, r0: int, r1: int) -> np.ndarray:
        r0, r1 = max(0, r0), min(self.rows, r1)
        if r1 <= r0:
            return np.zeros((0, self.n_cols))
        self.f.flush()
        self.f.seek(r0 * self.n_cols * 8)
        return np.fromfile(self.f, np.float64, (r1 - r0) * self.n_cols).reshape(-1, self.n_cols)


class DiskRows:
    """A read-only 2-D float64 array kept in a temporary file: ``a[i0:i1, k]`` and
    ``a[i0:i1]`` read only those rows; ``np.asarray(a)`` reads them all (the figures)."""

    def __init__(self, rows: _RowFile, n_rows: int, col: int | None = None):
        self._rows, self._n, self._col = rows, n_rows, col
        self.dtype = np.dtype(np.float64)

    @property
    def shape(self):
        return (self._n,) if self._col is not None else (self._n, self._rows.n_cols)

    def __len__(self):
        return self._n

    def _read(self, r0, r1):
        a = self._rows.read(r0, min(r1, self._n))
        return a[:, self._col] if self._col is not None else a

    def __getitem__(self, key):
        rows, rest = (key[0], key[1:]) if isinstance(key, tuple) else (key, ())
        if isinstance(rows, slice):
            r0, r1, step = rows.indices(self._n)
            a = self._read(r0, r1)[::step] if step > 0 else np.asarray(self)[rows]
        else:
            a = np.asarray(self)[rows]
        return a[(slice(None),) + rest] if rest else a

    def __array__(self, dtype=None, copy=None):
        a = self._read(0, self._n)
        return a if dtype is None else a.astype(dtype)


class DiskJetFrames:
    """:class:`.jet.JetFrames` whose Pm lives in a temporary file (the one-period grid
    of a long recording): arrays computed when read."""

    def __init__(self, t_s: np.ndarray, pm: DiskRows | None, f1_hz: float, W_m: float | None, rho: float):
        self.t_s, self._pm, self._c = t_s, pm, (f1_hz, W_m, rho)

    @property
    def pm_pa(self) -> np.ndarray:
        return np.full(len(self.t_s), np.nan) if self._pm is None else np.asarray(self._pm)

    @property
    def uj_m_s(self) -> np.ndarray:
        return np.sqrt(2.0 * np.maximum(self.pm_pa, 0.0) / self._c[2])

    @property
    def theta(self) -> np.ndarray:
        f1, W, _ = self._c
        return self.uj_m_s / (f1 * W) if W is not None else np.full(len(self.t_s), np.nan)


class _Decimated:
    """Every ``step``-th item of a stream, at most ``2 * limit`` kept (the step doubles)."""

    parts: list[np.ndarray]

    def __init__(self, limit: int):
        self.limit, self.step, self.count, self.parts, self.kept = limit, 1, 0, [], 0

    def add(self, rows: np.ndarray) -> None:
        n = len(rows)
        first = (-self.count) % self.step
        if first < n:
            part = np.array(rows[first::self.step])
            self.parts.append(part)
            self.kept += len(part)
        self.count += n
        if self.kept > 2 * self.limit:
            a = np.concatenate(self.parts)[::2].copy()
            self.parts, self.kept = [a], len(a)
            self.step *= 2

    def array(self, empty_shape=(0,), dtype=np.float64) -> np.ndarray:
        return np.concatenate(self.parts) if self.parts else np.zeros(empty_shape, dtype)
