"""Compiled sample-by-sample kernel of the jet-drive recorder model.

All physics of one acoustic sample lives in :func:`recorder_step`; the layout of
the ``params`` and ``state`` float64 arrays is given by the ``P_*`` and ``S_*``
indices of :mod:`artmouth.kernels.recorder_layout` (re-exported here). The equations
are in docs/recorder-equations.md; :mod:`artmouth.instruments.recorder` gives the
parameters and their calibration.

Order of operations in one sample (dt = 1/fs), k the sample index:

1. windway: rho*lc*Cd*dUj/dt = Pm - p_w - rho/2*Uj|Uj| - R_v*S_eff*(Uj - Uj_lp)
   (explicit step; p_w the window pressure of the previous step; lc = 0 gives
   the quasi-static Bernoulli Uj = sqrt(2 Pm / rho));
2. jet receptivity filter: the acoustic velocity in the window of the previous
   sample, v = Q[k-1]/Sm, goes through the Strouhal-dependent jet filter
   H(s) = wc^2/(s^2 + s wc/Qh + wc^2), wc = St_c*Uj/b (bilinear, coefficients
   recomputed every sample because Uj varies), and is written into a ring
   buffer;
   (St_g = 0: no filter, the constant-growth jet-drive models; with Fletcher's
   receptivity, P_RECEPT = 1, the buffered signal is the acoustic displacement
   xi = int v dt, a leaky integral);
3. convective delay tau = L/(kappa*Uj), L the jet's free length (W plus the
   chamfers): the filtered signal is read back tau*fs samples later with 4-tap
   (cubic) Lagrange fractional interpolation (Fletcher: eta = xi(t) - C xi(t - tau),
   C = cosh(alpha_i L));
4. jet at the labium eta = s*G0(Uj)*(h/Uj)*x(t - tau), G0(Uj) =
   exp(alpha_i,ref*W*(Uj/U_ref)**q) cached with the coefficients; jet-drive
   source dp_src = rho*delta_d*bw*b/Sm * Uj * d/dt tanh((eta - y0)/b), tanh by
   a clipped [7/6] Pade approximant;
5. turbulence noise dp_n = c_n*rho/2*Uj^2*n[k], n a unit-variance Irwin-Hall
   deviate (one generator word per sample) low-passed by a one-pole filter;
6. vortex-shedding losses dp_l = -rho/2 (Q/(alpha_v Sm))^2 sgn(Q), solved
   together with the resonator's direct feed-through in closed form;
7. resonator: Q = sum_n Y_n(s) dp, Y_n(s) = A_n s/(s^2 + s w_n/Q_n + w_n^2),
   each a bilinear 2-pole section prewarped at w_n;
8. outputs: mouth flow S_eff*Uj and the modal pressure at the microphone.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from artmouth.kernels.random import next_u64

# the params/state layout (its own module), re-exported: K.P_* and K.S_* for every user of the kernel
from artmouth.kernels.recorder_layout import (  # noqa: F401
    BUF_MASK,
    DEC_MASK,
    MAX_DELAY,
    MAX_JFIR,
    MAX_MODES,
    MAX_TAPS,
    MODE_STRIDE,
    N_PARAMS,
    N_SCALAR_PARAMS,
    N_SCALAR_STATE,
    N_STATE,
    NBUF,
    NDEC,
    P_AIW,
    P_BJ,
    P_BLSRC,
    P_BSUM,
    P_DIRECT,
    P_DT,
    P_FS,
    P_G0,
    P_GEXP,
    P_GUREF,
    P_H,
    P_INERT,
    P_INV_BJ,
    P_INV_SM,
    P_JFIR0,
    P_JFIR_C,
    P_JFIR_N,
    P_KAPPA,
    P_LOSS,
    P_MODE0,
    P_NMODES,
    P_NOISE,
    P_NOISE_A,
    P_NOISE_G,
    P_NTAPS,
    P_OS,
    P_QA,
    P_QG,
    P_RECEPT,
    P_RHO,
    P_RZ,
    P_SEFF,
    P_SIGN,
    P_SRC,
    P_TAPS0,
    P_UJ_MIN,
    P_W,
    P_WA_COEF,
    P_WG_COEF,
    P_WL_COEF,
    P_WW_BACK,
    P_WW_LPA,
    P_WW_RV,
    P_XI_A,
    P_Y0,
    P_ZC,
    S_ACC,
    S_ACC_1,
    S_ACC_2,
    S_ACC_3,
    S_ACCI,
    S_BUF,
    S_C_DA1,
    S_C_DA2,
    S_C_DELAY,
    S_C_EGAIN,
    S_C_HA,
    S_C_HB,
    S_C_LA1,
    S_C_LA2,
    S_C_LB0,
    S_C_N0,
    S_C_N1,
    S_C_N2,
    S_DEC,
    S_DIDX,
    S_DP,
    S_DPN,
    S_ETA,
    S_G,
    S_HPX,
    S_HPY,
    S_HSUM,
    S_JF1,
    S_JF2,
    S_JF3,
    S_JF4,
    S_JT,
    S_JT_OK,
    S_MODE0,
    S_NOISE,
    S_QPREV,
    S_TANH,
    S_UJ,
    S_UJC,
    S_UJLP,
    S_WIDX,
    S_XI,
    S_Z,
    SMODE_STRIDE,
    UJ_REL_TOL,
)

# Every kernel here is compiled with error_model="numpy": a division is the IEEE one without numba's
# per-division ZeroDivisionError test (no divisor of the model is ever zero; the results are the same
# bits; ~10 % of the kernel's time, docs/speed.md).

_M16 = np.uint64(0xFFFF)
_IH_MEAN = 4.0 * 65535.0 / 2.0
_IH_INV_STD = 1.0 / (65536.0 * np.sqrt(1.0 / 3.0))


@nb.njit(cache=True, error_model="numpy", inline="always")
def noise_deviate(rng):
    """Zero-mean, unit-variance deviate: sum of the four 16-bit words of one draw.

    Irwin-Hall with 4 terms (kurtosis 2.7 instead of 3, bounded at 3.46 sigma).
    The turbulence noise is low-passed by the one-pole filter right after, which
    makes it Gaussian to within the accuracy that matters here; one generator
    call and no transcendental per sample (the polar method cost ~30 ns).
    """
    u = next_u64(rng)
    a = (u & _M16) + ((u >> np.uint64(16)) & _M16) + ((u >> np.uint64(32)) & _M16) + (u >> np.uint64(48))
    return (np.float64(a) - _IH_MEAN) * _IH_INV_STD


TANH_CLIP = 4.971786  # where the [7/6] Pade approximant of tanh reaches 1


@nb.njit(cache=True, error_model="numpy", inline="always")
def fast_tanh(z):
    """tanh by its [7/6] Pade approximant, clipped to +-1 where it reaches 1.

    Continuous, odd, monotonic, |error| < 1e-4 (the libm call cost ~45 ns per
    sample in the loop).
    """
    if z > TANH_CLIP:
        return 1.0
    if z < -TANH_CLIP:
        return -1.0
    z2 = z * z
    return z * (135135.0 + z2 * (17325.0 + z2 * (378.0 + z2))) / \
        (135135.0 + z2 * (62370.0 + z2 * (3150.0 + 28.0 * z2)))


LN2 = 0.6931471805599453


@nb.njit(cache=True, error_model="numpy", inline="always")
def _g_tanh(z, th):
    """G(z) = z tanh(z) - log cosh(z), the antiderivative of z sech^2(z) (even, -> ln 2).

    ``th`` is the (clipped) tanh of z already computed; beyond the clip G is ln 2.
    """
    az = abs(z)
    if az >= TANH_CLIP:
        return LN2
    return z * th - (az + np.log1p(np.exp(-2.0 * az)) - LN2)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _b3(x):
    """Centred cubic B-spline at |x| (support [-2, 2], unit area)."""
    if x < 1.0:
        return 2.0 / 3.0 - x * x + 0.5 * x * x * x
    if x < 2.0:
        t = 2.0 - x
        return t * t * t / 6.0
    return 0.0


@nb.njit(cache=True, error_model="numpy")
def _update_coefficients(params, state, ue):
    """Jet-filter coefficients and convective delay for jet velocity ``ue``."""
    fs = params[P_FS]
    k2 = 2.0 * fs
    kk = k2 * k2
    # growth low-pass wg^2/(s^2 + s wg/Qg + wg^2), bilinear
    wg = params[P_WG_COEF] * ue
    wg2 = wg * wg
    kw = k2 * wg / params[P_QG]
    inv_a0 = 1.0 / (kk + kw + wg2)
    state[S_C_LB0] = wg2 * inv_a0
    state[S_C_LA1] = 2.0 * (wg2 - kk) * inv_a0
    state[S_C_LA2] = (kk - kw + wg2) * inv_a0
    # high-pass s/(s + wl)
    wl = params[P_WL_COEF] * ue
    inv = 1.0 / (k2 + wl)
    state[S_C_HB] = k2 * inv
    state[S_C_HA] = (k2 - wl) * inv
    # g*(s^2 - s wz/Qa + wz^2)/(s^2 + s wa/Qa + wa^2), wz = rz*wa, g = 1/rz^2:
    # unit gain at low St, phase lag growing by 2 pi across wa, gain 1/rz^2 above
    wa = params[P_WA_COEF] * ue
    if wa > 0.0:
        wa2 = wa * wa
        kw = k2 * wa / params[P_QA]
        inv_a0 = 1.0 / (kk + kw + wa2)
        state[S_C_DA1] = 2.0 * (wa2 - kk) * inv_a0
        state[S_C_DA2] = (kk - kw + wa2) * inv_a0
        rz = params[P_RZ]
        wz = rz * wa
        wz2 = wz * wz
        kz = k2 * wz / params[P_QA]
        g = inv_a0 / (rz * rz)
        state[S_C_N0] = (kk - kz + wz2) * g
        state[S_C_N1] = 2.0 * (wz2 - kk) * g
        state[S_C_N2] = (kk + kz + wz2) * g
    # convective delay in samples, relative to the newest buffer entry (jet FIR: samples per unit s_k)
    if params[P_JFIR_N] > 0.0:
        state[S_C_DELAY] = params[P_JFIR_C] / ue
        state[S_JT_OK] = 0.0  # the taps' offsets and weights follow at their next use (_jet_taps)
        if params[P_RECEPT] > 0.0:  # Fletcher: eta = xi(t) - [J * xi](t), no 1/Uj
            state[S_C_EGAIN] = -params[P_SIGN]
        else:
            state[S_C_EGAIN] = params[P_SIGN] * params[P_H] / ue
        state[S_UJC] = ue
        return
    d = params[P_W] / (params[P_KAPPA] * ue) * fs - 1.0 - params[P_BLSRC]
    if d > MAX_DELAY:
        d = MAX_DELAY
    if d < 1.0:
        d = 1.0
    state[S_C_DELAY] = d
    # jet amplification G0(Uj) = exp(alpha_i(Uj) W): thinner exit shear layers
    # at higher Uj grow faster (see recorder.py)
    g0 = params[P_G0]
    if params[P_RECEPT] > 0.0:
        # Fletcher: eta = xi(t) - cosh(alpha_i W) xi(t - tau), no 1/Uj (the displacement is xi itself)
        state[S_C_EGAIN] = -params[P_SIGN] * g0
        state[S_UJC] = ue
        return
    if params[P_GEXP] != 0.0:
        g0 = np.exp(params[P_AIW] * (ue / params[P_GUREF]) ** params[P_GEXP])
    state[S_C_EGAIN] = params[P_SIGN] * g0 * params[P_H] / ue
    state[S_UJC] = ue


@nb.njit(cache=True, error_model="numpy", inline="always")
def _acoustic_displacement(params, state, v):
    """Fletcher's receptivity: advance xi = int v dt (leaky, corner XI_LEAK_HZ) and return it; 0 otherwise."""
    if params[P_RECEPT] > 0.0:
        xi = params[P_XI_A] * state[S_XI] + params[P_DT] * v
        state[S_XI] = xi
        return xi
    return 0.0


