"""Harmonic balance of the recorder kernel, with alternating frequency-time (AFT) evaluation of the source.

The periodic solution of the compiled loop (:mod:`artmouth.kernels.recorder`, jet ``stability``) is
sought as the Fourier series of the acoustic flow through the window, Q(t) = sum_h 2 Re(Q_h e^{i h w t})
(m^3/s), h = 1..H, and its angular frequency w (rad/s); the phase condition Im Q_1 = 0 fixes the
time origin.

What is shared with the time-domain kernel (one import path, nothing re-derived from the equations):

* every coefficient comes from the ``params`` array that :class:`~artmouth.instruments.recorder.RecorderModel`
  builds for the kernel (``P_*`` slots): the modal sections b0, a1, a2, the microphone gains, the jet
  taps s_k, w_k, their delay per jet velocity P_JFIR_C, the leak P_XI_A, P_DIRECT, P_SIGN, P_Y0,
  P_INV_BJ, P_SRC, P_LOSS, P_BLSRC, the decimation FIR;
* the linear parts are the kernel's own difference equations evaluated exactly at z = exp(i h w T),
  T the internal step: Y_m(z) = b0 (1 - z^-2)/(1 + a1 z^-1 + a2 z^-2) (each bilinear modal section,
  DF2T), the one-sample delay of the jet's input (v = Q[k-1]/Sm), the leaky integrator
  xi_k = a xi_(k-1) + T v_k, the jet FIR with the kernel's integer offsets and linear-interpolation
  weights (i_k, f_k of ``_jet_taps``), the direct term, the first difference of the tanh times fs and
  the cubic B-spline spreading over 4 samples;
* the non-linear parts are evaluated in time on N points per period by the kernel's own compiled
  scalar functions: ``fast_tanh`` (the clipped [7/6] Pade tanh), ``_g_tanh`` (the antiderivative that
  places each step's change at its centroid c) and ``_b3`` (the B-spline weights), with the
  vortex loss P_LOSS * Q|Q|.

What is not the kernel's (stated, measured by tests/instruments/test_branches.py against holds of the
kernel): the jet velocity is the steady Bernoulli one, Uj = sqrt(2 Pm/rho) = theta f1 W, constant over
the period (the kernel's windway, with back action, makes Uj follow the window pressure by a few
tenths of a percent, which modulates the taps' delays and the source strength); the noise is off;
the centroid c and the jet delays use the exact period, not the kernel's sample grid.
"""

from __future__ import annotations

import math

import numpy as np

from artmouth.kernels import recorder as K

from ..recorder import RecorderModel, decimation_taps

_TANH = np.frompyfunc(K.fast_tanh, 1, 1)
_G = np.frompyfunc(K._g_tanh, 2, 1)
_B3 = np.frompyfunc(K._b3, 1, 1)


def _f(a) -> np.ndarray:
    return np.asarray(a, dtype=float)


