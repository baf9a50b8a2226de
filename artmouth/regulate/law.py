"""The control law's Python side: settings packed into the compiled step's arrays.

The step itself, one call per control period (40 us at 25 kHz), is compiled in
:mod:`artmouth.kernels.law` (re-exported here with its named slots). Settings
(:class:`~artmouth.regulate.settings.ControllerSettings`) are packed into a
float64 parameter array by :func:`pack_controller`; the controller's memory is a
float64 state array. Both live with the caller between blocks, so a run can be cut
into blocks of any size with identical results.

Per step (error e in kPa, command in V):

1. filtered target derivative -> feed-forward and Coulomb offset;
2. online gradient estimator of K = Pm / (u - V0) (eq. 24-26), continuous-time
   gain gamma (K += gamma dt eps u), in the quasi-static band only, floored,
   optionally low-passed;
3. the integral gain from the schedule (fixed, eq. 27, or pole-compensating);
4. PI with conditional-integration anti-windup and clamping, I += ki e dt;
5. dither and the external excitation added after the clamp.

Start-up and the quasi-static band (not in the paper's eq. 24-27): eq. 24 defines
K = Pm / (Vdac - V0) under quasi-static conditions, so the estimator adapts only while
|e| <= ``QUASI_STATIC_ERROR`` |target| + ``QUASI_STATIC_FLOOR_KPA`` (10 % + 2 Pa, the floor so
that sensor noise at rest does not count as a step): while the pressure is still far from its
target (a step from rest, a large step, a saturated valve) the ratio is a transient
that reads K too low and sends ki up. A run whose first period is outside that band
starts K_hat at K0 (so ki at beta ki0, the fixed PI's gain) instead of at its floor
(ki ~17 ki0), and keeps K_hat >= K0 until the error first changes sign (``S_K_HOLD``):
from rest, ``regulate --target 500 --controller adaptive`` peaked at 1658 Pa with the
paper's start and peaks at 500.9 Pa now (fixed PI 500.2 Pa; docs/startup.md). A run
that starts at equilibrium (a ramp from 0, a step response) starts at the floor as before.

With dither on, an optional notch at the dither frequency on the measured
pressure (not in the paper) keeps the loop from amplifying the ripple that the
dither itself makes: the loop's sensitivity peaks near the armature resonance,
where the dither sits.
"""

from __future__ import annotations

import numpy as np

from artmouth.kernels import law as K
from artmouth.kernels.law import *  # noqa: F403  (re-exported: the slots P_*, S_*, SCHEDULE_* and the step)
from artmouth.kernels.law import _scheduled_ki
from artmouth.regulate.settings import DITHER_SHAPES, SCHEDULES, ControllerSettings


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
                                               ("tau_per_k_s", tau_per_k, s.tau_per_k_s))
               if given is None and value is None]
    if missing:
        raise ValueError(f"pack_controller needs resolved settings (resolve_settings): {', '.join(missing)} unset")
    if v0 is None:
        v0 = s.estimator_offset_v
    p = np.zeros(K.N_PARAMS)
    p[K.P_OPEN_LOOP] = 1.0 if s.open_loop else 0.0
    p[K.P_KP] = s.kp_v_per_kpa
    p[K.P_KI0] = s.ki_v_per_kpa_s
    p[K.P_UMIN] = s.command_min_v if u_min is None else u_min
    p[K.P_UMAX] = s.command_max_v if u_max is None else u_max
    p[K.P_SCHEDULE] = SCHEDULES.index(s.gain_schedule)
    p[K.P_GAMMA] = s.estimator_gamma
    p[K.P_V0] = v0 if s.estimator_offset_v is None else s.estimator_offset_v
    p[K.P_KLP_TAU] = s.estimator_lowpass_s
    p[K.P_KREF] = k_ref if s.k_ref_kpa_per_v is None else s.k_ref_kpa_per_v
    p[K.P_KFLOOR] = k_floor if s.k_floor_kpa_per_v is None else s.k_floor_kpa_per_v
    p[K.P_BETA] = s.beta
    p[K.P_TAU_PER_K] = tau_per_k if s.tau_per_k_s is None else s.tau_per_k_s
    p[K.P_KI_MAX] = s.ki_max_v_per_kpa_s
    p[K.P_DITHER_SHAPE] = DITHER_SHAPES.index(s.dither_shape)
    p[K.P_DITHER_AMP] = s.dither_amplitude_v if s.dither_shape != "none" else 0.0
    p[K.P_DITHER_FREQ] = s.dither_frequency_hz
    p[K.P_COULOMB] = s.coulomb_offset_v
    p[K.P_COULOMB_THRESH] = s.coulomb_rate_threshold_pa_s * 1e-3
    p[K.P_FF_STATIC] = s.feedforward_static_v
    p[K.P_FF_DERIV] = s.feedforward_derivative_v_per_kpa_s
    p[K.P_FF_TAU] = s.feedforward_filter_s
    p[K.P_I_START] = v0 if s.integrator_start_v is None else s.integrator_start_v
    p[K.P_DT] = dt_s
    p[K.P_RATE] = 1.0 / dt_s
    p[K.P_FF_A] = dt_s / (s.feedforward_filter_s + dt_s)
    p[K.P_KLP_A] = dt_s / (s.estimator_lowpass_s + dt_s) if s.estimator_lowpass_s > 0 else 0.0
    if s.dither_notch and s.dither_shape != "none" and s.dither_amplitude_v > 0.0:
        import scipy.signal  # here, not at import: scipy.signal takes ~1 s to import

        b, a = scipy.signal.iirnotch(s.dither_frequency_hz, s.dither_notch_q, fs=1.0 / dt_s)
        p[K.P_NOTCH_ON] = 1.0
        p[K.P_NB0], p[K.P_NB1], p[K.P_NB2] = b / a[0]
        p[K.P_NA1], p[K.P_NA2] = a[1] / a[0], a[2] / a[0]
    return p


def initial_controller_state(params: np.ndarray) -> np.ndarray:
    """Controller state at rest: integral at its start value, K_hat at its floor.

    The first period moves K_hat to K0 when it finds the pressure outside the
    quasi-static band (start-up, module docstring).
    """
    s = np.zeros(K.N_STATE)
    s[K.S_INTEGRAL] = min(max(params[K.P_I_START], params[K.P_UMIN]), params[K.P_UMAX])
    s[K.S_K_RAW] = params[K.P_KFLOOR]
    s[K.S_K_HAT] = params[K.P_KFLOOR]
    s[K.S_PREV_TARGET] = np.nan
    s[K.S_KI] = _scheduled_ki(params, params[K.P_KFLOOR])
    s[K.S_U_PI] = s[K.S_INTEGRAL]
    return s


def prime_notch(params: np.ndarray, state: np.ndarray, measured_pa: float) -> None:
    """Set the notch memory to its steady state for a constant input (no start transient)."""
    if params[K.P_NOTCH_ON] > 0.5:
        y = measured_pa
        state[K.S_NOTCH1] = y - params[K.P_NB0] * measured_pa
        state[K.S_NOTCH2] = params[K.P_NB2] * measured_pa - params[K.P_NA2] * y
