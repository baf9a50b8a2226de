"""The simulated plant's control period in compiled stages: each piece of plant physics written once.

Two kernels compose these stages, in the same order and with the same random draws, so that a
processor-in-the-loop run with the simulated rig's seed is the simulated run bit for bit:
:func:`artmouth.kernels.loop.run_block` (the controller and the plant advanced together) and
:mod:`artmouth.kernels.pil_plant` (the plant stepped around each exchange with the firmware). A
period (dt = 1/25 kHz) of the plant is

1. :func:`sensor_reading`: the true mouth pressure read with the sensor's gain and offset errors and
   the auto-zero's trim, white and turbulent noise (Ornstein-Uhlenbeck, rms growing as the square of
   the valve flow), the 16-bit ADC with saturation (:func:`quantise`) and any injected sensor fault;
2. (the safety layer and the controller: the loop's or the firmware's, not the plant's);
3. :func:`amplifier_current` (mA) on the DAC's command; :func:`supply_pressure` (the supply line
   following its set value, the sinusoidal fluctuation and random drift, bar) and
   :func:`supply_settings` (what the supply sets: opening current, friction play, supercritical
   flow); the flow-limit interlock's cap at that supply, :func:`flow_cap_command_v` (V);
4. :func:`plant_substeps`: the held current through ``Q_NSUB`` sub-steps of the armature (exact
   zero-order-hold discretisation), the friction play (:func:`friction_play`), the linear opening,
   the valve's flow law (eq. 3/4) and the isothermal cavity dPm/dt = (Qi - alpha sqrt(Pm) - q_inst) / nu
   integrated implicitly in sqrt(Pm) (closed form, stable down to Pm = 0), with the instrument model
   advanced at the acoustic rate when one is attached.

The stages read the plant's parameters ``q`` by the slots declared in :mod:`artmouth.kernels.loop`
and take and return the state as scalars, so that a composition keeps it in registers over a block.
Compiled like the loop (``error_model="numpy"``: IEEE divisions, the same bits; docs/speed.md).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from artmouth.constants import PA_PER_BAR, PATM_PA
from artmouth.kernels import random as _rng
from artmouth.kernels.recorder import recorder_step
from artmouth.kernels.valve import valve_flow_m3s


@nb.njit(cache=True, error_model="numpy")
def quantise(x, lsb, full_scale):
    """A converter's reading of ``x``: clamped to +/- ``full_scale``, rounded to the nearest step ``lsb``."""
    if x > full_scale:
        x = full_scale
    elif x < -full_scale:
        x = -full_scale
    return math.floor(x * (1.0 / lsb) + 0.5) * lsb


@nb.njit(cache=True, error_model="numpy")
def sensor_reading(q, pm, qi, turb, held, rng):
    """Stage 1: the pressure sensor's reading (Pa) of the true mouth pressure ``pm`` (Pa, relative).

    ``qi``: the valve flow (m^3/s) that sets the turbulent noise; ``turb``: its unit-variance state;
    ``held``: the reading an injected stuck-sensor fault holds. Returns ``(measured, turb, held)``.
    """
    measured = q[K.Q_SENS_GAIN] * pm + q[K.Q_SENS_OFFSET] - q[K.Q_SENS_ZERO]  # the auto-zero trims before the ADC
    if q[K.Q_NOISE] > 0.5:
        n1, n2 = _rng.normal_pair(rng)
        turb_a = q[K.Q_TURB_A]
        turb = turb_a * turb + math.sqrt(1.0 - turb_a * turb_a) * n2
        ratio = qi * (1.0 / q[K.Q_TURB_QREF])
        measured += q[K.Q_NOISE_GAIN] * (q[K.Q_WHITE] * n1 + q[K.Q_TURB] * ratio * ratio * turb)
    measured = quantise(measured, q[K.Q_SENS_LSB], q[K.Q_SENS_FS])
    fault = int(q[K.Q_SENS_FAULT])
    if fault == 1:
        measured = np.nan
    elif fault == 2:
        measured = held
    elif fault == 3:
        measured = q[K.Q_SENS_FS]
    else:
        held = measured
    return measured, turb, held


@nb.njit(cache=True, error_model="numpy")
def amplifier_current(q, command):
    """Stage 3: the amplifier's coil current (mA) for the DAC's command (V), clipped to its range."""
    current = q[K.Q_AMP_OFFSET] + q[K.Q_AMP_GAIN] * command
    if current < q[K.Q_IMIN]:
        current = q[K.Q_IMIN]
    elif current > q[K.Q_IMAX]:
        current = q[K.Q_IMAX]
    return current


