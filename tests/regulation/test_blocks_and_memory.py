"""Streaming contracts: block-size independence, determinism, bounded memory."""

import numpy as np

from artmouth.engine import HalfStats, run
from artmouth.experiments.plans import protocol_for
from artmouth.experiments.regulation import run_experiment
from artmouth.protocol.plan import make_plan
from artmouth.regulate import controller_preset
from artmouth.regulate import targets as tg
from artmouth.rig.factory import make_rig
from artmouth.signals import CONTROL_SIGNALS


def _signals(params, block_ms, seed=7, name="adaptive-dither"):
    settings = controller_preset(name, coulomb_offset_v=0.02, feedforward_derivative_v_per_kpa_s=0.1)
    target = tg.concatenate([tg.ramp(0.0, 800.0, 2.0), tg.constant(800.0, 1.0), tg.ramp(800.0, 30.0, 1.0)])
    return run_experiment(params, settings, target, signals=None, seed=seed, block_ms=block_ms)


def test_block_size_independence(full_rig):
    """Blocks of 5 ms and of 200 ms (125 and 5 000 samples) give the same signals, bit for bit."""
    small = _signals(full_rig, 5.0)
    large = _signals(full_rig, 200.0)
    for name in CONTROL_SIGNALS:
        np.testing.assert_array_equal(small[name], large[name], err_msg=name)


def test_seed_reproducibility(full_rig):
    a = _signals(full_rig, 40.0, seed=11)
    b = _signals(full_rig, 40.0, seed=11)
    c = _signals(full_rig, 40.0, seed=12)
    np.testing.assert_array_equal(a["pm_measured_pa"], b["pm_measured_pa"])
    assert not np.array_equal(a["pm_measured_pa"], c["pm_measured_pa"])


def test_every_signal_is_reported_per_sample(full_rig):
    s = _signals(full_rig, 80.0)
    n = 4 * 25_000
    assert set(CONTROL_SIGNALS) <= set(s)
    assert all(s[k].shape == (n,) and np.all(np.isfinite(s[k])) for k in CONTROL_SIGNALS)
    assert np.all((s["opening"] >= 0) & (s["opening"] <= 1))
    assert np.all((s["current_ma"] >= 0) & (s["current_ma"] <= 400))


def test_valve_closed_after_run(full_rig):
    """Every run ends with the fail-safe command and 0.1 s of log with the valve closed."""
    from artmouth.runner import run_plan

    plan = make_plan(protocol_for(full_rig, controller_preset("adaptive"), tg.constant(500.0, 0.5)))
    result, keep = run_plan(plan, closing=True)
    tail = keep.blocks[-1].control
    assert result.status == "complete"
    assert tail["command_v"][-1] == -10.0 and tail["opening"][-1] == 0.0
    assert tail["pm_true_pa"][-1] < 1.0
    assert [e for e in keep.events if e["kind"] == "fail_safe"][0]["closed"] is True


def test_regulation_memory_does_not_grow(full_rig):
    """A 60 s run keeps no more memory than a 1 s run (blocks go to the subscribers and are dropped)."""
    import tracemalloc

    peaks = []
    for duration in (1.0, 60.0):
        plan = make_plan(protocol_for(full_rig, controller_preset("adaptive"), tg.constant(300.0, duration)))
        rig = make_rig(plan, 0)
        tracemalloc.start()
        run(plan, rig, [HalfStats()])
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
    assert peaks[1] < peaks[0] + 1_000_000
