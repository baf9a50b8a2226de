"""Recorder jet-drive model: regime changes, whistle tones, streaming, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from artmouth.errors import ArtmouthError, InputFileError, ParameterError
from artmouth.instruments import RecorderModel, drive, recorder_step

from .conftest import regime_thresholds, stft_modes

PAPER = {"chamfered": (10.6, 8.6), "straight": (8.9, 8.4)}
WHISTLE_MODE = {"chamfered": 1, "straight": 2}   # pipe mode of the whistle tones (paper, figs. 18-19)


# ---------------------------------------------------------------- regimes
@pytest.mark.parametrize("geo", ["chamfered", "straight"])
def test_ramp_thresholds_match_paper(ramp_runs, geo):
    m, pm, p, _ = ramp_runs[geo]
    theta, a1, a2 = stft_modes(m, pm, p)
    up, down = regime_thresholds(theta, a1, a2)
    up_ref, down_ref = PAPER[geo]
    assert abs(up - up_ref) <= 0.5, f"{geo}: theta_up = {up:.2f}, paper {up_ref}"
    assert abs(down - down_ref) <= 0.5, f"{geo}: theta_down = {down:.2f}, paper {down_ref}"
    assert up > down, "no hysteresis"
    # both regimes are real oscillations, far above the noise floor
    main1 = a1[(theta > 6.5) & (theta < down - 0.3)].min()
    half = len(theta) // 2
    sel2 = np.zeros(len(theta), bool)
    sel2[:half] = theta[:half] > up + 0.3
    main2 = a2[sel2].min()
    floor = np.median(a1[theta < 2.0])
    assert main1 > 100 * floor and main2 > 100 * floor


def test_chamfers_sound_louder_and_wider_hysteresis(ramp_runs):
    """Paper, sec. V: with chamfers the transition is safer (wider hysteresis)."""
    widths = {}
    for geo in ("chamfered", "straight"):
        m, pm, p, _ = ramp_runs[geo]
        up, down = regime_thresholds(*stft_modes(m, pm, p))
        widths[geo] = up - down
    assert widths["chamfered"] > widths["straight"] + 0.5


@pytest.mark.parametrize("geo", ["chamfered", "straight"])
def test_whistle_tones_weak_and_on_the_right_mode(ramp_runs, geo):
    m, pm, p, _ = ramp_runs[geo]
    theta, a1, a2 = stft_modes(m, pm, p)
    amp = {1: a1, 2: a2}
    w = WHISTLE_MODE[geo]
    other = 3 - w
    band = (theta > 2.8) & (theta < 4.3)
    whistle = amp[w][band].max()
    floor = np.median(amp[w][theta < 2.0])
    main = a1[(theta > 6.5) & (theta < 8.0)].max()
    level_db = 20 * math.log10(whistle / main)
    assert whistle > 10 * floor, f"{geo}: no whistle tone ({whistle:.3g} Pa vs floor {floor:.3g} Pa)"
    assert level_db <= -20.0, f"{geo}: whistle tone only {level_db:.1f} dB below the main regime"
    assert amp[other][band].max() < 0.5 * whistle, f"{geo}: whistle tone on the wrong pipe mode"
    # and it is where the paper puts it
    th_peak = theta[band][np.argmax(amp[w][band])]
    assert 2.8 < th_peak < 4.3


@pytest.mark.parametrize("geo", ["chamfered", "straight"])
def test_continuation_brackets_ramp_thresholds(ramp_runs, geo):
    """Fixed pressures held in turn, state kept: up then down (no ramp)."""
    m_ramp, pm, p, _ = ramp_runs[geo]
    up_ramp, down_ramp = regime_thresholds(*stft_modes(m_ramp, pm, p))
    m = RecorderModel("G4", geo, seed=3)
    fs = m.acoustic_rate_hz
    thetas = np.arange(6.5, 13.01, 0.25)
    hold = int(0.5 * fs)

    def regime_at(theta):
        p_blk, _ = m.drive(np.full(hold, m.pm_for_theta(theta)))
        # regime = the pipe mode whose band (+-7 % around its resonance) holds
        # the spectral peak of the last 0.1 s. The playing frequency sits a few
        # per cent off the passive resonance (the jet's phase pulls it along the
        # resonance curve), so a projection on the exact f_n with a rectangular
        # 0.1 s window (nulls every 10 Hz) cannot tell the regimes apart.
        seg = p_blk[-int(0.1 * fs):]
        nfft = 8 * len(seg)
        spec = np.abs(np.fft.rfft(seg * np.hanning(len(seg)), nfft))
        fr = np.fft.rfftfreq(nfft, 1.0 / fs)
        a = [spec[(fr > 0.93 * f) & (fr < 1.07 * f)].max() for f in m.mode_frequencies_hz[:2]]
        return 1 if a[0] >= a[1] else 2

    up_seq = [regime_at(th) for th in thetas]
    down_seq = [regime_at(th) for th in thetas[::-1]]
    # going up: last theta still on mode 1 and first on mode 2
    i2 = up_seq.index(2)
    assert 2 not in up_seq[:i2] and all(r == 2 for r in up_seq[i2:])
    lo_up, hi_up = thetas[i2 - 1], thetas[i2]
    j1 = down_seq.index(1)
    lo_dn, hi_dn = thetas[::-1][j1], thetas[::-1][j1 - 1]
    # continuation brackets (with one grid step of slack for the ramp's lag)
    step = thetas[1] - thetas[0]
    assert lo_up - step <= up_ramp <= hi_up + 2 * step, (lo_up, hi_up, up_ramp)
    assert lo_dn - 2 * step <= down_ramp <= hi_dn + step, (lo_dn, hi_dn, down_ramp)
    assert hi_dn < hi_up, "continuation shows no hysteresis"


# --------------------------------------------------------------- streaming
def test_deterministic_with_seed():
    pm = np.full(20000, 150.0)
    a = RecorderModel("G4", "chamfered", seed=7).drive(pm)[0]
    b = RecorderModel("G4", "chamfered", seed=7).drive(pm)[0]
    c = RecorderModel("G4", "chamfered", seed=8).drive(pm)[0]
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_block_size_independence():
    rng = np.random.default_rng(0)
    pm = 120.0 + 20.0 * np.sin(np.arange(30011) / 3000.0) + rng.normal(0, 1.0, 30011)
    whole = RecorderModel("Eb", "straight", seed=5)
    p_ref, q_ref = whole.drive(pm)
    m = RecorderModel("Eb", "straight", seed=5)
    cuts = [0, 1, 2, 17, 500, 4097, 4098, 12000, 30011]
    ps, qs = [], []
    for a, b in zip(cuts[:-1], cuts[1:], strict=False):
        p, q = drive(m.params, m.state, m.rng, pm[a:b])
        ps.append(p)
        qs.append(q)
    assert np.array_equal(np.concatenate(ps), p_ref)
    assert np.array_equal(np.concatenate(qs), q_ref)
    # and sample by sample through the rig's entry point
    m2 = RecorderModel("Eb", "straight", seed=5)
    out = [recorder_step(m2.params, m2.state, m2.rng, x) for x in pm[:3000]]
    assert np.array_equal(np.array([o[1] for o in out]), p_ref[:3000])
    assert np.array_equal(np.array([o[0] for o in out]), q_ref[:3000])


def test_flow_is_bernoulli_load():
    m = RecorderModel("G4", "chamfered", seed=0)
    pm = 300.0
    _, q = m.drive(np.full(int(0.3 * m.acoustic_rate_hz), pm))
    # the window's acoustic pressure acts back on the windway flow (two-way coupling): the flow oscillates
    # and, Bernoulli's law being convex, its mean is a little below the static load (-1 % at 300 Pa)
    tail = int(0.1 * m.acoustic_rate_hz)
    assert 0.97 < np.mean(q[-tail:]) / m.static_flow(pm) < 1.0
    one_way = RecorderModel("G4", "chamfered", seed=0, windway_back_action=False)
    _, q1 = one_way.drive(np.full(int(0.3 * m.acoustic_rate_hz), pm))
    assert np.mean(q1[-tail:]) == pytest.approx(m.static_flow(pm), rel=1e-3)
    assert m.alpha == pytest.approx(m.flue_area_m2 * math.sqrt(2 / m.rho))
    # the windway inertia makes the flow lag a pressure step
    assert q[10] < 0.5 * m.static_flow(pm)
    md = m.metadata()
    assert md["fingering"] == "G4" and md["geometry"] == "chamfered"
    assert md["f1_hz"] == pytest.approx(392.0) and 4e-3 <= md["W_m"] <= 5e-3
    assert 3e-6 < md["flue_area_m2"] < 1e-5


def test_theta_convention():
    m = RecorderModel("G4", "chamfered")
    assert 150.0 <= m.pm_for_theta(10.0) <= 250.0
    assert 15.0 <= m.pm_for_theta(3.5) <= 30.0
    assert m.theta(m.pm_for_theta(8.6)) == pytest.approx(8.6)


def test_eb_plays_its_inharmonic_modes():
    m = RecorderModel("Eb", "chamfered", seed=2)
    f = m.mode_frequencies_hz
    assert abs(f[1] / f[0] - 2.0) > 0.05  # far from harmonic
    fs = m.acoustic_rate_hz
    for theta, k in ((7.0, 0), (13.5, 1)):
        m.reset(2)
        p, _ = m.drive(np.full(int(0.6 * fs), m.pm_for_theta(theta)))
        seg = p[-int(0.2 * fs):]
        spec = np.abs(np.fft.rfft(seg * np.hanning(len(seg))))
        fpk = np.fft.rfftfreq(len(seg), 1 / fs)[np.argmax(spec)]
        assert abs(fpk - f[k]) < 0.03 * f[k], (theta, fpk, f[k])


# --------------------------------------------------------------- bad input
def _write(tmp_path, name, data):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return str(path)


GOOD = {"name": "X", "modes": [{"f": 400.0, "Q": 30.0, "A": 1e-3}, {"f": 800.0, "Q": 30.0, "A": 1e-3}]}


@pytest.mark.parametrize("mutate, field, value", [
    (lambda d: d.pop("modes"), "modes", None),
    (lambda d: d.__setitem__("modes", []), "modes", "[]"),
    (lambda d: d["modes"][1].__setitem__("f", 0.0), "modes[1].f", "0.0"),
    (lambda d: d["modes"][0].__setitem__("f", -392.0), "modes[0].f", "-392.0"),
    (lambda d: d["modes"][0].__setitem__("Q", 0.0), "modes[0].Q", "0.0"),
    (lambda d: d["modes"][1].__setitem__("Q", -3.0), "modes[1].Q", "-3.0"),
    (lambda d: d["modes"][1].pop("A"), "modes[1].A", None),
])
def test_bad_fingering_file(tmp_path, mutate, field, value):
    import copy
    d = copy.deepcopy(GOOD)
    mutate(d)
    path = _write(tmp_path, "bad.yaml", d)
    with pytest.raises(InputFileError) as ei:
        RecorderModel(path, "chamfered")
    msg = str(ei.value)
    assert "\n" not in msg
    assert path in msg and field in msg
    if value is not None:
        assert value in msg
    assert isinstance(ei.value, ArtmouthError) and ei.value.exit_code == 2


def test_good_user_fingering_file(tmp_path):
    path = _write(tmp_path, "mine.yaml", GOOD)
    m = RecorderModel(path, "straight")
    assert m.f1_hz == 400.0


@pytest.mark.parametrize("kw, name, value", [
    ({"fingering": "H9"}, "fingering", "H9"),
    ({"geometry": "curved"}, "geometry", "curved"),
    ({"acoustic_rate_hz": 30000}, "acoustic_rate_hz", "30000"),
    # the filter-chain head: its shortest delay needs more samples than 44.1 kHz gives at 200 kPa
    ({"geometry": "chamfered", "acoustic_rate_hz": 44100, "pm_max_pa": 2.0e5}, "acoustic_rate_hz", "44100"),
    # the default (stability) head: its response cannot start at the first tap; lower pm_max or raise the rate
    ({"acoustic_rate_hz": 44100, "pm_max_pa": 2.0e5}, "pm_max_pa", "200000.0"),
])
def test_bad_names_and_rates(kw, name, value):
    with pytest.raises(ParameterError) as ei:
        RecorderModel(**kw)
    msg = str(ei.value)
    assert "\n" not in msg and name in msg and value in msg


def test_rate_too_low_for_the_modes(tmp_path):
    d = {"modes": [{"f": 392.0, "Q": 30.0, "A": 1e-3}, {"f": 18000.0, "Q": 30.0, "A": 1e-3}]}
    path = _write(tmp_path, "high.yaml", d)
    with pytest.raises(ParameterError) as ei:
        RecorderModel(path, "chamfered", acoustic_rate_hz=40000)
    assert "acoustic_rate_hz" in str(ei.value) and "18000" in str(ei.value)
    RecorderModel(path, "chamfered", acoustic_rate_hz=48000)  # 18 kHz < 0.4 * 48 kHz


def test_bad_geometry_file(tmp_path):
    import copy

    from artmouth.instruments.recorder import load_geometry
    d = yaml.safe_load(open(load_geometry("chamfered").source))
    d = copy.deepcopy(d)
    d["jet"]["kappa"] = -0.4
    path = _write(tmp_path, "geo.yaml", d)
    with pytest.raises(InputFileError) as ei:
        RecorderModel("G4", path)
    assert path in str(ei.value) and "jet.kappa" in str(ei.value) and "-0.4" in str(ei.value)


# --------------------------------------------------------------- kernel numerics
def test_fast_tanh_accuracy_and_monotonic():
    from artmouth.kernels.recorder import TANH_CLIP, fast_tanh
    z = np.linspace(-8.0, 8.0, 40001)
    y = np.array([fast_tanh(v) for v in z])
    assert np.abs(y - np.tanh(z)).max() < 1e-4
    assert np.all(np.diff(y) >= 0.0)
    assert abs(fast_tanh(TANH_CLIP - 1e-9) - 1.0) < 1e-8   # continuous at the clip
    assert fast_tanh(-3.0) == -fast_tanh(3.0)


def test_noise_deviate_unit_variance():
    import numba as nb

    from artmouth import rng as _rng
    from artmouth.kernels.recorder import noise_deviate

    @nb.njit
    def draw(r, n):
        out = np.empty(n)
        for k in range(n):
            out[k] = noise_deviate(r)
        return out

    x = draw(_rng.new_state(11), 200_000)
    assert abs(x.mean()) < 0.01 and abs(x.var() - 1.0) < 0.01
    assert np.abs(x).max() <= 2.0 * math.sqrt(3.0) + 1e-9    # Irwin-Hall(4) bound
    assert abs(np.corrcoef(x[:-1], x[1:])[0, 1]) < 0.01


def test_jet_amplification_grows_with_jet_velocity():
    """G0(Uj) (growth law): weak at whistle-tone velocities, strong at the regime change."""
    from artmouth.kernels import recorder as K
    for geo in ("chamfered", "straight"):
        g0 = []
        for th in (3.5, 9.0):
            m = RecorderModel("G4", geo, seed=0)
            m.drive(np.full(int(0.3 * m.acoustic_rate_hz), m.pm_for_theta(th)))  # windway settled
            st = m.state   # the kernel's cached jet gain G0*h/Uj at the cached Uj
            g0.append(st[K.S_C_EGAIN] * st[K.S_UJC] / m.params[K.P_H])
        assert 1.0 < g0[0] < 2.5 and g0[1] > 1.5 * g0[0], (geo, g0)


@pytest.mark.parametrize("geo", ["chamfered", "straight"])
def test_ramp_plays_only_pipe_modes_1_and_2(ramp_runs, geo):
    """Paper, sec. V: the G4 ramp shows mode 1 and mode 2 only (no other regimes).

    The regime detection above projects on f1 and f2 only; here the components
    at f3 and f4 are checked as well, for the session's ramp (seed 1) and for a
    second noise seed (a transition can fall onto another regime by chance).
    """
    from .conftest import ramp_pm

    runs = [ramp_runs[geo][:3]]
    m2 = RecorderModel("G4", geo, seed=2)
    pm2 = ramp_pm(m2)
    runs.append((m2, pm2, m2.drive(pm2)[0]))
    for m, pm, p in runs:
        theta, a1, a2 = stft_modes(m, pm, p)
        fs = m.acoustic_rate_hz
        n = int(round(2.0 * fs / m.f1_hz))
        frames = p[: len(theta) * n].reshape(len(theta), n)
        t = np.arange(n) / fs
        w = np.hanning(n)
        a_hi = np.max([np.abs((frames * w) @ np.exp(-2j * np.pi * f * t)) * 2.0 / w.sum()
                       for f in m.mode_frequencies_hz[2:4]], axis=0)
        sel = theta > 4.6   # above the onset of the main regime
        frac = float((a_hi[sel] > np.maximum(a1, a2)[sel]).mean())
        assert frac <= 0.002, f"{geo}, seed {m.seed}: {100 * frac:.1f} % of the frames on pipe mode 3 or 4"


def _flow_line_db(model, pm_pa, seconds=0.6):
    """Level (dB re the mean flow) of the mouth flow's line at the sounding frequency, steady part."""
    _, q = model.drive(np.full(int(seconds * model.acoustic_rate_hz), pm_pa))
    q = q[int(0.3 * model.acoustic_rate_hz):]
    spec = np.abs(np.fft.rfft((q - q.mean()) * np.hanning(len(q)))) * 4.0 / len(q)
    f = np.fft.rfftfreq(len(q), 1.0 / model.acoustic_rate_hz)
    band = (f > 0.8 * model.f1_hz) & (f < 1.2 * model.f1_hz)
    return 20 * np.log10(spec[band].max() / q.mean()), f[band][np.argmax(spec[band])]