@nb.njit(cache=True, error_model="numpy")
def supply_pressure(q, p1_line, drift, index, rng):
    """Stage 3: the supply pressure of control period ``index`` (bar, relative, >= 0).

    The line ``p1_line`` follows its set value by one pole; the sinusoidal fluctuation and the random
    drift (one-pole, ``drift``, bar) add to it. Returns ``(p1, p1_line, drift)``.
    """
    p1_line += q[K.Q_SUPPLY_A] * (q[K.Q_P1] - p1_line)
    p1 = p1_line + drift
    if q[K.Q_FLUCT_AMP] > 0.0:
        p1 += q[K.Q_FLUCT_AMP] * math.sin(2.0 * math.pi * index * q[K.Q_DT] / q[K.Q_FLUCT_PERIOD])
    if q[K.Q_DRIFT_RMS] > 0.0:
        ad = q[K.Q_DRIFT_A]
        drift = ad * drift + q[K.Q_DRIFT_RMS] * math.sqrt(1.0 - ad * ad) * _rng.normal(rng)
    if p1 < 0.0:
        p1 = 0.0
    return p1, p1_line, drift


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


@nb.njit(cache=True, error_model="numpy")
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


@nb.njit(cache=True, error_model="numpy")
def plant_substeps(q, current, i_open, half_play, inv_span, p1_abs, q_full_super,
                   pm, y, ydot, z, caught, qi, opening, extra, ip, ist, irng, acoustic_out, a_idx):
    """Stage 4: the ``Q_NSUB`` plant sub-steps of one period on the held coil current ``current`` (mA).

    ``i_open`` ... ``q_full_super``: :func:`supply_settings` of the period. State: mouth pressure ``pm``
    (Pa, relative), armature position ``y`` (mA) and rate ``ydot`` (mA/s), the friction play's output
    ``z`` (mA) and ``caught`` flag, valve flow ``qi`` (m^3/s) and ``opening`` (0..1), and ``extra``, the
    instrument's flow minus its quasi-static part alpha_inst sqrt(Pm) (m^3/s), held between acoustic
    samples. With an instrument attached (``Q_INST_ON``) its model (``ip``, ``ist``, ``irng``) advances
    every ``Q_INST_EVERY`` sub-steps on the mouth pressure and writes its acoustic pressure (Pa) to
    ``acoustic_out`` from ``a_idx``. Returns ``(pm, y, ydot, z, caught, qi, opening, extra, a_idx)``.
    """
    nsub = int(q[K.Q_NSUB])
    c_cav = q[K.Q_DT] / nsub * q[K.Q_INV_NU]
    b = c_cav * q[K.Q_ALPHA]
    b2 = b * b
    inst_on = q[K.Q_INST_ON] > 0.5
    inst_every = int(q[K.Q_INST_EVERY])
    alpha_inst = q[K.Q_ALPHA_INST]
    valve_stuck = q[K.Q_VALVE_STUCK] > 0.5
    phi00, phi01, phi10, phi11 = q[K.Q_PHI00], q[K.Q_PHI01], q[K.Q_PHI10], q[K.Q_PHI11]
    gam0, gam1 = q[K.Q_GAM0], q[K.Q_GAM1]
    stiction, spot = q[K.Q_STICTION], q[K.Q_STICTION_SPOT]
    kv, temp, rho = q[K.Q_KV], q[K.Q_TEMP], q[K.Q_RHO]
    for j in range(nsub):
        if inst_on and j % inst_every == 0:
            q_inst, p_ac = recorder_step(ip, ist, irng, pm)
            extra = q_inst - alpha_inst * math.sqrt(pm if pm > 0.0 else 0.0)
            acoustic_out[a_idx] = p_ac
            a_idx += 1
        if not valve_stuck:
            y_new = phi00 * y + phi01 * ydot + gam0 * current
            ydot = phi10 * y + phi11 * ydot + gam1 * current
            y = y_new
        z, caught = friction_play(z, y, half_play, caught, stiction, spot)
        opening = (z - i_open) * inv_span
        if opening < 0.0:
            opening = 0.0
        elif opening > 1.0:
            opening = 1.0
        if p1_abs > 2.0 * (pm + PATM_PA):  # supercritical: independent of Pm (eq. 4)
            qi = q_full_super * opening
        else:
            qi = valve_flow_m3s(kv, opening, p1_abs, pm + PATM_PA, temp, rho)
        # implicit in s = sqrt(Pm): s^2 + c alpha s - (Pm + c Qi) = 0
        rhs = pm + c_cav * (qi - extra)
        if rhs <= 0.0:
            pm = rhs
        else:
            s = 0.5 * (-b + math.sqrt(b2 + 4.0 * rhs))
            pm = s * s
    return pm, y, ydot, z, caught, qi, opening, extra, a_idx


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