class PeriodicModel:
    """The kernel's loop at a constant mouth pressure, as a harmonic-balance residual.

    ``model``: a :class:`RecorderModel` with the ``stability`` jet (its ``params`` are read, never
    copied into other constants). ``harmonics`` H and ``points`` N (time samples per period, >= 4H).
    """

    def __init__(self, model: RecorderModel, harmonics: int = 24, points: int = 256):
        if model.params[K.P_JFIR_N] <= 0:
            from artmouth.errors import ParameterError

            raise ParameterError("geometry", model.geometry.name,
                                 "a head whose jet comes from its linear stability (jet.model: stability)")
        self.model = model
        p = model.params
        self.p = p
        self.H = int(harmonics)
        self.N = int(points)
        self.h = np.arange(1, self.H + 1)
        self.fs = p[K.P_FS]
        self.T = p[K.P_DT]
        nm = int(p[K.P_NMODES])
        base = K.P_MODE0 + K.MODE_STRIDE * np.arange(nm)
        self.b0, self.a1, self.a2, self.gmic = p[base], p[base + 1], p[base + 2], p[base + 3]
        nj = int(p[K.P_JFIR_N])
        self.s_k = p[K.P_JFIR0:K.P_JFIR0 + 2 * nj:2].copy()
        self.w_k = p[K.P_JFIR0 + 1:K.P_JFIR0 + 2 * nj:2].copy()
        self.fir = decimation_taps(model.oversampling)
        self.f1 = model.f1_hz
        self.W = model.W_m
        self.q_scale = 1e-4  # m^3/s: unknowns are Q_h / q_scale
        j = np.arange(self.N)
        self.E = np.exp(2j * np.pi * np.outer(j, self.h) / self.N)  # N x H: e^{i h w t_j}

    # ---- operating point ----------------------------------------------------------------------
    def jet_velocity(self, theta: float) -> float:
        """Steady Bernoulli jet velocity (m/s) at the dimensionless velocity theta = Uj/(f1 W)."""
        return float(theta) * self.f1 * self.W

    def pm(self, theta: float) -> float:
        """Mouth pressure (Pa) of theta."""
        return float(self.model.pm_for_theta(theta))

    # ---- linear operators at z_h = exp(i h w T) -------------------------------------------------
    def _z(self, w: float, s: complex = 0.0) -> np.ndarray:
        return np.exp((s + 1j * self.h * w) * self.T)

    def resonator(self, z: np.ndarray) -> np.ndarray:
        """Sum of the kernel's bilinear modal sections, Q/dp (m^3 s^-1 Pa^-1), at z."""
        zi = 1.0 / z[:, None]
        return np.sum(self.b0 * (1.0 - zi ** 2) / (1.0 + self.a1 * zi + self.a2 * zi ** 2), axis=1)

    def microphone(self, z: np.ndarray) -> np.ndarray:
        """Microphone pressure per window pressure (Pa/Pa) at z, decimation FIR included."""
        zi = 1.0 / z[:, None]
        ym = self.b0 * (1.0 - zi ** 2) / (1.0 + self.a1 * zi + self.a2 * zi ** 2)
        mic = np.sum(self.gmic * ym * (1.0 - zi), axis=1)
        if len(self.fir):
            k = np.arange(len(self.fir))
            mic = mic * (np.exp(-np.log(z)[:, None] * k[None, :]) @ self.fir)
        return mic

    def jet(self, z: np.ndarray, uj: float) -> np.ndarray:
        """eta/Q (m per m^3/s) at z: leaky displacement integral, taps and direct term of the kernel."""
        p = self.p
        per = p[K.P_JFIR_C] / uj
        dk = np.clip(self.s_k * per - (1.0 + p[K.P_BLSRC]), 0.0, K.MAX_DELAY)
        i = np.floor(dk)
        f = dk - i
        lz = np.log(z)[:, None]
        taps = (self.w_k * ((1.0 - f) * np.exp(-lz * i) + f * np.exp(-lz * (i + 1.0)))).sum(axis=1)
        xi = p[K.P_DT] * p[K.P_INV_SM] / (z - p[K.P_XI_A])  # xi_k = a xi_(k-1) + T Q_(k-1)/Sm
        if p[K.P_RECEPT] > 0.0:
            return -p[K.P_SIGN] * (taps - p[K.P_DIRECT]) * xi
        return p[K.P_SIGN] * p[K.P_H] / uj * taps * xi * (z - p[K.P_XI_A]) / (p[K.P_DT] * z)  # pragma: no cover

    def spreading(self, z: np.ndarray) -> np.ndarray:
        """Source per change of tanh at c = 1/2 (Pa s / m / unit): fs (1 - z^-1) and the B-spline."""
        zi = 1.0 / z
        if self.p[K.P_BLSRC] > 0.0:
            b = K._b3(1.5) + K._b3(0.5) * zi + K._b3(0.5) * zi ** 2 + K._b3(1.5) * zi ** 3
        else:
            b = np.ones_like(z)
        return self.p[K.P_SRC] * self.fs * (1.0 - zi) * b

    # ---- time signals -----------------------------------------------------------------------------
    def to_time(self, c: np.ndarray) -> np.ndarray:
        """Samples on the N-point period grid of sum_h 2 Re(c_h e^{i h w t})."""
        full = np.zeros(self.N // 2 + 1, dtype=complex)
        full[1:self.H + 1] = c
        return np.fft.irfft(full, self.N) * self.N

    def to_freq(self, x: np.ndarray) -> np.ndarray:
        """Coefficients c_h (h = 1..H) of N periodic samples (x = sum 2 Re(c_h e^{i h w t}) + mean)."""
        return np.fft.rfft(x)[1:self.H + 1] / self.N

    def _columns_to_freq(self, a: np.ndarray) -> np.ndarray:
        """:meth:`to_freq` of each column of ``a`` (FFTs: small BLAS products are slow when threaded)."""
        return np.fft.fft(a, axis=0)[1:self.H + 1] / self.N

    def unpack(self, x: np.ndarray) -> tuple[float, np.ndarray]:
        """``x = [w/w1, Re Q1, Re Q2, Im Q2, ...]/q_scale`` -> (w rad/s, Q_h m^3/s)."""
        w = x[0] * 2.0 * math.pi * self.f1
        q = np.empty(self.H, dtype=complex)
        q[0] = x[1]
        q[1:] = x[2::2] + 1j * x[3::2]
        return w, q * self.q_scale

    def pack(self, w: float, q: np.ndarray) -> np.ndarray:
        qs = np.asarray(q) / self.q_scale
        x = np.empty(2 * self.H)
        x[0] = w / (2.0 * math.pi * self.f1)
        x[1] = qs[0].real
        x[2::2] = qs[1:].real
        x[3::2] = qs[1:].imag
        return x

    def source(self, eta_coef: np.ndarray, w: float, uj: float, centroid: bool = True) -> np.ndarray:
        """Coefficients of the jet-drive source dp_src (Pa) from those of eta (m), by AFT.

        The kernel's step: z = (eta - y0)/b at t and t - T, dT = fast_tanh(z1) - fast_tanh(z0), its
        centroid c from _g_tanh, a = SRC Uj dT fs spread over 4 samples by _b3(1 + c - j), j = 0..3.
        """
        p = self.p
        zt = lambda c: (self.to_time(c) - p[K.P_Y0]) * p[K.P_INV_BJ]  # noqa: E731
        z1 = zt(eta_coef)
        if not centroid:
            th = _f(_TANH(z1))
            return self.spreading(self._z(w)) * uj * self.to_freq(th)
        zi = 1.0 / self._z(w)
        z0 = zt(eta_coef * zi)
        if p[K.P_BLSRC] <= 0.0:  # pragma: no cover - the former scheme
            return self.to_freq(p[K.P_SRC] * uj * (_f(_TANH(z1)) - _f(_TANH(z0))) * self.fs)
        out = np.zeros(self.H, dtype=complex)
        for jj, g in enumerate(self.spread_terms(z0, z1, uj)):
            out += self.to_freq(g) * zi ** jj
        return out

    def spread_terms(self, z0: np.ndarray, z1: np.ndarray, uj: float) -> list[np.ndarray]:
        """The kernel's step from z0 to z1 (samples of the period): a _b3(1 + c - j), j = 0..3 (Pa), with
        a = SRC Uj (fast_tanh(z1) - fast_tanh(z0)) fs and c the centroid from _g_tanh; sample j later
        of each step gets term j."""
        th1, th0 = _f(_TANH(z1)), _f(_TANH(z0))
        g1, g0 = _f(_G(z1, th1)), _f(_G(z0, th0))
        dth = th1 - th0
        dz = z1 - z0
        ok = (np.abs(dz) > 1e-9) & (np.abs(dth) > 1e-12)
        c = np.full(len(z1), 0.5)
        c[ok] = np.clip(((g1[ok] - g0[ok]) / dth[ok] - z0[ok]) / dz[ok], 0.0, 1.0)
        a = self.p[K.P_SRC] * uj * dth * self.fs
        return [a * _f(_B3(arg)) for arg in (1.0 + c, c, 1.0 - c, 2.0 - c)]

    def residual(self, x: np.ndarray, theta: float, centroid: bool = True) -> np.ndarray:
        """Q_h - Y(z_h) DP_h for h = 1..H (real and imaginary parts, in units of q_scale)."""
        w, q = self.unpack(x)
        uj = self.jet_velocity(theta)
        z = self._z(w)
        src = self.source(self.jet(z, uj) * q, w, uj, centroid)
        qt = self.to_time(q)
        dp = src - self.to_freq(self.p[K.P_LOSS] * qt * np.abs(qt))
        r = (q - self.resonator(z) * dp) / self.q_scale
        out = np.empty(2 * self.H)
        out[0::2] = r.real
        out[1::2] = r.imag
        return out

    def jacobian(self, x: np.ndarray, theta: float) -> np.ndarray:
        """d residual / d (x, theta), analytic in Q (tanh' = 1 - tanh^2, c = 1/2), by differences in w, theta."""
        p = self.p
        w, q = self.unpack(x)
        uj = self.jet_velocity(theta)
        z = self._z(w)
        leta = self.jet(z, uj)
        eta = self.to_time(leta * q)
        zz = (eta - p[K.P_Y0]) * p[K.P_INV_BJ]
        th = _f(_TANH(zz))
        dth = np.where(np.abs(zz) >= K.TANH_CLIP, 0.0, 1.0 - th * th) * p[K.P_INV_BJ]
        qt = self.to_time(q)
        # columns: Re Q_h and Im Q_h (per m^3/s)
        bq = np.concatenate([2.0 * self.E.real, -2.0 * self.E.imag], axis=1)  # N x 2H
        le = self.E * leta[None, :]
        beta = np.concatenate([2.0 * le.real, -2.0 * le.imag], axis=1)
        dsrc = (self.spreading(z) * uj)[:, None] * self._columns_to_freq(dth[:, None] * beta)
        dloss = self._columns_to_freq((2.0 * p[K.P_LOSS] * np.abs(qt))[:, None] * bq)
        iq = np.concatenate([np.eye(self.H), 1j * np.eye(self.H)], axis=1)
        dr = iq - self.resonator(z)[:, None] * (dsrc - dloss)  # H x 2H complex, per m^3/s
        jr = np.empty((2 * self.H, 2 * self.H))
        jr[0::2] = dr.real
        jr[1::2] = dr.imag
        # reorder columns to x's layout: [w, ReQ1, ReQ2, ImQ2, ...]; Im Q1 is fixed (phase condition)
        cols = [0] + [c for h in range(1, self.H) for c in (h, self.H + h)]
        jq = jr[:, cols]
        jac = np.empty((2 * self.H, 2 * self.H + 1))
        jac[:, 1:2 * self.H] = jq  # per unit of q_scale: dR/dQ * q_scale / q_scale
        r0 = self.residual(x, theta, centroid=False)
        dw = 1e-7 * max(abs(x[0]), 1.0)
        xw = x.copy()
        xw[0] += dw
        jac[:, 0] = (self.residual(xw, theta, centroid=False) - r0) / dw
        dt = 1e-6 * max(abs(theta), 1.0)
        jac[:, -1] = (self.residual(x, theta + dt, centroid=False) - r0) / dt
        return jac

    # ---- outputs ------------------------------------------------------------------------------------
    def microphone_harmonics(self, x: np.ndarray, theta: float) -> tuple[float, np.ndarray]:
        """(f Hz, complex microphone pressure amplitudes P_h, h = 1..H: p = sum 2 Re(P_h e^{i h w t}))."""
        w, q = self.unpack(x)
        dp = q / self.resonator(self._z(w))
        return w / (2 * math.pi), self.microphone(self._z(w)) * dp
