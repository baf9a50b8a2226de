"""The simulated plant's control period in compiled stages: each piece of plant physics written once.

Two kernels compose these stages, in the same order and with the same random draws, so that a
processor-in-the-loop run with the simulated rig's seed is the simulated run bit for bit:
:func:`artmouth.kernels.loop.run_block` (the controller and the plant advanced together) and
:mod:`artmouth.kernels.pil_plant` (the plant stepped around each exchange with the firmware). A
period (dt = 1/25 kHz) of the plant is

1. :func:`sensor_noise` (the period's random draws) and :func:`sensor_reading`: the true mouth
   pressure read with the sensor's gain and offset errors and the auto-zero's trim, white and
   turbulent noise (Ornstein-Uhlenbeck, rms growing as the square of the valve flow), the 16-bit
   ADC with saturation (:func:`quantise`) and any injected sensor fault;
2. (the safety layer and the controller: the loop's or the firmware's, not the plant's);
3. :func:`amplifier_current` (mA) on the DAC's command; :func:`supply_pressure` (the supply line
   following its set value, the sinusoidal fluctuation, bar), :func:`supply_drift` (its random
   drift) and :func:`supply_settings` (what the supply sets: opening current, friction play,
   supercritical flow); the flow-limit interlock's cap at that supply, :func:`flow_cap_command_v` (V);
4. ``Q_NSUB`` times :func:`plant_substep` on the held current: the armature (exact zero-order-hold
   discretisation), the friction play (:func:`friction_play`), the linear opening, the valve's flow
   law (eq. 3/4) and the isothermal cavity dPm/dt = (Qi - alpha sqrt(Pm) - q_inst) / nu integrated
   implicitly in sqrt(Pm) (closed form, stable down to Pm = 0); with an instrument attached, its
   model (:func:`artmouth.kernels.recorder.recorder_step`, the instrument's own kernel) advances
   every ``Q_INST_EVERY`` sub-steps and :func:`instrument_flow` is what its flow adds to the balance.

The stages read the plant's parameters once per block into named tuples (:func:`sensor_constants`,
:func:`drive_constants`, :func:`substep_constants`; the slots are declared in
:mod:`artmouth.kernels.loop`) and take and return the state as scalars, so that a composition keeps
it in registers. The per-period stages are inlined into the compositions (``inline="always"``) and
take no array: an array passed to an inlined function costs a reference-count update each call
(measured: the regulation loop about 40 % slower per period with them); the draws (:func:`sensor_noise`,
:func:`supply_drift`) and the rarely-needed :func:`supply_settings` and :func:`flow_cap_command_v`
are ordinary calls. Compiled like the loop (``error_model="numpy"``: IEEE divisions, the same bits;
docs/speed.md).
"""

from __future__ import annotations

import math
from collections import namedtuple

import numba as nb
import numpy as np

from artmouth.constants import PA_PER_BAR, PATM_PA
from artmouth.kernels import random as _rng
from artmouth.kernels.valve import valve_flow_m3s


@nb.njit(cache=True, error_model="numpy", inline="always")
def quantise(x, lsb, full_scale):
    """A converter's reading of ``x``: clamped to +/- ``full_scale``, rounded to the nearest step ``lsb``."""
    if x > full_scale:
        x = full_scale
    elif x < -full_scale:
        x = -full_scale
    return math.floor(x * (1.0 / lsb) + 0.5) * lsb


#: the sensor's parameters, read from ``q`` once (:func:`sensor_constants`) and held over a block
SensorConstants = namedtuple("SensorConstants", [
    "gain", "offset", "zero", "noise", "noise_gain", "white", "turb_gain", "turb_a", "turb_b", "inv_qref",
    "lsb", "full_scale", "fault"])


@nb.njit(cache=True, error_model="numpy")
def sensor_constants(q):
    """The sensor's parameters from ``q``: gain, offset (Pa) and the auto-zero's trim (Pa), the noises (white rms
    Pa, turbulent rms Pa at the reference flow, its one-pole coefficient and sqrt(1 - a^2), 1 / reference flow
    s/m^3), the ADC's step and full scale (Pa) and the injected fault (0 none, 1 dropout, 2 stuck, 3 saturated)."""
    turb_a = q[K.Q_TURB_A]
    return SensorConstants(q[K.Q_SENS_GAIN], q[K.Q_SENS_OFFSET], q[K.Q_SENS_ZERO], q[K.Q_NOISE] > 0.5,
                           q[K.Q_NOISE_GAIN], q[K.Q_WHITE], q[K.Q_TURB], turb_a, math.sqrt(1.0 - turb_a * turb_a),
                           1.0 / q[K.Q_TURB_QREF], q[K.Q_SENS_LSB], q[K.Q_SENS_FS], int(q[K.Q_SENS_FAULT]))


