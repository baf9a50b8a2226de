"""The predictive recorder (issue 14 items 3-6): a jet from the linear stability of its profile with
Fletcher's receptivity, chamfers as geometry, the published constant-growth jet-drive model, and a
calibration of at most 3 parameters."""

from __future__ import annotations

import math

import numpy as np
import pytest

from artmouth.errors import InputFileError, ParameterError
from artmouth.instruments import RecorderModel
from artmouth.instruments.datafiles import find
from artmouth.instruments.jet_response import design_taps, response
from artmouth.instruments.recorder import Geometry, jet_length_m, parse_geometry
from artmouth.kernels import recorder as K
from artmouth.yamlio import load_yaml

from .conftest import ramp_pm, regime_thresholds, stft_modes

HEADS = ("jetdrive_chamfered", "jetdrive_straight")
FINGERING = "G4_bore"  #: the predictive heads are blown with the bore-computed resonators


def _data(name: str) -> dict:
    return load_yaml(find("geometries", name, "geometry"))


def test_the_two_heads_differ_only_in_their_chamfers():
    ch, st = _data(HEADS[0]), _data(HEADS[1])
    ch.pop("calibration", None)
    assert ch.pop("name") != st.pop("name")
    assert 0.0 < ch["flue"].pop("chamfer_m") <= 1.5e-3 and st["flue"].pop("chamfer_m") == 0.0
    assert ch == st  # the fitted half-width included: it is the shared channel's


def test_at_most_three_fitted_parameters_and_every_value_within_its_physical_range():
    from artmouth.instruments.parameter_table import parameter_table, summary
    from artmouth.report.reproduce import FITTED_GOAL, fitted_parameters

    assert len(fitted_parameters()) <= FITTED_GOAL
    table = parameter_table(HEADS)
    sm = summary(table)
    assert sm["outside_range"] == [] and sm["ad_hoc"] == []
    assert {r["parameter"] for r in table} >= {"chamfer_m", "chamfer_angle_deg", "half_width_over_h", "y0_over_h"}
    assert "kappa" not in {r["parameter"] for r in table}  # the stability jet has no convection parameter


def test_chamfer_mechanism_lengthens_the_jet_and_its_dipole():
    ch, st = RecorderModel(FINGERING, HEADS[0]), RecorderModel(FINGERING, HEADS[1])
    c = ch.geometry.chamfer_m
    assert jet_length_m(ch.geometry) == pytest.approx(4.5e-3 + c) and jet_length_m(st.geometry) == pytest.approx(4.5e-3)
    assert ch.metadata()["jet_length_m"] == pytest.approx(4.5e-3 + c)
    assert ch.delta_d_m / st.delta_d_m == pytest.approx(math.sqrt((4.5e-3 + c) / 4.5e-3))
    # the jet's response is designed for L/b (chamfered: 12.4 half-widths, straight: 10.4)
    assert ch.jet_taps["s"][-1] > st.jet_taps["s"][-1]
    # Fletcher's receptivity: eta = xi(t) - [J * xi](t)
    assert ch.params[K.P_RECEPT] == 1.0 and ch.params[K.P_DIRECT] == 1.0
    # theta keeps the paper's definition with the nominal W (the window), not the jet's length
    assert ch.theta(300.0) == pytest.approx(st.theta(300.0))


def test_fletcher_response_is_both_waves_and_its_taps_fit_it():
    """J(St) = cosh(alpha_i L) exp(-j alpha_r L): |J| -> 1 as the growth vanishes (St -> 0), the growing
    wave's exp(-alpha_i L)/2 when it is large; the convective-time FIR fits it within 0.5 dB / 0.06 rad."""
    from artmouth.instruments.jet_stability import spatial_sinuous_mode

    st = np.array([0.05, 0.26])
    a = spatial_sinuous_mode(st)
    jf, jv = response(st, 12.5, "fletcher"), response(st, 12.5)
    assert np.abs(jf) == pytest.approx(np.cosh(a.imag * 12.5))
    assert np.angle(jf) == pytest.approx(np.angle(jv))  # same convection
    assert np.abs(jf[1]) == pytest.approx(0.5 * np.abs(jv[1]), rel=3e-3)  # growth e^3.45: the decaying wave is gone
    _, _, q = design_taps(12.5, receptivity="fletcher")
    assert q["max_error_db"] < 0.5 and q["max_error_rad"] < 0.06


