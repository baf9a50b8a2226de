"""A progress bar on stderr for runs: the live regulation error, or the measured pressure of an open-loop run.

:class:`RunProgress` feeds a :class:`ProgressBar` from a run's documents. The bar's total is
the plan's longest duration until a segment ends: a ``wait_until_settled`` segment that settles
before its timeout shortens the run, and the total becomes the time reached plus what the
remaining segments plan, so that a run that completes ends at 100 %.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

import numpy as np

from artmouth.engine.core import Start, Stop, Subscriber
from artmouth.engine.stats import ErrorStats
from artmouth.signals import SignalBlock


class ProgressBar:
    """Redraws one line on a terminal (at most 10 times a second); prints every 10 % otherwise.

    The line ends with the run's rms tracking error (Pa), or, when :attr:`open_loop` is set
    (no target is tracked), with :attr:`measured_pa`, the mouth pressure measured last (Pa).
    """

    def __init__(self, label: str, width: int = 30, stream: TextIO | None = None):
        self.label, self.width = label, width
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self._last_draw = 0.0
        self._last_decile = -1
        self.open_loop = False
        self.measured_pa = float("nan")

    def __call__(self, t_s: float, total_s: float, stats: ErrorStats) -> None:
        frac = min(t_s / total_s, 1.0) if total_s > 0 else 1.0
        now = time.monotonic()
        decile = int(frac * 10)
        if self.tty and now - self._last_draw < 0.1 and frac < 1.0:
            return
        if not self.tty and decile == self._last_decile:
            return
        self._last_draw, self._last_decile = now, decile
        filled = int(round(frac * self.width))
        bar = "#" * filled + "-" * (self.width - filled)
        what = (f"Pm {self.measured_pa:6.1f} Pa measured (open loop)" if self.open_loop
                else f"rms error {stats.rms:6.2f} Pa")
        text = f"{self.label} [{bar}] {frac:4.0%} {t_s:7.1f}/{total_s:.1f} s  {what}"
        self.stream.write(("\r" + text) if self.tty else text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()


class RunProgress(Subscriber):
    """Draws ``bar`` after every trajectory block, with the total corrected as segments end and
    the bar completed (100 %) when the run completes."""

    def __init__(self, bar: ProgressBar):
        self.bar = bar
        self.stats = ErrorStats()
        self.total_s = 0.0
        self._planned: list[float] = []  #: planned duration of each segment (s; a settle: its timeout)
        self._t_s = 0.0

    def start(self, doc: Start) -> None:
        self._planned = [s.duration_s for s in doc.plan.segments]
        self.total_s = doc.plan.duration_s
        self.bar.open_loop = doc.plan.controller.open_loop

    def block(self, block: SignalBlock, segment: int | None) -> None:
        if segment is None:
            return
        pm = block.control["pm_measured_pa"]
        self.stats.add(pm - block.control["target_pa"])
        if block.n:
            self.bar.measured_pa = float(np.mean(pm))
        self._t_s = (block.start_index + block.n) / block.control_rate_hz
        self.bar(self._t_s, self.total_s, self.stats)

    def event(self, kind: str, t_s: float, fields: dict[str, Any]) -> None:
        if kind == "segment_end":  # what is left: the time reached and the later segments' plans
            self.total_s = max(t_s + sum(self._planned[int(fields["index"]) + 1:]), t_s)

    def stop(self, doc: Stop) -> None:
        if doc.status == "complete" and doc.duration_s > 0:
            self.bar(doc.duration_s, doc.duration_s, self.stats)
