"""Uncertainty budgets of the thresholds and the moist-air density (issue 15, items 6-7): known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from artmouth.acoustics.transitions import Transition
from artmouth.acoustics.uncertainty import Inputs, rate_bias, threshold_budget, width_budget
from artmouth.environment import NOMINAL, Environment, moist_air_density
from artmouth.errors import ParameterError

INPUTS = Inputs(W_m=4.5e-3, u_W_m=1e-4, rho_kg_m3=1.2, u_rho_rel=0.01, rho_note="test", sensor_gain=0.005,
                sensor_offset_pa=1.0)


def _tr(theta, p, u=0.03, rate=0.2, direction="up"):
    return Transition(direction, 1, 2, theta, u, p, 0.0, 0.01, 0, 0.0, rate)


def test_air_density_20c_50_percent_known_answer():
    """CIPM-2007 at 20 degC, 50 % RH, 101 325 Pa: 1.1993 kg/m^3 (Picard et al. 2008); an independent
    ideal-gas mixture (dry air + vapour at 50 % of Buck's saturation pressure) agrees within 0.05 %."""
    rho = moist_air_density(20.0, 50.0, 101_325.0)
    assert rho == pytest.approx(1.1993, abs=2e-4)
    t_k = 293.15
    p_sat = 611.21 * math.exp((18.678 - 20.0 / 234.5) * (20.0 / (257.14 + 20.0)))  # Buck (1981), Pa
    pv = 0.5 * p_sat
    ideal = (101_325.0 - pv) / (287.05 * t_k) + pv / (461.52 * t_k)
    assert rho == pytest.approx(ideal, rel=5e-4)
    # dry air: the perfect gas (1.2041) corrected by the compressibility Z = 0.99964
    assert moist_air_density(20.0, 0.0, 101_325.0) == pytest.approx(101_325.0 / (287.05 * t_k) / 0.99964, rel=1e-4)
    # humid air is lighter, warm air is lighter, low pressure is lighter
    assert moist_air_density(20, 80, 101_325) < rho < moist_air_density(20, 20, 101_325)
    assert moist_air_density(30, 50, 101_325) < rho and moist_air_density(20, 50, 90_000) < rho


def test_density_budget_combines_its_readings():
    env = Environment(20.0, 50.0, 101_325.0, 0.5, 3.0, 100.0)
    b = env.density_budget()
    t = b["terms"]
    # d rho/dT: -rho/T for dry air; at 50 % RH more, the vapour pressure rising with T (8 % more here)
    dry = Environment(20.0, 0.0, 101_325.0, 0.5, 3.0, 100.0).density_budget()
    assert dry["terms"]["temperature"] == pytest.approx(dry["rho_kg_m3"] / 293.15 * 0.5, rel=0.01)
    assert 1.04 < t["temperature"] / (b["rho_kg_m3"] / 293.15 * 0.5) < 1.12
    assert t["pressure"] == pytest.approx(b["rho_kg_m3"] / 101_325.0 * 100.0, rel=0.01)  # d rho/dp ~ rho/p
    assert b["u_rho_kg_m3"] == pytest.approx(math.sqrt(sum(v * v for v in t.values())))
    assert NOMINAL.density_budget()["u_rho_kg_m3"] > 5 * b["u_rho_kg_m3"]  # unlogged: much wider


def test_environment_ranges_are_refused_with_the_field():
    with pytest.raises(ParameterError, match="environment.temperature_c"):
        Environment(80.0).validate()
    with pytest.raises(ParameterError, match="relative_humidity_percent"):
        Environment(20.0, 120.0).validate()


def test_threshold_budget_combination_known_answer():
    trs = [_tr(10.0, 190.0), _tr(10.2, 195.0)]
    b = threshold_budget("theta_up", "1<->2", trs, INPUTS)
    theta = 10.1
    stat = math.hypot(0.03 / math.sqrt(2), np.std([10.0, 10.2], ddof=1) / math.sqrt(2))
    w = theta * 1e-4 / 4.5e-3
    rho = 0.5 * theta * 0.01
    sensor = 0.5 * theta * math.hypot(0.005, 1.0 / 192.5)
    assert b.value == pytest.approx(theta)
    assert b.term("statistical").u == pytest.approx(stat)
    assert b.term("W").u == pytest.approx(w)
    assert b.term("air density").u == pytest.approx(rho)
    assert b.term("pressure sensor calibration").u == pytest.approx(sensor)
    assert b.term("ramp-rate bias").u is None and b.not_estimated == ["ramp-rate bias"]  # one ramp rate
    assert b.combined == pytest.approx(math.sqrt(stat ** 2 + w ** 2 + rho ** 2 + sensor ** 2))
    d = b.to_dict()
    assert d["combined_excludes"] == "ramp-rate bias" and len(d["terms"]) == 5
    assert b.term("W").u > 2 * stat  # W alone (2.2 %) dwarfs the statistics of two sweeps


def test_ramp_rate_bias_from_two_rates():
    """theta = 10.0 + 1.0 s * rate: at the sweeps' mean rate (0.2 /s) the bias is +0.2."""
    bias, note = rate_bias([10.1, 10.3], [0.1, 0.3])
    assert bias == pytest.approx(0.2) and "linear fit" in note
    assert rate_bias([10.1, 10.3], [0.2, 0.21])[0] is None  # rates too close: not estimated
    b = threshold_budget("theta_up", "1<->2", [_tr(10.1, 190.0, rate=0.1), _tr(10.3, 196.0, rate=0.3)], INPUTS)
    assert b.term("ramp-rate bias").u == pytest.approx(0.2) and b.not_estimated == []


def test_width_budget_correlated_terms():
    up = threshold_budget("theta_up", "1<->2", [_tr(10.6, 220.0)], INPUTS)
    down = threshold_budget("theta_down", "1<->2", [_tr(8.6, 145.0, direction="down")], INPUTS)
    w = width_budget("1<->2", up, down, INPUTS)
    assert w.value == pytest.approx(2.0)
    assert w.term("W").u == pytest.approx(2.0 * 1e-4 / 4.5e-3)  # scales like theta: not the up/down hypot
    assert w.term("statistical").u == pytest.approx(math.hypot(0.03, 0.03))
    assert w.term("W").u < math.hypot(up.term("W").u, down.term("W").u) / 4


def test_one_sweep_says_its_scatter_is_not_estimated():
    """Issue 29 item 2: with one sweep and one run the JSON says so; no default factor stands in."""
    b = threshold_budget("theta_up", "1<->2", [_tr(10.6, 220.0)], INPUTS).to_dict()
    assert b["scatter"] == "not estimated"
    assert "run-to-run scatter" not in [t["name"] for t in b["terms"]]


def test_repeated_sweeps_give_the_scatter_known_answer():
    trs = [_tr(10.0, 200.0), _tr(10.2, 205.0), _tr(10.4, 210.0)]
    b = threshold_budget("theta_up", "1<->2", trs, INPUTS)
    sc = b.to_dict()["scatter"]
    assert sc["n"] == 3 and "3 repeated sweeps" in sc["source"]
    assert sc["sd"] == pytest.approx(0.2) and sc["u"] == pytest.approx(0.2 / math.sqrt(3))
    assert b.term("statistical").u == pytest.approx(math.hypot(0.03 / math.sqrt(3), 0.2 / math.sqrt(3)))


def test_a_negative_width_is_not_resolved_with_its_interval():
    up = threshold_budget("theta_up", "0<->2", [_tr(2.60, 20.0)], INPUTS)
    down = threshold_budget("theta_down", "0<->2", [_tr(2.62, 20.5, direction="down")], INPUTS)
    w = width_budget("0<->2", up, down, INPUTS).to_dict()
    assert w["value"] == pytest.approx(-0.02)
    assert w["status"] == "not resolved"
    u = w["combined_uncertainty"]
    assert w["interval"] == [pytest.approx(-0.02 - u), pytest.approx(-0.02 + u)]
    assert w["scatter"] == "not estimated"
    wide = width_budget("1<->2", threshold_budget("theta_up", "1<->2", [_tr(10.6, 220.0), _tr(10.8, 225.0)], INPUTS),
                        threshold_budget("theta_down", "1<->2", [_tr(8.6, 145.0, direction="down"),
                                                                 _tr(8.4, 140.0, direction="down")], INPUTS),
                        INPUTS).to_dict()
    assert wide["status"] == "resolved" and wide["value"] == pytest.approx(2.2)
    assert wide["scatter"]["sd"] == pytest.approx(math.hypot(0.1414214, 0.1414214), rel=1e-5)


def test_runs_of_several_seeds_carry_their_scatter_known_answer():
    """The issue's straight head: theta_up 2.610, 2.602, 2.437 +- 0.003-0.004 over seeds 1-3. Combined over
    the three runs, the mean carries sd / sqrt 3 and the flag says the runs' stated uncertainty misses it."""
    from artmouth.acoustics.uncertainty import combine_runs

    runs = []
    for theta, u in ((2.610, 0.004), (2.602, 0.003), (2.437, 0.003)):
        b = threshold_budget("theta_up", "0<->2", [_tr(theta, 20.0, u=u)], INPUTS).to_dict()
        runs.append([b])
    runs[0].append(threshold_budget("theta_up", "1<->2", [_tr(10.6, 220.0)], INPUTS).to_dict())  # one run only
    got = {(b["pair"], b["quantity"]): b for b in combine_runs(runs, ["seed 1", "seed 2", "seed 3"])}
    b = got[("0<->2", "theta_up")]
    sd = float(np.std([2.610, 2.602, 2.437], ddof=1))
    assert b["value"] == pytest.approx(np.mean([2.610, 2.602, 2.437]))
    assert b["scatter"]["sd"] == pytest.approx(sd) and b["scatter"]["u"] == pytest.approx(sd / math.sqrt(3))
    assert b["scatter"]["scatter_exceeds_stated"] is True
    terms = {t["name"]: t["u"] for t in b["terms"]}
    assert terms["run-to-run scatter"] == pytest.approx(sd / math.sqrt(3))
    assert terms["W"] == pytest.approx(np.mean([2.610, 2.602, 2.437]) * 1e-4 / 4.5e-3, rel=1e-3)  # not averaged down
    assert b["combined_uncertainty"] >= sd / math.sqrt(3)
    assert b["runs"] == ["seed 1", "seed 2", "seed 3"]
    single = got[("1<->2", "theta_up")]
    assert single["scatter"] == "not estimated" and single["n"] == 1


def test_whistle_tones_carry_budgets_known_answer():
    from types import SimpleNamespace

    from artmouth.acoustics.analysis_settings import AnalysisSettings
    from artmouth.acoustics.uncertainty import whistle_budgets
    from artmouth.acoustics.whistle import WhistleTone

    def tone(lo, hi, direction="up"):  # theta lo -> hi over 2 s: 0.5/s
        return WhistleTone(lo, hi, 2, 0.1, -30.0, 10.0, 12.0, 15.0, 25.0, direction, 820.0)

    rec = SimpleNamespace(W_m=4.5e-3, rho_kg_m3=1.2, meta=None)
    out = {(b.pair, b.quantity): b for b in whistle_budgets([tone(2.5, 3.5), tone(2.7, 3.7), tone(3.0, 4.0, "down")],
                                                            0.01, rec, AnalysisSettings())}
    up = out[("whistle mode 2 (up)", "whistle_theta_min")]
    assert up.value == pytest.approx(2.6) and up.n == 2
    own = 0.5 * 0.01 * 0.5
    assert up.term("statistical").u == pytest.approx(math.hypot(own / math.sqrt(2), math.sqrt(0.02) / math.sqrt(2)))
    assert up.to_dict()["scatter"]["sd"] == pytest.approx(math.sqrt(0.02))
    down = out[("whistle mode 2 (down)", "whistle_theta_max")].to_dict()
    assert down["value"] == pytest.approx(4.0) and down["scatter"] == "not estimated"
    assert down["combined_uncertainty"] > 0.5 * 0.01 * 0.5  # W and the sensor are in it


def test_the_analysis_json_marks_a_negative_width_not_resolved():
    from types import SimpleNamespace

    from artmouth.acoustics.analysis import AnalysisResult
    from artmouth.acoustics.transitions import Hysteresis

    up = threshold_budget("theta_up", "0<->2", [_tr(2.60, 20.0)], INPUTS)
    down = threshold_budget("theta_down", "0<->2", [_tr(2.62, 20.5, direction="down")], INPUTS)
    w = width_budget("0<->2", up, down, INPUTS)
    res = SimpleNamespace(budgets=[up, down, w])
    h = Hysteresis(0, 2, 2.60, 2.62, -0.02, 20.0, 20.5, [2.60], [2.62])
    got = AnalysisResult.width_status(res, h)
    assert got["width_status"] == "not resolved"
    assert got["width_interval"] == [pytest.approx(-0.02 - w.combined), pytest.approx(-0.02 + w.combined)]
    none = AnalysisResult.width_status(res, Hysteresis(1, 2, 10.6, None, None, 200.0, None, [10.6], []))
    assert none == {"width_status": None, "width_interval": None}
