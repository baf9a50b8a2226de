"""Identification of the rig's parameters from measured arrays (paper III), each with an uncertainty.

Pure computation: arrays in, fits out. The experiments that produce the data are
in :mod:`artmouth.experiments.identification`. Uncertainties are one standard error from
the fit's covariance (residual variance times (J^T J)^-1), propagated to derived
quantities to first order; they cover the measurement noise, not model errors.

- :func:`fit_kv` (fig. 4): flow at full opening against the supply pressure,
  eq. 3/4 with x = 1, linear in kv (least squares through the origin).
- :func:`fit_valve_characteristic` (fig. 5): a slow up/down sweep of the coil
  current; both branches of the flow are lines of a common slope, shifted by
  the play: Q = s (i - i0) - s (w/2) dir, dir = +1 rising, -1 falling. The fit
  gives the opening onset i0 (centre of the play), the hysteresis width w and
  Ksv = s * (mA per V).
- :func:`fit_armature`: output-error fit of the armature (eq. 5) followed by the
  play and the linear opening on a chirp (or any rich) current record; started
  from the peak of the empirical frequency response (Welch cross-spectrum).
- :func:`fit_process_steps` and :func:`fit_process` (figs. 6-8): each flow step
  of a step series is fitted by a first-order response to the measured flow
  (gain ri, time constant tau); then ri = c Pm0^n (log-log least squares, n = 0.5
  expected, eq. 17) and tau = nu ri (eq. 18, nu = V / Patm expected).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.optimize
import scipy.signal

from artmouth.constants import PA_PER_BAR, PATM_PA, air_density
from artmouth.errors import ParameterError
from artmouth.kernels.armature import simulate_armature
from artmouth.kernels.valve import valve_flow_m3s
from artmouth.plant.armature import zoh_matrix


@dataclass(frozen=True)
class Estimate:
    """A fitted value with its standard error."""

    value: float
    stderr: float
    unit: str = ""

    def rel(self) -> float:
        return self.stderr / abs(self.value) if self.value else float("inf")

    def to_dict(self) -> dict:
        return {"value": self.value, "stderr": self.stderr, "unit": self.unit}

    def __str__(self) -> str:
        return f"{self.value:.6g} ± {self.stderr:.2g} {self.unit}".rstrip()


def _new_axes(ax, size=(6.0, 4.2)):
    if ax is None:
        from matplotlib.figure import Figure

        ax = Figure(figsize=size, layout="constrained").subplots()
    return ax


class _EstimatesTable:
    """Mixin of the fits: their :class:`Estimate` fields as a table (python-control's ``*_response`` pattern)."""

    if TYPE_CHECKING:  # for the type checker only: every fit defines it
        def to_dict(self) -> dict: ...

    def to_pandas(self):
        """One row per fitted quantity: value, standard error, unit."""
        import dataclasses

        import pandas as pd

        rows = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
                if isinstance(getattr(self, f.name), Estimate)}
        return pd.DataFrame([{"quantity": k, **e.to_dict()} for k, e in rows.items()]).set_index("quantity")


def _need(arrays: dict, names, what: str) -> None:
    missing = [n for n in names if n not in arrays or arrays[n] is None]
    if missing:
        raise ParameterError(f"{what} data", "missing " + ", ".join(missing), "signals " + ", ".join(names))


def _as1d(name: str, x, n: int | None = None, min_size: int = 3) -> np.ndarray:
    a = np.asarray(x, dtype=float).ravel()
    if a.size < min_size:
        raise ParameterError(name, f"{a.size} samples", f"at least {min_size} samples")
    if n is not None and a.size != n:
        raise ParameterError(name, f"{a.size} samples", f"{n} samples, like the other signals")
    if not np.all(np.isfinite(a)):
        raise ParameterError(name, "non-finite values", "finite numbers")
    return a


def _lstsq_cov(m: np.ndarray, y: np.ndarray):
    coef, *_ = np.linalg.lstsq(m, y, rcond=None)
    res = y - m @ coef
    dof = max(y.size - m.shape[1], 1)
    s2 = float(res @ res) / dof
    cov = s2 * np.linalg.inv(m.T @ m)
    return coef, cov, res


