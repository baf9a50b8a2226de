"""The paper's design and identification figures (artmouth.report.paper_figures): what each one draws.

Every figure is checked against the data object it is drawn from: the number of axes and curves, the
axis labels and units, and the physics the curve must show (a Bode magnitude at the static gain, the
datasheet line at the declared kv, the cycle markers on the loop's Nichols curve...). The fits come
from the short cached experiments of ``design_helpers`` (a fraction of a second each).
"""

from __future__ import annotations

import functools
import math

import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np
import pytest
from design_helpers import RIG, experiment_run
from matplotlib.figure import Figure

from artmouth.constants import LPM_PER_M3S
from artmouth.experiments import identification as ex
from artmouth.experiments.regulation import paper_step
from artmouth.regulate import describing as dsc
from artmouth.regulate import identify as idf
from artmouth.regulate import linear as lin
from artmouth.regulate import tuning
from artmouth.regulate.settings import controller_preset
from artmouth.report import paper_figures as pf

POINTS = (10.0, 3000.0)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def labelled(ax) -> dict:
    """The axes' curves by label (python-control's grid and markers are unlabelled: ``_child...``)."""
    return {line.get_label(): line for line in ax.lines if not line.get_label().startswith("_")}


def legend_texts(ax) -> list[str]:
    leg = ax.get_legend()
    assert leg is not None, "the axes have no legend"
    return [t.get_text() for t in leg.get_texts()]


