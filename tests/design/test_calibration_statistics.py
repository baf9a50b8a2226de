"""The recorder fit's statistics (issue 29 item 1) on synthetic models of known answer: the cache, the noise
seeds, the sensitivity step against the roughness, the standard error from the seed scatter, the refusals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from artmouth.experiments import recorder_calibration as rc

BOUNDS = {"a": (0.0, 1.0), "b": (0.0, 2.0)}


def linear_model(slopes: dict[str, tuple[float, float]], sd=(0.01, 0.03), calls=None):
    """theta_up = 10 + sum s_up x, theta_down = 8 + sum s_down x, plus noise of ``sd`` drawn from the seed and
    the point (a one-seed objective is rough: its noise changes from point to point, as the model's does)."""
    def run(values, seed):
        if calls is not None:
            calls.append((tuple(values.values()), seed))
        n = np.random.default_rng([seed, *(int(round(v * 1e6)) for v in values.values())]).standard_normal(2)
        up = 10.0 + sum(slopes[k][0] * v for k, v in values.items()) + sd[0] * n[0]
        down = 8.0 + sum(slopes[k][1] * v for k, v in values.items()) + sd[1] * n[1]
        return {"theta_up": up, "theta_down": down}, {"theta_up": 0.0, "theta_down": 0.0}
    return run


def test_noise_seeds_never_take_the_runs_own():
    assert rc.noise_seeds(None, 3) == [rc.OBJECTIVE_SEED, rc.OBJECTIVE_SEED + 1, rc.OBJECTIVE_SEED + 2]
    got = rc.noise_seeds(rc.OBJECTIVE_SEED + 1, 3)
    assert rc.OBJECTIVE_SEED + 1 not in got and len(set(got)) == 3


def test_each_point_is_run_once():
    calls: list = []
    pts = rc.ModelPoints(linear_model({"a": (1.0, 1.0)}, calls=calls), ["a"], {"a": (0.0, 1.0)})
    first = pts({"a": 0.3}, 5)
    assert pts({"a": 0.3 + 1e-6}, 5) is first  # within the snap: the same point, from the cache
    pts({"a": 0.3}, 6)  # another seed is another run
    assert pts.evaluations == 2 == len(calls) == len(set(calls)) and pts.hits == 1
    assert first["values"] == {"a": pytest.approx(0.3)}


def test_standard_error_is_the_seed_scatter_through_the_jacobian():
    """One parameter, slopes j = (2, -1), scatter s: SE^2 = 2 (j_up^2 s_up^2 + j_down^2 s_down^2) / |j|^4 (the
    targets' own realisation scatters as the model's), with the estimated slopes, which are the true ones
    within the step's noise."""
    slopes = {"a": (2.0, -1.0)}
    pts = rc.ModelPoints(linear_model(slopes), ["a"], {"a": BOUNDS["a"]})
    seeds = rc.noise_seeds(None, 8)
    best = pts({"a": 0.5}, seeds[0])
    out = rc._identifiability(pts, ["a"], best, {"a": BOUNDS["a"]}, seeds, targets_scatter=True, log=lambda m: None)
    sd = out["scatter"]
    ju, jd = out["matrix"]["theta_up"]["a"], out["matrix"]["theta_down"]["a"]
    want = math.sqrt(2 * (ju ** 2 * sd["theta_up"] ** 2 + jd ** 2 * sd["theta_down"] ** 2)) / (ju ** 2 + jd ** 2)
    assert out["standard_error"]["a"] == pytest.approx(want, rel=1e-9)
    assert out["standard_error"]["a"] == pytest.approx(math.sqrt(2 * (4 * 0.01 ** 2 + 0.03 ** 2)) / 5, rel=0.5)
    # the slopes: least squares through the objective's points, within the noise of a 5-scatter step
    # (a 0.2 step: noise sqrt(2) s / 0.2 = 0.07 and 0.21 per unit; within three of it)
    assert out["matrix"]["theta_up"]["a"] == pytest.approx(2.0, abs=0.21)
    assert out["matrix"]["theta_down"]["a"] == pytest.approx(-1.0, abs=0.64)
    assert out["step_moves_over_scatter"]["a"] >= rc.STEP_OVER_ROUGHNESS
    assert 0.005 < sd["theta_up"] < 0.02 and 0.015 < sd["theta_down"] < 0.06
    given = rc._identifiability(pts, ["a"], best, {"a": BOUNDS["a"]}, seeds, targets_scatter=False,
                                log=lambda m: None)
    assert given["standard_error"]["a"] == pytest.approx(out["standard_error"]["a"] / math.sqrt(2), rel=0.05)


def test_two_parameters_report_their_correlation():
    """Nearly collinear sensitivities: the fitted values are strongly (anti-)correlated, and it says so."""
    slopes = {"a": (2.0, 1.0), "b": (1.0, 0.6)}
    free = ["a", "b"]
    pts = rc.ModelPoints(linear_model(slopes, sd=(0.002, 0.002)), free, BOUNDS)
    seeds = rc.noise_seeds(None, 6)
    best = pts({"a": 0.5, "b": 1.0}, seeds[0])
    out = rc._identifiability(pts, free, best, BOUNDS, seeds, targets_scatter=True, log=lambda m: None)
    corr = np.array(out["correlation"])
    assert corr.shape == (2, 2) and corr[0, 0] == pytest.approx(1.0)
    assert corr[0, 1] < -0.9  # theta_up ~ 2a + b and theta_down ~ a + 0.6b: a up, b down keeps both
    j = np.array([[2.0, 1.0], [1.0, 0.6]])
    s = 2 * np.diag([out["scatter"]["theta_up"] ** 2, out["scatter"]["theta_down"] ** 2])
    a = np.linalg.inv(j.T @ j) @ j.T
    want = np.sqrt(np.diag(a @ s @ a.T))
    got = [out["standard_error"][k] for k in free]
    assert got == pytest.approx(list(want), rel=0.5)  # the slopes are estimated within the step's noise


def test_the_step_grows_until_it_beats_the_roughness():
    """A weak slope (0.04 per unit against a 0.01 scatter): the first step (0.4) moves 0.016, so the step doubles
    until the move it sees (trend and roughness) is >= 5 scatters."""
    pts = rc.ModelPoints(linear_model({"b": (0.04, 0.0)}, sd=(0.01, 0.01)), ["b"], {"b": BOUNDS["b"]})
    seeds = rc.noise_seeds(None, 6)
    best = pts({"b": 1.0}, seeds[0])
    out = rc._identifiability(pts, ["b"], best, {"b": BOUNDS["b"]}, seeds, targets_scatter=True, log=lambda m: None)
    assert out["step"]["b"] >= 0.8 - 1e-9  # doubled
    assert out["step_moves_over_scatter"]["b"] >= rc.STEP_OVER_ROUGHNESS
    # three points over 0.8: slope noise sqrt(2) 0.01 / 0.8 = 0.018 per unit; within three of it
    assert out["matrix"]["theta_up"]["b"] == pytest.approx(0.04, abs=0.055)


def test_a_parameter_within_its_noise_over_its_whole_range_is_refused():
    pts = rc.ModelPoints(linear_model({"a": (0.001, 0.001)}, sd=(0.01, 0.01)), ["a"], {"a": BOUNDS["a"]})
    seeds = rc.noise_seeds(None, 5)
    best = pts({"a": 0.5}, seeds[0])
    with pytest.raises(rc.NotIdentifiedError, match="whole range 0-1"):
        rc._identifiability(pts, ["a"], best, {"a": BOUNDS["a"]}, seeds, targets_scatter=True, log=lambda m: None)


def test_a_threshold_read_on_another_branch_is_left_out_of_the_slope():
    """A 2 -> 1 change read at a whistle tone (theta 3 instead of 8.6) at one step's end must not become a
    slope of 70 per unit (the bench's z of -391 before this)."""
    mid = {"achieved": {"theta_down": 8.6}}
    lo = {"achieved": {"theta_down": 3.0}}
    hi = {"achieved": {"theta_down": 8.7}}
    d = rc._difference(lo, mid, hi, "theta_down", 0.4, 0.5, 0.6, 8.6)
    assert d == pytest.approx((8.7 - 8.6) / 0.1)  # one-sided, from the fit and the good end
    assert not rc._same_branch(3.0, 8.6) and rc._same_branch(8.7, 8.6) and not rc._same_branch(None, 8.6)
    assert rc._difference(lo, {"achieved": {"theta_down": None}}, lo, "theta_down", 0.4, 0.5, 0.6, 8.6) is None
