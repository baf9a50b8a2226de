"""The controller's compiled step (one call per control period) and the named slots of its arrays.

See :mod:`artmouth.regulate.law` for the law, its settings and how they are packed.
"""

from __future__ import annotations

import math

import numba as nb

from artmouth.kernels.layout import slot_count

#: the controller's parameter array (float64), packed by artmouth.regulate.law.pack_controller
N_PARAMS = slot_count("P_", [
    ('OPEN_LOOP', '1: no feedback, command = feed-forward + excitation'),
    ('KP', 'proportional gain (V/kPa)'),
    ('KI0', 'integral gain at the reference point (V/(kPa s))'),
    ('UMIN', 'lower command clamp (V)'),
    ('UMAX', 'upper command clamp (V); the rig lowers it to its flow limit'),
    ('SCHEDULE', 'SCHEDULE_FIXED, _ADAPTIVE or _POLE'),
    ('GAMMA', 'gradient gain of the K estimator (1/(V^2 s))'),
    ('V0', 'opening command of K = Pm/(u - V0) (V)'),
    ('KLP_TAU', 'time constant of the low-pass on K_hat (s)'),
    ('KREF', 'K0 at the reference point (kPa/V)'),
    ('KFLOOR', 'floor of K_hat (kPa/V)'),
    ('BETA', 'beta of eq. 27'),
    ('TAU_PER_K', 'tau/K of the pole-compensating schedule (s V/kPa)'),
    ('KI_MAX', 'upper bound of the scheduled ki (V/(kPa s))'),
    ('DITHER_SHAPE', 'index in DITHER_SHAPES'),
    ('DITHER_AMP', 'dither amplitude (V)'),
    ('DITHER_FREQ', 'dither frequency (Hz)'),
    ('COULOMB', 'Coulomb offset (V)'),
    ('COULOMB_THRESH', 'target slope below which no offset (kPa/s)'),
    ('FF_STATIC', 'static feed-forward (V)'),
    ('FF_DERIV', 'gain on the filtered target derivative (V s/kPa)'),
    ('FF_TAU', 'time constant of the derivative filter (s)'),
    ('DT', 'control period (s)'),
    ('NOTCH_ON', '1: notch the measured pressure at the dither frequency'),
    ('NB0', 'notch numerator b0'),
    ('NB1', 'notch numerator b1'),
    ('NB2', 'notch numerator b2'),
    ('NA1', 'notch denominator a1'),
    ('NA2', 'notch denominator a2'),
    ('FF_A', 'dt / (tau_ff + dt)'),
    ('KLP_A', 'dt / (tau_K + dt), 0 when the low-pass is off'),
    ('RATE', '1 / dt'),
    ('I_START', 'integral term at start (V)'),
])
# <slots P_> generated from the declaration above by python -m artmouth.kernels.layout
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
P_FF_A = 29
P_KLP_A = 30
P_RATE = 31
P_I_START = 32
# </slots P_>

#: the controller's state array (float64)
N_STATE = slot_count("S_", [
    ('INTEGRAL', 'integral term (V)'),
    ('K_RAW', 'gradient estimate of K (kPa/V)'),
    ('K_HAT', 'low-passed estimate used by the schedule (kPa/V)'),
    ('PREV_TARGET', 'previous target (kPa); NaN before the first step'),
    ('DERIV', 'filtered target derivative (kPa/s)'),
    ('PHASE', 'dither phase (cycles, in [0, 1))'),
    ('KI', 'integral gain in use (V/(kPa s))'),
    ('U_PI', 'last command before dither and excitation (V)'),
    ('NOTCH1', 'notch filter memory (transposed direct form II)'),
    ('NOTCH2', 'notch memory'),
    ('K_HOLD', 'sign of the first error while K_hat is held >= K0 after a step from rest, 0 once released'),
])
# <slots S_> generated from the declaration above by python -m artmouth.kernels.layout
S_INTEGRAL = 0
S_K_RAW = 1
S_K_HAT = 2
S_PREV_TARGET = 3
S_DERIV = 4
S_PHASE = 5
S_KI = 6
S_U_PI = 7
S_NOTCH1 = 8
S_NOTCH2 = 9
S_K_HOLD = 10
# </slots S_>

SCHEDULE_FIXED, SCHEDULE_ADAPTIVE, SCHEDULE_POLE = 0, 1, 2

#: Quasi-static band of the K estimator (eq. 24 defines K under quasi-static conditions): it adapts only
#: while |error| <= QUASI_STATIC_ERROR |target| + QUASI_STATIC_FLOOR_KPA. A run that starts outside the band
#: (a step from rest) starts K_hat at K0, so ki starts at beta ki0, and does not let K_hat below K0 (ki above its
#: start) until the error first changes sign (the pressure has reached its target). Not in the paper: see
#: artmouth/regulate/law.py.
QUASI_STATIC_ERROR = 0.1
#: ... plus this (kPa): the band is never narrower than the sensor can resolve (0.5 Pa rms noise, 0.3 Pa ADC)
QUASI_STATIC_FLOOR_KPA = 0.002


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

    quasi_static = abs(error) <= QUASI_STATIC_ERROR * abs(target) + QUASI_STATIC_FLOOR_KPA

    # 1. target derivative (filtered) -> feed-forward, Coulomb offset
    if math.isnan(s[S_PREV_TARGET]):  # the first period
        s[S_PREV_TARGET] = target
        if not quasi_static:  # a step from rest: start at the reference point, not at the floor; hold K_hat >= K0
            s[S_K_RAW] = max(p[P_KREF], p[P_KFLOOR])
            s[S_K_HAT] = s[S_K_RAW]
            s[S_K_HOLD] = 1.0 if error > 0.0 else -1.0
    if s[S_K_HOLD] != 0.0 and error * s[S_K_HOLD] <= 0.0:  # the pressure has reached its target: release
        s[S_K_HOLD] = 0.0
    slope = (target - s[S_PREV_TARGET]) * p[P_RATE]
    s[S_PREV_TARGET] = target
    s[S_DERIV] += p[P_FF_A] * (slope - s[S_DERIV])
    extra = p[P_FF_STATIC] + p[P_FF_DERIV] * s[S_DERIV]
    if p[P_COULOMB] > 0.0 and abs(s[S_DERIV]) > p[P_COULOMB_THRESH]:
        extra += p[P_COULOMB] if s[S_DERIV] > 0.0 else -p[P_COULOMB]

    # 2. online estimator of K (eq. 26), on the command above the opening offset, quasi-static only;
    #    during the start-up hold not below K0 (ki not above its start value)
    u_open = s[S_U_PI] - p[P_V0]
    floor = p[P_KFLOOR]
    if u_open > 0.05 and quasi_static:
        eps = measured_pa * 1e-3 - s[S_K_RAW] * u_open
        s[S_K_RAW] += p[P_GAMMA] * dt * eps * u_open
        if s[S_K_HOLD] != 0.0 and s[S_K_RAW] < p[P_KREF]:
            s[S_K_RAW] = p[P_KREF]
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
