"""Physics of the simulated rig: flow balance, eq. 19 small-signal model, flow regimes."""

import math

import numpy as np
import pytest
import scipy.signal

from artmouth.constants import PA_PER_BAR, PATM_PA
from artmouth.experiments import regulation as ex
from artmouth.kernels.valve import valve_flow_m3s
from artmouth.plant import static_model as sm
from artmouth.regulate import controller_preset
from artmouth.regulate import targets as tg
from artmouth.regulate.resolve import resolve_settings
from artmouth.rig import RigParameters, SimulatedRig


@pytest.mark.parametrize("load", ["recorder", "leak"])
def test_equilibrium_flow_balance(clean_rig, load):
    """At rest the valve flow equals the load flow alpha sqrt(Pm) (eq. 12, 14)."""
    params = clean_rig.with_overrides({"load": {"kind": load, "leak_area_m2": 4e-6 if load == "leak" else 0.0}})
    d = ex.run_experiment(params, controller_preset("fixed"), tg.constant(500.0, 2.0),
                          signals=["flow_m3s", "pm_true_pa"], seed=0, track_error_pa=1e9)
    tail = slice(-12_500, None)
    pm = d["pm_true_pa"][tail].mean()
    assert pm == pytest.approx(500.0, abs=0.5)
    assert d["flow_m3s"][tail].mean() == pytest.approx(params.load_alpha * math.sqrt(pm), rel=2e-3)


@pytest.mark.parametrize("pm0", [30.0, 3000.0])
def test_small_step_matches_eq19(clean_rig, pm0):
    """Open-loop command step around Pm0: gain ri Ksv and time constant nu ri of eq. 19."""
    rig = SimulatedRig(clean_rig)
    rig.configure(resolve_settings(controller_preset("open-loop"), rig.model))
    rig.set_pressure(pm0)
    v0 = sm.command_for_pressure(clean_rig, pm0)
    dv = 0.002 * (v0 - sm.opening_command_v(clean_rig)) + 0.01
    n_pre, n_post = 2_500, 10_000
    exc = np.r_[np.full(n_pre, v0), np.full(n_post, v0 + dv)]
    block = rig.run_block(np.zeros(exc.size), exc)
    y = block.control["pm_true_pa"] - block.control["pm_true_pa"][:n_pre].mean()
    ri = sm.process_gain_pa_s_per_m3(clean_rig, pm0)
    ksv = sm.valve_gain_m3s_per_v(clean_rig)
    tau = sm.process_time_constant_s(clean_rig, pm0)
    w = 2 * math.pi * clean_rig.valve.armature_frequency_hz
    xi = clean_rig.valve.armature_damping
    num = [ri * ksv * dv * w * w]
    den = np.polymul([tau, 1.0], [1.0, 2 * xi * w, w * w])
    t = np.arange(n_post) / rig.control_rate_hz
    _, model = scipy.signal.step((num, den), T=t)
    measured = y[n_pre:]
    # DAC quantisation changes dv by up to half an LSB (0.15 mV): compare shapes and gains
    assert measured[-500:].mean() == pytest.approx(model[-1], rel=0.03)
    assert np.max(np.abs(measured - model)) < 0.05 * model[-1]
    # time constant: 63 % of the final value reached at tau (+ the armature's delay)
    t63 = t[np.argmax(measured >= 0.632 * measured[-500:].mean())]
    t63_model = t[np.argmax(model >= 0.632 * model[-1])]
    assert t63 == pytest.approx(t63_model, rel=0.1, abs=2 / rig.control_rate_hz)
    assert t63_model == pytest.approx(tau, rel=0.5, abs=1e-3)


