"""(b) The firmware's safety layer (host build) trips like the kernel's: same code, same period, same value.

Each sequence is recorded from a SimulatedRig run that trips; the C pipeline (safety, controller
or fail-safe, flow-limit ceiling, DAC) replays the recorded readings from the same start.
"""

from __future__ import annotations

import numpy as np
import pytest
from fw_helpers import CLEAN, FULL, bits, record, safety_params_from_rig

from artmouth.firmware import wire
from artmouth.kernels import loop as K
from artmouth.regulate import controller_preset
from artmouth.regulate import targets as tg

HOLD = tg.constant(400.0, 0.8)
# name -> (rig, preset, target, injection (period, kind, value), expected fault code)
TRIP_CASES = {
    "nan": (FULL, "adaptive-dither", HOLD, (12_500, "sensor_dropout", None), K.FAULT_NAN),
    "stuck-noisy": (FULL, "adaptive", tg.ramp(50.0, 500.0, 0.8), (10_000, "sensor_stuck", None), K.FAULT_STUCK),
    # noise off: a stuck sensor is proven by a reading that stays frozen stuck_sensor_s after the command moved
    "stuck-command-moved": (CLEAN, "fixed", tg.ramp(50.0, 500.0, 1.0), (10_000, "sensor_stuck", None), K.FAULT_STUCK),
    "saturation": (FULL, "fixed", HOLD, (12_500, "sensor_saturation", None), K.FAULT_SATURATION),
    "overpressure": (FULL.with_overrides({"safety": {"max_pressure_pa": 600.0}}), "adaptive",
                     tg.constant(560.0, 0.8), (12_500, "noise_burst", 400.0), K.FAULT_OVERPRESSURE),
    "rate": (FULL.with_overrides({"safety": {"trip_rate_pa_s": 20_000.0}}), "fixed", tg.constant(3000.0, 0.3), None,
             K.FAULT_RATE),
}


@pytest.fixture(scope="module", params=sorted(TRIP_CASES))
def trip_case(request):
    rig, preset, target, inject, code = TRIP_CASES[request.param]
    return request.param, record(rig, controller_preset(preset), target, seed=2, inject=inject), code


@pytest.mark.host_cc
def test_c_safety_trips_like_the_kernel(trip_case, hostlib):
    name, r, code = trip_case
    rig = r["rig"]
    fault = rig.fault
    assert fault is not None and fault["code"] == code, f"{name}: the kernel did not trip as intended: {fault}"
    c = hostlib.HostControl(r["cp"], safety_params_from_rig(r["q"]))
    c.set_law_state(r["cs"])
    out = c.run(r["target_pa"], r["measured_pa"], r["excitation_v"], r["ceiling_v"])
    st = c.state()
    k_trip = int(round(rig._x[K.X_FAULT_INDEX]))
    print(f"{name}: kernel trips at period {k_trip} ({fault['reason']}), C at {st['fault_index']}")
    assert st["fault"] == code
    assert st["fault_index"] == k_trip
    assert bits(np.array([st["safety"][7]]))[0] == bits(np.array([rig._x[K.X_FAULT_VALUE]]))[0]
    # the reply's fault code is 0 before the trip and the code from the trip period on
    assert np.all(out["fault"][:k_trip] == 0) and np.all(out["fault"][k_trip:] == code)
    assert np.all(out["status"][k_trip:] & wire.ST_FAULT) and not np.any(out["status"][k_trip:] & wire.ST_RUNNING)
    # the DAC commands, period by period, bit for bit (the fail-safe code from the trip period on)
    assert np.array_equal(bits(out["command_v"]), bits(r["command_v"])), \
        f"{name}: first differing period {np.argmax(bits(out['command_v']) != bits(r['command_v']))}"
    assert np.all(out["command_v"][k_trip:] == r["q"][K.Q_SAFE_CMD])
    # the filters and the stuck detector end in the kernel's state, and so does the law
    x = rig._x
    kernel_safety = np.array([x[K.X_PF], x[K.X_RATE], x[K.X_RATE_SLOW], x[K.X_STUCK_COUNT], x[K.X_STUCK_LAST],
                              x[K.X_STUCK_CMD], x[K.X_LAST_CMD]])
    assert np.array_equal(st["safety"][:7], kernel_safety, equal_nan=True)
    finite = np.isfinite(kernel_safety)
    assert np.array_equal(bits(st["safety"][:7][finite]), bits(kernel_safety[finite]))
    assert np.array_equal(st["law"], rig._cs, equal_nan=True)


@pytest.mark.host_cc
def test_no_trip_on_a_healthy_run(hostlib):
    r = record(FULL, controller_preset("adaptive-dither"), tg.ramp(0.0, 3000.0, 1.0), seed=5)
    assert r["rig"].fault is None
    c = hostlib.HostControl(r["cp"], safety_params_from_rig(r["q"]))
    c.set_law_state(r["cs"])
    out = c.run(r["target_pa"], r["measured_pa"], r["excitation_v"], r["ceiling_v"])
    assert c.state()["fault"] == 0
    assert np.array_equal(bits(out["command_v"]), bits(r["command_v"]))
    assert np.all(out["status"] & wire.ST_RUNNING)


@pytest.mark.host_cc
def test_interlocks_off_never_trip_nor_cap(hostlib):
    """With the safety layer off (rig.safety.interlocks false) neither side trips or applies the ceiling."""
    rig = CLEAN.with_overrides({"supply": {"p1_rel_bar": 0.3}, "safety": {"interlocks": False}})
    target = tg.PiecewiseLinear((0.0, 0.3, 0.3, 0.6), (3500.0, 3500.0, 200.0, 200.0))  # saturates, then drops
    r = record(rig, controller_preset("fixed"), target, seed=2)
    assert r["rig"].fault is None
    sp = safety_params_from_rig(r["q"])
    assert sp[0] == 0.0
    c = hostlib.HostControl(r["cp"], sp)
    c.set_law_state(r["cs"])
    out = c.run(r["target_pa"], r["measured_pa"], r["excitation_v"], r["ceiling_v"])
    assert c.state()["fault"] == 0
    assert np.array_equal(bits(out["command_v"]), bits(r["command_v"]))


