"""The pre-run check covers every supply the run can see (issue 27 item 1).

The valve must close at the fail-safe command over the whole declared supply
interval, whatever the sign of the opening current's slope with P1.
"""


import numpy as np
import pytest

from artmouth.errors import InputFileError, ParameterError
from artmouth.plant.parameters import RigParameters
from artmouth.protocol.loader import load_protocol_text
from artmouth.protocol.plan import make_plan
from artmouth.regulate.resolve import resolve_settings
from artmouth.regulate.settings import controller_preset
from artmouth.rig.simulated import SimulatedRig

#: The hostile pass's rig: the opening current rises with P1 (+60 mA/bar). At the nominal 2.5 bar and
#: at the bottom of the fluctuation (0.5 bar) the valve is fine (it opens at 310 / 190 mA < i_full 400 mA),
#: but once the supply rises past 4 bar the opening current passes i_full, the span inverts and the
#: fail-safe current (0 mA) opens the valve fully. It validated before issue 27 item 1.
RISING = {"valve": {"i_open_slope_ma_per_bar": 60.0},
          "supply": {"p1_rel_bar": 2.5, "fluctuation_amplitude_bar": 2.0, "fluctuation_period_s": 1.0}}


def test_a_rig_whose_fail_safe_opens_the_valve_at_high_supply_is_refused():
    # with the default reducer (relief 2.5 bar) the 4.5 bar peak is itself beyond the highest supply
    with pytest.raises(ParameterError, match=r"rig\.supply\.fluctuation_amplitude_bar = 2\.0"):
        RigParameters().with_overrides(RISING)
    # without it (the 6 bar network) the valve's span inverts at the top of the interval
    with pytest.raises(ParameterError, match=r"rig\.supply\.network_bar = 6\.0.*i_full"):
        RigParameters().with_overrides({**RISING, "supply": {**RISING["supply"], "regulator": None}})


def test_the_hostile_supply_really_opens_the_valve_at_the_fail_safe_command():
    """What the refusal prevents: on the +60 mA/bar valve (valid with the default reducer, relief 2.5 bar)
    a supply rising to 5 bar, injected past the plan's check, fills the mouth at the fail-safe command."""
    rig = RigParameters().with_overrides({"valve": RISING["valve"], "safety": {"max_pressure_pa": 1000.0}})
    sim = SimulatedRig(rig, seed=1)
    sim.configure(resolve_settings(controller_preset("fixed"), sim.model))
    sim.close_valve()  # the fail-safe command from the first period on
    n = int(0.1 * rig.loop.control_rate_hz)
    before = sim.run_block(np.zeros(n)).control
    sim.inject("supply_step", 5.0)
    after = sim.run_block(np.zeros(4 * n)).control
    assert np.all(after["command_v"] == rig.fail_safe_command_v)
    assert before["opening"].max() == 0.0 and after["opening"].max() == 1.0
    assert after["pm_true_pa"].max() > 10_000.0  # against a 1 kPa limit
    with pytest.raises(ParameterError, match=r"faults\[0\]\.value = 5\.0"):
        rig.check_valve_closes((5.0,), step_field="faults[0].value")


def test_positive_slope_checked_at_the_lowest_supply():
    """A slope of +300 mA/bar puts the opening current below 0 mA at the bottom of a 4-sigma drift."""
    with pytest.raises(ParameterError, match=r"rig\.supply\.drift_rms_bar"):
        RigParameters().with_overrides({"valve": {"i_open_slope_ma_per_bar": 300.0},
                                        "supply": {"drift_rms_bar": 0.3}})


def test_i_full_checked_over_the_interval():
    """i_full just above the opening current at 1.5 bar: at the reducer's lower bound (1.45 bar) it is below."""
    with pytest.raises(ParameterError, match=r"rig\.supply\.regulator\.accuracy_bar.*i_full"):
        RigParameters().with_overrides({"valve": {"i_full_ma": 250.5, "stiction_spot_ma": 200.0}})


def test_default_rig_declares_the_papers_reducer():
    s = RigParameters().supply
    assert s.network_bar == 6.0 and s.regulator is not None
    assert s.regulator.set_point_bar == s.p1_rel_bar
    assert RigParameters().supply_interval_bar() == pytest.approx(
        (s.regulator.set_point_bar - s.regulator.accuracy_bar, s.regulator.relief_bar))


def test_without_a_reducer_the_network_is_the_highest_supply():
    rig = RigParameters().with_overrides({"supply": {"regulator": None, "network_bar": 8.0}})
    assert rig.supply_bound_bar == 8.0
    with pytest.raises(ParameterError, match=r"rig\.supply\.p1_rel_bar"):
        RigParameters().with_overrides({"supply": {"regulator": None, "p1_rel_bar": 7.0}})


def test_a_partial_regulator_override_keeps_the_rest():
    rig = RigParameters().with_overrides({"supply": {"regulator": {"relief_bar": 3.0}}})
    assert rig.supply.regulator is not None and rig.supply.regulator.relief_bar == 3.0
    assert rig.supply.regulator.set_point_bar == 1.5
    with pytest.raises(ParameterError, match=r"rig\.supply\.regulator\.relief_bar"):
        RigParameters().with_overrides({"supply": {"regulator": {"relief_bar": 7.0}}})  # above the 6 bar network
    with pytest.raises(ParameterError, match=r"rig\.supply\.regulator\.bogus"):
        RigParameters().with_overrides({"supply": {"regulator": {"bogus": 1.0}}})


PROTO = """version: 1
controller: {type: fixed}
trajectory:
  - {type: hold, duration_s: 1.0}
safety: {max_pressure_pa: 1000.0}
"""


def test_a_supply_step_above_the_highest_supply_is_refused():
    text = PROTO + "faults:\n  - {type: supply_step, at_s: 0.5, value: 4.0}\n"
    with pytest.raises(ParameterError, match=r"faults\[0\]\.value.*2\.5"):
        make_plan(load_protocol_text(text, "p").protocol)


def test_a_supply_step_up_within_the_interval_is_accepted():
    text = PROTO + "faults:\n  - {type: supply_step, at_s: 0.5, value: 2.5}\n"
    assert make_plan(load_protocol_text(text, "p").protocol).protocol.faults[0].type == "supply_step"


def test_a_supply_step_down_the_valve_cannot_close_at_is_refused():
    """+170 mA/bar: valid over the reducer's [1.45, 2.5] bar, but a step down to 0 bar puts the opening
    current at -5 mA, below the fail-safe current: refused, naming the fault."""
    text = PROTO.replace("controller:", "rig: {overrides: {valve: {i_open_slope_ma_per_bar: 170.0, i_full_ma: 500.0}}}"
                         "\ncontroller:") + "faults:\n  - {type: supply_step, at_s: 0.5, value: 0.0}\n"
    with pytest.raises(ParameterError, match=r"faults\[0\]\.value = 0\.0"):
        make_plan(load_protocol_text(text, "p").protocol)
    make_plan(load_protocol_text(text.replace("value: 0.0", "value: 1.0"), "p").protocol)


def test_supply_drop_is_refused_with_a_pointer_to_supply_step():
    text = PROTO + "faults:\n  - {type: supply_drop, at_s: 0.5, value: 0.4}\n"
    with pytest.raises(InputFileError, match="supply_step"):
        load_protocol_text(text, "p")
