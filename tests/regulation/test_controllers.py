"""Each controller feature, alone and combined, judged by what the rig does."""

import numpy as np
import pytest

from artmouth.experiments import regulation as ex
from artmouth.plant import static_model as sm
from artmouth.regulate import controller_preset
from artmouth.regulate import targets as tg


def _run(params, settings, target, seed=0, signals=None, **kw):
    """A target through the engine; the regulation-lost monitor is off (some tests saturate on purpose)."""
    return ex.run_experiment(params, settings, target, signals=signals, seed=seed, track_error_pa=1e9, **kw)


HOLD_5V = [{"type": "hold", "command_v": 5.0, "duration_s": 0.4}]  #: a constant 5 V excitation


@pytest.mark.parametrize("pressure", [20.0, 500.0])
@pytest.mark.parametrize("name", ["fixed", "adaptive-dither", "pole-compensating-dither"])
def test_steady_mean_error_within_1pa(full_rig, name, pressure):
    """Paper: regulation of the mean pressure to about 1 Pa, noise and friction on."""
    r = ex.steady_error(full_rig, controller_preset(name), pressure, duration_s=10.0, last_s=5.0)
    assert abs(r["mean_error_pa"]) <= 1.0
    assert abs(r["true_mean_error_pa"]) <= 1.0


def test_anti_windup_recovers_from_saturation(clean_rig):
    """An unreachable target saturates the command; after it drops the loop recovers at once."""
    # with the sensor's noise on: a noise-free reading frozen at the saturated equilibrium is (rightly) a
    # stuck sensor for the safety layer, which would close the valve when the command moves
    params = clean_rig.with_overrides({"supply": {"p1_rel_bar": 0.3}, "sensor": {"noise": True}})
    target = tg.PiecewiseLinear((0.0, 0.5, 0.5, 1.0), (3500.0, 3500.0, 200.0, 200.0))
    d = _run(params, controller_preset("fixed"), target)
    sat = d["command_v"][int(0.3 * 25_000):int(0.5 * 25_000)]
    assert np.all(sat == pytest.approx(10.0, abs=1e-3))  # clamped at the upper limit
    after = d["pm_true_pa"][int(0.5 * 25_000):]
    t_back = np.argmax(np.abs(after - 200.0) < 10.0) / 25_000
    assert t_back < 0.08  # an integrator wound up for 0.5 s would need seconds


def test_estimator_converges_to_k(clean_rig):
    """The gradient estimator (eq. 26) converges to K = Pm / (Vdac - V0) at steady state."""
    for p in (100.0, 3000.0):
        d = _run(clean_rig, controller_preset("adaptive"), tg.constant(p, 1.0),
                 signals=["k_hat_kpa_per_v", "ki_v_per_kpa_s"])
        k_true = sm.k_static_kpa_per_v(clean_rig, p)
        assert d["k_hat_kpa_per_v"][-1] == pytest.approx(k_true, rel=0.02)
        k0 = sm.k_static_kpa_per_v(clean_rig, 3000.0)
        assert d["ki_v_per_kpa_s"][-1] == pytest.approx(700.0 * k0 / d["k_hat_kpa_per_v"][-1], rel=1e-6)


def test_estimator_floor_bounds_ki(clean_rig):
    d = _run(clean_rig, controller_preset("adaptive"), tg.constant(0.0, 0.2),
             signals=["k_hat_kpa_per_v", "ki_v_per_kpa_s"])
    floor = sm.k_static_kpa_per_v(clean_rig, 10.0)
    assert d["k_hat_kpa_per_v"].min() >= floor - 1e-12
    assert d["ki_v_per_kpa_s"].max() <= 700.0 * sm.k_static_kpa_per_v(clean_rig, 3000.0) / floor + 1e-6


def test_lowpass_on_k_hat_slows_it(clean_rig):
    target = tg.PiecewiseLinear((0, 0.3, 0.3, 0.6), (200.0, 200.0, 2000.0, 2000.0))
    fast = _run(clean_rig, controller_preset("adaptive"), target, signals=["k_hat_kpa_per_v"])["k_hat_kpa_per_v"]
    slow = _run(clean_rig, controller_preset("adaptive", estimator_lowpass_s=0.05), target,
                signals=["k_hat_kpa_per_v"])["k_hat_kpa_per_v"]
    k = int(0.32 * 25_000)  # 20 ms after the step
    assert slow[k] < fast[k]
    assert slow[-1] == pytest.approx(fast[-1], rel=0.02)


