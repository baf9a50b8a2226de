"""The paper's design and identification figures (4, 5, 7, 8, 10, 11, 12, 13) plus the Nichols analysis.

Compute first, plot second: every function takes data objects (fits, models,
predictions), draws on the axes it is given (``ax=``; a pair of axes for Bode
plots) or on a new figure, and returns the figure; nothing calls ``plt.show()``.
Bode and Nichols curves are drawn by python-control (``bode_plot``,
``nichols_plot``). The backend is Agg.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import cast

import matplotlib

matplotlib.use("Agg")
import control as ct  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from artmouth.plant.parameters import RigParameters  # noqa: E402
from artmouth.regulate import describing as dsc  # noqa: E402
from artmouth.regulate import identify as idf  # noqa: E402
from artmouth.regulate import linear as lin  # noqa: E402
from artmouth.regulate.tuning import StepPrediction  # noqa: E402

DATASHEET_KV = 0.04  #: the manufacturer's kv (m^3/h), paper III.A.2


def _ax(ax, **kw):
    if ax is None:
        fig, ax = plt.subplots(figsize=kw.get("figsize", (6.0, 4.2)), constrained_layout=True)
    return ax.figure, ax


def _bode_axes(ax):
    if ax is None:
        fig, axes = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True, constrained_layout=True)
        return fig, np.asarray(axes).reshape(2, 1)
    axes = np.asarray(ax).reshape(2, 1)
    return axes[0, 0].figure, axes


def fig4_kv(fit: idf.KvFit, datasheet_kv: float = DATASHEET_KV, temperature_k: float = 293.15, ax=None):
    """Fig. 4: full-opening flow vs supply pressure; measured (+), datasheet kv (dot-dashed), identified (dotted)."""
    fig, ax = _ax(ax)
    fit.plot(ax, datasheet_kv=datasheet_kv, temperature_k=temperature_k)  # the fit draws itself
    ax.set_title("Fig. 4: flow at maximal opening")
    return fig


def fig5_valve(fits: Sequence[idf.ValveFit], ax=None, max_points: int = 4000):
    """Fig. 5: flow vs coil current for each supply pressure (rising and falling branches)."""
    fig, ax = _ax(ax)
    for f in sorted(fits, key=lambda f: f.p1_rel_bar):
        f.plot(ax, max_points=max_points)  # each fit draws itself
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=7)
    ax.set_title("Fig. 5: static valve characteristic with hysteresis")
    return fig


def fig7_process_gain(fit: idf.ProcessFit, ax=None):
    """Fig. 7: amplitude of each pressure step (same flow step) vs Pm0 (+) and the square-root law (dotted)."""
    fig, ax = _ax(ax)
    fit.plot(ax)  # the fit draws itself
    ax.set_title("Fig. 7: process gain vs operating point")
    return fig


def fig8_process_steps(fit: idf.ProcessFit, ax=None):
    """Fig. 8: the steps synchronised (plain) and first-order responses with ri from fig. 7, tau = nu ri (dotted)."""
    import scipy.signal

    fig, ax = _ax(ax)
    for s in fit.steps:
        line, = ax.plot(s.t_s * 1e3, (s.pm_pa - s.pm0_pa) * 1e-3, lw=0.8)
        ri = fit.coefficient.value * s.pm_mid_pa ** fit.exponent.value
        tau = fit.nu.value * ri
        dt = float(np.median(np.diff(s.t_s)))
        al = math.exp(-dt / tau)
        q_model = cast(np.ndarray, s.q_model_m3s)  # set by every step fit (idf.fit_step)
        q = q_model - q_model[0]
        model = ri * scipy.signal.lfilter([0.0, 1 - al], [1, -al], q)
        ax.plot(s.t_s * 1e3, model * 1e-3, ":", color=line.get_color(), lw=1.5)
    ax.set_xlim(s.t_s[0] * 1e3 if fit.steps else 0, min(30.0, fit.steps[-1].t_s[-1] * 1e3))
    ax.set_xlabel("Time from the step (ms)")
    ax.set_ylabel("Pressure step responses pm (kPa)")
    ax.set_title(f"Fig. 8: steps and first-order models, τ = ν ri (ν = {fit.nu.value:.3g} m³/Pa)")
    return fig


def _omega(lo_hz=1.0, hi_hz=5e3, n=600):
    return 2 * math.pi * np.geomspace(lo_hz, hi_hz, n)


def fig10_plant_bode(rig: RigParameters, points: Sequence[float], ax=None, windway=None):
    """Fig. 10: Bode diagram of H(s) (eq. 19) at the operating points (with a windway branch if given)."""
    fig, axes = _bode_axes(ax)
    systems = [lin.plant_tf(rig, p, windway=windway) for p in lin.check_points(points, rig)]
    ct.bode_plot(systems, _omega(), ax=axes, Hz=True, dB=True, label=[f"Pm0 = {p:g} Pa" for p in points],
                 title="Fig. 10: process and servo-valve H(s), eq. 19" + (", with the windway" if windway else ""))
    return fig


def fig11_loop_bode(rig: RigParameters, points: Sequence[float], controller, ax=None, title: str | None = None,
                    windway=None):
    """Fig. 11: Bode diagram of the open loop C(s) H(s) (eq. 22) at the operating points."""
    fig, axes = _bode_axes(ax)
    pts = lin.check_points(points, rig)
    systems = [lin.open_loop_tf(rig, p, controller, windway=windway) for p in pts]
    labels = []
    for p in pts:
        m = lin.loop_margins(rig, p, controller, windway=windway)
        state = "" if m.closed_loop_stable else ", UNSTABLE"
        labels.append(f"Pm0 = {p:g} Pa (GM {m.gain_margin_db:.1f} dB, PM {m.phase_margin_deg:.0f}°{state})")
    ct.bode_plot(systems, _omega(0.5), ax=axes, Hz=True, dB=True, label=labels,
                 title=title or ("Fig. 11: open loop C(s)H(s), eq. 22" + (", with the windway" if windway else "")))
    return fig


def step_figure(predictions: Sequence[StepPrediction], simulated: Sequence | None = None, ax=None,
                title: str = "Closed-loop step response (eq. 23)"):
    """Figs. 12-13: predicted (linear) unit steps; optional simulated rig steps (dashed) on top."""
    fig, ax = _ax(ax)
    for k, p in enumerate(predictions):
        line, = ax.plot(p.t_s[1:] * 1e3, p.response[1:],
                        label=f"{p.pm0_pa:g} Pa: rise {p.rise_time_s * 1e3:.2f} ms, settles in "
                              f"{p.settling_time_s * 1e3:.1f} ms, overshoot {100 * p.overshoot:.1f} % (model)")
        if simulated is not None and k < len(simulated) and simulated[k] is not None:
            s = simulated[k]  # a StepResponse: it draws itself
            s.plot(ax, label=f"{s.summary()} (simulated rig)", ls="--", color=line.get_color(), lw=0.9)
    ax.axhline(1.0, color="0.6", lw=0.6)
    ax.set_xlabel("Time (ms)")
    ax.set_ylabel("Amplitude")
    ax.set_xscale("log")
    ax.set_xlim(left=0.05)
    ax.legend(fontsize=8)
    ax.set_title(title)
    return fig


def fig12_steps(predictions, simulated=None, ax=None):
    return step_figure(predictions, simulated, ax, "Fig. 12: steps with a single PI tuning (fixed)")


def fig13_steps(predictions, simulated=None, ax=None):
    return step_figure(predictions, simulated, ax, "Fig. 13: steps with ki adapted (eq. 27)")


def nichols_figure(analyses: Sequence[dsc.LimitCycleAnalysis], ax=None, title: str | None = None):
    """Nichols plane: L(jw) at each point (python-control) and the critical locus -1/N(a) of the friction."""
    fig, ax = _ax(ax, figsize=(6.4, 5.2))
    systems = [a.loop for a in analyses]
    ct.nichols_plot(systems, 2 * math.pi * np.geomspace(0.5, 3e3, 800), ax=ax,
                    label=[f"L at {a.pm0_pa:g} Pa" for a in analyses],
                    title=title or "Nichols plane: loop and friction")
    if analyses:
        a = analyses[0]
        nz = np.abs(a.n_values) > 0
        crit = -1.0 / a.n_values[nz]
        ph = np.degrees(np.unwrap(np.angle(crit)))
        ph = ph - 360.0 * np.round((ph.mean() + 180.0) / 360.0)  # near -180 deg, like the loop curves
        ax.plot(ph, 20 * np.log10(np.abs(crit)), "k--", lw=1.5, label="−1/N(a), friction play")
    for a in analyses:
        for c in a.cycles:
            loop_at = complex(np.squeeze(a.loop(2j * math.pi * c.frequency_hz)))
            phase = math.degrees(np.angle(loop_at))
            phase = phase - 360.0 if phase > 0 else phase
            ax.plot([phase], [20 * math.log10(abs(loop_at))], "o" if c.stable else "x", color="r", ms=8,
                    label=f"{'stable' if c.stable else 'unstable'} cycle {a.pm0_pa:g} Pa: "
                          f"{c.frequency_hz:.0f} Hz, {c.pressure_amplitude_pa:.3g} Pa")
    ax.set_ylim(-40, 40)
    ax.set_xlim(-270, -60)
    ax.legend(fontsize=7, loc="lower right")
    return fig


def armature_figure(fit: idf.ArmatureFit, ax=None):
    """Empirical current -> opening response of the chirp, and the identified armature A(s) (the fit draws it)."""
    fig, axes = _bode_axes(ax)
    fit.plot(axes)
    return fig


def save(fig, path) -> None:
    """Write a figure (format from the file name) and close it."""
    fig.savefig(path, dpi=120)
    plt.close(fig)


__all__ = [
    "fig4_kv", "fig5_valve", "fig7_process_gain", "fig8_process_steps", "fig10_plant_bode", "fig11_loop_bode",
    "step_figure", "fig12_steps", "fig13_steps", "nichols_figure", "armature_figure", "save", "DATASHEET_KV",
]