# ------------------------------------------------------------------ kv (fig. 4)
@dataclass(frozen=True)
class KvFit(_EstimatesTable):
    kv: Estimate  #: m^3/h (datasheet convention, modelling notes)
    p1_rel_bar: np.ndarray
    flow_m3s: np.ndarray
    model_m3s: np.ndarray  #: eq. 3/4 with the fitted kv
    residual_rms_m3s: float

    def to_dict(self) -> dict:
        return {"kv": self.kv.to_dict(), "points": int(self.p1_rel_bar.size), "residual_rms_m3s": self.residual_rms_m3s}

    def plot(self, ax=None, datasheet_kv: float | None = None, temperature_k: float = 293.15):
        """Fig. 4: full-opening flow vs supply pressure: measured (+), datasheet kv (dot-dashed), fitted (dotted)."""
        from artmouth.constants import LPM_PER_M3S

        ax = _new_axes(ax)
        p = np.linspace(0.0, max(1.5, float(self.p1_rel_bar.max())), 200)[1:]
        ax.plot(self.p1_rel_bar, self.flow_m3s * LPM_PER_M3S, "+", color="k", label="measured")
        if datasheet_kv is not None:
            ax.plot(p, flow_law(datasheet_kv, p, 0.0, temperature_k) * LPM_PER_M3S, "-.",
                    label=f"datasheet kv = {datasheet_kv:g}")
        ax.plot(p, flow_law(self.kv.value, p, 0.0, temperature_k) * LPM_PER_M3S, ":", lw=2,
                label=f"identified kv = {self.kv.value:.4f} ± {self.kv.stderr:.1g}")
        ax.set_xlabel("Air supply pressure P1 − Patm (bar)")
        ax.set_ylabel("Volume flow Qi (L/min)")
        ax.set_xlim(0, p[-1])
        ax.set_ylim(bottom=0)
        ax.legend()
        return ax


def flow_law(kv: float, p1_rel_bar: np.ndarray, p2_rel_pa: np.ndarray | float = 0.0,
             temperature_k: float = 293.15, opening: float = 1.0) -> np.ndarray:
    """Eq. 3/4 (via :func:`artmouth.kernels.valve.valve_flow_m3s`) on arrays: m^3/s at ambient density."""
    p1 = np.asarray(p1_rel_bar, dtype=float) * PA_PER_BAR + PATM_PA
    p2 = np.broadcast_to(np.asarray(p2_rel_pa, dtype=float), p1.shape) + PATM_PA
    rho = air_density(temperature_k, PATM_PA)
    return np.array([valve_flow_m3s(kv, opening, a, b, temperature_k, rho)
                     for a, b in zip(p1.ravel(), p2.ravel(), strict=False)])


def fit_kv(p1_rel_bar, flow_m3s, p2_rel_pa=None, temperature_k: float = 293.15, opening=None) -> KvFit:
    """kv from the flow at (nearly) full opening at several supply pressures (P2 = Patm + p2_rel_pa).

    ``opening``, when measured, scales the flow law (x of eq. 3/4); otherwise x = 1. The
    play keeps the valve up to w/2 short of full opening when the coil current is at
    its maximum (mean x about 0.99 on the default rig), which ignoring x turns into a
    -1 % bias of kv.
    """
    p1 = _as1d("p1_rel_bar", p1_rel_bar)
    q = _as1d("flow_m3s", flow_m3s, p1.size)
    p2 = np.zeros_like(p1) if p2_rel_pa is None else _as1d("p2_rel_pa", p2_rel_pa, p1.size)
    x = np.ones_like(p1) if opening is None else _as1d("opening", opening, p1.size)
    if np.any(p1 <= 0):
        raise ParameterError("p1_rel_bar", float(p1.min()), "supply pressures > 0 bar (relative)")
    if np.any(x <= 0.5):
        raise ParameterError("opening", float(x.min()), "a (nearly) fully open valve, x > 0.5")
    f = flow_law(1.0, p1, p2, temperature_k) * x
    coef, cov, res = _lstsq_cov(f[:, None], q)
    kv = Estimate(float(coef[0]), float(math.sqrt(cov[0, 0])), "m^3/h")
    return KvFit(kv, p1, q, f * kv.value, float(np.sqrt(np.mean(res ** 2))))


