"""Operating-point models (eq. 17-23): values, python-control agreement, margins, bad requests."""

import math

import control as ct
import numpy as np
import pytest
from design_helpers import RIG

from artmouth.errors import ArtmouthError, ParameterError
from artmouth.plant import static_model as sm
from artmouth.regulate import linear as lin
from artmouth.regulate.settings import controller_preset


def test_gain_difference_10pa_3kpa_is_25db_and_matches_python_control():
    g = lin.low_frequency_gain_difference_db(RIG, 10.0, 3000.0)
    assert abs(g["formula_db"] - 25.0) <= 1.0
    assert g["formula_db"] == pytest.approx(10 * math.log10(300.0), abs=1e-9)  # eq. 17: ri ∝ sqrt(Pm0)
    # python-control's own computation on the same objects
    h_lo, h_hi = lin.plant_tf(RIG, 10.0), lin.plant_tf(RIG, 3000.0)
    dc = 20 * math.log10(ct.dcgain(h_hi) / ct.dcgain(h_lo))
    mag = [float(np.squeeze(ct.frequency_response(h, [1e-3]).magnitude)) for h in (h_lo, h_hi)]
    assert g["dcgain_db"] == pytest.approx(dc, abs=1e-9)
    assert 20 * math.log10(mag[1] / mag[0]) == pytest.approx(g["formula_db"], abs=1e-4)
    assert g["frequency_response_db"] == pytest.approx(g["formula_db"], abs=1e-3)


def test_plant_structure_matches_eq_19():
    op = lin.operating_point(RIG, 3000.0)
    h = lin.plant_tf(RIG, 3000.0)
    assert float(ct.dcgain(h)) == pytest.approx(1e-3 * op.ri_pa_s_per_m3 * op.ksv_m3s_per_v, rel=1e-9)
    poles = np.sort_complex(h.poles())
    assert min(abs(p) for p in poles) == pytest.approx(1 / op.tau_s, rel=1e-6)  # process pole 1/(nu ri)
    w = 2 * math.pi * RIG.valve.armature_frequency_hz
    assert max(abs(p) for p in poles) == pytest.approx(w, rel=1e-6)  # armature pair
    assert op.tau_s == pytest.approx(RIG.nu_m3_per_pa * sm.process_gain_pa_s_per_m3(RIG, 3000.0))
    assert 4e-3 < op.tau_s < 6e-3 and 2e-4 < lin.operating_point(RIG, 10.0).tau_s < 4e-4  # notes: 5 ms / 0.3 ms


def test_open_and_closed_loop_are_python_control_compositions():
    c = lin.controller_tf(lin.PIGains(3.0, 700.0))
    h = lin.plant_tf(RIG, 1000.0)
    loop = lin.open_loop_tf(RIG, 1000.0, controller_preset("fixed"))
    g = lin.closed_loop_tf(RIG, 1000.0, controller_preset("fixed"))
    w = 2 * math.pi * np.array([1.0, 50.0, 240.0, 1000.0])
    np.testing.assert_allclose(loop(1j * w), (c * h)(1j * w), rtol=1e-9)
    np.testing.assert_allclose(g(1j * w), ct.feedback(c * h, 1)(1j * w), rtol=1e-9)


def test_margins_fixed_pi_paper_values():
    m = {x.pm0_pa: x for x in lin.margins_table(RIG, [10, 3000], controller_preset("fixed"))}
    # notes: kp = 3 leaves about +2 dB at 3 kPa ("kp cannot be increased at will")
    assert 1.0 < m[3000].gain_margin_db < 3.5
    assert m[10].gain_margin_db > m[3000].gain_margin_db + 10
    gm, pm, *_ = ct.stability_margins(lin.open_loop_tf(RIG, 3000, controller_preset("fixed")))
    assert m[3000].gain_margin_db == pytest.approx(20 * math.log10(gm))
    assert m[3000].phase_margin_deg == pytest.approx(pm)
    g = lin.closed_loop_tf(RIG, 3000, controller_preset("fixed"))
    assert m[3000].bandwidth_hz == pytest.approx(ct.bandwidth(g) / (2 * math.pi))
    # the bandwidth disparity the paper's adaptive command removes
    assert m[3000].bandwidth_hz > 10 * m[10].bandwidth_hz
    # kp = 4 crosses into instability at 3 kPa
    assert lin.loop_margins(RIG, 3000, lin.PIGains(4.0, 700.0)).gain_margin_db < 0


def test_adaptive_schedule_linearised_as_eq_27():
    s = controller_preset("adaptive")
    g10 = lin.controller_gains(s, RIG, 10.0)
    g3k = lin.controller_gains(s, RIG, 3000.0)
    assert g3k.ki == pytest.approx(700.0)
    k0, k10 = sm.k_static_kpa_per_v(RIG, 3000.0), sm.k_static_kpa_per_v(RIG, 10.0)
    assert g10.ki == pytest.approx(700.0 * k0 / k10)
    pc = lin.controller_gains(controller_preset("pole-compensating"), RIG, 300.0)
    assert pc.kp / pc.ki == pytest.approx(lin.operating_point(RIG, 300.0).tau_s, rel=1e-6)  # zero on the pole


@pytest.mark.parametrize("bad", [0.0, -10.0, float("nan"), float("inf")])
def test_bad_operating_points(bad):
    with pytest.raises(ParameterError, match="operating point"):
        lin.plant_tf(RIG, bad)


def test_point_above_safety_limit_refused():
    with pytest.raises(ParameterError, match="safety limit"):
        lin.check_points([7000.0], RIG)


def test_improper_and_unstable_requests():
    with pytest.raises(lin.ModelError, match="improper"):
        lin.controller_tf(lin.PIGains(3.0, 700.0, kd=1e-3))
    c = lin.controller_tf(lin.PIGains(3.0, 700.0, kd=1e-5, derivative_filter_s=1e-5))  # filtered: proper
    assert len(c.den[0][0]) >= len(c.num[0][0])
    with pytest.raises(lin.ModelError, match="unstable"):
        lin.closed_loop_tf(RIG, 3000.0, lin.PIGains(10.0, 700.0), require_stable=True)
    with pytest.raises(ArtmouthError, match="open-loop"):
        lin.open_loop_tf(RIG, 100.0, controller_preset("open-loop"))
