"""Injected faults: the mouth pressure stays within 5 % of the maximum and runs end as documented.

Documented end states (README, "Safety"):
- a bad reading (not a number, stuck, at full scale), an overpressure or a runaway rate
  trips the rig's safety layer: valve commanded closed in that control period, run aborted;
- a stuck valve, a supply or a leak the regulation cannot compensate: "regulation lost",
  run aborted;
- a leak, a supply drop or a noise burst that the regulation absorbs: run complete;
- a stalled loop: the watchdog commands the valve closed, run aborted.
Every fault and every reaction is an event of the MCAP file.
"""

import numpy as np
import pytest

from artmouth.io import open_run
from artmouth.protocol.loader import load_protocol_text
from artmouth.runner import EXIT_ABORTED, run_protocol

#: the limit: under the flow-limit bound (docs/flow-limit-bound.md) the declared rig reaches about 47 % of it
MAX_PA = 1000.0


def protocol(trajectory: str, faults: str, max_pa: float = MAX_PA) -> str:
    indent = lambda block: "\n".join("  " + line for line in block.splitlines())  # noqa: E731
    return "\n".join([
        "version: 1",
        "instrument: {model: recorder, acoustic: false}",
        "controller: {type: adaptive-dither}",
        "trajectory:", indent(trajectory),
        f"safety: {{max_pressure_pa: {max_pa}, max_rate_pa_s: 2000, track_time_s: 0.5, watchdog_s: 1.0}}",
        "faults:", indent(faults),
        "seed: 4", ""])


HOLD = "- {type: ramp, from_pa: 0, to_pa: 300, duration_s: 0.5}\n- {type: hold, duration_s: 2.5}"
RAMP = "- {type: ramp, from_pa: 50, to_pa: 400, duration_s: 3.0}"

CASES = [
    # name, trajectory, faults, expected status, reason fragment, event kinds that must be logged
    ("sensor dropout", HOLD, "- {type: sensor_dropout, at_s: 1.0, duration_s: 0.5}", "aborted", "not a number",
     ["fault_injected", "safety_trip"]),
    ("sensor stuck", RAMP, "- {type: sensor_stuck, at_s: 1.0}", "aborted", "stuck", ["fault_injected", "safety_trip"]),
    ("sensor saturation", HOLD, "- {type: sensor_saturation, at_s: 1.0, duration_s: 0.2}", "aborted", "full scale",
     ["fault_injected", "safety_trip"]),
    ("valve stuck", RAMP, "- {type: valve_stuck, at_s: 1.0}", "aborted", "regulation lost",
     ["fault_injected", "regulation_lost"]),
    ("sudden leak absorbed", HOLD, "- {type: leak, at_s: 1.0, duration_s: 1.0, value: 1.0e-6}", "complete", "",
     ["fault_injected", "fault_cleared"]),
    # the flow-limit interlock refuses the flow that would overpressure the recorder once the leak closes
    ("leak beyond the flow limit", HOLD, "- {type: leak, at_s: 1.0, duration_s: 1.0, value: 3.0e-6}", "aborted",
     "regulation lost", ["fault_injected", "regulation_lost"]),
    ("leak too large", HOLD, "- {type: leak, at_s: 1.0, value: 1.0e-4}", "aborted", "regulation lost",
     ["fault_injected", "regulation_lost"]),
    ("supply drop absorbed (subcritical)", HOLD, "- {type: supply_step, at_s: 1.0, duration_s: 1.0, value: 0.4}",
     "complete", "", ["fault_injected", "fault_cleared"]),
    ("supply lost", HOLD, "- {type: supply_step, at_s: 1.0, value: 0.002}", "aborted", "regulation lost",
     ["fault_injected", "regulation_lost"]),
    ("noise burst", HOLD, "- {type: noise_burst, at_s: 1.0, duration_s: 0.5, value: 10}", "complete", "",
     ["fault_injected", "fault_cleared"]),
    ("noise burst near the limit trips", "- {type: ramp, from_pa: 0, to_pa: 440, duration_s: 0.5}\n"
     "- {type: hold, duration_s: 2.0}", "- {type: noise_burst, at_s: 1.0, duration_s: 0.5, value: 1000}", "aborted",
     "overpressure", ["fault_injected", "safety_trip"]),
    pytest.param("stalled loop", HOLD, "- {type: stall, at_s: 1.0, duration_s: 2.0}", "aborted", "watchdog",
                 ["fault_injected", "watchdog"], marks=[pytest.mark.realtime, pytest.mark.slow], id="stalled loop"),
]


