"""The controller's compiled step: one call per control period (40 us at 25 kHz).

Settings (:class:`~artmouth.regulate.settings.ControllerSettings`) are packed into a
float64 parameter array by :func:`pack_controller`; the controller's memory is a
float64 state array. Both live with the caller between blocks, so a run can be cut
into blocks of any size with identical results.

Per step (error e in kPa, command in V):

1. filtered target derivative -> feed-forward and Coulomb offset;
2. online gradient estimator of K = Pm / (u - V0) (eq. 24-26), continuous-time
   gain gamma (K += gamma dt eps u), floored, optionally low-passed;
3. the integral gain from the schedule (fixed, eq. 27, or pole-compensating);
4. PI with conditional-integration anti-windup and clamping, I += ki e dt;
5. dither and the external excitation added after the clamp.

With dither on, an optional notch at the dither frequency on the measured
pressure (not in the paper) keeps the loop from amplifying the ripple that the
dither itself makes: the loop's sensitivity peaks near the armature resonance,
where the dither sits.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from artmouth.regulate.settings import DITHER_SHAPES, SCHEDULES, ControllerSettings

# parameter indices
P_OPEN_LOOP = 0
P_KP = 1
P_KI0 = 2
P_UMIN = 3
P_UMAX = 4
P_SCHEDULE = 5
P_GAMMA = 6
P_V0 = 7
P_KLP_TAU = 8
P_KREF = 9
P_KFLOOR = 10
P_BETA = 11
P_TAU_PER_K = 12
P_KI_MAX = 13
P_DITHER_SHAPE = 14
P_DITHER_AMP = 15
P_DITHER_FREQ = 16
P_COULOMB = 17
P_COULOMB_THRESH = 18
P_FF_STATIC = 19
P_FF_DERIV = 20
P_FF_TAU = 21
P_DT = 22
P_NOTCH_ON = 23
P_NB0 = 24
P_NB1 = 25
P_NB2 = 26
P_NA1 = 27
P_NA2 = 28
P_FF_A = 29  # dt / (tau_ff + dt)
P_KLP_A = 30  # dt / (tau_K + dt), 0 when the low-pass is off
P_RATE = 31  # 1 / dt
P_I_START = 32  # integral term at start (V)
N_PARAMS = 33

# state indices
S_INTEGRAL = 0  # integral term (V)
S_K_RAW = 1  # gradient estimate of K (kPa/V)
S_K_HAT = 2  # low-passed estimate used by the schedule (kPa/V)
S_PREV_TARGET = 3  # previous target (kPa); NaN before the first step
S_DERIV = 4  # filtered target derivative (kPa/s)
S_PHASE = 5  # dither phase (cycles, in [0, 1))
S_KI = 6  # integral gain in use (V/(kPa s))
S_U_PI = 7  # last command before dither and excitation (V)
S_NOTCH1 = 8  # notch filter memory (transposed direct form II)
S_NOTCH2 = 9
N_STATE = 10

SCHEDULE_FIXED, SCHEDULE_ADAPTIVE, SCHEDULE_POLE = 0, 1, 2


def pack_controller(settings: ControllerSettings, dt_s: float, v0: float | None = None, k_ref: float | None = None,
                    k_floor: float | None = None, tau_per_k: float | None = None, u_min: float | None = None,
                    u_max: float | None = None) -> np.ndarray:
    """Pack settings resolved by :func:`artmouth.regulate.resolve.resolve_settings` into the kernel's array.

    ``v0``, ``k_ref``, ``k_floor`` and ``tau_per_k`` stand in for values the settings
    leave ``None`` (unit tests of the law without a plant). ``u_min`` and ``u_max``
    (V), when given, replace the command clamps (the rig's flow-limit interlock).
    """
    s = settings
    missing = [name for name, given, value in (("estimator_offset_v", v0, s.estimator_offset_v),
                                               ("k_ref_kpa_per_v", k_ref, s.k_ref_kpa_per_v),
                                               ("k_floor_kpa_per_v", k_floor, s.k_floor_kpa_per_v),
                                               ("tau_per_k_s", tau_per_k, s.tau_per_k_s)) if given is None and value is None]
    if missing:
        raise ValueError(f"pack_controller needs resolved settings (resolve_settings): {', '.join(missing)} unset")
    if v0 is None:
        v0 = s.estimator_offset_v
    p = np.zeros(N_PARAMS)
    p[P_OPEN_LOOP] = 1.0 if s.open_loop else 0.0
    p[P_KP] = s.kp_v_per_kpa
    p[P_KI0] = s.ki_v_per_kpa_s
    p[P_UMIN] = s.command_min_v if u_min is None else u_min
    p[P_UMAX] = s.command_max_v if u_max is None else u_max
    p[P_SCHEDULE] = SCHEDULES.index(s.gain_schedule)
    p[P_GAMMA] = s.estimator_gamma
    p[P_V0] = v0 if s.estimator_offset_v is None else s.estimator_offset_v
    p[P_KLP_TAU] = s.estimator_lowpass_s
    p[P_KREF] = k_ref if s.k_ref_kpa_per_v is None else s.k_ref_kpa_per_v
    p[P_KFLOOR] = k_floor if s.k_floor_kpa_per_v is None else s.k_floor_kpa_per_v
    p[P_BETA] = s.beta
    p[P_TAU_PER_K] = tau_per_k if s.tau_per_k_s is None else s.tau_per_k_s
    p[P_KI_MAX] = s.ki_max_v_per_kpa_s
    p[P_DITHER_SHAPE] = DITHER_SHAPES.index(s.dither_shape)
    p[P_DITHER_AMP] = s.dither_amplitude_v if s.dither_shape != "none" else 0.0
    p[P_DITHER_FREQ] = s.dither_frequency_hz
    p[P_COULOMB] = s.coulomb_offset_v
    p[P_COULOMB_THRESH] = s.coulomb_rate_threshold_pa_s * 1e-3
    p[P_FF_STATIC] = s.feedforward_static_v
    p[P_FF_DERIV] = s.feedforward_derivative_v_per_kpa_s
    p[P_FF_TAU] = s.feedforward_filter_s
    p[P_I_START] = v0 if s.integrator_start_v is None else s.integrator_start_v
    p[P_DT] = dt_s
    p[P_RATE] = 1.0 / dt_s
    p[P_FF_A] = dt_s / (s.feedforward_filter_s + dt_s)
    p[P_KLP_A] = dt_s / (s.estimator_lowpass_s + dt_s) if s.estimator_lowpass_s > 0 else 0.0
    if s.dither_notch and s.dither_shape != "none" and s.dither_amplitude_v > 0.0:
        import scipy.signal  # here, not at import: scipy.signal takes ~1 s to import

        b, a = scipy.signal.iirnotch(s.dither_frequency_hz, s.dither_notch_q, fs=1.0 / dt_s)
        p[P_NOTCH_ON] = 1.0
        p[P_NB0], p[P_NB1], p[P_NB2] = b / a[0]
        p[P_NA1], p[P_NA2] = a[1] / a[0], a[2] / a[0]
    return p


def initial_controller_state(params: np.ndarray) -> np.ndarray:
    """Controller state at rest: integral at its start value, K_hat at its floor."""
    s = np.zeros(N_STATE)
    s[S_INTEGRAL] = min(max(params[P_I_START], params[P_UMIN]), params[P_UMAX])
    s[S_K_RAW] = params[P_KFLOOR]
    s[S_K_HAT] = params[P_KFLOOR]
    s[S_PREV_TARGET] = np.nan
    s[S_KI] = _scheduled_ki(params, params[P_KFLOOR])
    s[S_U_PI] = s[S_INTEGRAL]
    return s


def prime_notch(params: np.ndarray, state: np.ndarray, measured_pa: float) -> None:
    """Set the notch memory to its steady state for a constant input (no start transient)."""
    if params[P_NOTCH_ON] > 0.5:
        y = measured_pa
        state[S_NOTCH1] = y - params[P_NB0] * measured_pa
        state[S_NOTCH2] = params[P_NB2] * measured_pa - params[P_NA2] * y


@nb.njit(cache=True)
def _scheduled_ki(p, k_hat):
    schedule = int(p[P_SCHEDULE])
    if schedule == SCHEDULE_FIXED:
        return p[P_KI0]
    if schedule == SCHEDULE_ADAPTIVE:
        ki = p[P_BETA] * p[P_KI0] * p[P_KREF] / k_hat
    else:
        ki = p[P_KP] / (p[P_TAU_PER_K] * k_hat)
    return min(ki, p[P_KI_MAX])


@nb.njit(cache=True)
def controller_step(p, s, target_pa, measured_pa, excitation_v):
    """Advance the controller one period; return the command (V) before the DAC."""
    dt = p[P_DT]
    if p[P_NOTCH_ON] > 0.5:  # keep the loop from answering the ripple its own dither makes
        y = p[P_NB0] * measured_pa + s[S_NOTCH1]
        s[S_NOTCH1] = p[P_NB1] * measured_pa - p[P_NA1] * y + s[S_NOTCH2]
        s[S_NOTCH2] = p[P_NB2] * measured_pa - p[P_NA2] * y
        measured_pa = y
    target = target_pa * 1e-3
    error = target - measured_pa * 1e-3

    # 1. target derivative (filtered) -> feed-forward, Coulomb offset
    if math.isnan(s[S_PREV_TARGET]):
        s[S_PREV_TARGET] = target
    slope = (target - s[S_PREV_TARGET]) * p[P_RATE]
    s[S_PREV_TARGET] = target
    s[S_DERIV] += p[P_FF_A] * (slope - s[S_DERIV])
    extra = p[P_FF_STATIC] + p[P_FF_DERIV] * s[S_DERIV]
    if p[P_COULOMB] > 0.0 and abs(s[S_DERIV]) > p[P_COULOMB_THRESH]:
        extra += p[P_COULOMB] if s[S_DERIV] > 0.0 else -p[P_COULOMB]

    # 2. online estimator of K (eq. 26), on the command above the opening offset
    u_open = s[S_U_PI] - p[P_V0]
    floor = p[P_KFLOOR]
    if u_open > 0.05:
        eps = measured_pa * 1e-3 - s[S_K_RAW] * u_open
        s[S_K_RAW] += p[P_GAMMA] * dt * eps * u_open
    if s[S_K_RAW] < floor:
        s[S_K_RAW] = floor
    if p[P_KLP_A] > 0.0:
        s[S_K_HAT] += p[P_KLP_A] * (s[S_K_RAW] - s[S_K_HAT])
    else:
        s[S_K_HAT] = s[S_K_RAW]
    k_hat = max(s[S_K_HAT], floor)

    # 3. integral gain from the schedule
    ki = _scheduled_ki(p, k_hat)
    s[S_KI] = ki

    # 4. PI with anti-windup (or open loop)
    if p[P_OPEN_LOOP] > 0.5:
        u = extra + excitation_v
        s[S_U_PI] = u
    else:
        u = p[P_KP] * error + s[S_INTEGRAL] + extra
        integrate = True
        if u > p[P_UMAX]:
            u = p[P_UMAX]
            integrate = error < 0.0
        elif u < p[P_UMIN]:
            u = p[P_UMIN]
            integrate = error > 0.0
        if integrate:
            s[S_INTEGRAL] += ki * error * dt
            if s[S_INTEGRAL] > p[P_UMAX]:
                s[S_INTEGRAL] = p[P_UMAX]
            elif s[S_INTEGRAL] < 2.0 * p[P_UMIN] - p[P_UMAX]:  # one command span below the lower clamp
                s[S_INTEGRAL] = 2.0 * p[P_UMIN] - p[P_UMAX]
        s[S_U_PI] = u
        u += excitation_v

    # 5. dither
    amp = p[P_DITHER_AMP]
    if amp > 0.0:
        phase = s[S_PHASE]
        shape = int(p[P_DITHER_SHAPE])
        if shape == 1:
            u += amp if phase < 0.5 else -amp
        else:
            u += amp * math.sin(2.0 * math.pi * phase)
        phase += p[P_DITHER_FREQ] * dt
        s[S_PHASE] = phase - math.floor(phase)
    return u