@nb.njit(cache=True, error_model="numpy")
def sensor_noise(c, rng):
    """Stage 1's random draws: two standard normal deviates (white, turbulent) when the noises are on, else zeros."""
    if c.noise:
        return _rng.normal_pair(rng)
    return 0.0, 0.0


@nb.njit(cache=True, error_model="numpy", inline="always")
def sensor_reading(c, pm, qi, turb, held, n1, n2):
    """Stage 1: the pressure sensor's reading (Pa) of the true mouth pressure ``pm`` (Pa, relative).

    ``c``: :func:`sensor_constants`; ``qi``: the valve flow (m^3/s) that sets the turbulent noise; ``turb``:
    its unit-variance state; ``held``: the reading an injected stuck-sensor fault holds; ``n1``, ``n2``:
    :func:`sensor_noise`. Returns ``(measured, turb, held)``.
    """
    measured = c.gain * pm + c.offset - c.zero  # the auto-zero trims the offset before the ADC
    if c.noise:
        turb = c.turb_a * turb + c.turb_b * n2
        ratio = qi * c.inv_qref
        measured += c.noise_gain * (c.white * n1 + c.turb_gain * ratio * ratio * turb)
    measured = quantise(measured, c.lsb, c.full_scale)
    if c.fault == 1:
        measured = np.nan
    elif c.fault == 2:
        measured = held
    elif c.fault == 3:
        measured = c.full_scale
    else:
        held = measured
    return measured, turb, held


#: the amplifier's and the supply's parameters, read from ``q`` once (:func:`drive_constants`)
DriveConstants = namedtuple("DriveConstants", [
    "amp_offset", "amp_gain", "imin", "imax", "supply_a", "p1_set", "fluct_amp", "fluct_period", "dt",
    "drift_rms", "drift_a", "drift_b"])


@nb.njit(cache=True, error_model="numpy")
def drive_constants(q):
    """The amplifier's current at 0 V (mA), gain (mA/V) and range (mA); the supply line's one-pole coefficient
    and set value (bar), its sinusoidal fluctuation (bar, s), the control period (s) and the random drift (rms
    bar, one-pole coefficient a and sqrt(1 - a^2)), from ``q``."""
    drift_a = q[K.Q_DRIFT_A]
    return DriveConstants(q[K.Q_AMP_OFFSET], q[K.Q_AMP_GAIN], q[K.Q_IMIN], q[K.Q_IMAX], q[K.Q_SUPPLY_A], q[K.Q_P1],
                          q[K.Q_FLUCT_AMP], q[K.Q_FLUCT_PERIOD], q[K.Q_DT], q[K.Q_DRIFT_RMS], drift_a,
                          math.sqrt(1.0 - drift_a * drift_a))


@nb.njit(cache=True, error_model="numpy", inline="always")
def amplifier_current(c, command):
    """Stage 3: the amplifier's coil current (mA) for the DAC's command (V), clipped to its range."""
    current = c.amp_offset + c.amp_gain * command
    if current < c.imin:
        current = c.imin
    elif current > c.imax:
        current = c.imax
    return current


@nb.njit(cache=True, error_model="numpy", inline="always")
def supply_pressure(c, p1_line, drift, index):
    """Stage 3: the supply pressure of control period ``index`` (bar, relative, >= 0).

    The line ``p1_line`` follows its set value by one pole; the sinusoidal fluctuation and the random
    drift ``drift`` (bar, :func:`supply_drift`) add to it. Returns ``(p1, p1_line)``.
    """
    p1_line += c.supply_a * (c.p1_set - p1_line)
    p1 = p1_line + drift
    if c.fluct_amp > 0.0:
        p1 += c.fluct_amp * math.sin(2.0 * math.pi * index * c.dt / c.fluct_period)
    if p1 < 0.0:
        p1 = 0.0
    return p1, p1_line


@nb.njit(cache=True, error_model="numpy")
def supply_drift(c, drift, rng):
    """Stage 3: the random drift of the supply (bar) for the next period (one pole on a normal draw), if any."""
    if c.drift_rms > 0.0:
        return c.drift_a * drift + c.drift_rms * c.drift_b * _rng.normal(rng)
    return drift