@nb.njit(cache=True, error_model="numpy", inline="always")
def _jet_taps(params, state, nj, widx):
    """The jet's convective-time FIR on the delay line: sum_k w_k x(t - s_k b/Uj), linear interpolation.

    Each tap's buffer offset and its two interpolation weights depend on Uj only: they are computed
    at the first use after a coefficient update and kept (S_JT), so a quasi-static jet velocity
    (updated at most once per output sample) reads them back; the same products either way.
    """
    if not state[S_JT_OK] > 0.0:
        # the offsets and weights for the current Uj, in a loop of their own (no gathers: ~8 % of the
        # kernel against computing them inside the sum; the same values, the same sum)
        per = state[S_C_DELAY]
        off = 1.0 + params[P_BLSRC]
        for k in range(nj):
            dk = params[P_JFIR0 + 2 * k] * per - off
            if dk < 0.0:
                dk = 0.0
            elif dk > MAX_DELAY:
                dk = MAX_DELAY
            i = int(dk)
            f = dk - i
            w = params[P_JFIR0 + 2 * k + 1]
            state[S_JT + 3 * k] = i
            state[S_JT + 3 * k + 1] = w * (1.0 - f)
            state[S_JT + 3 * k + 2] = w * f
        state[S_JT_OK] = 1.0
    xd = 0.0
    for k in range(nj):
        i = int(state[S_JT + 3 * k])
        xd += state[S_JT + 3 * k + 1] * state[S_BUF + ((widx - i) & BUF_MASK)] \
            + state[S_JT + 3 * k + 2] * state[S_BUF + ((widx - i - 1) & BUF_MASK)]
    return xd