@pytest.mark.parametrize("name,trajectory,faults,status,reason,events", CASES,
                         ids=[str(getattr(c, "id", None) or c[0]) for c in CASES])
def test_fault(tmp_path, name, trajectory, faults, status, reason, events):
    loaded = load_protocol_text(protocol(trajectory, faults), name.replace(" ", "_"))
    result = run_protocol(loaded, output=tmp_path / "run.mcap")
    run = open_run(result.output)
    pm = run.control_arrays()["pm_true_pa"]
    assert pm.max() <= 1.05 * MAX_PA, f"{name}: {pm.max():.1f} Pa"
    assert result.status == status and run.run_end["status"] == status, result.reason
    assert reason in result.reason and reason in run.run_end["reason"]
    assert result.exit_code == (EXIT_ABORTED if status == "aborted" else 0)
    ev = run.events()
    kinds = list(ev["kind"])
    for kind in events + ["fail_safe"]:
        assert kind in kinds, (name, kinds)
    # every end: the fail-safe command, and the valve's measured state logged after it
    c = run.control_arrays()
    assert c["command_v"][-1] == -10.0 and c["current_ma"][-1] == 0.0
    fail_safe = ev[ev["kind"] == "fail_safe"].iloc[-1]
    stuck = "valve_stuck" in faults
    assert bool(fail_safe["closed"]) is (not stuck), (name, fail_safe.to_dict())
    assert ("valve_not_closed" in kinds) is stuck
    if stuck:
        assert "the valve did not close" in result.reason
    else:
        assert c["opening"][-1] == 0.0


def test_trip_closes_valve_within_one_control_period(tmp_path):
    text = protocol(HOLD, "- {type: sensor_dropout, at_s: 1.0}")
    result = run_protocol(load_protocol_text(text, "dropout"), output=tmp_path / "run.mcap")
    run = open_run(result.output)
    c = run.control_arrays()
    trip = run.events().query("kind == 'safety_trip'").iloc[0]
    k = int(round(trip["t_s"] * 25_000))
    assert k == 25_000  # the very first bad reading (fault at 1.0 s)
    assert np.all(c["command_v"][k:] == -10.0)  # the fail-safe command (DAC minimum) from that period on
    assert np.all(c["command_v"][k - 100:k] > 2.0)


def test_interlocks_can_be_configured_off_and_limits_apply(tmp_path):
    """With interlocks off a dropout is not caught by the safety layer (the regulation-lost monitor still ends it)."""
    text = protocol(HOLD, "- {type: sensor_dropout, at_s: 1.0}").replace(
        "safety: {", "safety: {interlocks: false, ")
    result = run_protocol(load_protocol_text(text, "nolocks"), output=tmp_path / "run.mcap")
    assert "safety" not in result.reason


#: a rig without its pressure reducer, on a 10 bar network: supplies and steps up to 10 bar are accepted
NO_REDUCER = "regulator: null, network_bar: 10.0"


def high_supply(text: str, kp: float = 1.0) -> str:
    """The same protocol at a 10 bar supply, no reducer (kp lowered: the valve gain is ~2.6x the 1.5 bar one)."""
    return text.replace("controller: {type: adaptive-dither}",
                        f"rig: {{overrides: {{supply: {{p1_rel_bar: 10.0, {NO_REDUCER}}}}}}}\n"
                        f"controller: {{type: adaptive-dither, settings: {{kp_v_per_kpa: {kp}}}}}")


def _first_open_instant(tmp_path, trajectory: str, after_s: float) -> float:
    """The first control period after ``after_s`` (s) at which the valve is open by >= 1 %, from the same
    seeded run without the fault (identical up to the fault's instant)."""
    result = run_protocol(load_protocol_text(high_supply(protocol(trajectory, "[]")), "probe"),
                          output=tmp_path / "probe.mcap")
    assert result.output is not None  # run_protocol was given an output path
    opening = open_run(result.output).control_arrays()["opening"]
    k0 = int(round(after_s * 25_000))
    k = k0 + int(np.argmax(opening[k0:] >= 0.01))
    assert opening[k] >= 0.01, "the valve never opens after the instant asked for"
    return k / 25_000


HIGH_SUPPLY_CASES = [
    ("stuck sensor", RAMP, "- {type: sensor_stuck, at_s: 1.0}"),
    ("sensor dropout", HOLD, "- {type: sensor_dropout, at_s: 1.0}"),
    ("leak clears", HOLD, "- {type: leak, at_s: 1.0, duration_s: 1.0, value: 0.8e-6}"),
]
# (no stuck valve here: at 10 bar the interlock keeps the valve all but shut, the declared rig reaching 0.5 Pa of the
# 1000 Pa limit, since the opening current's +/-10 mA tolerance spans the capped flow's whole current range)