def distance_to_curve(xy: np.ndarray, pt: np.ndarray) -> float:
    """Distance of a point to a polyline (its segments, not only its vertices)."""
    a, b = xy[:-1], xy[1:]
    ab = b - a
    u = np.clip(np.einsum("ij,ij->i", pt - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
    return float(np.min(np.hypot(*(a + u[:, None] * ab - pt).T)))


@functools.cache
def process_fit() -> idf.ProcessFit:
    return ex.identify_process(experiment_run("process"))


@functools.cache
def fixed_predictions() -> tuple:
    return tuple(tuning.predict_steps(RIG, POINTS, controller_preset("fixed")))


# ------------------------------------------------------------------ fig. 4
def test_fig4_datasheet_line_is_the_flow_law_at_the_declared_kv():
    fit = ex.identify_kv(experiment_run("kv"))
    fig = pf.fig4_kv(fit)
    (ax,) = fig.axes
    assert ax.get_title() == "Fig. 4: flow at maximal opening"
    assert "(bar)" in ax.get_xlabel() and "(L/min)" in ax.get_ylabel()
    lines = labelled(ax)
    assert len(lines) == 3  # measured, datasheet, identified
    measured = lines["measured"]
    assert measured.get_marker() == "+" and len(measured.get_xdata()) == fit.p1_rel_bar.size
    np.testing.assert_allclose(measured.get_ydata(), fit.flow_m3s * LPM_PER_M3S)
    sheet = lines[f"datasheet kv = {pf.DATASHEET_KV:g}"]
    assert sheet.get_linestyle() == "-."
    p = np.asarray(sheet.get_xdata())
    np.testing.assert_allclose(sheet.get_ydata(), idf.flow_law(pf.DATASHEET_KV, p) * LPM_PER_M3S, rtol=1e-12)
    (ident,) = [line for label, line in lines.items() if label.startswith("identified kv")]
    assert ident.get_linestyle() == ":" and f"{fit.kv.value:.4f}" in ident.get_label()
    # the flow law is linear in kv: the identified curve is the datasheet curve times kv / 0.04
    np.testing.assert_allclose(np.asarray(ident.get_ydata()) / np.asarray(sheet.get_ydata()),
                               fit.kv.value / pf.DATASHEET_KV, rtol=1e-9)
    assert fit.kv.value / pf.DATASHEET_KV == pytest.approx(RIG.valve.kv / 0.04, rel=0.05)  # the rig's kv, 0.052
    assert ax.get_xlim()[0] == 0 and ax.get_ylim()[0] == 0


def test_fig4_other_datasheet_kv_and_given_axes():
    """A declared kv of 0.061 is drawn at 0.061, on the caller's axes (the figure returned is theirs)."""
    p1 = np.linspace(0.1, 1.5, 12)
    fit = idf.fit_kv(p1, idf.flow_law(0.05, p1))
    ax = Figure().subplots()
    assert pf.fig4_kv(fit, datasheet_kv=0.061, ax=ax) is ax.figure
    sheet = labelled(ax)["datasheet kv = 0.061"]
    p = np.asarray(sheet.get_xdata())
    np.testing.assert_allclose(sheet.get_ydata(), idf.flow_law(0.061, p) * LPM_PER_M3S, rtol=1e-12)


# ------------------------------------------------------------------ fig. 5
def test_fig5_one_curve_pair_per_supply_sorted_by_pressure():
    fits = [ex.identify_valve(experiment_run("valve", k)) for k in (4, 0)]  # 1.5 bar first
    fig = pf.fig5_valve(fits, max_points=500)
    (ax,) = fig.axes
    assert ax.get_title().startswith("Fig. 5")
    assert ax.get_xlabel() == "Driving current i (mA)" and ax.get_ylabel() == "Volume flow Qi (L/min)"
    assert len(ax.lines) == 4  # measured sweep + fitted characteristic, per supply
    texts = legend_texts(ax)
    assert [t.split(":")[0] for t in texts] == ["P1 − Patm = 0.5 bar", "P1 − Patm = 1.5 bar"]  # sorted
    assert ax.get_ylim()[0] == 0
    by_p = sorted(fits, key=lambda f: f.p1_rel_bar)
    for k, f in enumerate(by_p):
        sweep, model = ax.lines[2 * k], ax.lines[2 * k + 1]
        assert len(sweep.get_xdata()) <= 500 + 1  # decimated to max_points
        assert model.get_color() == sweep.get_color() and model.get_linestyle() == ":"
        x, y = np.asarray(model.get_xdata()), np.asarray(model.get_ydata())
        assert x[0] == pytest.approx(f.onset_falling_ma) and y[0] == pytest.approx(0.0, abs=1e-12)  # opens there
        assert (y[1] - y[0]) / (x[1] - x[0]) == pytest.approx(f.slope_m3s_per_ma.value * LPM_PER_M3S)
        assert f"onset {f.onset_ma.value:.1f} mA" in texts[k]
    assert by_p[1].onset_ma.value < by_p[0].onset_ma.value  # a higher supply opens the valve earlier


# ------------------------------------------------------------------ figs. 7-8
def test_fig7_steps_follow_the_square_root_law():
    fit = process_fit()
    ax = Figure().subplots()
    fig = pf.fig7_process_gain(fit, ax=ax)
    assert fig is ax.figure and ax.get_title() == "Fig. 7: process gain vs operating point"
    assert ax.get_xlabel() == "Pressure Pm0 (kPa)" and ax.get_ylabel() == "Pressure step amplitude (kPa)"
    points, law = ax.lines
    assert points.get_marker() == "+" and len(points.get_xdata()) == len(fit.steps)
    assert law.get_linestyle() == ":" and f"n = {fit.exponent.value:.3f}" in law.get_label()
    x, y = np.asarray(points.get_xdata()), np.asarray(points.get_ydata())
    on_law = np.interp(x, law.get_xdata(), law.get_ydata())
    assert np.median(np.abs(y / on_law - 1)) < 0.05  # the steps lie on the fitted law
    # the dotted law is c Pm0^n times the median flow step, with n near the square root of eq. 17
    gx, gy = np.asarray(law.get_xdata()), np.asarray(law.get_ydata())
    np.testing.assert_allclose(gy[1:] / gy[-1], (gx[1:] / gx[-1]) ** fit.exponent.value, rtol=1e-9)
    assert gx[0] == 0 and gy[0] == 0 and gx[-1] == pytest.approx(1.05 * x.max())
    assert abs(fit.exponent.value - 0.5) < 0.05


def test_fig8_first_order_models_with_tau_nu_ri_track_the_steps():
    fit = process_fit()
    fig = pf.fig8_process_steps(fit)
    (ax,) = fig.axes
    assert ax.get_xlabel() == "Time from the step (ms)" and ax.get_ylabel() == "Pressure step responses pm (kPa)"
    assert "τ = ν ri" in ax.get_title() and f"{fit.nu.value:.3g}" in ax.get_title()
    assert len(ax.lines) == 2 * len(fit.steps)
    assert ax.get_xlim()[1] <= 30.0
    for k, s in enumerate(fit.steps):
        measured, model = ax.lines[2 * k], ax.lines[2 * k + 1]
        assert model.get_linestyle() == ":" and model.get_color() == measured.get_color()
        np.testing.assert_allclose(measured.get_xdata(), s.t_s * 1e3)
        amp = (s.pm1_pa - s.pm0_pa) * 1e-3
        late = np.asarray(measured.get_xdata()) > 30.0  # settled: tau <= ~5 ms
        assert np.mean(np.asarray(model.get_ydata())[late]) == pytest.approx(amp, rel=0.15)
        assert np.mean(np.asarray(measured.get_ydata())[late]) == pytest.approx(amp, rel=0.1)


# ------------------------------------------------------------------ figs. 10-11
def test_fig10_magnitude_at_low_frequency_is_the_static_gain():
    fig = pf.fig10_plant_bode(RIG, POINTS)
    mag_ax, phase_ax = fig.axes
    assert mag_ax.get_ylabel() == "Magnitude [dB]" and phase_ax.get_ylabel() == "Phase [deg]"
    assert phase_ax.get_xlabel() == "Frequency [Hz]" and mag_ax.get_xscale() == "log"
    mags, phases = labelled(mag_ax), labelled(phase_ax)
    assert list(mags) == [f"Pm0 = {p:g} Pa" for p in POINTS] and list(phases) == list(mags)
    for p in POINTS:
        line = mags[f"Pm0 = {p:g} Pa"]
        f = np.asarray(line.get_xdata())
        assert f[0] == pytest.approx(1.0) and f[-1] == pytest.approx(5e3)  # Hz, not rad/s
        static_db = 20 * math.log10(lin.operating_point(RIG, p).dc_gain_kpa_per_v)
        assert line.get_ydata()[0] == pytest.approx(static_db, abs=0.05)
        ph = np.asarray(phases[f"Pm0 = {p:g} Pa"].get_ydata())
        assert abs(ph[0]) < 3 and ph[-1] < -180  # first-order process + second-order armature
    diff = mags["Pm0 = 3000 Pa"].get_ydata()[0] - mags["Pm0 = 10 Pa"].get_ydata()[0]
    assert diff == pytest.approx(10 * math.log10(300), abs=0.1)  # eq. 17: ri ~ sqrt(Pm0)


@pytest.mark.xfail(strict=True, reason="python-control 0.10 ignores bode_plot(title=) when ax= is given, "
                   "and paper_figures always passes its axes: fig. 10/11 have no title")
def test_fig10_has_its_title():
    fig = pf.fig10_plant_bode(RIG, POINTS)
    assert "Fig. 10" in fig.get_suptitle() + "".join(ax.get_title() for ax in fig.axes)


def test_fig11_labels_carry_the_margins_and_the_curve_is_c_times_h():
    fixed = controller_preset("fixed")
    unstable = controller_preset("fixed", kp_v_per_kpa=10.0, ki_v_per_kpa_s=700.0)
    axes = Figure(figsize=(6.4, 5.6)).subplots(2, 1, sharex=True)
    fig = pf.fig11_loop_bode(RIG, POINTS, fixed, ax=axes, title="custom")
    assert fig is axes[0].figure
    mags = labelled(axes[0])
    assert len(mags) == 2 and len(labelled(axes[1])) == 2
    for p, (label, line) in zip(POINTS, mags.items(), strict=True):
        m = lin.loop_margins(RIG, p, fixed)
        assert label == f"Pm0 = {p:g} Pa (GM {m.gain_margin_db:.1f} dB, PM {m.phase_margin_deg:.0f}°)"
        f0 = float(line.get_xdata()[0])
        assert f0 == pytest.approx(0.5)
        loop = lin.open_loop_tf(RIG, p, fixed)
        expected = 20 * math.log10(abs(complex(np.squeeze(loop(2j * math.pi * f0)))))
        assert line.get_ydata()[0] == pytest.approx(expected, abs=0.01)
    # the integrator: -20 dB/decade at low frequency
    line = next(v for k, v in mags.items() if k.startswith("Pm0 = 10 Pa"))
    f, y = np.asarray(line.get_xdata()), np.asarray(line.get_ydata())
    assert np.interp(5.0, f, y) - y[0] == pytest.approx(-20.0, abs=1.5)
    fig = pf.fig11_loop_bode(RIG, [3000.0], unstable)
    assert list(labelled(fig.axes[0]))[0].endswith(", UNSTABLE)")


# ------------------------------------------------------------------ figs. 12-13
def test_fig12_predicted_and_simulated_steps():
    preds = list(fixed_predictions())
    fixed = controller_preset("fixed")
    sims = [None, paper_step(RIG, fixed, 3000.0)]  # no simulation at 10 Pa: only the prediction is drawn
    fig = pf.fig12_steps(preds, sims)
    (ax,) = fig.axes
    assert ax.get_title() == "Fig. 12: steps with a single PI tuning (fixed)"
    assert ax.get_xlabel() == "Time (ms)" and ax.get_ylabel() == "Amplitude" and ax.get_xscale() == "log"
    assert ax.get_xlim()[0] == pytest.approx(0.05)
    curves = labelled(ax)
    assert len(curves) == 3 and len(ax.lines) == 4  # 2 predictions, 1 simulation, the unit line
    unit = [line for line in ax.lines if line.get_label().startswith("_")]
    assert len(unit) == 1 and set(unit[0].get_ydata()) == {1.0}
    for p in preds:
        (label,) = [k for k in curves if k.startswith(f"{p.pm0_pa:g} Pa:") and k.endswith("(model)")]
        assert f"rise {p.rise_time_s * 1e3:.2f} ms" in label and f"overshoot {100 * p.overshoot:.1f} %" in label
        y = np.asarray(curves[label].get_ydata())
        assert y[-1] == pytest.approx(1.0, abs=0.02)  # integral action: no static error
        np.testing.assert_allclose(curves[label].get_xdata(), p.t_s[1:] * 1e3)  # t = 0 is off the log axis
    (sim_label,) = [k for k in curves if k.endswith("(simulated rig)")]
    sim = curves[sim_label]
    assert sim_label.startswith(sims[1].summary()) and sim.get_linestyle() == "--"
    (pred_3k,) = [v for k, v in curves.items() if k.startswith("3000 Pa:") and k.endswith("(model)")]
    assert sim.get_color() == pred_3k.get_color()
    assert np.mean(np.asarray(sim.get_ydata())[-50:]) == pytest.approx(1.0, abs=0.03)  # the rig settles too
    # linear prediction and rig agree on the rise time (paper IV.C)
    assert sims[1].rise_time_s == pytest.approx(preds[1].rise_time_s, rel=0.3)


def test_fig13_title_and_a_custom_step_figure_on_given_axes():
    preds = tuning.predict_steps(RIG, POINTS, controller_preset("adaptive"))
    fig = pf.fig13_steps(preds)
    assert fig.axes[0].get_title() == "Fig. 13: steps with ki adapted (eq. 27)"
    assert len(labelled(fig.axes[0])) == 2
    ax = Figure().subplots()
    assert pf.step_figure(preds[:1], ax=ax, title="one step") is ax.figure
    assert ax.get_title() == "one step" and len(legend_texts(ax)) == 1


# ------------------------------------------------------------------ Nichols
def test_nichols_cycle_markers_lie_on_the_loop_and_on_the_critical_locus():
    pi = controller_preset("fixed", kp_v_per_kpa=0.3, ki_v_per_kpa_s=700.0)  # low kp: friction cycles at 3 kPa
    analyses = [dsc.predict_limit_cycles(RIG, p, pi) for p in (3000.0, 10.0)]
    assert analyses[0].oscillates and not analyses[1].cycles
    fig = pf.nichols_figure(analyses)
    (ax,) = fig.axes
    assert ax.get_xlabel() == "Phase [deg]" and ax.get_ylabel() == "Magnitude [dB]"
    assert ax.get_xlim() == (-270, -60) and ax.get_ylim() == (-40, 40)
    curves = labelled(ax)
    assert "L at 3000 Pa" in curves and "L at 10 Pa" in curves
    locus = curves["−1/N(a), friction play"]
    assert locus.get_linestyle() == "--"
    loc = np.column_stack([locus.get_xdata(), locus.get_ydata()])
    assert np.all(np.abs(loc[:, 0] + 180) < 90)  # drawn near -180 deg, like the loop curves
    loop = np.column_stack([curves["L at 3000 Pa"].get_xdata(), curves["L at 3000 Pa"].get_ydata()])
    markers = {k: v for k, v in curves.items() if "cycle" in k}
    assert len(markers) == len(analyses[0].cycles) == 2
    for c in analyses[0].cycles:
        (label,) = [k for k in markers if f"{c.frequency_hz:.0f} Hz" in k]
        assert label.startswith("stable" if c.stable else "unstable")
        assert markers[label].get_marker() == ("o" if c.stable else "x")
        pt = np.array([markers[label].get_xdata()[0], markers[label].get_ydata()[0]])
        assert distance_to_curve(loop, pt) < 0.5  # on L(jw) (deg, dB)
        assert distance_to_curve(loc, pt) < 0.5  # ... where it meets -1/N(a)
    assert legend_texts(ax)[:3] == ["L at 3000 Pa", "L at 10 Pa", "−1/N(a), friction play"]


# ------------------------------------------------------------------ armature
def test_armature_figure_peaks_at_the_identified_resonance():
    fit = ex.identify_armature(experiment_run("armature"))
    fig = pf.armature_figure(fit)
    mag_ax, phase_ax = fig.axes
    assert phase_ax.get_xlabel() == "Frequency [Hz]" and mag_ax.get_ylabel() == "Magnitude [dB]"
    (model,) = [v for k, v in labelled(mag_ax).items() if k.startswith("A(s):")]
    assert f"{fit.frequency_hz.value:.1f} Hz" in model.get_label()
    measured = labelled(mag_ax)["measured"]
    assert measured.get_marker() == "." and len(measured.get_xdata()) == fit.frf_freq_hz.size
    f, y = np.asarray(model.get_xdata()), np.asarray(model.get_ydata())
    xi = fit.damping.value
    peak_hz = fit.frequency_hz.value * math.sqrt(1 - 2 * xi * xi)
    assert f[np.argmax(y)] == pytest.approx(peak_hz, rel=0.03)
    assert y[0] == pytest.approx(-20 * math.log10(fit.span_ma.value), abs=0.5)  # static gain 1/span (1/mA)
    # the model fits the measured response around the resonance
    band = (fit.frf_freq_hz > 0.5 * peak_hz) & (fit.frf_freq_hz < 1.5 * peak_hz)
    err = np.asarray(measured.get_ydata())[band] - np.interp(fit.frf_freq_hz[band], f, y)
    assert np.median(np.abs(err)) < 1.5


# ------------------------------------------------------------------ save
@pytest.mark.parametrize("suffix", ["png", "pdf"])
def test_save_writes_the_format_of_the_name_and_closes(tmp_path, suffix):
    fig = pf.fig7_process_gain(process_fit())
    num = fig.number
    path = tmp_path / f"fig7.{suffix}"
    pf.save(fig, path)
    assert not plt.fignum_exists(num)
    data = path.read_bytes()
    if suffix == "png":
        img = mpimg.imread(path)
        assert img.shape[:2] == (round(4.2 * 120), round(6.0 * 120))  # figsize x dpi 120
        assert img[..., :3].std() > 0.05  # something is drawn
    else:
        assert data.startswith(b"%PDF-") and b"%%EOF" in data[-64:]