@nb.njit(cache=True, error_model="numpy", inline="always")
def _substep(params, state, pm_pa, uj_qs):
    """One step of the jet-drive loop at the internal rate M*fs_out.

    Returns ``(uj, p_mic)``: jet velocity (m/s) and microphone pressure (Pa)
    at the internal rate (not yet band-limited).
    """
    fs = params[P_FS]
    rho = params[P_RHO]

    # 1. windway: jet velocity (uj_qs: the quasi-static one, computed once per output sample)
    uj = state[S_UJ]
    inert = params[P_INERT]
    if inert > 0.0:
        # rho lc Cd dUj/dt = Pm - p_w - rho/2 Uj|Uj| - R_v S_eff (Uj - Uj_lp): the window pressure of the
        # previous sub-step acts back, and the friction of the wall layers damps the unsteady flow only
        # (the steady profile's losses are the discharge coefficient)
        ulp = state[S_UJLP]
        drive_pa = pm_pa - params[P_WW_BACK] * state[S_DP] - 0.5 * rho * uj * abs(uj) \
            - params[P_WW_RV] * (uj - ulp)
        state[S_UJLP] = ulp + params[P_WW_LPA] * (uj - ulp)
        uj += inert * drive_pa
    else:
        uj = uj_qs
    state[S_UJ] = uj
    u = abs(uj)
    umin = params[P_UJ_MIN]
    ue = u if u > umin else umin

    # 2. jet filter (Strouhal-dependent growth and dispersion); its input is
    #    the acoustic velocity in the window at the previous sample. The
    #    coefficients (and the delay) depend on Uj only; they are recomputed
    #    when Uj has moved by more than UJ_REL_TOL since the last time (the
    #    cache lives in the state, so runs stay block-size independent).
    if abs(ue - state[S_UJC]) > UJ_REL_TOL * ue:
        _update_coefficients(params, state, ue)
    v = state[S_QPREV] * params[P_INV_SM]
    nj = int(params[P_JFIR_N])
    if nj > 0:
        # jet response from the linear stability of its profile: taps at convective delays s_k b/Uj
        # (exactly a function of St = omega b/Uj), linear interpolation in the delay line
        widx = int(state[S_WIDX])
        xi = _acoustic_displacement(params, state, v)
        # Fletcher's receptivity: the FIR acts on the acoustic displacement; Verge's: on the velocity
        state[S_BUF + widx] = xi if params[P_RECEPT] > 0.0 else v
        xd = _jet_taps(params, state, nj, widx)
        if params[P_RECEPT] > 0.0:
            xd -= params[P_DIRECT] * xi
        state[S_WIDX] = (widx + 1) & BUF_MASK
        return _labium_and_pipe(params, state, u, xd, fs, uj)
    #  growth: low-pass  wg^2/(s^2 + s wg/Qg + wg^2) (St_g = 0: none, the constant-growth jet-drive models)
    if params[P_WG_COEF] > 0.0:
        b0 = state[S_C_LB0]
        x = b0 * v + state[S_JF1]
        state[S_JF1] = 2.0 * b0 * v - state[S_C_LA1] * x + state[S_JF2]
        state[S_JF2] = b0 * v - state[S_C_LA2] * x
    else:
        x = v
    xi = _acoustic_displacement(params, state, v)
    if params[P_RECEPT] > 0.0:  # Fletcher's receptivity: the jet is convected from the displacement
        x = xi
    #  low-Strouhal decay of the growth: high-pass s/(s + wl)
    if params[P_WL_COEF] > 0.0:
        y = state[S_C_HB] * (x - state[S_HPX]) + state[S_C_HA] * state[S_HPY]
        state[S_HPX] = x
        state[S_HPY] = y
        x = y
    #  dispersion and high-Strouhal decay: non-minimum-phase biquad
    if params[P_WA_COEF] > 0.0:
        y = state[S_C_N0] * x + state[S_JF3]
        state[S_JF3] = state[S_C_N1] * x - state[S_C_DA1] * y + state[S_JF4]
        state[S_JF4] = state[S_C_N2] * x - state[S_C_DA2] * y
        x = y

    widx = int(state[S_WIDX])
    state[S_BUF + widx] = x          # this is x at time k-1

    # 3. convective delay, read x(t_k - tau); the newest entry is 1 sample old
    d = state[S_C_DELAY]
    i = int(d)
    f = d - i
    # Lagrange cubic on taps at delays i-1, i, i+1, i+2 (fraction f from i)
    xm1 = state[S_BUF + ((widx - i + 1) & BUF_MASK)]
    x0 = state[S_BUF + ((widx - i) & BUF_MASK)]
    x1 = state[S_BUF + ((widx - i - 1) & BUF_MASK)]
    x2 = state[S_BUF + ((widx - i - 2) & BUF_MASK)]
    fm1 = f + 1.0
    f1 = f - 1.0
    f2 = f - 2.0
    xd = (-f * f1 * f2 / 6.0) * xm1 + (fm1 * f1 * f2 * 0.5) * x0 \
        + (-fm1 * f * f2 * 0.5) * x1 + (fm1 * f * f1 / 6.0) * x2
    if params[P_RECEPT] > 0.0:
        # eta = xi(t) - C xi(t - tau) = EGAIN * (xi(t - tau) - xi(t)/C), EGAIN = -C (displacement zero at the exit)
        xd -= params[P_DIRECT] * xi
    state[S_WIDX] = (widx + 1) & BUF_MASK
    return _labium_and_pipe(params, state, u, xd, fs, uj)