@pytest.mark.parametrize("name,trajectory,faults", HIGH_SUPPLY_CASES, ids=[c[0] for c in HIGH_SUPPLY_CASES])
def test_fault_at_10_bar_supply_stays_below_the_limit(tmp_path, name, trajectory, faults):
    """At 10 bar the fail-safe current still closes the valve and the flow limit bounds the pressure."""
    if "valve_stuck" in faults:  # stick it where it is open: the regulation cycles the valve shut and open here
        faults = faults.replace("at_s: 1.0", f"at_s: {_first_open_instant(tmp_path, trajectory, 1.0)}")
    text = high_supply(protocol(trajectory, faults))
    result = run_protocol(load_protocol_text(text, "high"), output=tmp_path / "run.mcap")
    run = open_run(result.output)
    c = run.control_arrays()
    assert c["pm_true_pa"].max() <= 1.05 * MAX_PA, f"{name}: {c['pm_true_pa'].max():.1f} Pa ({result.reason})"
    assert c["command_v"][-1] == -10.0
    fs = run.events().query("kind == 'fail_safe'").iloc[-1]
    assert bool(fs["closed"]) is ("valve_stuck" not in faults)


def test_supply_step_to_10_bar_trips_below_the_limit(tmp_path):
    text = protocol("- {type: ramp, from_pa: 0, to_pa: 560, duration_s: 0.5}\n- {type: hold, duration_s: 2.0}",
                    "- {type: supply_step, at_s: 1.0, value: 10.0}").replace(
        "controller: {type: adaptive-dither}",
        f"rig: {{overrides: {{supply: {{{NO_REDUCER}}}}}}}\ncontroller: {{type: adaptive-dither}}")
    result = run_protocol(load_protocol_text(text, "step"), output=tmp_path / "run.mcap")
    pm = open_run(result.output).control_arrays()["pm_true_pa"]
    assert pm.max() <= 1.05 * MAX_PA and result.status == "aborted"


def test_a_supply_the_valve_cannot_close_against_is_refused(tmp_path):
    """With a 150 mA minimum current the valve cannot close at 10 bar (it opens at 148 mA): refused before the run."""
    from artmouth.errors import ParameterError

    text = protocol(HOLD, "- {type: noise_burst, at_s: 1.0, duration_s: 0.5, value: 2}").replace(
        "controller: {type: adaptive-dither}",
        f"rig: {{overrides: {{supply: {{p1_rel_bar: 10.0, {NO_REDUCER}}}, amplifier: {{i_min_ma: 150.0}}}}}}\n"
        "controller: {type: adaptive-dither}")
    with pytest.raises(ParameterError, match="valve closes"):
        run_protocol(load_protocol_text(text, "unsafe"), output=tmp_path / "run.mcap")
    assert not list(tmp_path.iterdir())


def test_a_supply_step_the_valve_cannot_close_against_is_refused(tmp_path):
    from artmouth.errors import ParameterError

    text = protocol(HOLD, "- {type: supply_step, at_s: 1.0, value: 10.0}").replace(
        "controller: {type: adaptive-dither}",
        "rig: {overrides: {amplifier: {i_min_ma: 150.0}}}\ncontroller: {type: adaptive-dither}")
    # the step lies above the reducer's relief (2.5 bar): refused, the valve would not close at 10 bar
    with pytest.raises(ParameterError, match=r"faults\[0\]\.value = 10\.0.*relief_bar = 2\.5"):
        run_protocol(load_protocol_text(text, "unsafe"), output=tmp_path / "run.mcap")


def test_interlocks_off_warns_records_and_a_run_over_the_limit_is_not_complete(tmp_path):
    text = protocol("- {type: ramp, from_pa: 0, to_pa: 560, duration_s: 0.5}\n- {type: hold, duration_s: 1.0}",
                    "- {type: noise_burst, at_s: 1.0, duration_s: 0.2, value: 1000}").replace(
        "safety: {", "safety: {interlocks: false, ")
    warnings = []
    result = run_protocol(load_protocol_text(text, "nolocks"), output=tmp_path / "run.mcap",
                          on_warning=warnings.append)
    assert warnings and "interlocks are off" in warnings[0]
    run = open_run(result.output)
    ev = run.events()
    assert "interlocks are off" in ev.query("kind == 'warning'").iloc[0]["message"]
    assert run.metadata["rig"]["parameters"]["safety"]["interlocks"] is False
    assert result.status == "aborted" and "exceeded with the interlocks off" in result.reason
    assert result.exit_code == EXIT_ABORTED
