"""Friction in the loop: describing function of the valve's play and limit-cycle prediction.

The valve's friction is a play (backlash) of total width w (mA) on the armature
output (the rig model, paper III.A.4). Its first-harmonic describing function
N(a) for a sinusoid of amplitude a > w/2 at its input is python-control's
``friction_backlash_nonlinearity(w)``; it has unit slope, so the loop's linear
part is exactly L(s) = C(s) H(s) of :mod:`artmouth.regulate.linear` and a
limit cycle of amplitude a (mA at the play input) and frequency w0 is predicted
where L(j w0) = -1 / N(a) (the paper's first-harmonic analysis in the Nichols
plane, after its ref. 8).

With a dither the play sees the slow signal plus the armature's periodic
response to the dither. :class:`DitheredPlay` computes the first harmonic of the
play's output for the slow sinusoid in the presence of that periodic waveform
(a dual-input describing function) numerically, from the armature's steady
response to the actual dither shape; for a sinusoidal dither of amplitude d it
tends to the play of width max(w - 2 d, 0), which the tests check. It assumes the
dither much faster than the cycle (ratio ~200). With the paper's 240 Hz dither
and a loop whose crossover is near 60-120 Hz that assumption fails: the time
simulation then shows sub-harmonic cycles (120 Hz, 80 Hz) or, with the dither
notch eating the phase margin, a large 60 Hz cycle that this analysis does not
predict; :attr:`LimitCycleAnalysis.notes` flags such loops.

Stability of a predicted limit cycle follows Loeb's criterion, counted on the
Nyquist curve of L: a cycle is stable if a slightly larger amplitude moves the
critical point -1/N out of the encircled region (the oscillation decays back)
and a slightly smaller one moves it in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np
import scipy.optimize

from artmouth.errors import ParameterError
from artmouth.plant.parameters import RigParameters
from artmouth.regulate import linear as lin
from artmouth.regulate.settings import ControllerSettings


# ------------------------------------------------------------------ nonlinearities
def play_nonlinearity(width_ma: float) -> ct.DescribingFunctionNonlinearity:
    """The friction play of total width ``width_ma`` (python-control's backlash)."""
    if not (math.isfinite(width_ma) and width_ma > 0):
        raise ParameterError("play width", width_ma, "a finite width > 0 mA")
    return ct.friction_backlash_nonlinearity(float(width_ma))


def _play_outputs(x: np.ndarray, width: float, z0: np.ndarray) -> np.ndarray:
    """Play operator along axis 1 of x (one row per amplitude), vectorised over rows."""
    half = 0.5 * width
    z = z0.copy()
    out = np.empty_like(x)
    for k in range(x.shape[1]):
        xk = x[:, k]
        z = np.minimum(np.maximum(z, xk - half), xk + half)
        out[:, k] = z
    return out


def armature_dither_waveform(rig: RigParameters, settings: ControllerSettings, n: int = 256) -> np.ndarray:
    """One period (``n`` samples) of the armature's steady response to the dither, at the play input (mA).

    The command dither (square or sine, amplitude in V) goes through the amplifier
    (mA/V) and the armature A(s); the periodic response is summed over the odd
    harmonics of the square (up to the 31st).
    """
    amp_v = settings.dither_amplitude_v if settings.dither_shape != "none" else 0.0
    if amp_v <= 0:
        return np.zeros(n)
    f = settings.dither_frequency_hz
    a = lin.armature_tf(rig)
    phi = 2 * math.pi * np.arange(n) / n
    wave = np.zeros(n)
    harmonics = [(1, 1.0)] if settings.dither_shape == "sine" else [(k, 4.0 / (math.pi * k)) for k in range(1, 32, 2)]
    for k, c in harmonics:
        g = complex(np.squeeze(a(2j * math.pi * f * k)))
        wave += c * abs(g) * np.sin(k * phi + np.angle(g))
    return rig.amplifier.gain_ma_per_v * amp_v * wave


class DitheredPlay(ct.DescribingFunctionNonlinearity):
    """Play of width ``width_ma`` seen by a slow sinusoid while a periodic ``dither`` (mA) is added.

    ``dither`` is one period of the waveform at the play input (e.g.
    :func:`armature_dither_waveform`); ``ratio`` is the dither-to-signal frequency
    ratio used for the computation (non-integer, large: the dither is fast). The
    describing function is tabulated once on a log grid of amplitudes and
    interpolated; below the effective threshold it is 0.
    """

    def __init__(self, width_ma: float, dither: np.ndarray, ratio: float = 211.37,
                 cycles: int = 4, samples_per_dither: int = 16, grid: int = 160, a_max_factor: float = 200.0):
        super().__init__()
        if not (math.isfinite(width_ma) and width_ma > 0):
            raise ParameterError("play width", width_ma, "a finite width > 0 mA")
        self.width = float(width_ma)
        self.dither = np.asarray(dither, dtype=float)
        self.dither_amplitude = 0.5 * float(np.ptp(self.dither)) if self.dither.size else 0.0
        self.center = 0.0
        self.ratio = float(ratio)
        n = int(round(ratio * samples_per_dither))  # samples per slow cycle
        theta = 2 * math.pi * np.arange(cycles * n) / n
        dphase = (np.arange(cycles * n) * ratio / n) % 1.0
        d = np.interp(dphase * self.dither.size, np.arange(self.dither.size + 1),
                      np.r_[self.dither, self.dither[:1]]) if self.dither.size else np.zeros_like(theta)
        self._amps = np.geomspace(1e-3 * self.width, a_max_factor * self.width, grid)
        x = self._amps[:, None] * np.sin(theta)[None, :] + d[None, :]
        z = _play_outputs(x, self.width, np.zeros(grid))
        last = slice(2 * n, cycles * n)  # after two slow cycles of transient
        s, c = np.sin(theta[last]), np.cos(theta[last])
        zl = z[:, last] - z[:, last].mean(axis=1, keepdims=True)
        b1 = 2 * (zl * s).mean(axis=1)
        a1 = 2 * (zl * c).mean(axis=1)
        self._n = (b1 + 1j * a1) / self._amps
        self._n[np.abs(self._n) < 1e-6] = 0.0

    def __call__(self, x):  # quasi-static effective play (slow signals), for time-domain use
        half = max(0.5 * self.width - self.dither_amplitude, 0.0)
        if x - self.center > half:
            self.center = x - half
        elif x - self.center < -half:
            self.center = x + half
        return self.center

    def _isstatic(self):
        return False

    def describing_function(self, A):
        if A < 0:
            raise ValueError("cannot evaluate describing function for A < 0")
        if A <= self._amps[0]:
            return complex(self._n[0])
        if A >= self._amps[-1]:
            return complex(self._n[-1])
        la = np.log(self._amps)
        return complex(np.interp(math.log(A), la, self._n.real) + 1j * np.interp(math.log(A), la, self._n.imag))

    @property
    def threshold_ma(self) -> float:
        """Smallest amplitude with a non-zero describing function (mA)."""
        nz = np.nonzero(np.abs(self._n) > 0)[0]
        return float(self._amps[nz[0]]) if nz.size else float("inf")


def loop_nonlinearity(rig: RigParameters, settings: ControllerSettings | None = None,
                      pm0_pa: float | None = None) -> ct.DescribingFunctionNonlinearity:
    """The valve's play at the rig's supply pressure, dithered if ``settings`` has a dither."""
    width = rig.valve.hysteresis_width_ma(rig.supply.p1_rel_bar)
    if width <= 0:
        raise ParameterError("rig.valve.hysteresis_ma", width,
                             "> 0 mA (friction on) for a describing-function analysis")
    if settings is not None and settings.dither_shape != "none" and settings.dither_amplitude_v > 0:
        return DitheredPlay(width, armature_dither_waveform(rig, settings))
    return play_nonlinearity(width)


# ------------------------------------------------------------------ limit cycles
@dataclass(frozen=True)
class LimitCycle:
    """A predicted limit cycle: L(j w) = -1/N(a)."""

    amplitude_ma: float  #: first-harmonic amplitude at the play input (armature output, mA)
    frequency_hz: float
    stable: bool  #: Loeb's criterion: a stable cycle is the one observed
    pressure_amplitude_pa: float  #: first-harmonic amplitude of the mouth pressure (Pa)
    current_amplitude_ma: float  #: first-harmonic amplitude of the coil current (mA)
    command_amplitude_v: float  #: first-harmonic amplitude of the command (V)

    def to_dict(self) -> dict:
        return dict(self.__dict__)


@dataclass(frozen=True)
class LimitCycleAnalysis:
    """Describing-function analysis of the loop at one operating point."""

    pm0_pa: float
    loop: ct.TransferFunction
    nonlinearity: ct.DescribingFunctionNonlinearity
    amplitudes_ma: np.ndarray
    n_values: np.ndarray  #: N(a) on ``amplitudes_ma``
    cycles: tuple[LimitCycle, ...] = field(default_factory=tuple)
    notes: tuple[str, ...] = field(default_factory=tuple)  #: where the analysis' assumptions are strained

    @property
    def oscillates(self) -> bool:
        """True if a stable limit cycle is predicted."""
        return any(c.stable for c in self.cycles)

    @property
    def predicted(self) -> LimitCycle | None:
        """The stable limit cycle of largest amplitude (what the rig settles into), or None."""
        stable = [c for c in self.cycles if c.stable]
        return max(stable, key=lambda c: c.amplitude_ma) if stable else None

    def to_dict(self) -> dict:
        p = self.predicted
        return {"pm0_pa": self.pm0_pa, "oscillates": self.oscillates, "linear_loop_stable": self.linear_loop_stable,
                "predicted": p.to_dict() if p else None, "cycles": [c.to_dict() for c in self.cycles],
                "notes": list(self.notes)}

    @property
    def linear_loop_stable(self) -> bool:
        """The loop without friction (N = 1) is stable."""
        return lin.is_stable(ct.feedback(self.loop, 1))


def _nyquist_curve(loop: ct.TransferFunction, omega: np.ndarray) -> np.ndarray:
    """Closed Nyquist curve of L: the positive-frequency response (python-control), its mirror, and
    the small right-half-plane arc s = w_min e^(j theta) around the origin (integrator indentation)."""
    resp = ct.frequency_response(loop, omega)
    vals = np.asarray(resp.complex).ravel()
    theta = np.linspace(-math.pi / 2, math.pi / 2, 181)
    arc = np.asarray(loop(omega[0] * np.exp(1j * theta))).ravel()
    return np.concatenate([arc, vals, np.conj(vals[::-1])])


def _encircled(curve: np.ndarray, point: complex) -> bool:
    """Whether the closed curve winds around ``point`` (open-loop stable L: encircled = unstable)."""
    closed = np.r_[curve, curve[:1]]
    ang = np.unwrap(np.angle(closed - point))
    return abs(ang[-1] - ang[0]) > math.pi


def predict_limit_cycles(rig: RigParameters, pm0_pa: float, controller: ControllerSettings | lin.PIGains,
                         nonlinearity: ct.DescribingFunctionNonlinearity | None = None,
                         omega: np.ndarray | None = None, amplitudes_ma: np.ndarray | None = None,
                         delay_s: float | None = None) -> LimitCycleAnalysis:
    """Intersections of L(jw) with -1/N(a) (python-control ``describing_function_response``), refined and
    classified by Loeb's criterion. ``nonlinearity`` defaults to the rig's play, dithered when the
    controller settings have a dither. ``delay_s`` defaults to the sampled loop's zero-order hold,
    half a control period (20 us at 25 kHz), which the rig the prediction is compared with has."""
    if delay_s is None:
        delay_s = 0.5 / rig.loop.control_rate_hz
    gains = lin.controller_gains(controller, rig, pm0_pa)
    loop = lin.open_loop_tf(rig, pm0_pa, gains, delay_s)
    settings = controller if isinstance(controller, ControllerSettings) else None
    f = nonlinearity if nonlinearity is not None else loop_nonlinearity(rig, settings)
    width = getattr(f, "width", getattr(f, "b", None))
    threshold = getattr(f, "threshold_ma", 0.5 * width if width else 1e-3)
    if amplitudes_ma is None:
        amplitudes_ma = threshold * np.geomspace(1.0 + 1e-4, 300.0, 160)
    if omega is None:
        omega = 2 * math.pi * np.geomspace(0.05, 5e3, 800)
    resp = ct.describing_function_response(loop, f, amplitudes_ma, omega=omega, refine=False, warn_nyquist=False)
    n_vals = np.array([complex(f.describing_function(a)) for a in amplitudes_ma])
    curve = _nyquist_curve(loop, omega)
    k_play = rig.amplifier.gain_ma_per_v
    cycles = []
    for a0, w0 in resp.intersections:
        a, w = _refine(loop, f, a0, w0, amplitudes_ma, omega)
        n_lo = f.describing_function(a * 0.97)
        n_hi = f.describing_function(a * 1.03)
        in_lo = abs(n_lo) > 0 and _encircled(curve, -1.0 / n_lo)
        in_hi = abs(n_hi) > 0 and _encircled(curve, -1.0 / n_hi)
        c_jw = complex(np.squeeze(lin.controller_tf(gains)(1j * w)))
        a_jw = complex(np.squeeze(lin.armature_tf(rig)(1j * w)))
        e_kpa = a / abs(k_play * c_jw * a_jw)  # error amplitude that drives amplitude a at the play
        cycles.append(LimitCycle(amplitude_ma=float(a), frequency_hz=float(w / (2 * math.pi)),
                                 stable=bool(in_lo and not in_hi), pressure_amplitude_pa=float(1e3 * e_kpa),
                                 current_amplitude_ma=float(a / abs(a_jw)),
                                 command_amplitude_v=float(e_kpa * abs(c_jw))))
    cycles.sort(key=lambda c: c.amplitude_ma)
    notes = []
    if isinstance(f, DitheredPlay) and settings is not None:
        fd = settings.dither_frequency_hz
        mag = float(np.abs(np.squeeze(loop(1j * math.pi * fd))))
        if mag > 0.5:
            notes.append(f"the dither ({fd:g} Hz) is not much faster than the loop (|L| = {mag:.2f} at {fd / 2:g} Hz): "
                         "it can entrain sub-harmonic cycles (fd/2, fd/3) that this analysis does not see")
        pm_deg = float(ct.stability_margins(loop)[1])
        if np.isfinite(pm_deg) and pm_deg < 20.0:
            notes.append(f"phase margin {pm_deg:.0f} deg: the lag the dithered play keeps at cycle frequencies near "
                         f"{fd:g}/4 Hz (dither not much faster than the cycle) can still destabilise the loop")
    if not lin.is_stable(ct.feedback(loop, 1)):
        notes.append("the loop is unstable without friction: the oscillation grows until the valve saturates")
    return LimitCycleAnalysis(float(pm0_pa), loop, f, np.asarray(amplitudes_ma), n_vals, tuple(cycles), tuple(notes))


def _refine(loop, f, a0, w0, amps, omega):
    """Solve L(jw) N(a) = -1 near a coarse intersection, within one grid step of it."""
    ia = int(np.clip(np.searchsorted(amps, a0), 1, amps.size - 1))
    iw = int(np.clip(np.searchsorted(omega, w0), 1, omega.size - 1))
    lo = [math.log(amps[max(ia - 2, 0)]), math.log(omega[max(iw - 2, 0)])]
    hi = [math.log(amps[min(ia + 1, amps.size - 1)]), math.log(omega[min(iw + 1, omega.size - 1)])]

    def res(x):
        v = 1.0 + complex(np.squeeze(loop(1j * math.exp(x[1])))) * f.describing_function(math.exp(x[0]))
        return [v.real, v.imag]

    x0 = np.clip([math.log(a0), math.log(w0)], lo, hi)
    try:
        sol = scipy.optimize.least_squares(res, x0, bounds=(lo, hi), xtol=1e-12, ftol=1e-12)
        if np.hypot(*sol.fun) < np.hypot(*res(x0)):
            return math.exp(sol.x[0]), math.exp(sol.x[1])
    except ValueError:
        pass
    return float(a0), float(w0)


# ------------------------------------------------------------------ measurement
@dataclass(frozen=True)
class Oscillation:
    """Dominant periodic component of a signal (first harmonic)."""

    amplitude: float
    frequency_hz: float
    rms: float  #: rms of the detrended signal

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def measure_oscillation(t_s: np.ndarray, y: np.ndarray, f_min_hz: float = 1.0) -> Oscillation:
    """First-harmonic amplitude and frequency of the strongest oscillation above ``f_min_hz``.

    Linear trend removed; the peak of the Hann-windowed spectrum is refined by a
    least-squares sine fit (frequency, phase, amplitude).
    """
    t = np.asarray(t_s, dtype=float)
    y = np.asarray(y, dtype=float)
    if t.size < 16 or t.size != y.size:
        raise ParameterError("signal", t.size, "at least 16 samples, times and values of equal length")
    y = y - np.polyval(np.polyfit(t - t[0], y, 1), t - t[0])
    dt = float(np.median(np.diff(t)))
    spec = np.abs(np.fft.rfft(y * np.hanning(y.size)))
    freqs = np.fft.rfftfreq(y.size, dt)
    spec[freqs < f_min_hz] = 0.0
    k = int(np.argmax(spec))
    f0 = float(freqs[k])
    if f0 <= 0:
        return Oscillation(0.0, float("nan"), float(np.std(y)))

    def model(p):
        w = 2 * math.pi * p[0]
        return p[1] * np.sin(w * t) + p[2] * np.cos(w * t)

    df = freqs[1] - freqs[0]
    w = 2 * math.pi * f0
    m = np.column_stack([np.sin(w * t), np.cos(w * t)])
    ab = np.linalg.lstsq(m, y, rcond=None)[0]
    sol = scipy.optimize.least_squares(lambda p: model(p) - y, [f0, ab[0], ab[1]],
                                       bounds=([max(f0 - df, 1e-9), -np.inf, -np.inf], [f0 + df, np.inf, np.inf]))
    return Oscillation(float(np.hypot(sol.x[1], sol.x[2])), float(sol.x[0]), float(np.std(y)))


__all__ = [
    "play_nonlinearity", "armature_dither_waveform", "DitheredPlay", "loop_nonlinearity", "LimitCycle",
    "LimitCycleAnalysis", "predict_limit_cycles", "Oscillation", "measure_oscillation",
]
