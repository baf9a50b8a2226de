"""Holes in a run's data: found while recovering a file, and while exporting one.

A run's samples sit on a regular grid (``t_s = index / rate``, index from 0), so a
hole is a jump in the index.  A gap is a dict ``start_s`` (first missing sample),
``end_s`` (first sample after the hole, or the recorded end of the run),
``duration_s``, ``control_samples`` (missing, at the control rate) and ``cause``.
"""

from __future__ import annotations

import numpy as np

from ._common import LogClock


def gap(first: int, end: int, rate: float, cause: str) -> dict:
    """The gap of the missing sample indices ``first <= i < end`` at ``rate`` (Hz)."""
    return {
        "start_s": first / rate,
        "end_s": end / rate,
        "duration_s": (end - first) / rate,
        "control_samples": int(end - first),
        "cause": cause,
    }


def gap_text(gaps: list[dict], limit: int = 3) -> str:
    """``1 gap: 1.000-1.840 s (0.840 s lost)``, or several on one line (the first ``limit``)."""
    spans = [f"{g['start_s']:.3f}-{g['end_s']:.3f} s" for g in gaps[:limit]]
    more = f" and {len(gaps) - limit} more" if len(gaps) > limit else ""
    lost = sum(float(g["duration_s"]) for g in gaps)
    return f"{len(gaps)} gap{'s' if len(gaps) != 1 else ''}: {', '.join(spans)}{more} ({lost:.3f} s lost)"


class GapTracker:
    """Follow control blocks in file order; report each jump of the sample index as a gap.

    ``corrupt(offset)`` notes a skipped chunk: it becomes the cause of the next gap.
    """

    def __init__(self):
        self.gaps: list[dict] = []
        self.end_index = 0  # one past the last control sample seen
        self.rate = 0.0
        self.start_ns: int | None = None  # the run's time origin, from the first block's log_time
        self._corrupt: list[int] = []

    def corrupt(self, offset: int) -> None:
        self._corrupt.append(offset)

    def _cause(self) -> str:
        offsets, self._corrupt = self._corrupt, []
        if not offsets:
            return "blocks missing from the file"
        where = ", ".join(str(o) for o in offsets)
        return f"corrupt chunk{'s' if len(offsets) > 1 else ''} at offset{'s' if len(offsets) > 1 else ''} {where}"

    def block(self, first: int, n: int, rate: float, log_ns: int) -> tuple[dict, int] | None:
        """A control block of ``n`` samples from index ``first`` logged at ``log_ns``; returns the gap
        before it and the ``log_time`` of the gap's start (the writer's arithmetic), if there is one."""
        if self.start_ns is None:
            self.start_ns = int(log_ns) - LogClock(0).ns(first, rate)
        found = None
        if first > self.end_index:
            found = self._add(self.end_index, first, rate)
        elif self._corrupt and first == self.end_index:
            self._corrupt = []  # the skipped chunk held no control samples
        self.end_index = max(self.end_index, first + n)
        self.rate = rate
        return found

    def end(self, recorded_end_index: int) -> tuple[dict, int] | None:
        """The data stop here; ``recorded_end_index``: where the original ``run_end`` says they stopped."""
        if self.rate > 0 and recorded_end_index > self.end_index:
            return self._add(self.end_index, recorded_end_index, self.rate)
        return None

    def _add(self, first: int, end: int, rate: float) -> tuple[dict, int]:
        found = gap(first, end, rate, self._cause())
        self.gaps.append(found)
        return found, LogClock(self.start_ns or 0).ns(first, rate)


def jumps(t: np.ndarray, rate: float, before: float | None = None) -> list[tuple[float, float]]:
    """``(start_s, end_s)`` of each hole in the sample times ``t`` (s) at ``rate``; ``before``: the
    last time of the previous piece (a hole between pieces counts)."""
    if len(t) == 0:
        return []
    full = np.concatenate(([before], t)) if before is not None else t
    idx = np.flatnonzero(np.diff(full) > 1.5 / rate)
    return [(float(full[i]) + 1.0 / rate, float(full[i + 1])) for i in idx]
