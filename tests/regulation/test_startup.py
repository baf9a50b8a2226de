"""Start-up from rest (issue 15, item 4): the adaptive controllers do not overshoot like the paper's start.

With K_hat at its floor at the first sample (ki ~12 000 V/(kPa s)) and an estimator that also adapted
while the pressure was still rising, ``regulate --target 500 --controller adaptive`` peaked at 1658 Pa;
with K_hat started at K0 but free to fall during the rise, at 504.3 Pa (fixed PI: 500.2 Pa).
"""

from __future__ import annotations

import numpy as np
import pytest

from artmouth.experiments import regulation as ex
from artmouth.regulate import controller_preset
from artmouth.regulate import law as L
from artmouth.regulate.resolve import resolve_settings
from artmouth.regulate.settings import PRESETS
from artmouth.rig import RigParameters, SimulatedRig

TARGET = 500.0
FULL = RigParameters()


def _fixed_dither():
    """The fixed PI with the dither (and notch) of the dithered presets: the reference for their raw peaks."""
    kw = {k: v for k, v in PRESETS["adaptive-dither"].items() if k not in ("gain_schedule", "beta")}
    return controller_preset("fixed", **kw)


@pytest.fixture(scope="module", params=[500.0, 10.0, 3000.0], ids=lambda t: f"{t:g}Pa")
def reference(request):
    """The fixed PI's start-up to one target, its allowance (2 x the reading's noise rms there) and the
    dithered fixed PI's raw peak."""
    target = request.param
    fixed = ex.start_from_rest(FULL, controller_preset("fixed"), target)
    return target, fixed, 2.0 * fixed["reading_noise_pa"], ex.start_from_rest(FULL, _fixed_dither(), target)


@pytest.mark.parametrize("name", ["adaptive", "adaptive-dither", "pole-compensating", "pole-compensating-dither"])
def test_adaptive_start_overshoots_no_more_than_the_fixed_pi(name, reference):
    """From rest (friction and noise on, 0.3 s as ``regulate --target``): the peak is at most the fixed PI's
    plus 2 x the sensor's noise rms at that target (1.7 Pa at 500 Pa), the resolution of the start-up the
    controller can see. Dithered controllers: the peak of the dither-period mean (their raw peak holds the
    dither's ripple, which the fixed PI with the same dither has too: that raw peak is bounded by its own).
    500 Pa, measured: fixed 500.2; adaptive 500.9, adaptive-dither 500.5 (raw 505.1, fixed + dither 507.2),
    pole-compensating 500.3 Pa."""
    target, fixed, allow, fixed_dither = reference
    r = ex.start_from_rest(FULL, controller_preset(name), target)
    assert fixed["peak_pa"] < target * 1.025  # the fixed PI itself barely overshoots (3 kPa: +2.3 %)
    assert r["reach_s"] < 0.3 or r["mean_peak_pa"] > 0.99 * target, f"{name}: does not get there"
    if "dither" in name:
        assert r["mean_peak_pa"] <= fixed["peak_pa"] + allow, (name, r, fixed["peak_pa"], allow)
        assert r["peak_pa"] <= fixed_dither["peak_pa"] + allow, (name, r, fixed_dither["peak_pa"], allow)
    else:
        assert r["peak_pa"] <= fixed["peak_pa"] + allow, (name, r, fixed["peak_pa"], allow)


def test_the_hold_is_released_once_the_target_is_reached():
    """The start-up hold (K_hat >= K0) ends when the error first changes sign; a start inside the band has none."""
    p = L.pack_controller(controller_preset("adaptive"), 40e-6, v0=2.0, k_ref=0.58, k_floor=0.034, tau_per_k=0.01)
    s = L.initial_controller_state(p)
    L.controller_step(p, s, TARGET, 0.0, 0.0)
    assert s[L.S_K_HOLD] == 1.0
    L.controller_step(p, s, TARGET, 400.0, 0.0)
    assert s[L.S_K_HOLD] == 1.0
    L.controller_step(p, s, TARGET, 501.0, 0.0)  # overshot by 1 Pa: released
    assert s[L.S_K_HOLD] == 0.0
    s = L.initial_controller_state(p)
    L.controller_step(p, s, TARGET, 495.0, 0.0)
    assert s[L.S_K_HOLD] == 0.0


def test_first_period_outside_the_band_starts_k_hat_at_k0():
    """A step from rest starts K_hat at K0 (ki = beta ki0); a start at equilibrium keeps the paper's floor."""
    p = L.pack_controller(controller_preset("adaptive"), 40e-6, v0=2.0, k_ref=0.58, k_floor=0.034, tau_per_k=0.01)
    s = L.initial_controller_state(p)
    assert s[L.S_K_HAT] == p[L.P_KFLOOR]
    L.controller_step(p, s, TARGET, 0.0, 0.0)  # rest, target 500 Pa: outside the 10 % band
    assert s[L.S_K_HAT] == pytest.approx(0.58) and s[L.S_KI] == pytest.approx(700.0)
    s = L.initial_controller_state(p)
    L.controller_step(p, s, TARGET, 495.0, 0.0)  # at equilibrium (within 10 %)
    assert s[L.S_K_HAT] == pytest.approx(0.034) and s[L.S_KI] == pytest.approx(700.0 * 0.58 / 0.034)


def test_estimator_holds_outside_the_quasi_static_band():
    """|e| > 10 % of the target: K is not updated (eq. 24 is quasi-static); inside, the gradient moves it."""
    p = L.pack_controller(controller_preset("adaptive"), 40e-6, v0=2.0, k_ref=0.58, k_floor=0.034, tau_per_k=0.01)
    s = L.initial_controller_state(p)
    L.controller_step(p, s, TARGET, 495.0, 0.0)
    s[L.S_U_PI] = 4.0  # 2 V above V0
    k = s[L.S_K_RAW]
    L.controller_step(p, s, TARGET, 300.0, 0.0)  # 40 % low: held
    assert s[L.S_K_RAW] == k
    L.controller_step(p, s, TARGET, 480.0, 0.0)  # 4 % low: eps = 0.48 - k u > 0, K rises
    assert s[L.S_K_RAW] > k


def test_the_start_matters():
    """The check can fail: the same run without the start-up rule (first period already past) overshoots."""
    rig = SimulatedRig(RigParameters(), seed=0)
    rig.configure(resolve_settings(controller_preset("adaptive"), rig.model))
    rig._cs[L.S_PREV_TARGET] = TARGET * 1e-3  # the first period has "happened": K_hat stays at its floor
    pm = rig.run_block(np.full(7500, TARGET)).control["pm_true_pa"]
    assert pm.max() > 1.5 * TARGET