# ------------------------------------------------------------------ valve characteristic (fig. 5)
@dataclass(frozen=True)
class ValveFit(_EstimatesTable):
    p1_rel_bar: float
    onset_ma: Estimate  #: current at which the valve starts to open (centre of the play)
    hysteresis_ma: Estimate  #: width of the play
    slope_m3s_per_ma: Estimate
    ksv: Estimate  #: m^3/s per V of command (slope times the amplifier's mA/V)
    onset_rising_ma: float
    onset_falling_ma: float
    current_ma: np.ndarray = field(repr=False)
    flow_m3s: np.ndarray = field(repr=False)
    rising: np.ndarray = field(repr=False)  #: bool per sample

    def to_dict(self) -> dict:
        return {"p1_rel_bar": self.p1_rel_bar, "onset_ma": self.onset_ma.to_dict(),
                "hysteresis_ma": self.hysteresis_ma.to_dict(), "ksv": self.ksv.to_dict(),
                "slope_m3s_per_ma": self.slope_m3s_per_ma.to_dict(),
                "onset_rising_ma": self.onset_rising_ma, "onset_falling_ma": self.onset_falling_ma}

    def plot(self, ax=None, max_points: int = 4000, **style):
        """Fig. 5 (one supply): flow vs coil current, both branches, and the fitted linear characteristic."""
        from artmouth.constants import LPM_PER_M3S

        ax = _new_axes(ax)
        step = max(1, self.current_ma.size // max_points)
        line, = ax.plot(self.current_ma[::step], self.flow_m3s[::step] * LPM_PER_M3S, lw=0.8,
                        label=f"P1 − Patm = {self.p1_rel_bar:g} bar: onset {self.onset_ma.value:.1f} mA, "
                              f"w {self.hysteresis_ma.value:.2f} mA", **style)
        i = np.linspace(self.onset_falling_ma, self.current_ma.max(), 2)
        ax.plot(i, self.slope_m3s_per_ma.value * (i - self.onset_falling_ma) * LPM_PER_M3S, ":",
                color=line.get_color(), lw=0.8)
        ax.set_xlabel("Driving current i (mA)")
        ax.set_ylabel("Volume flow Qi (L/min)")
        return ax


def fit_valve_characteristic(current_ma, flow_m3s, gain_ma_per_v: float = 20.0, p1_rel_bar: float = float("nan"),
                             band: tuple[float, float] = (0.15, 0.85), smooth: int = 251) -> ValveFit:
    """Onset, hysteresis width and Ksv from a slow up/down current sweep (flow in the ``band`` of its range)."""
    i = _as1d("current_ma", current_ma, min_size=100)
    q = _as1d("flow_m3s", flow_m3s, i.size)
    k = max(1, min(smooth, i.size // 20) | 1)
    di = np.gradient(scipy.signal.savgol_filter(i, k, 1) if k > 2 else i)
    rising = di > 0
    moving = np.abs(di) > 0.05 * np.max(np.abs(di))
    if not (np.any(rising & moving) and np.any(~rising & moving)):
        raise ParameterError("current_ma", "a one-way or constant record", "an up-and-down sweep of the current")
    turns = int(np.count_nonzero(np.diff(rising[moving].astype(np.int8)) != 0))
    if turns > 8:
        raise ParameterError("current_ma", f"a record that reverses {turns} times",
                             "a slow (quasi-static) up-and-down sweep of the current")
    qs = scipy.signal.savgol_filter(q, k, 1) if k > 2 else q
    lo, hi = band[0] * np.max(qs), band[1] * np.max(qs)
    sel = moving & (qs > lo) & (qs < hi)
    if np.count_nonzero(sel & rising) < 20 or np.count_nonzero(sel & ~rising) < 20:
        raise ParameterError("flow_m3s", "too few samples in the valve's linear range",
                             "a sweep that opens the valve over most of its range on both branches")
    d = np.where(rising, 1.0, -1.0)
    m = np.column_stack([i[sel], np.ones(sel.sum()), d[sel]])
    (s, b0, b1), cov, _ = _lstsq_cov(m, q[sel])
    i0 = -b0 / s
    w = -2.0 * b1 / s
    # delta method
    j_i0 = np.array([b0 / s ** 2, -1.0 / s, 0.0])
    j_w = np.array([2.0 * b1 / s ** 2, 0.0, -2.0 / s])
    def se(j: np.ndarray) -> float:
        return float(math.sqrt(j @ cov @ j))

    return ValveFit(float(p1_rel_bar), Estimate(float(i0), se(j_i0), "mA"), Estimate(float(w), se(j_w), "mA"),
                    Estimate(float(s), float(math.sqrt(cov[0, 0])), "m^3/s/mA"),
                    Estimate(float(s * gain_ma_per_v), float(math.sqrt(cov[0, 0]) * gain_ma_per_v), "m^3/s/V"),
                    float(i0 + w / 2), float(i0 - w / 2), i, q, rising)


# ------------------------------------------------------------------ armature (eq. 5)
@dataclass(frozen=True)
class ArmatureFit(_EstimatesTable):
    frequency_hz: Estimate
    damping: Estimate
    play_ma: Estimate
    onset_ma: Estimate
    span_ma: Estimate
    residual_rms: float
    frf_freq_hz: np.ndarray = field(repr=False)
    frf: np.ndarray = field(repr=False)  #: empirical current -> opening frequency response (1/mA)

    def to_dict(self) -> dict:
        return {k: getattr(self, k).to_dict()
                for k in ("frequency_hz", "damping", "play_ma", "onset_ma", "span_ma")} | {
            "residual_rms": self.residual_rms}

    def plot(self, axes=None):
        """Bode pair: the chirp's empirical current -> opening response (dots) and the identified A(s) (line)."""
        import math

        import control as ct

        if axes is None:
            from matplotlib.figure import Figure

            axes = Figure(figsize=(6.4, 5.6), layout="constrained").subplots(2, 1, sharex=True)
        axes = np.asarray(axes).reshape(2, 1)
        w = 2 * math.pi * self.frequency_hz.value
        a = ct.tf([w * w / self.span_ma.value], [1, 2 * self.damping.value * w, w * w])
        ct.bode_plot(a, 2 * math.pi * self.frf_freq_hz, ax=axes, Hz=True, dB=True,
                     label=f"A(s): {self.frequency_hz.value:.1f} Hz, ξ = {self.damping.value:.3f}",
                     title="Armature: chirp response and identified model")
        axes[0, 0].plot(self.frf_freq_hz, 20 * np.log10(np.abs(self.frf)), ".", ms=3, label="measured")
        axes[1, 0].plot(self.frf_freq_hz, np.degrees(np.unwrap(np.angle(self.frf))), ".", ms=3)
        axes[0, 0].legend(fontsize=8)
        return axes


def empirical_frf(t_s, u, y, nperseg: int = 4096):
    """H1 estimate of the frequency response u -> y (Welch cross- and auto-spectra)."""
    fs = 1.0 / float(np.median(np.diff(t_s)))
    f, puu = scipy.signal.welch(u - u.mean(), fs, nperseg=min(nperseg, u.size))
    _, puy = scipy.signal.csd(u - u.mean(), y - y.mean(), fs, nperseg=min(nperseg, u.size))
    return f, puy / np.where(puu > 0, puu, np.inf), puu


def fit_armature(t_s, current_ma, opening, band_hz: tuple[float, float] = (20.0, 1000.0),
                 substeps: int = 4) -> ArmatureFit:
    """omega_r, xi (and the play, onset, span) from a chirp of the coil current and the measured opening."""
    t = _as1d("t_s", t_s, min_size=1000)
    i = _as1d("current_ma", current_ma, t.size)
    x = _as1d("opening", opening, t.size)
    dt = float(np.median(np.diff(t)))
    if np.ptp(i) <= 0:
        raise ParameterError("current_ma", "constant", "an excitation (chirp) of the coil current")
    inside = (x > 0.02) & (x < 0.98)
    if inside.mean() < 0.8:
        raise ParameterError("opening", f"{100 * inside.mean():.0f} % of samples in the linear range",
                             "a chirp that keeps the valve between closed and fully open (>= 80 % of samples)")
    f, h, puu = empirical_frf(t, i, x)
    band = (f >= band_hz[0]) & (f <= band_hz[1]) & (puu > 1e-3 * puu.max())
    if np.count_nonzero(band) < 8:
        raise ParameterError("current_ma", "too little excitation in the band",
                             f"a chirp covering {band_hz[0]:g}-{band_hz[1]:g} Hz")
    mag = np.abs(h[band])
    fb = f[band]
    f_pk = float(fb[np.argmax(mag)])
    g_low = float(np.median(mag[: max(3, mag.size // 10)]))
    peak = float(mag.max()) / max(g_low, 1e-12)
    xi0 = float(np.clip(1.0 / (2.0 * max(peak, 1.01)), 0.05, 0.9))
    span0 = 1.0 / max(g_low, 1e-12)
    i_open0 = float(np.mean(i) - np.mean(x) * span0)

    def resid(p):
        fr, xi, play, i_open, span = p
        sim = simulate_armature(i, zoh_matrix(fr, xi, dt / substeps), substeps, 0.5 * play, i_open, span,
                                float(i[0]))
        return sim[skip:] - x[skip:]

    skip = min(int(0.02 / dt), t.size // 10)
    best: Any = None  # scipy.optimize.OptimizeResult (scipy ships no stubs)
    for play0 in (2.0, 8.0):
        p0 = [f_pk / math.sqrt(max(1 - 2 * xi0 ** 2, 0.1)), xi0, play0, i_open0, span0]
        lo = [0.2 * f_pk, 0.01, 0.0, i_open0 - 0.5 * span0, 0.2 * span0]
        hi = [5.0 * f_pk, 2.0, 0.5 * span0, i_open0 + 0.5 * span0, 5.0 * span0]
        sol = scipy.optimize.least_squares(resid, np.clip(p0, lo, hi), bounds=(lo, hi), x_scale="jac",
                                           diff_step=1e-4)
        if best is None or sol.cost < best.cost:
            best = sol
    j = best.jac
    dof = max(best.fun.size - j.shape[1], 1)
    s2 = 2 * best.cost / dof
    # the residuals are correlated over about one armature period (model error + coloured noise):
    # inflate by the number of samples per correlation length
    corr = max(1.0, 1.0 / (best.x[0] * dt) / 4.0)
    cov = np.linalg.pinv(j.T @ j) * s2 * corr
    se = np.sqrt(np.clip(np.diag(cov), 0, None))
    v = best.x
    return ArmatureFit(Estimate(float(v[0]), float(se[0]), "Hz"), Estimate(float(v[1]), float(se[1])),
                       Estimate(float(v[2]), float(se[2]), "mA"), Estimate(float(v[3]), float(se[3]), "mA"),
                       Estimate(float(v[4]), float(se[4]), "mA"), float(math.sqrt(s2)), f[band], h[band])


# ------------------------------------------------------------------ process (figs. 6-8)
def detect_steps(command_v, min_jump_v: float = 0.02) -> np.ndarray:
    """Sample indices where the command jumps by more than ``min_jump_v`` (the first sample after)."""
    u = _as1d("command_v", command_v)
    d = np.diff(u)
    return np.nonzero(np.abs(d) > min_jump_v)[0] + 1


@dataclass(frozen=True)
class StepFit(_EstimatesTable):
    pm0_pa: float  #: pressure before the step
    pm1_pa: float  #: pressure after the step
    dq_m3s: float  #: flow step
    ri: Estimate  #: Pa s/m^3
    tau: Estimate  #: s
    t_s: np.ndarray = field(repr=False)  #: time from the step
    pm_pa: np.ndarray = field(repr=False)  #: measured pressure
    model_pa: np.ndarray = field(repr=False)  #: fitted first-order response
    #: fitted (noise-free) flow step, the model's input
    q_model_m3s: np.ndarray | None = field(repr=False, default=None)

    @property
    def pm_mid_pa(self) -> float:
        """Pressure whose linearisation the finite step measures: ((sqrt P0 + sqrt P1)/2)^2 (eq. 17)."""
        return (0.5 * (math.sqrt(max(self.pm0_pa, 0.0)) + math.sqrt(max(self.pm1_pa, 0.0)))) ** 2

    def to_dict(self) -> dict:
        return {"pm0_pa": self.pm0_pa, "pm1_pa": self.pm1_pa, "pm_mid_pa": self.pm_mid_pa, "dq_m3s": self.dq_m3s,
                "ri": self.ri.to_dict(), "tau": self.tau.to_dict()}


def fit_step(t_s, pm_pa, flow_m3s, k_step: int, before: int, after: int) -> StepFit:
    """First-order response p = p_base + ri * LPF_tau(q - q_base) to the measured flow around one step."""
    t = np.asarray(t_s, dtype=float)
    p = np.asarray(pm_pa, dtype=float)
    q = np.asarray(flow_m3s, dtype=float)
    a, b = max(k_step - before, 0), min(k_step + after, t.size)
    if k_step - a < 10 or b - k_step < 10:
        raise ParameterError("step", int(k_step), "a step with data before and after it")
    dt = float(np.median(np.diff(t)))
    tt, pp, qq = t[a:b] - t[k_step], p[a:b], q[a:b]
    pre = slice(0, k_step - a)
    post = slice(b - a - (after // 3), b - a)
    q_base, p_base0 = float(qq[pre].mean()), float(pp[pre].mean())
    dq = float(qq[post].mean() - q_base)
    dp0 = float(pp[post].mean() - p_base0)
    if abs(dq) <= 0:
        raise ParameterError("flow_m3s", "no flow step", "a flow change at each command step")
    ri0 = dp0 / dq
    qq = _flow_step_model(tt, qq, q_base, dq)  # noise-free input: flow-meter noise would bias tau upwards

    def model(par):
        ri, log_tau, pb = par
        tau = math.exp(log_tau)
        al = math.exp(-dt / tau)
        # p[k+1] = al p[k] + (1 - al) ri q[k]: the flow of a period raises the pressure sampled after it
        resp = scipy.signal.lfilter([0.0, 1 - al], [1, -al], qq - q_base)
        return pb + ri * resp

    best: Any = None  # scipy.optimize.OptimizeResult (scipy ships no stubs)
    for tau0 in (1e-4, 1e-3, 1e-2):
        sol = scipy.optimize.least_squares(lambda par: model(par) - pp, [ri0, math.log(tau0), p_base0],
                                           x_scale=[abs(ri0), 1.0, max(abs(dp0), 1.0)])
        if best is None or sol.cost < best.cost:
            best = sol
    j = best.jac
    s2 = 2 * best.cost / max(pp.size - 3, 1)
    cov = np.linalg.pinv(j.T @ j) * s2
    ri, log_tau, pb = best.x
    tau = math.exp(log_tau)
    return StepFit(p_base0, float(pp[post].mean()), dq,
                   Estimate(float(ri), float(math.sqrt(max(cov[0, 0], 0))), "Pa s/m^3"),
                   Estimate(tau, tau * float(math.sqrt(max(cov[1, 1], 0))), "s"), tt, pp, model(best.x), qq)


def _flow_step_model(t, q, q_base, dq):
    """Fit the flow around a step by a second-order rise held at its first peak (the armature moving the
    play up, then reversing by less than the play), and return the fitted, noise-free flow."""
    after = t >= 0

    def shape(par):
        w, xi, t0 = math.exp(par[0]), min(max(par[1], 0.02), 0.99), par[2]
        tau = np.clip(t - t0, 0.0, None)
        wd = w * math.sqrt(1 - xi * xi)
        t_peak = math.pi / wd
        tau = np.minimum(tau, t_peak)
        r = 1 - np.exp(-xi * w * tau) * (np.cos(wd * tau) + xi / math.sqrt(1 - xi * xi) * np.sin(wd * tau))
        return r / max(r[-1], 1e-12) if r[-1] > 0 else r

    def res(par):
        return (q_base + par[3] * shape(par) - q)[after | (t > -0.002)]

    best = None
    for w0 in (2 * math.pi * 150, 2 * math.pi * 400):
        sol = scipy.optimize.least_squares(res, [math.log(w0), 0.3, 0.0, dq],
                                           bounds=([math.log(2 * math.pi * 5), 0.02, -1e-4, -np.inf],
                                                   [math.log(2 * math.pi * 5e3), 0.99, 2e-3, np.inf]),
                                           x_scale=[1.0, 0.1, 1e-4, abs(dq)])
        if best is None or sol.cost < best.cost:
            best = sol
    return q_base + best.x[3] * shape(best.x)


def fit_process_steps(t_s, pm_pa, flow_m3s, command_v, min_jump_v: float = 0.02,
                      before_s: float = 0.02, after_s: float = 0.05) -> list[StepFit]:
    """Detect the command steps of a step series and fit each (first order, gain ri and tau)."""
    t = _as1d("t_s", t_s, min_size=100)
    p = _as1d("pm_pa", pm_pa, t.size)
    q = _as1d("flow_m3s", flow_m3s, t.size)
    u = _as1d("command_v", command_v, t.size)
    dt = float(np.median(np.diff(t)))
    steps = detect_steps(u, min_jump_v)
    if steps.size < 3:
        raise ParameterError("command_v", f"{steps.size} steps", "a series of at least 3 command steps")
    before, after = int(round(before_s / dt)), int(round(after_s / dt))
    gaps = np.diff(steps) * dt
    if np.any(gaps < 0.5 * after_s):
        raise ParameterError("command_v", f"{int(np.sum(gaps < 0.5 * after_s))} jumps less than "
                             f"{500 * after_s:g} ms apart", "a step series (steps held at least "
                             f"{1000 * after_s:g} ms, moves between levels as ramps)")
    fits = []
    for k, s in enumerate(steps):
        nxt = steps[k + 1] if k + 1 < steps.size else t.size
        prv = steps[k - 1] if k > 0 else 0
        fits.append(fit_step(t, p, q, int(s), min(before, int(s - prv) - 1), min(after, int(nxt - s))))
    return fits


@dataclass(frozen=True)
class ProcessFit(_EstimatesTable):
    exponent: Estimate  #: n of ri = c Pm0^n (0.5 expected, eq. 17)
    coefficient: Estimate  #: c (Pa^(1-n) s/m^3)
    alpha: Estimate  #: 2 / c when n is fixed at 0.5: the load's alpha (m^3/s/Pa^0.5)
    nu: Estimate  #: tau / ri (m^3/Pa), eq. 18
    tau_ri_exponent: Estimate  #: m of tau = k ri^m (1 expected: tau proportional to ri)
    steps: tuple[StepFit, ...] = field(repr=False)
    log_cov: np.ndarray | None = field(default=None, repr=False)  #: covariance of (n, ln c) of the power law

    def ri_at(self, pm_pa: float) -> Estimate:
        """ri = c Pm^n at ``pm_pa`` with its standard error (the power law's covariance, first order)."""
        v = self.coefficient.value * pm_pa ** self.exponent.value
        if self.log_cov is None:
            return Estimate(v, float("nan"), "Pa s/m^3")
        j = np.array([math.log(pm_pa), 1.0])
        return Estimate(v, v * float(math.sqrt(max(j @ self.log_cov @ j, 0.0))), "Pa s/m^3")

    def to_dict(self) -> dict:
        return {"exponent": self.exponent.to_dict(), "coefficient": self.coefficient.to_dict(),
                "alpha": self.alpha.to_dict(), "nu": self.nu.to_dict(),
                "tau_ri_exponent": self.tau_ri_exponent.to_dict(),
                "steps": [s.to_dict() for s in self.steps]}

    def plot(self, ax=None):
        """Fig. 7: amplitude of each pressure step (same flow step) vs Pm0 (+) and the fitted power law (dotted)."""
        ax = _new_axes(ax)
        dq = float(np.median([s.dq_m3s for s in self.steps]))
        pm = np.array([s.pm_mid_pa for s in self.steps])
        amp = np.array([s.ri.value for s in self.steps]) * dq
        ax.plot(pm * 1e-3, amp * 1e-3, "+", ms=9, color="k", label="steps (ri × median flow step)")
        grid = np.linspace(0, pm.max() * 1.05, 200)
        ax.plot(grid * 1e-3, self.coefficient.value * grid ** self.exponent.value * dq * 1e-3, ":", lw=2,
                label=f"ri ∝ Pm0^n, n = {self.exponent.value:.3f} ± {self.exponent.stderr:.3f}")
        ax.set_xlabel("Pressure Pm0 (kPa)")
        ax.set_ylabel("Pressure step amplitude (kPa)")
        ax.set_xlim(left=0)
        ax.set_ylim(bottom=0)
        ax.legend()
        return ax


def fit_process(steps: list[StepFit], min_pressure_pa: float = 1.0) -> ProcessFit:
    """Square-root law of ri against Pm0 and tau proportional to ri, from fitted steps (weighted)."""
    use = [s for s in steps if s.pm_mid_pa > min_pressure_pa and s.ri.value > 0 and s.tau.value > 0]
    if len(use) < 3:
        raise ParameterError("steps", len(use), f"at least 3 steps above {min_pressure_pa:g} Pa")
    lp = np.log([s.pm_mid_pa for s in use])
    lr = np.log([s.ri.value for s in use])
    wr = 1.0 / np.maximum([s.ri.rel() for s in use], 1e-6)
    m = np.column_stack([lp, np.ones_like(lp)])
    (n, lc), cov, _ = _lstsq_cov(m * wr[:, None], lr * wr)
    c = math.exp(lc)
    # alpha with n fixed at 0.5: ri = (2/alpha) sqrt(P)
    y = np.array([s.ri.value for s in use]) / np.sqrt([s.pm_mid_pa for s in use])
    w2 = 1.0 / np.maximum([s.ri.rel() for s in use], 1e-6) ** 2
    c_half = float(np.sum(w2 * y) / np.sum(w2))
    c_half_se = float(math.sqrt(np.sum(w2 * (y - c_half) ** 2) / max(len(use) - 1, 1) / np.sum(w2)))
    alpha = 2.0 / c_half
    ri = np.array([s.ri.value for s in use])
    tau = np.array([s.tau.value for s in use])
    sig = np.maximum([s.tau.stderr for s in use], 1e-3 * tau)
    (nu,), cov_nu, _ = _lstsq_cov((ri / sig)[:, None], tau / sig)  # tau = nu ri, weighted
    wt = tau / sig
    (mexp, _), cov_m, _ = _lstsq_cov(np.column_stack([np.log(ri), np.ones_like(ri)]) * wt[:, None], np.log(tau) * wt)
    return ProcessFit(Estimate(float(n), float(math.sqrt(cov[0, 0]))),
                      Estimate(c, c * float(math.sqrt(cov[1, 1]))),
                      Estimate(alpha, alpha * c_half_se / c_half, "m^3/s/Pa^0.5"),
                      Estimate(float(nu), float(math.sqrt(cov_nu[0, 0])), "m^3/Pa"),
                      Estimate(float(mexp), float(math.sqrt(cov_m[0, 0]))), tuple(use), np.asarray(cov))


__all__ = [
    "Estimate", "KvFit", "flow_law", "fit_kv", "ValveFit", "fit_valve_characteristic", "ArmatureFit",
    "empirical_frf", "fit_armature", "detect_steps", "StepFit", "fit_step", "fit_process_steps", "ProcessFit",
    "fit_process",
]