def test_window_pressure_acts_back_on_the_mouth_flow():
    """Issue 14 item 2: the sounding pipe modulates the flow leaving the mouth at its frequency, through
    the windway; without the back-action (or without a windway) the flow does not see the sound."""
    pm = RecorderModel("G4", "chamfered").pm_for_theta(8.0)  # regime 1, well established
    coupled_db, f_line = _flow_line_db(RecorderModel("G4", "chamfered", seed=3), pm)
    one_way_db, _ = _flow_line_db(RecorderModel("G4", "chamfered", seed=3, windway_back_action=False), pm)
    quasi_static_db, _ = _flow_line_db(RecorderModel("G4", "chamfered", seed=3, channel_length_m=0.0), pm)
    assert abs(f_line - 392.0) < 15.0
    assert coupled_db > -40.0                      # a modulation of >= 1 % of the mean flow
    assert coupled_db > one_way_db + 20.0 and coupled_db > quasi_static_db + 20.0


def test_windway_constants_from_its_dimensions():
    m = RecorderModel("G4", "chamfered")
    g = m.geometry
    mu = 1.81e-5
    assert m.windway_inertance == pytest.approx(m.rho * g.channel_length_m / (g.h_m * g.width_m))
    assert m.windway_resistance == pytest.approx(12 * mu * g.channel_length_m / (g.h_m ** 3 * g.width_m), rel=0.01)
    assert m.windway_viscous_time_s == pytest.approx((g.h_m / 2) ** 2 * m.rho / mu, rel=0.01)