@nb.njit(cache=True, error_model="numpy", inline="always")
def _labium_and_pipe(params, state, u, xd, fs, uj):
    """Steps 4-7 of a sub-step: the jet at the labium (``xd``: the convected perturbation), the source,
    the noise, the losses and the resonator. Returns ``(uj, p_mic)``."""
    # 4. jet at the labium and jet-drive source, band-limited by construction:
    #    over this step z = (eta - y0)/b goes linearly from z0 to z1 and the
    #    jet flow changes by dT = tanh(z1) - tanh(z0); dT is placed at its
    #    centroid in time (first moment, exact through the antiderivative
    #    G(z) = z tanh z - log cosh z) and spread over the next 4 samples by
    #    the cubic B-spline, whose spectrum sinc^4(f/fs) nulls every component
    #    that would fold near a multiple of fs. The B-spline's 2-sample delay
    #    is taken off the convective delay (_update_coefficients).
    eta = state[S_C_EGAIN] * xd
    state[S_ETA] = eta
    z1 = (eta - params[P_Y0]) * params[P_INV_BJ]
    z0 = state[S_Z]
    th = fast_tanh(z1)
    dth = th - state[S_TANH]
    state[S_TANH] = th
    state[S_Z] = z1
    ai = int(state[S_ACCI])
    if params[P_BLSRC] > 0.0:
        g0 = state[S_G]  # G(z0), kept from the previous sub-step
        g1 = _g_tanh(z1, th)
        state[S_G] = g1
        if dth != 0.0:
            c = 0.5
            dz = z1 - z0
            if abs(dz) > 1e-9 and abs(dth) > 1e-12:
                zc = (g1 - g0) / dth
                c = (zc - z0) / dz
                if c < 0.0:
                    c = 0.0
                elif c > 1.0:
                    c = 1.0
            a = params[P_SRC] * u * dth * fs
            # centroid at t_c = t_(k-1) + c*dt; sample k+m gets a*B3(m + 1 - c - 2)
            state[S_ACC + (ai & 3)] += a * _b3(1.0 + c)
            state[S_ACC + ((ai + 1) & 3)] += a * _b3(c)
            state[S_ACC + ((ai + 2) & 3)] += a * _b3(1.0 - c)
            state[S_ACC + ((ai + 3) & 3)] += a * _b3(2.0 - c)
        dp_src = state[S_ACC + (ai & 3)]
        state[S_ACC + (ai & 3)] = 0.0
    else:
        dp_src = params[P_SRC] * u * dth * fs
    state[S_ACCI] = (ai + 1) & 3

    # 5. turbulence noise, drawn once per output sample (recorder_step)
    dp_n = state[S_DPN] * u * u

    # 6.-7. resonator with instantaneous vortex-shedding losses:
    #    Q = H + B*(S - c*Q|Q|)  ->  closed-form root
    nm = int(params[P_NMODES])
    hsum = state[S_HSUM]
    bsum = params[P_BSUM]
    s_drive = dp_src + dp_n
    r = hsum + bsum * s_drive
    c = params[P_LOSS]
    q = 2.0 * r / (1.0 + np.sqrt(1.0 + 4.0 * bsum * c * abs(r)))
    dp = s_drive - c * q * abs(q)
    state[S_DP] = dp

    p_mic = 0.0
    hnext = 0.0
    for m in range(nm):
        pb = P_MODE0 + MODE_STRIDE * m
        sb = S_MODE0 + SMODE_STRIDE * m
        b0m = params[pb]
        y = b0m * dp + state[sb]
        s1 = -params[pb + 1] * y + state[sb + 1]
        state[sb] = s1
        hnext += s1
        state[sb + 1] = -b0m * dp - params[pb + 2] * y
        p_mic += params[pb + 3] * (y - state[sb + 2])
        state[sb + 2] = y
    state[S_HSUM] = hnext
    state[S_QPREV] = q
    return uj, p_mic