@nb.njit(cache=True, error_model="numpy")
def supply_settings(q, p1):
    """Stage 3: what the supply ``p1`` (bar, relative) sets in the valve, a pure function of it.

    Returns ``(i_open, half_play, inv_span, p1_abs, q_full_super)``: the opening current (mA), the
    friction play's half width (mA; 0 without friction), 1 / (full-opening current - opening current)
    (1/mA), the absolute supply (Pa) and the supercritical flow at full opening (m^3/s).
    """
    i_open = q[K.Q_I_OPEN_REF] + q[K.Q_I_OPEN_SLOPE] * (p1 - q[K.Q_P1_REF])
    half_play = 0.0
    if q[K.Q_FRICTION] > 0.5:
        half_play = 0.5 * max(q[K.Q_HYST_REF] + q[K.Q_HYST_SLOPE] * (p1 - q[K.Q_P1_REF]), 0.0)
    inv_span = 1.0 / (q[K.Q_I_FULL] - i_open)
    p1_abs = p1 * PA_PER_BAR + PATM_PA
    return i_open, half_play, inv_span, p1_abs, q[K.Q_SUPER_PER_PA] * p1_abs


@nb.njit(cache=True, error_model="numpy", inline="always")
def friction_play(z, y, half_play, caught, stiction, spot):
    """The friction play on the armature position y: its new output z and whether it is caught at the sticky spot.

    Without stiction (``stiction`` 0): the plain play (backlash) of width 2 half_play.
    With stiction, an output that crosses the sticky spot ``spot`` is caught there
    (caught = 1) and breaks away only when y leaves the play by ``stiction`` more; it
    then jumps to the play's edge (the armature's sudden release of fig. 15).
    """
    if caught > 0.5:
        if z < y - half_play - stiction:
            return y - half_play, 0.0
        if z > y + half_play + stiction:
            return y + half_play, 0.0
        return z, caught
    z_old = z
    if z < y - half_play:
        z = y - half_play
    elif z > y + half_play:
        z = y + half_play
    if stiction > 0.0 and (z_old < spot <= z or z <= spot < z_old):
        return spot, 1.0
    return z, caught


#: the sub-steps' parameters, read from ``q`` once (:func:`substep_constants`) and held over a block
SubstepConstants = namedtuple("SubstepConstants", [
    "nsub", "c_cav", "b", "b2", "inst_on", "inst_every", "alpha_inst", "valve_stuck",
    "phi00", "phi01", "phi10", "phi11", "gam0", "gam1", "stiction", "spot", "kv", "temp", "rho"])


@nb.njit(cache=True, error_model="numpy")
def substep_constants(q):
    """The sub-steps' parameters from ``q``: their number per period, the cavity's h / nu (Pa s/m^3, h the
    sub-step) with b = alpha h / nu and b^2, the instrument's coupling, the armature's ZOH matrices, the
    stiction (mA), the valve's flow coefficient (m^3/h), the air's temperature (K) and density (kg/m^3)."""
    nsub = int(q[K.Q_NSUB])
    c_cav = q[K.Q_DT] / nsub * q[K.Q_INV_NU]
    b = c_cav * q[K.Q_ALPHA]
    return SubstepConstants(nsub, c_cav, b, b * b, q[K.Q_INST_ON] > 0.5, int(q[K.Q_INST_EVERY]), q[K.Q_ALPHA_INST],
                            q[K.Q_VALVE_STUCK] > 0.5, q[K.Q_PHI00], q[K.Q_PHI01], q[K.Q_PHI10], q[K.Q_PHI11],
                            q[K.Q_GAM0], q[K.Q_GAM1], q[K.Q_STICTION], q[K.Q_STICTION_SPOT], q[K.Q_KV],
                            q[K.Q_TEMP], q[K.Q_RHO])


@nb.njit(cache=True, error_model="numpy", inline="always")
def instrument_flow(c, q_inst, pm):
    """Stage 4: the instrument's flow ``q_inst`` (m^3/s, from its model's step on the mouth pressure ``pm``, Pa)
    minus its quasi-static part alpha_inst sqrt(Pm), already in the load: what enters the cavity's balance."""
    return q_inst - c.alpha_inst * math.sqrt(pm if pm > 0.0 else 0.0)


