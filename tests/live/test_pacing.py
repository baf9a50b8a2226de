"""The pacer (artmouth/engine/pacing.py) on a fake clock: each block is held until its end in run time / speed,
a late loop goes on without a burst, and the speeds a run may ask for."""

from __future__ import annotations

import numpy as np
import pytest

from artmouth.engine.pacing import Pacer, check_speed
from artmouth.errors import ParameterError
from artmouth.signals import SignalBlock


class Clock:
    def __init__(self) -> None:
        self.t = 100.0
        self.waits: list[float] = []

    def __call__(self) -> float:
        return self.t

    def sleep(self, s: float) -> None:
        self.waits.append(s)
        self.t += s


def _block(start: int, n: int, rate: float = 1000.0) -> SignalBlock:
    return SignalBlock(start, rate, {"target_pa": np.zeros(n), "pm_measured_pa": np.zeros(n)}, 0, 0.0, {})


def test_blocks_are_held_until_their_end_at_the_pace():
    clock = Clock()
    p = Pacer(2.0, clock=clock, sleep=clock.sleep)
    p.start(None)  # the pacer reads nothing of the Start
    p.block(_block(0, 40), 0)  # 40 ms of run at x2: held 20 ms from the first block's arrival
    assert clock.waits == [pytest.approx(0.02)]
    clock.t += 0.005  # the next block took 5 ms to compute
    p.block(_block(40, 40), 0)
    assert clock.waits[-1] == pytest.approx(0.015) and clock.t == pytest.approx(100.04)
    assert p.slept_s == pytest.approx(0.035) and p.restarts == 0


def test_a_late_loop_goes_on_from_where_it_is_without_a_burst():
    clock = Clock()
    p = Pacer(1.0, clock=clock, sleep=clock.sleep, max_lag_s=0.5)
    p.start(None)
    p.block(_block(0, 100), 0)  # held 0.1 s
    clock.t += 2.0  # a 2 s stall
    p.block(_block(100, 100), 0)  # 1.9 s behind: no wait, the pacing restarts from here
    assert len(clock.waits) == 1 and p.restarts == 1
    p.block(_block(200, 100), 0)  # paced again: 0.1 s after the late block
    assert clock.waits[-1] == pytest.approx(0.1)
    clock.t += 0.3  # 0.2 s late: within max_lag_s, no restart and no wait
    p.block(_block(300, 100), 0)
    p.block(_block(400, 100), 0)  # still 0.1 s late: no wait
    assert p.restarts == 1 and len(clock.waits) == 2
    p.block(_block(500, 100), 0)  # caught up: due exactly now (the lag was absorbed, nothing sent in a burst)
    p.block(_block(600, 100), 0)  # on the schedule again: held 0.1 s
    assert len(clock.waits) == 3 and clock.waits[-1] == pytest.approx(0.1) and clock.t == pytest.approx(102.6)


def test_speeds_a_run_may_use():
    assert check_speed(1.0, 40.0, 2.0) == 1.0 and check_speed(1000, 40.0, 2.0) == 1000.0
    assert check_speed(0.04, 40.0, 2.0) == 0.04  # a 40 ms block waits 1 s = half the 2 s watchdog
    for bad in (0.0, -1.0, float("nan"), float("inf"), 1001.0, 0.001):
        with pytest.raises(ParameterError, match="--speed"):
            check_speed(bad, 40.0, 2.0)
    with pytest.raises(ParameterError, match="half the stall watchdog"):
        check_speed(0.03, 40.0, 2.0)
    with pytest.raises(ParameterError):
        Pacer(0.0)
