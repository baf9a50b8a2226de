"""Tuning on the linear models: PI for a margin spec, beta of eq. 27, predicted steps (figs. 12-13)."""

import pytest
from design_helpers import RIG

from artmouth.errors import ParameterError
from artmouth.regulate import linear as lin
from artmouth.regulate import tuning
from artmouth.regulate.settings import ControllerSettings, controller_preset


def test_tune_pi_meets_the_spec_and_is_maximal():
    spec = tuning.MarginSpec(3.0, 45.0)
    t = tuning.tune_pi(RIG, 3000.0, spec)
    m = t.margins
    assert m.closed_loop_stable and m.gain_margin_db >= 3.0 - 1e-6 and m.phase_margin_deg >= 45.0 - 1e-6
    # 3 % more ki, or the best kp of a neighbour, breaks the spec or gives less ki
    assert not spec.met(lin.loop_margins(RIG, 3000.0, lin.PIGains(t.kp, 1.03 * t.ki)))
    for f in (0.7, 1.4):
        assert tuning._max_ki(RIG, 3000.0, f * t.kp, spec) <= t.ki * 1.01


def test_stricter_spec_gives_lower_gains():
    loose = tuning.tune_pi(RIG, 3000.0, tuning.MarginSpec(2.0, 40.0))
    strict = tuning.tune_pi(RIG, 3000.0, tuning.MarginSpec(8.0, 60.0))
    assert strict.ki < loose.ki


def test_unreachable_or_invalid_spec():
    with pytest.raises(ParameterError):
        tuning.MarginSpec(-1.0, 45.0)
    with pytest.raises(ParameterError):
        tuning.MarginSpec(3.0, 95.0)


def test_beta_at_highest_point():
    b = tuning.choose_beta(RIG, [10, 300, 3000], controller_preset("fixed"), tuning.MarginSpec(2.0, 45.0))
    top = [m for m in b.margins if m.pm0_pa == 3000][0]
    assert top.gain_margin_db >= 2.0 - 1e-6 and top.phase_margin_deg >= 45.0 - 1e-3
    worse = lin.loop_margins(RIG, 3000, b.settings.with_overrides({"beta": b.beta * 1.02}))
    assert not tuning.MarginSpec(2.0, 45.0).met(worse)
    # constraining every point gives a smaller (safer) beta: the low-pressure end binds
    b_all = tuning.choose_beta(RIG, [10, 300, 3000], controller_preset("fixed"), tuning.MarginSpec(2.0, 45.0),
                               all_points=True)
    assert b_all.beta < b.beta


def test_predicted_steps_fixed_disparity_adaptive_homogenised():
    fixed = {p.pm0_pa: p for p in tuning.predict_steps(RIG, [10, 3000], controller_preset("fixed"))}
    adapt = {p.pm0_pa: p for p in tuning.predict_steps(RIG, [10, 3000], controller_preset("adaptive"))}
    # notes: fixed PI 56 ms / 1.3 ms, adaptive 1.2 ms / 1.3 ms
    assert fixed[10].rise_time_s / fixed[3000].rise_time_s > 20
    assert 0.7 < adapt[10].rise_time_s / adapt[3000].rise_time_s < 1.4
    assert fixed[3000].rise_time_s == pytest.approx(1.3e-3, rel=0.3)
    assert abs(fixed[3000].response[-1] - 1.0) < 0.01  # integral action: no static error


def test_unstable_step_request_is_refused():
    with pytest.raises(lin.ModelError, match="unstable"):
        tuning.predict_steps(RIG, [10, 3000], ControllerSettings(kp_v_per_kpa=10.0))