@nb.njit(cache=True, error_model="numpy", inline="always")
def plant_substep(c, current, i_open, half_play, inv_span, p1_abs, q_full_super, pm, y, ydot, z, caught, extra):
    """Stage 4: one plant sub-step (h = dt / ``Q_NSUB``) on the held coil current ``current`` (mA).

    ``c``: :func:`substep_constants`; ``i_open`` ... ``q_full_super``: :func:`supply_settings` of the
    period. State: mouth pressure ``pm`` (Pa, relative), armature position ``y`` (mA) and rate ``ydot``
    (mA/s), the friction play's output ``z`` (mA) and ``caught`` flag; ``extra``: :func:`instrument_flow`
    (m^3/s), held between acoustic samples. Returns ``(pm, y, ydot, z, caught, qi, opening)`` with the
    valve's flow ``qi`` (m^3/s) and opening (0..1).
    """
    if not c.valve_stuck:
        y_new = c.phi00 * y + c.phi01 * ydot + c.gam0 * current
        ydot = c.phi10 * y + c.phi11 * ydot + c.gam1 * current
        y = y_new
    z, caught = friction_play(z, y, half_play, caught, c.stiction, c.spot)
    opening = (z - i_open) * inv_span
    if opening < 0.0:
        opening = 0.0
    elif opening > 1.0:
        opening = 1.0
    if p1_abs > 2.0 * (pm + PATM_PA):  # supercritical: independent of Pm (eq. 4)
        qi = q_full_super * opening
    else:
        qi = valve_flow_m3s(c.kv, opening, p1_abs, pm + PATM_PA, c.temp, c.rho)
    # implicit in s = sqrt(Pm): s^2 + c alpha s - (Pm + c Qi) = 0
    rhs = pm + c.c_cav * (qi - extra)
    if rhs <= 0.0:
        pm = rhs
    else:
        s = 0.5 * (-c.b + math.sqrt(c.b2 + 4.0 * rhs))
        pm = s * s
    return pm, y, ydot, z, caught, qi, opening


@nb.njit(cache=True, error_model="numpy")
def _cap_at(q, p1):
    """Highest command (V) of the flow-limit interlock at the supply ``p1`` (bar, relative)."""
    p1_abs = p1 * PA_PER_BAR + PATM_PA
    p_bound = q[K.Q_CAP_P_BOUND]
    q_full = valve_flow_m3s(q[K.Q_CAP_KV], 1.0, p1_abs, p_bound + PATM_PA, q[K.Q_TEMP], q[K.Q_RHO])
    if q[K.Q_CEIL_FLOW] >= q_full:
        return q[K.Q_DAC_RANGE]
    i_open = q[K.Q_CAP_I_OPEN_REF] + q[K.Q_CAP_I_OPEN_SLOPE] * (p1 - q[K.Q_CAP_P1_REF])
    i_cap = i_open + q[K.Q_CEIL_FLOW] / q_full * (q[K.Q_CAP_I_FULL] - i_open) - q[K.Q_CAP_MARGIN]
    return (i_cap - q[K.Q_CAP_AMP_OFFSET]) / q[K.Q_CAP_AMP_GAIN]


@nb.njit(cache=True, error_model="numpy")
def flow_cap_command_v(q, p1, p1_last):
    """The flow-limit interlock's cap on the spool (V of command) at the measured supply ``p1`` (bar, relative).

    From the declared rig at its most adverse within the declared tolerances (highest
    kv, lowest opening current, highest amplifier offset, in the ``Q_CAP_*`` slots): a
    spool at or below the cap's position keeps the valve's flow at or below
    ``Q_CEIL_FLOW``, the flow that holds ``Q_CAP_P_BOUND`` through the declared load
    (the armature governor keeps the spool there, :mod:`artmouth.kernels.governor`). A
    rising supply (``p1 > p1_last``, one period apart) is extrapolated over
    ``Q_CAP_LEAD_N`` periods (the armature's settling time); the lower of the two caps
    is taken, as the opening current's slope may have either sign. Derivation: docs/flow-limit-bound.md.
    """
    cap = _cap_at(q, p1)
    rise = p1 - p1_last
    if rise > 0.0:
        ahead = _cap_at(q, p1 + rise * q[K.Q_CAP_LEAD_N])
        if ahead < cap:
            cap = ahead
    return cap


# The slot indices: declared in loop.py (the plant's parameter and state layout), which composes these stages and
# so imports this module first; numba reads K.Q_* when it compiles a stage, after both modules are loaded. Imported
# last, so that either module may be imported first.
from artmouth.kernels import loop as K  # noqa: E402
