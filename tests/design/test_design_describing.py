"""Friction play describing function (with and without dither) and limit cycles against the time simulation."""

import math

import control as ct
import numpy as np
import pytest
from design_helpers import QUIET, RIG

from artmouth.experiments.regulation import limit_cycle_run
from artmouth.regulate import describing as dsc
from artmouth.regulate import linear as lin
from artmouth.regulate.settings import controller_preset


def test_undithered_table_matches_python_control_backlash():
    f = dsc.DitheredPlay(6.0, np.zeros(16))
    ref = ct.friction_backlash_nonlinearity(6.0)
    for a in (3.5, 5.0, 10.0, 40.0):
        assert abs(f.describing_function(a) - ref.describing_function(a)) < 0.02
    assert f.describing_function(2.5) == 0  # inside the play: no output


def test_fast_sine_dither_narrows_the_play():
    """Dither of amplitude d at the play input: the slow signal sees a play of width w - 2d."""
    d = 2.0
    f = dsc.DitheredPlay(6.0, d * np.sin(2 * np.pi * np.arange(64) / 64))
    eff = ct.friction_backlash_nonlinearity(6.0 - 2 * d)
    for a in (3.0, 6.0, 20.0):
        assert abs(f.describing_function(a) - eff.describing_function(a)) < 0.04
    big = dsc.DitheredPlay(6.0, 3.5 * np.sin(2 * np.pi * np.arange(64) / 64))
    assert abs(big.describing_function(1.0) - 1.0) < 0.02  # dither beyond half the play: linearised


def test_preset_dither_linearises_the_valve():
    n = dsc.loop_nonlinearity(RIG, controller_preset("adaptive-dither"))
    assert isinstance(n, dsc.DitheredPlay)
    assert n.dither_amplitude > 0.5 * RIG.valve.hysteresis_width_ma(RIG.supply.p1_rel_bar)
    assert abs(n.describing_function(2.0) - 1.0) < 0.02


def test_fixed_pi_paper_gains_predicted_quiet_and_simulation_agrees():
    s = controller_preset("fixed")
    for pm in (10.0, 3000.0):
        an = dsc.predict_limit_cycles(RIG, pm, s)
        assert not an.oscillates
        run = limit_cycle_run(QUIET, pm, s)
        assert not run.oscillates(), run.to_dict()


@pytest.mark.parametrize("kp, ki", [(0.3, 700.0), (2.0, 2000.0)])
def test_fixed_pi_limit_cycle_amplitude_and_frequency_within_30_percent(kp, ki):
    s = controller_preset("fixed", kp_v_per_kpa=kp, ki_v_per_kpa_s=ki)
    assert lin.loop_margins(RIG, 3000.0, s).closed_loop_stable  # linearly stable: the play makes the cycle
    an = dsc.predict_limit_cycles(RIG, 3000.0, s)
    assert an.oscillates
    p = an.predicted
    run = limit_cycle_run(QUIET, 3000.0, s)
    assert run.oscillates()
    assert abs(run.pressure.frequency_hz / p.frequency_hz - 1) < 0.3
    assert abs(run.pressure.amplitude / p.pressure_amplitude_pa - 1) < 0.3
    assert abs(run.current.amplitude / p.current_amplitude_ma - 1) < 0.3


def test_dither_removes_the_cycle_when_it_is_much_faster_than_the_loop():
    s = controller_preset("fixed", kp_v_per_kpa=0.3, ki_v_per_kpa_s=700.0, dither_shape="square",
                          dither_amplitude_v=0.08, dither_frequency_hz=240.0)
    an = dsc.predict_limit_cycles(RIG, 3000.0, s)
    assert not an.oscillates and not an.notes
    run = limit_cycle_run(QUIET, 3000.0, s)
    # what remains is the dither's own 240 Hz ripple, far below the 94 Pa cycle without dither
    assert run.pressure.amplitude < 10.0 or abs(run.pressure.frequency_hz - 240.0) < 2.0


def test_dither_analysis_flags_loops_where_its_assumption_fails():
    # loop crossover near 100 Hz: the 240 Hz dither entrains a 120 Hz cycle in the simulation
    s = controller_preset("fixed", kp_v_per_kpa=2.0, ki_v_per_kpa_s=2000.0, dither_shape="square",
                          dither_amplitude_v=0.08, dither_frequency_hz=240.0)
    an = dsc.predict_limit_cycles(RIG, 3000.0, s)
    assert any("sub-harmonic" in n for n in an.notes)
    # the notch at the dither frequency is part of the linear controller
    sn = s.with_overrides({"dither_notch": True})
    assert lin.loop_margins(RIG, 3000.0, sn).phase_margin_deg < lin.loop_margins(RIG, 3000.0, s).phase_margin_deg


def test_play_with_notch_predicts_the_large_cycle():
    """kp = 0.3 with the dither notch (no dither): a 60 Hz cycle of several hundred Pa, predicted within 30 %."""
    import dataclasses

    g = dataclasses.replace(lin.controller_gains(controller_preset("fixed", kp_v_per_kpa=0.3), RIG, 3000.0),
                            notch_hz=240.0, notch_q=0.7)
    p = dsc.predict_limit_cycles(RIG, 3000.0, g).predicted
    assert p is not None and 40 < p.frequency_hz < 80
    s = controller_preset("fixed", kp_v_per_kpa=0.3, dither_shape="square", dither_amplitude_v=1e-4, dither_notch=True)
    run = limit_cycle_run(QUIET, 3000.0, s)
    assert abs(run.pressure.frequency_hz / p.frequency_hz - 1) < 0.3
    assert abs(run.pressure.amplitude / p.pressure_amplitude_pa - 1) < 0.3


def test_measure_oscillation_recovers_a_sine():
    t = np.arange(20000) / 25000.0
    y = 5.0 + 0.1 * t + 3.0 * np.sin(2 * math.pi * 41.3 * t + 0.4)
    o = dsc.measure_oscillation(t, y)
    assert o.frequency_hz == pytest.approx(41.3, rel=1e-3)
    assert o.amplitude == pytest.approx(3.0, rel=1e-2)
