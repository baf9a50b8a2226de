"""A progress bar on stderr for runs (live regulation error included)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

from artmouth.engine.stats import ErrorStats


class ProgressBar:
    """Redraws one line on a terminal (at most 10 times a second); prints every 10 % otherwise."""

    def __init__(self, label: str, width: int = 30, stream: TextIO | None = None):
        self.label, self.width = label, width
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self._last_draw = 0.0
        self._last_decile = -1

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
        text = (f"{self.label} [{bar}] {frac:4.0%} {t_s:7.1f}/{total_s:.1f} s  "
                f"rms error {stats.rms:6.2f} Pa")
        self.stream.write(("\r" + text) if self.tty else text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")
            self.stream.flush()
