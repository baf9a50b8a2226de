"""Steps measured like the paper (issue 15, item 5): one measurement behind reproduce, design and the bench."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from artmouth.cli import main
from artmouth.experiments import regulation as ex
from artmouth.regulate import controller_preset, tuning
from artmouth.rig import RigParameters


@pytest.fixture(scope="module")
def fixed_steps():
    return [ex.paper_step(RigParameters(), controller_preset("fixed"), p) for p in (10.0, 3000.0)]


def test_fixed_pi_disparity_without_quantisation(fixed_steps):
    """Fixed PI, +10 % steps on the measuring rig (24-bit ADC and DAC): ~35x, near the linear model's 42x
    and the reference model's 56/1.3 ms = 43x; with the 16-bit ADC the 1 Pa step read 102 ms (69x)."""
    low, high = fixed_steps
    assert low.rise_time_s == pytest.approx(0.052, rel=0.1) and high.rise_time_s == pytest.approx(1.4e-3, rel=0.2)
    lin = tuning.predict_steps(RigParameters(), [10.0, 3000.0], controller_preset("fixed"))
    assert low.rise_time_s == pytest.approx(lin[0].rise_time_s, rel=0.1)  # the linear model: 52 ms
    assert low.settled and high.settled and low.overshoot < 0.01


def test_design_step_prints_the_same_numbers(fixed_steps):
    r = CliRunner().invoke(main, ["design", "step", "--points", "10,3000", "--controller", "fixed",
                                  "--simulate", "--json"])
    assert r.exit_code == 0, r.output
    sims = json.loads(r.output)["simulated"]
    for s, ref in zip(sims, fixed_steps, strict=False):
        assert s["rise_time_s"] == ref.rise_time_s and s["settling_time_s"] == ref.settling_time_s
        assert s["overshoot"] == ref.overshoot and s["settled"] == ref.settled


def test_adaptive_steps_settle_on_the_measuring_rig_but_not_with_the_16_bit_adc():
    """The fig. 13 claim needs both steps to settle: they do without quantisation; with the rig's 16-bit ADC
    the 10 Pa step of the paper's law (beta = 1) stays in a limit cycle (docs/step-measurement.md)."""
    rig = RigParameters()
    low = ex.paper_step(rig, controller_preset("adaptive"), 10.0)
    assert low.settled and low.rise_time_s < 2e-3
    adc16 = ex.step_response(rig.with_overrides({"valve": {"friction": False}, "sensor": {"noise": False}}),
                             controller_preset("adaptive"), 10.0, after_s=0.4)
    assert not adc16.settled
    late = adc16.response[adc16.t_s >= 0.1]
    assert late.max() - late.min() > 0.4  # swings by more than 40 % of the step to the end
