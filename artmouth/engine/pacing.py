"""Pacing a simulated run at the rig's real speed (``--realtime``) or a multiple of it (``--speed X``).

A simulated rig computes a block of control periods far faster than the rig would run them.
:class:`Pacer` is a subscriber that holds each block until the wall clock reaches the block's
end in run time divided by the speed: the data of a block is handed on when a real rig would
have delivered it (its last period done). The engine kicks its stall watchdog before handing a
block on, so a paced block waits at most its own length / speed; :func:`check_speed` refuses a
speed at which that wait nears the watchdog's timeout.

A loop that falls behind (a stall, an injected ``stall`` fault, a slow machine) does not catch
up in a burst: past ``max_lag_s`` behind, the pacing restarts from the late block, as a real
rig's clock would go on from where it is.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from artmouth.engine.core import Start, Subscriber
from artmouth.errors import ParameterError
from artmouth.signals import SignalBlock

MAX_SPEED = 1000.0  #: fastest --speed (x real time); a simulation runs unpaced without it
MIN_SPEED = 0.01  #: slowest --speed (x real time)


def check_speed(speed: float, block_ms: float, watchdog_s: float) -> float:
    """``speed`` as a float if it is a finite number in [MIN_SPEED, MAX_SPEED] at which a paced block
    (``block_ms`` ms of run, waiting ``block_ms / speed`` ms) stays under half the ``watchdog_s`` (s)."""
    if not (isinstance(speed, (int, float)) and math.isfinite(speed) and MIN_SPEED <= speed <= MAX_SPEED):
        raise ParameterError("--speed", speed, f"a finite multiple of real time in {MIN_SPEED:g} .. {MAX_SPEED:g}")
    wait_s = block_ms * 1e-3 / speed
    if wait_s > 0.5 * watchdog_s:
        raise ParameterError("--speed", speed, f">= {2e-3 * block_ms / watchdog_s:g}: a {block_ms:g} ms block would "
                             f"wait {wait_s:g} s, more than half the stall watchdog (safety.watchdog_s = "
                             f"{watchdog_s:g} s)")
    return float(speed)


class Pacer(Subscriber):
    """Holds every block until ``origin + t_end / speed`` on the wall clock (s).

    ``speed``: run seconds per wall second (1.0: real time). ``clock`` and ``sleep`` are the
    wall clock and its wait (``time.perf_counter``, ``time.sleep``); ``max_lag_s``: how far
    behind (wall s) the pacing may fall before it restarts from the late block.
    """

    def __init__(self, speed: float = 1.0, *, max_lag_s: float = 0.5,
                 clock: Callable[[], float] = time.perf_counter, sleep: Callable[[float], None] = time.sleep):
        if not (math.isfinite(speed) and speed > 0):
            raise ParameterError("speed", speed, "a finite positive multiple of real time")
        self.speed, self.max_lag_s = float(speed), float(max_lag_s)
        self._clock, self._sleep = clock, sleep
        self._origin: float | None = None  #: wall time (s) of run time 0
        self.slept_s = 0.0  #: total wall time spent waiting (s)
        self.restarts = 0  #: how often the pacing fell behind by more than max_lag_s and restarted

    def start(self, doc: Start) -> None:
        self._origin = None

    def block(self, block: SignalBlock, segment: int | None) -> None:
        rate = block.control_rate_hz
        now = self._clock()
        if self._origin is None:  # the first block: its start is now
            self._origin = now - block.start_index / rate / self.speed
        due = self._origin + (block.start_index + block.n) / rate / self.speed
        wait = due - now
        if wait > 0:
            self._sleep(wait)
            self.slept_s += wait
        elif -wait > self.max_lag_s:  # behind: go on from here, no burst to catch up
            self._origin -= wait
            self.restarts += 1