def test_flow_law_regimes_meet_and_differ():
    """Eq. 3 and 4 meet at P1 = 2 P2; supercritical flow ignores P2, subcritical does not."""
    T, rho = 293.15, 1.204
    p1 = 2.5e5
    at_switch = valve_flow_m3s(0.052, 1.0, p1, p1 / 2, T, rho)
    assert valve_flow_m3s(0.052, 1.0, p1, p1 / 2 * (1 - 1e-9), T, rho) == pytest.approx(at_switch, rel=1e-6)
    assert valve_flow_m3s(0.052, 1.0, p1, 1.0e5, T, rho) == pytest.approx(valve_flow_m3s(0.052, 1.0, p1, 1.2e5, T, rho))
    assert valve_flow_m3s(0.052, 1.0, p1, 1.8e5, T, rho) < 0.9 * valve_flow_m3s(0.052, 1.0, p1, 1.2e5, T, rho)
    # modelling notes: kv = 0.052 at 1.5 bar relative gives about 28.8 L/min (normal)
    q_normal_lpm = valve_flow_m3s(0.052, 1.0, 1.5e5 + PATM_PA, PATM_PA, T, 1.293) * 60_000
    assert q_normal_lpm == pytest.approx(28.8, rel=0.02)


def test_subcritical_supply_in_the_loop(clean_rig):
    """With P1 = 0.5 bar the valve is subcritical: the held flow follows eq. 3, not eq. 4."""
    params = clean_rig.with_overrides({"supply": {"p1_rel_bar": 0.5}})
    d = ex.run_experiment(params, controller_preset("fixed"), tg.constant(2000.0, 1.0),
                          signals=["flow_m3s", "opening", "pm_true_pa"], seed=0, track_error_pa=1e9)
    x, q, pm = d["opening"][-1], d["flow_m3s"][-1], d["pm_true_pa"][-1]
    p1_abs = 0.5 * PA_PER_BAR + PATM_PA
    sub = valve_flow_m3s(params.valve.kv, x, p1_abs, pm + PATM_PA, params.supply.temperature_k, params.rho)
    root = math.sqrt(params.supply.temperature_k * 1.293)
    p2 = (pm + PATM_PA) / 1e5
    eq3 = 514 * params.valve.kv * x * math.sqrt(p2 * (p1_abs / 1e5 - p2)) / root / 3600 * 1.293 / params.rho
    eq4 = 257 * params.valve.kv * x * (p1_abs / 1e5) / root / 3600 * 1.293 / params.rho
    assert q == pytest.approx(sub, rel=1e-3)
    assert q == pytest.approx(eq3, rel=1e-3)
    assert abs(q - eq4) > 0.05 * eq4
    assert pm == pytest.approx(2000.0, abs=2.0)


def test_opening_current_and_play_depend_on_supply():
    v = RigParameters().valve
    assert v.opening_current_ma(2.5) < v.opening_current_ma(1.5) < v.opening_current_ma(0.5)
    assert v.hysteresis_width_ma(2.5) > v.hysteresis_width_ma(0.5)


def test_friction_play_width_seen_in_quasi_static_sweep(full_rig):
    """Open-loop slow sweep: flow-vs-command hysteresis equals the play width (6 mA = 0.3 V)."""
    from artmouth.experiments.regulation import valve_hysteresis

    width = valve_hysteresis(full_rig, controller_preset("open-loop"), sweep_s=8.0)["width_v"]
    assert width == pytest.approx(full_rig.valve.hysteresis_ma / full_rig.amplifier.gain_ma_per_v, rel=0.05)


def test_sensor_quantisation_and_noise_grow_with_flow(full_rig):
    """Measured Pm is on the ADC grid; its noise grows with the valve flow (turbulence)."""
    lsb = full_rig.sensor.lsb_pa
    rms = []
    for p in (50.0, 3000.0):
        d = ex.run_experiment(full_rig, controller_preset("fixed"), tg.constant(p, 1.0),
                              signals=["pm_measured_pa", "pm_true_pa"], seed=3, track_error_pa=1e9)
        m = d["pm_measured_pa"][-10_000:]
        np.testing.assert_allclose(m / lsb, np.round(m / lsb), atol=1e-6)
        rms.append(np.std(m - d["pm_true_pa"][-10_000:]))
    assert rms[1] > 2 * rms[0]
    assert rms[0] == pytest.approx(full_rig.sensor.white_noise_pa, rel=0.3)