@pytest.mark.parametrize("bad,match", [
    ({"jet": {"model": "jet-drive", "kappa": 0.4, "alpha_i_h": 0.4, "y0_over_h": 0.1, "strouhal_growth": 0.5}},
     "jet.strouhal_growth is not used with jet.model: jet-drive"),
    ({"jet": {"model": "stability", "receptivity": "coltman", "half_width_over_h": 0.4, "y0_over_h": 0.1}},
     "jet.receptivity = 'coltman'"),
    ({"jet": {"model": "stability", "kappa": 0.4, "half_width_over_h": 0.4, "y0_over_h": 0.1}},
     "jet.kappa is not used with jet.model: stability"),
    ({"flue": {"chamfer_angle_deg": 5.0}}, "flue.chamfer_angle_deg = 5.0 must be >= 15"),
    ({"flue": {"chamfer_m": -1e-4}}, "flue.chamfer_m = -0.0001 must be >= 0"),
])
def test_bad_jet_or_chamfer_fields_are_one_line_errors(bad, match):
    d = _data(HEADS[1])
    for section, values in bad.items():
        if section == "jet":
            d["jet"] = values
        else:
            d[section].update(values)
    with pytest.raises(InputFileError, match=match.replace("(", r"\(").replace(".", r"\.")):
        parse_geometry(d, "head.yaml")


def test_a_jet_too_wide_for_its_length_names_the_half_width():
    """b = 0.9 h on the chamfered head (L/b 5.96): the jet's response cannot start at its first tap.
    The refusal names the half-width and its range, not the maximum pressure (which does not set the tap)."""
    d = _data(HEADS[0])
    d["jet"]["half_width_over_h"] = 0.9
    with pytest.raises(ParameterError) as e:
        RecorderModel(FINGERING, parse_geometry(d), pm_max_pa=1000.0)
    assert e.value.name == "jet.half_width_over_h" and e.value.value == 0.9
    assert "physical range 0.2-0.6" in str(e.value) and "L/b = 5.96" in str(e.value)


def _ramp_thresholds(geometry, duration_s=60.0, **overrides):
    m = RecorderModel(FINGERING, geometry, seed=1, channel_length_m=0.0, pm_max_pa=600.0, **overrides)
    pm = ramp_pm(m, duration_s)
    p, _ = m.drive(pm)
    return regime_thresholds(*stft_modes(m, pm, p))


def _jet_drive(receptivity: str, kappa: float, alpha_i_h: float) -> Geometry:
    d = _data(HEADS[1])
    d["jet"] = {"model": "jet-drive", "receptivity": receptivity, "kappa": kappa, "alpha_i_h": alpha_i_h,
                "y0_over_h": 0.1}
    return parse_geometry(d)


def test_published_jet_drive_needs_a_convection_above_its_range_fletcher_receptivity_does_not():
    """Measured (60 s ramps of this helper): the constant-growth jet-drive model with Verge's receptivity
    (openwind's) changes regime above theta 11.5 (11.8) even with kappa at the top of its range, 0.6; with
    Fletcher's receptivity kappa 0.38, inside the Bickley jet's 0.35-0.42, gives 9.1 with the same head."""
    up_verge, _ = _ramp_thresholds(_jet_drive("verge", 0.6, 0.3))
    up_fletcher, down_fletcher = _ramp_thresholds(_jet_drive("fletcher", 0.38, 0.4))
    assert up_verge > 11.5
    assert 8.5 < up_fletcher < 10.0 and down_fletcher < up_fletcher


def test_a_chamfer_raises_the_regime_change():
    """The mechanism's prediction (paper, sec. V: chamfers raise the 1 -> 2 threshold)."""
    up_straight, _ = _ramp_thresholds(HEADS[1])
    up_chamfer, _ = _ramp_thresholds(HEADS[0])
    assert up_chamfer > up_straight + 0.5


@pytest.mark.parametrize("head", HEADS)
def test_predictive_heads_play_only_pipe_modes_1_and_2_above_the_whistle_tones(head):
    m = RecorderModel(FINGERING, head, seed=1, channel_length_m=0.0, pm_max_pa=600.0)
    pm = ramp_pm(m, 40.0)
    p, _ = m.drive(pm)
    fs, n = m.acoustic_rate_hz, 4096
    frames = p[: len(p) // n * n].reshape(-1, n) * np.hanning(n)
    spec = np.abs(np.fft.rfft(frames, axis=1))
    f = np.fft.rfftfreq(n, 1 / fs)
    theta = m.theta(pm[: len(p) // n * n].reshape(-1, n).mean(axis=1))
    peak = f[np.argmax(spec, axis=1)]
    modes = np.array(m.mode_frequencies_hz)
    mode = np.argmin(np.abs(peak[:, None] - modes[None, :]), axis=1) + 1
    assert set(mode[theta > 5.5]) <= {1, 2}
