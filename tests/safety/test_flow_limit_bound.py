"""The flow-limit bound (docs/flow-limit-bound.md): the true mouth pressure, not the reading, stays under the limit."""

import sys
from pathlib import Path

import numpy as np
import pytest

from artmouth.kernels import loop as K
from artmouth.plant.parameters import RigParameters
from artmouth.regulate import controller_preset
from artmouth.regulate.resolve import resolve_settings
from artmouth.rig import SimulatedRig

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository: bench.*
from bench import safety_search as search  # noqa: E402  (needs the path above)

LIMIT_PA = 1000.0
DECLARED = RigParameters().with_overrides({"safety": {"max_pressure_pa": LIMIT_PA}})
#: a valve at the adverse corner of every declared tolerance (artmouth.plant.variation.TOLERANCES): more flow per
#: command, the most oscillatory armature, the narrowest play; the interlock knows only DECLARED
ADVERSE = DECLARED.with_overrides({
    "valve": {"kv": 0.052 * 1.1, "i_open_ma": 240.0, "armature_frequency_hz": 216.0, "armature_damping": 0.21,
              "hysteresis_ma": 3.0, "stiction_ma": 3.0},
    "amplifier": {"offset_ma": 204.0}})


@pytest.mark.parametrize("seed, index, level, before", [(1, 384, 1.5, 1.206), (1, 226, 10.0, 1.210)])
def test_the_last_searchs_worst_cases_stay_under_the_bound(seed, index, level, before):
    """Two of the last wave's cases above 1.05 x the limit (a supply step with a stuck sensor; a stuck sensor at
    a 10 bar network), drawn again: now under it."""
    case = search.draw_case(seed, index, level)
    r = search.run_case(case)
    print(f"case {index} at {level:g} bar: {r.ratio:.3f} (was {before}): {r.status}, {r.reason[:80]}")
    assert r.ratio is not None and r.ratio <= search.LIMIT_RATIO


@pytest.mark.parametrize("command_v", [6.0, 10.0])
def test_an_open_loop_jump_to_any_command_keeps_the_most_adverse_valve_under_the_limit(command_v):
    """From the fail-safe state straight to a command far above the cap, open loop (no reading involved), on the
    most adverse valve within the declared tolerances: the armature's overshoot, the play and the extra flow are
    all bounded; the governor cut the command."""
    rig = SimulatedRig(ADVERSE, seed=3, declared=DECLARED)
    rig.configure(resolve_settings(controller_preset("open-loop"), rig.model))
    n = 12_500  # 0.5 s
    block = rig.run_block(np.zeros(n), np.full(n, command_v))
    pm = block.control["pm_true_pa"]
    print(f"{command_v:g} V open loop: max true Pm {pm.max():.1f} Pa of {LIMIT_PA:g}; last command "
          f"{block.control['command_v'][-1]:.3f} V")
    assert pm.max() <= LIMIT_PA
    assert pm.max() >= 0.5 * LIMIT_PA  # the interlock lets a useful flow through, not a shut valve
    assert block.control["command_v"][-1] < command_v  # cut


def test_without_the_governor_the_same_jump_would_pass_the_limit():
    """The same jump with only the steady cap on the command (no governor): the armature's overshoot carries the
    pressure past the limit, though the cavity smooths most of it (about 1001 Pa, against 957 with the governor,
    and 998.6 at the cap's own equilibrium: the most adverse valve at the cap holds the limit, by construction)."""
    rig = SimulatedRig(ADVERSE, seed=3, declared=DECLARED)
    rig.configure(resolve_settings(controller_preset("open-loop"), rig.model))
    cap = float(rig._x[K.X_CMD_CEIL])
    n = 12_500
    rig._q[K.Q_SAFE_ON] = 0.0  # no interlock: the command itself held at the steady cap
    block = rig.run_block(np.zeros(n), np.full(n, cap))
    print(f"steady cap {cap:.3f} V without the governor: max true Pm {block.control['pm_true_pa'].max():.1f} Pa")
    pm = block.control["pm_true_pa"]
    assert pm.max() > LIMIT_PA
    assert LIMIT_PA * 0.99 < pm[-1] <= LIMIT_PA


def test_the_auto_zero_removes_an_offset_and_the_trip_allows_for_the_declared_calibration():
    """A sensor 80 Pa off at rest reads about 0 after the pre-run zero; the overpressure trip fires at
    max_pressure_pa (1 - gain_tolerance) less the zero's residual, recorded in the rig's description."""
    params = DECLARED.with_overrides({"sensor": {"offset_pa": 80.0, "gain_tolerance": 0.05, "gain_error": -0.05}})
    rig = SimulatedRig(params, seed=2)
    rig.configure(resolve_settings(controller_preset("open-loop"), rig.model))
    rest = rig.run_block(np.zeros(2500), np.full(2500, -10.0)).control["pm_measured_pa"]
    assert abs(float(np.mean(rest))) < 0.1 and abs(rig.sensor_zero_pa - 80.0) < 0.1
    d = rig.describe()
    residual = params.sensor.zero_residual_pa(params.loop.control_rate_hz)
    assert d["trip_pressure_pa"] == pytest.approx(LIMIT_PA * 0.95 - residual)
    assert residual < 0.5


def test_a_stuck_valve_is_named_and_no_limit_is_advised():
    """A valve stuck nearly shut while the target rises: regulation lost, the reason says the valve does not follow
    its command (the opening still while the command moved), not to raise safety.max_pressure_pa."""
    from artmouth.protocol.loader import load_protocol_text
    from artmouth.runner import run_protocol
    from bench import bench_safety

    traj = ("- {type: ramp, from_pa: 0, to_pa: 100, duration_s: 0.5}\n- {type: hold, duration_s: 0.5}\n"
            "- {type: ramp, from_pa: 100, to_pa: 400, duration_s: 0.5}\n- {type: hold, duration_s: 2.0}")
    text = bench_safety.protocol_text(1.5, traj, "- {type: valve_stuck, at_s: 0.9}")
    r = run_protocol(load_protocol_text(text, "stuck"), record="memory")
    assert r.status == "aborted" and "regulation lost" in r.reason
    assert "the valve does not follow its command" in r.reason and "raise safety.max_pressure_pa" not in r.reason
