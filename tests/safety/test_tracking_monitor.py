"""The regulation-lost monitor: a run of bad samples counted across blocks, broken by one good sample."""

import numpy as np
import pytest

from artmouth.engine.safety import TrackingMonitor


def test_a_bad_run_spanning_blocks_trips_after_hold_and_one_good_sample_resets_it():
    mon = TrackingMonitor(tolerance_pa=5.0, hold_s=0.01, rate_hz=25_000.0)  # 250 samples
    target = np.full(100, 20.0)  # limit max(5, 2) = 5 Pa
    assert not mon.update(np.full(100, 1.0), target) and mon.run == 0
    bad = np.full(100, 6.0)
    bad[-1] = -7.5
    assert not mon.update(bad, target) and mon.run == 100 and mon.worst == 7.5
    assert not mon.update(np.full(100, 6.0), target) and mon.run == 200
    assert mon.update(np.full(100, 6.0), target) and mon.run == 300  # 12 ms > 10 ms
    assert not mon.oscillating
    mon = TrackingMonitor(tolerance_pa=5.0, hold_s=0.01, rate_hz=25_000.0)
    e = np.full(100, 9.0)
    e[49] = 0.0  # one good sample: the run restarts after it
    assert not mon.update(e, target) and mon.run == 50 and mon.worst == 9.0


def test_an_oscillation_is_lost_regulation_though_its_error_crosses_zero():
    """Bad in at least half of the last hold_s, with no run of hold_s: an oscillation (a limit cycle the
    flow-limit interlock keeps below the trips); bad in less than half: not lost."""
    rate, hold = 25_000.0, 0.01  # 250 samples
    target = np.full(1000, 20.0)
    t = np.arange(1000) / rate
    cycle = 9.0 * np.sin(2 * np.pi * 1000.0 * t)  # +-9 Pa around the target, limit 5 Pa: out 63 % of the time
    mon = TrackingMonitor(tolerance_pa=5.0, hold_s=hold, rate_hz=rate)
    assert mon.update(cycle, target) and mon.oscillating and mon.run < 250
    assert "an oscillation" in mon.describe(5.0, hold) and mon.worst == pytest.approx(9.0, abs=0.05)
    one_sided = np.where(np.arange(1000) % 5 < 3, 9.0, 0.0)  # out 60 % of the time, always above: no oscillation
    mon = TrackingMonitor(tolerance_pa=5.0, hold_s=hold, rate_hz=rate)
    assert mon.update(one_sided, target) and not mon.oscillating and mon.fraction == pytest.approx(0.6, abs=0.01)
    assert "oscillation" not in mon.describe(5.0, hold) and "in 60 % of the last 0.01 s" in mon.describe(5.0, hold)
    sparse = np.where(np.arange(1000) % 5 < 2, 9.0, 0.0)  # bad 40 % of the time
    mon = TrackingMonitor(tolerance_pa=5.0, hold_s=hold, rate_hz=rate)
    assert not mon.update(sparse, target)


def test_the_limit_is_ten_percent_of_the_target_above_the_tolerance_and_nan_is_not_bad():
    mon = TrackingMonitor(tolerance_pa=5.0, hold_s=1.0, rate_hz=25_000.0)
    target = np.full(10, 300.0)  # limit 30 Pa
    mon.update(np.full(10, 29.0), target)
    assert mon.run == 0
    mon.update(np.full(10, 31.0), target)
    assert mon.run == 10
    e = np.full(10, 31.0)
    e[-1] = np.nan
    mon.update(e, target)
    assert mon.run == 0
