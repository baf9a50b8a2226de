"""The paper's tuning rules applied to an identification (issue 29 item 3): the dither from the identified play
and armature, beta from the margins at the highest target on the identified linear model."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from artmouth.errors import ParameterError
from artmouth.experiments.calibrate import exact_calibration
from artmouth.plant.parameters import RigParameters
from artmouth.regulate import linear as lin
from artmouth.regulate import tuning
from artmouth.regulate.calibration import Calibration
from artmouth.regulate.resolve import resolve_settings
from artmouth.regulate.settings import controller_preset

RIG = RigParameters()


def calibration(**fits) -> Calibration:
    """The exact calibration of the default rig with some fits replaced: {"armature.damping": 0.2, ...}."""
    cal = exact_calibration(RIG)
    for key, value in fits.items():
        section, name = key.split(".")
        cal.data[section][name]["value"] = float(value)
    return cal


def tuned(name, cal, highest=3000.0, **kw):
    return tuning.tune_from_identification(resolve_settings(controller_preset(name), cal), cal, highest, **kw)


# ------------------------------------------------------------------ the identified linear model
def _analytic_margins(g0, tau, fr, xi, kp, ki):
    """GM (dB), PM (deg) of L = (kp + ki/s) g0 A(s) / (1 + tau s), A = wr^2 / (s^2 + 2 xi wr s + wr^2),
    from the closed-form magnitude and phase (crossovers by root finding; no python-control)."""
    wr = 2 * math.pi * fr

    def phase(w):
        u = w / wr
        return -math.atan(ki / (kp * w)) - math.atan(w * tau) - math.atan2(2 * xi * u, 1 - u * u)

    def mag(w):
        u = w / wr
        return (math.hypot(kp, ki / w) * g0 / math.hypot(1, w * tau)
                / math.hypot(1 - u * u, 2 * xi * u))

    w_pc = brentq(lambda w: phase(w) + math.pi, 1e-2 * wr, 1e2 * wr, xtol=1e-12)
    w_gc = brentq(lambda w: mag(w) - 1.0, 1e-3 * wr, w_pc, xtol=1e-12)
    return -20 * math.log10(mag(w_pc)), 180 + math.degrees(phase(w_gc))


@pytest.mark.parametrize("pm0, kp, ki, xi", [(3000.0, 3.0, 700.0, 0.3), (3000.0, 2.0, 300.0, 0.2),
                                             (100.0, 3.0, 4000.0, 0.35)])
def test_margins_of_an_identified_plant_match_the_closed_form(pm0, kp, ki, xi):
    cal = calibration(**{"armature.damping": xi, "armature.frequency_hz": 230.0})
    plant = lin.IdentifiedPlant.of(cal)
    m = lin.loop_margins(plant, pm0, lin.PIGains(kp, ki))
    ri = plant.ri(pm0)
    gm, pm = _analytic_margins(1e-3 * ri * plant.ksv_m3s_per_v, plant.nu_m3_per_pa * ri, 230.0, xi, kp, ki)
    assert m.gain_margin_db == pytest.approx(gm, abs=0.01)
    assert m.phase_margin_deg == pytest.approx(pm, abs=0.05)


def test_the_exact_calibration_gives_the_rig_own_linear_model():
    cal, plant = exact_calibration(RIG), lin.IdentifiedPlant.of(exact_calibration(RIG))
    for name in ("fixed", "adaptive", "adaptive-dither"):
        for p in (10.0, 3000.0):
            a = lin.loop_margins(RIG, p, resolve_settings(controller_preset(name), RIG))
            b = lin.loop_margins(plant, p, resolve_settings(controller_preset(name), cal))
            assert (a.gain_margin_db, a.phase_margin_deg, a.ki) == pytest.approx(
                (b.gain_margin_db, b.phase_margin_deg, b.ki), rel=1e-9)
    op = lin.operating_point(plant, 500.0)
    assert op.command_v == pytest.approx(lin.operating_point(RIG, 500.0).command_v, rel=1e-12)
    with pytest.raises(lin.ModelError, match="windway"):
        lin.process_tf(plant, 500.0, lin.Windway(1.0, 1.0, 1.0))
    with pytest.raises(ParameterError, match="safety limit"):
        lin.check_points([7000.0], lin.IdentifiedPlant.of(cal, max_pressure_pa=6000.0))


def test_a_calibration_without_its_fits_is_refused():
    cal = exact_calibration(RIG)
    del cal.data["armature"]
    with pytest.raises(ParameterError, match="calibration.armature.frequency_hz"):
        lin.IdentifiedPlant.of(cal)
    with pytest.raises(ParameterError, match="calibration.armature.frequency_hz"):
        tuned("adaptive-dither", cal)


# ------------------------------------------------------------------ the dither rule
def _fourier_square_peak(fr, xi, fd, harmonics=801):
    """Steady peak of A(s) = wr^2 / (s^2 + 2 xi wr s + wr^2) driven by a +-1 square at fd (Fourier series)."""
    t = np.linspace(0.0, 1.0 / fd, 5000, endpoint=False)
    x = np.zeros_like(t)
    wr = 2 * math.pi * fr
    for k in range(1, harmonics, 2):
        w = 2 * math.pi * k * fd
        x += 4 / (math.pi * k) * np.imag(wr * wr / (wr * wr - w * w + 2j * xi * wr * w) * np.exp(1j * w * t))
    return float(np.abs(x).max())


def test_the_armature_swing_of_a_square():
    # near resonance: the Fourier series of the square through A(s) (the ZOH at 25 kHz is within 0.5 %)
    for fr, xi in ((240.0, 0.3), (222.0, 0.21), (262.0, 0.39)):
        f, n = tuning.square_dither_frequency_hz(fr, 25_000.0)
        assert tuning.square_swing(fr, xi, n, 25_000.0) == pytest.approx(_fourier_square_peak(fr, xi, f), rel=5e-3)
    # a slow square: each edge is a full step of 2, the peak is -1 + 2 (1 + overshoot), exp(-pi xi / sqrt(1 - xi^2))
    slow = tuning.square_swing(240.0, 0.3, 1250, 25_000.0)
    assert slow == pytest.approx(1 + 2 * math.exp(-math.pi * 0.3 / math.sqrt(1 - 0.09)), rel=1e-3)
    with pytest.raises(ParameterError, match="damping"):
        tuning.square_swing(240.0, 0.0, 52, 25_000.0)


def test_dither_from_a_given_play_and_resonance():
    d = tuning.tune_dither(6.0, 20.0, 240.0, 0.3, 25_000.0)
    assert d.half_period_samples == 52 and d.frequency_hz == pytest.approx(25_000 / 104)  # 240.38 Hz
    # the armature swings by half the play: 3 mA = 20 mA/V x amplitude x swing (2.147 at 240 Hz, xi 0.3)
    assert d.swing == pytest.approx(_fourier_square_peak(240.0, 0.3, 25_000 / 104), rel=5e-3)
    assert d.gain_ma_per_v * d.amplitude_v * d.swing == pytest.approx(3.0, rel=1e-12)
    assert d.amplitude_v == pytest.approx(0.0699, abs=2e-4)
    assert tuning.square_dither_frequency_hz(260.0, 25_000.0) == (pytest.approx(25_000 / 96), 48)
    assert tuning.square_dither_frequency_hz(30_000.0, 25_000.0)[1] == 1  # never below one period per half
    wide = tuning.tune_dither(9.0, 20.0, 240.0, 0.3)
    assert wide.amplitude_v == pytest.approx(1.5 * d.amplitude_v, rel=1e-12)  # proportional to the play
    for args, name in (((-1.0, 20.0, 240.0, 0.3), "hysteresis"), ((6.0, 0.0, 240.0, 0.3), "gain"),
                       ((6.0, 20.0, math.nan, 0.3), "armature frequency")):
        with pytest.raises(ParameterError, match=name):
            tuning.tune_dither(*args)


def test_the_dither_rule_reads_the_calibration():
    t = tuned("adaptive-dither", calibration(**{"valve.hysteresis_ma": 8.0, "armature.frequency_hz": 250.0}))
    s = t.settings
    swing = tuning.square_swing(250.0, 0.3, 50, 25_000.0)
    assert (s.dither_shape, s.dither_frequency_hz) == ("square", 250.0)
    assert s.dither_amplitude_v == pytest.approx(0.5 * 8.0 / (20.0 * swing), rel=1e-12)
    assert t.dither is not None and t.dither.hysteresis_ma == 8.0 and t.dither.damping == 0.3
    plain = tuned("adaptive", calibration())  # no dither in the preset: none added
    assert plain.dither is None and plain.settings.dither_amplitude_v == 0.0


# ------------------------------------------------------------------ the beta rule
@pytest.mark.parametrize("name, xi, highest", [("adaptive-dither", 0.3, 3000.0), ("adaptive-dither", 0.22, 500.0),
                                               ("adaptive", 0.3, 3000.0), ("adaptive", 0.36, 1000.0)])
def test_beta_sits_on_the_margin_boundary(name, xi, highest):
    cal = calibration(**{"armature.damping": xi})
    t = tuned(name, cal, highest)
    spec, plant = tuning.MarginSpec(), lin.IdentifiedPlant.of(cal)
    m = lin.loop_margins(plant, highest, t.settings)
    assert spec.met(m)
    # the binding margin is at its limit: 2 dB within 0.1 dB, or 45 deg within 0.5 deg
    assert abs(m.gain_margin_db - 2.0) <= 0.1 or abs(m.phase_margin_deg - 45.0) <= 0.5, m
    assert not spec.met(lin.loop_margins(plant, highest, t.settings.with_overrides({"beta": 1.01 * t.settings.beta})))
    assert t.beta is not None and t.beta.highest_pa == highest


def test_beta_on_the_declared_plant_and_the_all_points_variant():
    cal = exact_calibration(RIG)
    t = tuned("adaptive", cal)
    # the paper's gains at 3 kPa keep 2.14 dB and 47.7 deg at beta = 1: the rule lets beta grow a little
    assert 1.0 < t.settings.beta < 1.2
    # the margins at 10 Pa are then gone (the rule looks at the highest point only) ...
    assert lin.loop_margins(RIG, 10.0, t.settings).gain_margin_db < 0.5
    # ... which the all-points variant keeps
    a = tuned("adaptive", cal, all_points=True)
    assert a.settings.beta < t.settings.beta
    for p in tuning.beta_points(a.settings, 3000.0, True):
        assert tuning.MarginSpec().met(lin.loop_margins(RIG, p, a.settings)), p
    assert tuning.beta_points(a.settings, 3000.0, False) == (3000.0,)
    assert tuning.beta_points(a.settings, 5.0, True) == (5.0,)
    assert np.isclose(tuning.beta_points(a.settings, 3000.0, True)[0], 10.0)


def test_no_beta_meets_the_margins_on_a_lightly_damped_armature():
    with pytest.raises(ParameterError, match="kp_v_per_kpa") as err:
        tuned("adaptive", calibration(**{"armature.damping": 0.15}))
    assert "0.15" in str(err.value)


def test_what_the_protocol_sets_is_kept_and_open_loop_gets_no_beta():
    cal = calibration()
    s = resolve_settings(controller_preset("adaptive-dither", beta=0.33, dither_amplitude_v=0.05), cal)
    t = tuning.tune_from_identification(s, cal, 3000.0, keep=("beta", "dither_amplitude_v"))
    assert (t.settings.beta, t.settings.dither_amplitude_v, t.settings.dither_frequency_hz) == (0.33, 0.05, 240.0)
    assert t.beta is None and t.dither is None and t.kept == ("dither_amplitude_v", "beta")
    ol = tuned("open-loop", cal)
    assert ol.beta is None and ol.settings == resolve_settings(controller_preset("open-loop"), cal)
    assert tuned("adaptive-dither", cal, 0.0).beta is None  # no closed-loop target: only the dither rule
    d = tuned("adaptive-dither", cal).to_dict()
    assert d["rules"] == tuning.TUNING_RULES and d["beta"]["highest_pa"] == 3000.0 and d["dither"]["amplitude_v"] > 0