def test_pole_compensating_ki_cancels_process_pole(clean_rig):
    """ki = kp / tau_hat: the PI zero sits on the process pole 1/(nu ri) at every point."""
    for p in (30.0, 3000.0):
        s = controller_preset("pole-compensating")
        d = _run(clean_rig, s, tg.constant(p, 1.0), signals=["ki_v_per_kpa_s"])
        zero = d["ki_v_per_kpa_s"][-1] / s.kp_v_per_kpa
        assert zero == pytest.approx(1.0 / sm.process_time_constant_s(clean_rig, p), rel=0.03)


def test_step_disparity_fixed_vs_adaptive(clean_rig):
    """Figs. 12-13: fixed PI rise times differ > 10x between 10 Pa and 3 kPa; adaptive ki < 2x."""
    fixed = [ex.step_response(clean_rig, controller_preset("fixed"), p).rise_time_s for p in (10.0, 3000.0)]
    adaptive = [ex.step_response(clean_rig, controller_preset("adaptive"), p).rise_time_s for p in (10.0, 3000.0)]
    assert fixed[0] / fixed[1] >= 10.0
    assert max(adaptive) / min(adaptive) <= 2.0


def test_dither_frequency_and_amplitude_in_command(full_rig):
    s = controller_preset("open-loop", dither_shape="square", dither_amplitude_v=0.1, dither_frequency_hz=250.0)
    d = _run(full_rig, s, tg.constant(0.0, 0.4), command=HOLD_5V, signals=["command_v"])
    c = d["command_v"] - 5.0
    assert np.max(c) == pytest.approx(0.1, abs=1e-3) and np.min(c) == pytest.approx(-0.1, abs=1e-3)
    spec = np.abs(np.fft.rfft(c))
    freqs = np.fft.rfftfreq(c.size, 1 / 25_000)
    assert freqs[np.argmax(spec)] == pytest.approx(250.0, abs=3.0)
    sine = controller_preset("open-loop", dither_shape="sine", dither_amplitude_v=0.1, dither_frequency_hz=250.0)
    c2 = _run(full_rig, sine, tg.constant(0.0, 0.4), command=HOLD_5V,
              signals=["command_v"])["command_v"] - 5.0
    assert np.std(c2) == pytest.approx(0.1 / np.sqrt(2), rel=0.02)


def test_dither_removes_quasi_static_hysteresis(full_rig):
    """Fig. 15: the tuned dither shrinks the flow-vs-command hysteresis more than 10x."""
    plain = ex.valve_hysteresis(full_rig, controller_preset("open-loop"), sweep_s=8.0)["width_v"]
    dith = ex.valve_hysteresis(full_rig, controller_preset("adaptive-dither"), sweep_s=8.0)["width_v"]
    assert plain / dith >= 10.0


def test_coulomb_offset_follows_target_direction(clean_rig):
    s = controller_preset("open-loop", coulomb_offset_v=0.15)
    target = tg.PiecewiseLinear((0.0, 0.2, 0.4, 0.6), (100.0, 300.0, 300.0, 100.0))
    c = _run(clean_rig, s, target, signals=["command_v"])["command_v"]
    assert c[int(0.15 * 25_000)] == pytest.approx(0.15, abs=1e-3)
    assert c[int(0.35 * 25_000)] == pytest.approx(0.0, abs=1e-3)
    assert c[int(0.55 * 25_000)] == pytest.approx(-0.15, abs=1e-3)


def test_feedforward_static_plus_filtered_derivative(clean_rig):
    s = controller_preset("open-loop", feedforward_static_v=2.5, feedforward_derivative_v_per_kpa_s=0.5,
                          feedforward_filter_s=0.005)
    target = tg.ramp(0.0, 1000.0, 1.0)  # 1 kPa/s
    c = _run(clean_rig, s, target, signals=["command_v"])["command_v"]
    assert c[0] == pytest.approx(2.5, abs=1e-3)
    assert c[int(0.5 * 25_000)] == pytest.approx(2.5 + 0.5 * 1.0, abs=2e-3)


def test_features_combine(full_rig):
    """Adaptive ki + dither + Coulomb + feed-forward together still regulate a ramp."""
    s = controller_preset("adaptive-dither", coulomb_offset_v=0.05, feedforward_derivative_v_per_kpa_s=0.2)
    d = _run(full_rig, s, tg.ramp(50.0, 1000.0, 2.0), signals=["pm_true_pa", "target_pa"])
    err = d["pm_true_pa"][12_500:] - d["target_pa"][12_500:]
    assert abs(err.mean()) < 2.0 and np.sqrt(np.mean(err ** 2)) < 8.0
