"""Sweep segmentation from Pm: any number of up/down sweeps, plateaus, holds."""

import numpy as np
import pytest

from artmouth.acoustics.sweeps import segment_sweeps

HOP = 0.01


def _seg(pm):
    t = np.arange(len(pm)) * HOP
    return segment_sweeps(t, pm, HOP, 0.25, 0.1)


@pytest.mark.parametrize("cycles", [1, 2, 5])
def test_triangles_give_alternating_sweeps(cycles):
    t = np.arange(int(60 / HOP)) * HOP
    tri = 1 - np.abs(2 * ((t * cycles / 60) % 1) - 1)
    pm = 5 + 300 * tri + np.random.default_rng(cycles).normal(0, 2, len(t))
    sweeps = _seg(pm)
    assert [s.direction for s in sweeps] == ["up", "down"] * cycles
    turns = [s.t_start_s for s in sweeps[1:]]
    np.testing.assert_allclose(turns, np.arange(1, 2 * cycles) * 30 / cycles, atol=0.3)
    assert sweeps[0].start == 0 and sweeps[-1].stop == len(t)
    assert all(a.stop == b.start for a, b in zip(sweeps, sweeps[1:], strict=False))


def test_plateau_between_ramps_and_hold():
    up = np.linspace(0, 200, 1000)
    pm = np.concatenate([up, np.full(500, 200.0), up[::-1]])
    assert [s.direction for s in _seg(pm)] == ["up", "down"]
    assert [s.direction for s in _seg(np.full(800, 90.0) + np.random.default_rng(0).normal(0, 0.3, 800))] == ["hold"]


def _tr(direction, a, b, theta, sweep):
    from artmouth.acoustics.transitions import Transition

    return Transition(direction=direction, from_regime=a, to_regime=b, theta=theta, theta_uncertainty=0.01,
                      pressure_pa=theta * 20.0, time_s=theta, time_uncertainty_s=0.01, sweep=sweep,
                      via_nonperiodic_s=0.0)


def test_hysteresis_branch_is_the_highest_theta_change_of_each_sweep():
    """A sweep that changes 1 -> 2 at a mode-2 whistle tone (theta 2.6) and again at the regime change
    (theta 12.0) has one hysteresis branch, the regime change; several sweeps average their branches."""
    from artmouth.acoustics.transitions import hysteresis, hysteresis_branches

    trs = [_tr("up", 1, 2, 2.6, 0), _tr("up", 2, 1, 3.3, 0), _tr("up", 1, 2, 12.0, 0),
           _tr("down", 2, 1, 8.8, 1), _tr("down", 1, 2, 3.2, 1), _tr("down", 2, 1, 2.4, 1),
           _tr("up", 1, 2, 11.0, 2), _tr("down", 2, 1, 9.2, 3)]
    branches = hysteresis_branches(trs)
    assert [t.theta for t in branches[(1, 2)]["up"]] == [12.0, 11.0]
    assert [t.theta for t in branches[(1, 2)]["down"]] == [8.8, 9.2]
    h = next(h for h in hysteresis(trs) if (h.from_regime, h.to_regime) == (1, 2))
    assert h.theta_up == pytest.approx(11.5) and h.theta_down == pytest.approx(9.0) and h.width == pytest.approx(2.5)