@nb.njit(cache=True, error_model="numpy")
def recorder_step(params, state, rng, pm_pa):
    """Advance the recorder by one acoustic (output) sample.

    Runs M = ``params[P_OS]`` sub-steps of the loop at the internal rate
    M*fs_out on the same mouth pressure, then decimates the microphone
    pressure with the linear-phase FIR of ``params`` (low-pass, stop band from
    fs_out/2), so that the harmonics of the non-linear source above fs_out/2
    do not fold into the band. Returns ``(flow_m3s, p_acoustic_pa)``: the
    volume flow leaving the mouth into the flue (m^3/s, ambient density; at
    the last sub-step) and the band-limited acoustic pressure at the
    microphone in the pipe (Pa; delayed by the FIR's (NTAPS-1)/2 internal
    samples, outside the loop).
    """
    # turbulence noise: one generator word per output sample (so the stream
    # does not depend on block boundaries), unit-variance Irwin-Hall deviate,
    # one-pole low-pass at the output rate, held over the sub-steps
    uj = 0.0
    n = noise_deviate(rng)
    an = params[P_NOISE_A]
    nl = state[S_NOISE] + an * (n - state[S_NOISE])
    state[S_NOISE] = nl
    m_os = int(params[P_OS])
    didx = int(state[S_DIDX])
    p_mic = 0.0
    state[S_DPN] = params[P_NOISE] * params[P_NOISE_G] * nl
    rho = params[P_RHO]
    if pm_pa > 0.0:
        uj_qs = np.sqrt(2.0 * pm_pa / rho)
    else:
        uj_qs = -np.sqrt(-2.0 * pm_pa / rho)
    for _j in range(m_os):
        uj, p_mic = _substep(params, state, pm_pa, uj_qs)
        state[S_DEC + didx] = p_mic
        state[S_DEC + NDEC + didx] = p_mic
        didx = (didx + 1) & DEC_MASK
    state[S_DIDX] = didx
    nt = int(params[P_NTAPS])
    if nt > 1:
        # the nt newest samples are contiguous in the mirrored half; the taps are
        # symmetric, so oldest-first order gives the same sum (4 partial sums: ILP)
        b = S_DEC + NDEC + ((didx - 1) & DEC_MASK) - nt + 1
        t0 = P_TAPS0
        a0 = a1 = a2 = a3 = 0.0
        i = 0
        while i + 4 <= nt:
            a0 += params[t0 + i] * state[b + i]
            a1 += params[t0 + i + 1] * state[b + i + 1]
            a2 += params[t0 + i + 2] * state[b + i + 2]
            a3 += params[t0 + i + 3] * state[b + i + 3]
            i += 4
        while i < nt:
            a0 += params[t0 + i] * state[b + i]
            i += 1
        p_mic = (a0 + a1) + (a2 + a3)

    # mouth flow (the load of the mouth cavity)
    flow = params[P_SEFF] * uj
    return flow, p_mic


@nb.njit(cache=True, error_model="numpy")
def drive(params, state, rng, pm_array):
    """Run the model on a block of mouth pressures sampled at the acoustic rate.

    Returns ``(p_ac, flow)`` arrays of the same length as ``pm_array``; the
    state and the generator advance so that consecutive blocks continue a run.
    """
    n = pm_array.shape[0]
    p_ac = np.empty(n)
    flow = np.empty(n)
    for k in range(n):
        fl, p = recorder_step(params, state, rng, pm_array[k])
        flow[k] = fl
        p_ac[k] = p
    return p_ac, flow
