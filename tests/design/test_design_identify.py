"""Identification on simulated noisy experiments recovers the rig's true values; fits on synthetic data; bad data."""

import math

import numpy as np
import pytest
from design_helpers import RIG, experiment_run, rel_err

from artmouth.errors import ParameterError
from artmouth.experiments import identification as ex
from artmouth.plant import static_model as sm
from artmouth.regulate import identify as idf


def test_kv_recovered_within_5_percent():
    run = experiment_run("kv")
    fit = ex.identify_kv(run)
    assert rel_err(fit.kv.value, RIG.valve.kv) < 0.05
    assert fit.p1_rel_bar.min() < 0.2 and fit.p1_rel_bar.max() > 1.4  # fig. 4's range, sub- and supercritical
    assert 0 < fit.kv.stderr < 0.01 * fit.kv.value


@pytest.mark.parametrize("index", [1, 4])  # 0.75 and 1.5 bar
def test_valve_onset_ksv_hysteresis_within_5_percent(index):
    run = experiment_run("valve", index)
    rig = ex.rig_from_metadata(run.metadata)
    fit = ex.identify_valve(run)
    truth = ex.true_values("valve", rig)
    assert fit.p1_rel_bar == rig.supply.p1_rel_bar
    assert rel_err(fit.onset_ma.value, truth["onset_ma"]) < 0.05
    assert rel_err(fit.ksv.value, truth["ksv"]) < 0.05
    assert rel_err(fit.hysteresis_ma.value, truth["hysteresis_ma"]) < 0.05
    assert fit.onset_rising_ma > fit.onset_falling_ma


def test_armature_recovered():
    fit = ex.identify_armature(experiment_run("armature"))
    assert rel_err(fit.frequency_hz.value, RIG.valve.armature_frequency_hz) < 0.05
    assert rel_err(fit.damping.value, RIG.valve.armature_damping) < 0.20
    assert rel_err(fit.play_ma.value, RIG.valve.hysteresis_ma) < 0.2


def test_process_square_root_law_and_tau_proportional_to_ri():
    fit = ex.identify_process(experiment_run("process"))
    assert abs(fit.exponent.value - 0.5) <= 0.05
    assert rel_err(fit.alpha.value, RIG.load_alpha) < 0.05
    assert rel_err(fit.nu.value, RIG.nu_m3_per_pa) < 0.10
    assert abs(fit.tau_ri_exponent.value - 1.0) < 0.15
    assert len(fit.steps) >= 10 and fit.steps[0].pm_mid_pa < 30 and fit.steps[-1].pm_mid_pa > 2000


def test_fit_valve_on_synthetic_play():
    # exact play on a slow triangle: Q = s (z - i0), z = play(i)
    i = np.r_[np.linspace(230, 400, 4000), np.linspace(400, 230, 4000)]
    w, i0, s = 5.0, 255.0, 3e-6
    z = np.empty_like(i)
    c = i[0]
    for k, x in enumerate(i):
        c = min(max(c, x - w / 2), x + w / 2)
        z[k] = c
    q = np.clip(s * (z - i0), 0, None)
    fit = idf.fit_valve_characteristic(i, q, 20.0, 1.0)
    assert fit.onset_ma.value == pytest.approx(i0, abs=0.05)
    assert fit.hysteresis_ma.value == pytest.approx(w, abs=0.05)
    assert fit.ksv.value == pytest.approx(20 * s, rel=1e-3)


def test_fit_kv_on_the_flow_law():
    p1 = np.linspace(0.1, 1.5, 15)
    q = idf.flow_law(0.061, p1)
    fit = idf.fit_kv(p1, q * (1 + 1e-3 * np.sin(np.arange(15))))
    assert fit.kv.value == pytest.approx(0.061, rel=2e-3)
    assert fit.kv.stderr > 0


def test_fit_process_on_synthetic_steps():
    rng = np.random.default_rng(1)
    alpha, nu = 8e-6, 3e-10
    steps = []
    for p in np.geomspace(20, 3000, 8):
        ri = 2 * math.sqrt(p) / alpha
        steps.append(idf.StepFit(p, p, 1e-6, idf.Estimate(ri * (1 + 0.01 * rng.standard_normal()), 0.01 * ri),
                                 idf.Estimate(nu * ri, 0.01 * nu * ri), np.zeros(1), np.zeros(1), np.zeros(1)))
    fit = idf.fit_process(steps)
    assert fit.exponent.value == pytest.approx(0.5, abs=0.02)
    assert fit.nu.value == pytest.approx(nu, rel=0.02)
    assert fit.alpha.value == pytest.approx(alpha, rel=0.02)


def test_missing_signals_named():
    run = experiment_run("armature")
    arrays = {k: v for k, v in run.arrays.items() if k != "opening"}
    with pytest.raises(ParameterError, match="opening"):
        ex.identify_armature(ex.ExperimentRun(None, arrays, run.metadata))
    with pytest.raises(ParameterError, match="flow_m3s"):
        ex.identify_process(ex.ExperimentRun(None, {"t_s": run.arrays["t_s"]}, run.metadata))


def test_wrong_experiment_for_the_fit():
    # a chirp is not a step series, a constant current is not a sweep
    with pytest.raises(ParameterError, match="step series"):
        ex.identify_process(experiment_run("armature"))
    with pytest.raises(ParameterError, match="quasi-static"):
        ex.identify_valve(experiment_run("armature"))
    with pytest.raises(ParameterError):
        idf.fit_valve_characteristic(np.full(1000, 300.0), np.full(1000, 1e-4))


def test_protocol_profile_round_trip():
    e = ex.process_experiment(RIG)
    prof = e.to_protocol().model_dump()
    assert prof["controller"]["type"] == "open-loop" and prof["command"][0]["type"] == "hold"
    t = np.arange(int(e.duration_s * 1000)) / 1000.0
    u = ex.evaluate_command(prof["command"], t)
    assert u.max() == pytest.approx(max(s.get("command_v", 0) for s in prof["command"]), abs=1e-9)
    assert u[0] == pytest.approx(sm.opening_command_v(RIG) - 0.2)
    with pytest.raises(ParameterError):
        ex.evaluate_command([{"type": "wiggle", "duration_s": 1.0}], t)


def test_fits_are_tables():
    """Every fit gives its estimates as a DataFrame (value, stderr, unit)."""
    fit = ex.identify_armature(ex.armature_experiment().run(seed=1))
    df = fit.to_pandas()
    assert set(df.index) >= {"frequency_hz", "damping"} and list(df.columns) == ["value", "stderr", "unit"]
    assert df.loc["frequency_hz", "value"] == pytest.approx(240.0, rel=1e-3)


def test_fits_draw_themselves():
    from matplotlib.figure import Figure

    fit = ex.identify_process(ex.process_experiment().run(seed=1))
    ax = Figure().subplots()
    assert fit.plot(ax) is ax and len(ax.lines) == 2