def _control(hostlib, link_timeout=0.0):
    r = record(FULL, controller_preset("fixed"), tg.constant(300.0, 0.01))
    return hostlib.HostControl(r["cp"], safety_params_from_rig(r["q"], link_timeout)), r


@pytest.mark.host_cc
def test_close_latches_the_fail_safe_command(hostlib):
    c, r = _control(hostlib)
    n = 100
    out = c.run(np.full(n, 300.0), np.full(n, 100.0) + np.arange(n) * 0.01, ceiling_v=r["ceiling_v"][1])
    assert np.all(out["command_v"] > -10.0)
    c.close()
    out = c.run(np.full(n, 300.0), np.full(n, 100.0) + np.arange(n) * 0.01, ceiling_v=r["ceiling_v"][1])
    assert np.all(out["command_v"] == -10.0)
    assert np.all(out["status"] & wire.ST_CLOSED) and not np.any(out["status"] & wire.ST_RUNNING)
    assert c.state()["fault"] == 0  # a close is not a trip


@pytest.mark.host_cc
def test_link_watchdog(hostlib):
    c, r = _control(hostlib, link_timeout=250)
    meas = np.full(10, 100.0) + np.arange(10) * 0.01
    c.link_elapsed(249)
    assert c.state()["fault"] == 0
    c.link_ok()
    c.link_elapsed(249)
    assert c.state()["fault"] == 0
    c.link_elapsed(1)
    st = c.state()
    assert st["fault"] == wire.FAULT_LINK_LOST
    out = c.run(np.full(10, 300.0), meas, ceiling_v=r["ceiling_v"][1])
    assert np.all(out["command_v"] == -10.0) and np.all(out["status"] & wire.ST_LINK_LOST)


@pytest.mark.host_cc
def test_flow_limit_ceiling_caps_and_lowers_the_clamp(hostlib):
    c, r = _control(hostlib)
    sp = safety_params_from_rig(r["q"])
    play_min = sp[wire.SAFETY_FIELDS.index("play_min_v")]
    half_lsb = 0.5 * 20.0 / 2**16
    i0 = c.state()["law"][0]
    out = c.run(np.full(200, 3000.0), np.zeros(200) + np.arange(200) * 0.01, ceiling_v=2.0)
    # the governor lets the armature up to the spool's cap plus the narrowest half play; the DAC rounds
    # to the nearest code (as the kernel does): within half an LSB
    assert np.all(out["command_v"] <= 2.0 + play_min + half_lsb)
    assert not np.any(out["status"] & wire.ST_CEILING)  # the PI's own clamp was lowered to the governor's limit
    out = c.run(np.full(200, 3000.0), np.zeros(200) + np.arange(200) * 0.01, excitation_v=np.ones(200), ceiling_v=2.0)
    assert np.all(out["command_v"] <= 2.0 + play_min + half_lsb)
    assert np.all(out["status"][-100:] & wire.ST_CEILING)  # the excitation on top of it was cut
    assert c.state()["law"][0] <= i0  # no wind-up against the ceiling


#: runs where the armature governor cuts the command in many periods: a dithered hold near what the interlock
#: lets through, and a step to a pressure above it (the controller's proportional kick)
GOVERNOR_CASES = {
    "dithered-hold-near-the-cap": (FULL.with_overrides({"safety": {"max_pressure_pa": 1000.0}}),
                                   "adaptive-dither", tg.constant(560.0, 0.6)),
    "step-above-the-cap": (FULL.with_overrides({"safety": {"max_pressure_pa": 1000.0}}), "pole-compensating-dither",
                           tg.constant(900.0, 0.4)),
}


@pytest.mark.host_cc
@pytest.mark.parametrize("name", sorted(GOVERNOR_CASES))
def test_c_governor_cuts_like_the_kernel(name, hostlib):
    """The whole firmware period with the armature governor active equals the kernel's, command by command."""
    rig, preset, target = GOVERNOR_CASES[name]
    r = record(rig, controller_preset(preset), target, seed=3)
    c = hostlib.HostControl(r["cp"], safety_params_from_rig(r["q"]))
    c.set_law_state(r["cs"])
    out = c.run(r["target_pa"], r["measured_pa"], r["excitation_v"], r["ceiling_v"])
    cut = np.count_nonzero(out["status"] & wire.ST_CEILING)
    print(f"{name}: the governor cut {cut} of {len(out['command_v'])} commands")
    assert cut > 100  # the case exercises the governor
    assert np.array_equal(bits(out["command_v"]), bits(r["command_v"])), \
        f"{name}: first differing period {np.argmax(bits(out['command_v']) != bits(r['command_v']))}"


@pytest.mark.host_cc
def test_invalid_settings_are_refused(hostlib):
    r = record(FULL, controller_preset("fixed"), tg.constant(300.0, 0.01))
    sp = safety_params_from_rig(r["q"])
    bad = r["cp"].copy()
    bad[4] = np.nan
    with pytest.raises(ValueError):
        hostlib.HostControl(bad, sp)
    bad_sp = sp.copy()
    bad_sp[wire.SAFETY_FIELDS.index("safe_cmd_v")] = 0.0  # the fail-safe must be the DAC's most negative code
    with pytest.raises(ValueError):
        hostlib.HostControl(r["cp"], bad_sp)
