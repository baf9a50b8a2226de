"""The simulated plant alone, stepped in two halves per control period, for processor-in-the-loop runs.

:func:`artmouth.kernels.loop.run_block` advances controller and plant together. When the
controller is the firmware (in QEMU, over a link), the host steps the plant around each
exchange: :func:`sense` is step 1 of that kernel (the sensor reading of the period, noise,
ADC and injected sensor faults), :func:`actuate` is steps 3-4 on the firmware's DAC command
(amplifier, supply line and the flow-limit ceiling it sets, the plant sub-steps with the
instrument model when one is attached). The same parameter and state arrays, the same random
draws in the same order: with the same command a PIL run reproduces the simulated rig bit for
bit. The safety layer and the controller are the firmware's; this kernel never runs them.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from artmouth.constants import PA_PER_BAR, PATM_PA
from artmouth.kernels import loop as K
from artmouth.kernels import random as _rng
from artmouth.kernels.recorder import recorder_step
from artmouth.kernels.valve import valve_flow_m3s


@nb.njit(cache=True)
def sense(q, x, rng):
    """The reading of the period (step 1 of the rig kernel); advances the sensor's noise state."""
    pm = x[K.X_PM]
    measured = q[K.Q_SENS_GAIN] * pm + q[K.Q_SENS_OFFSET] - q[K.Q_SENS_ZERO]  # the auto-zero's trim
    if q[K.Q_NOISE] > 0.5:
        n1, n2 = _rng.normal_pair(rng)
        turb_a = q[K.Q_TURB_A]
        turb = turb_a * x[K.X_TURB] + math.sqrt(1.0 - turb_a * turb_a) * n2
        x[K.X_TURB] = turb
        ratio = x[K.X_QI] * (1.0 / q[K.Q_TURB_QREF])
        measured += q[K.Q_NOISE_GAIN] * (q[K.Q_WHITE] * n1 + q[K.Q_TURB] * ratio * ratio * turb)
    measured = K._quantise(measured, q[K.Q_SENS_LSB], q[K.Q_SENS_FS])
    fault = int(q[K.Q_SENS_FAULT])
    if fault == 1:
        measured = np.nan
    elif fault == 2:
        measured = x[K.X_HELD]
    elif fault == 3:
        measured = q[K.Q_SENS_FS]
    else:
        x[K.X_HELD] = measured
    return measured


@nb.njit(cache=True)
def mean_reading(q, x, rng, n):
    """Mean of ``n`` readings of the plant state ``x`` held (the auto-zero at rest), in Pa."""
    total = 0.0
    for _ in range(n):
        total += sense(q, x, rng)
    return total / n


@nb.njit(cache=True)
def actuate(q, x, rng, command, out, k, ip, ist, irng, acoustic_out, a_idx):
    """Steps 3-4 of the rig kernel on the firmware's (quantised) DAC command for one period.

    Fills rows OUT_TRUE, OUT_COMMAND, OUT_CURRENT, OUT_OPENING, OUT_FLOW, OUT_SUPPLY of column ``k`` of
    ``out``, updates ``x`` (the flow-limit ceiling X_CMD_CEIL of the next period included) and
    writes the instrument's acoustic samples from ``a_idx``; returns the next acoustic index.
    """
    dt = q[K.Q_DT]
    nsub = int(q[K.Q_NSUB])
    h = dt / nsub
    c_cav = h * q[K.Q_INV_NU]
    alpha = q[K.Q_ALPHA]
    b = c_cav * alpha
    b2 = b * b
    inst_on = q[K.Q_INST_ON] > 0.5
    inst_every = int(q[K.Q_INST_EVERY])
    alpha_inst = q[K.Q_ALPHA_INST]
    valve_stuck = q[K.Q_VALVE_STUCK] > 0.5
    safe_on = q[K.Q_SAFE_ON] > 0.5
    friction = q[K.Q_FRICTION] > 0.5
    phi00, phi01, phi10, phi11 = q[K.Q_PHI00], q[K.Q_PHI01], q[K.Q_PHI10], q[K.Q_PHI11]
    gam0, gam1 = q[K.Q_GAM0], q[K.Q_GAM1]
    pm, y, ydot, z = x[K.X_PM], x[K.X_Y], x[K.X_YDOT], x[K.X_Z]
    qi, opening = x[K.X_QI], x[K.X_OPENING]
    extra, p1_line, drift = x[K.X_INST_EXTRA], x[K.X_P1], x[K.X_DRIFT]
    index = x[K.X_INDEX]
    cmd_ceil = x[K.X_CMD_CEIL]
    stiction, spot, caught = q[K.Q_STICTION], q[K.Q_STICTION_SPOT], x[K.X_CAUGHT]

    current = q[K.Q_AMP_OFFSET] + q[K.Q_AMP_GAIN] * command
    if current < q[K.Q_IMIN]:
        current = q[K.Q_IMIN]
    elif current > q[K.Q_IMAX]:
        current = q[K.Q_IMAX]

    # 3. supply pressure and what it sets (recomputed each period: a pure function of p1)
    p1_line += q[K.Q_SUPPLY_A] * (q[K.Q_P1] - p1_line)
    p1 = p1_line + drift
    if q[K.Q_FLUCT_AMP] > 0.0:
        p1 += q[K.Q_FLUCT_AMP] * math.sin(2.0 * math.pi * index * dt / q[K.Q_FLUCT_PERIOD])
    if q[K.Q_DRIFT_RMS] > 0.0:
        ad = q[K.Q_DRIFT_A]
        drift = ad * drift + q[K.Q_DRIFT_RMS] * math.sqrt(1.0 - ad * ad) * _rng.normal(rng)
    if p1 < 0.0:
        p1 = 0.0
    i_open = q[K.Q_I_OPEN_REF] + q[K.Q_I_OPEN_SLOPE] * (p1 - q[K.Q_P1_REF])
    half_play = 0.0
    if friction:
        half_play = 0.5 * max(q[K.Q_HYST_REF] + q[K.Q_HYST_SLOPE] * (p1 - q[K.Q_P1_REF]), 0.0)
    inv_span = 1.0 / (q[K.Q_I_FULL] - i_open)
    p1_abs = p1 * PA_PER_BAR + PATM_PA
    q_full_super = q[K.Q_SUPER_PER_PA] * p1_abs
    if safe_on:
        cmd_ceil = K.flow_cap_command_v(q, p1, x[K.X_P1_LAST])
    x[K.X_P1_LAST] = p1

    # 4. plant sub-steps
    pm_sampled = pm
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
        z, caught = K.friction_play(z, y, half_play, caught, stiction, spot)
        opening = (z - i_open) * inv_span
        if opening < 0.0:
            opening = 0.0
        elif opening > 1.0:
            opening = 1.0
        if p1_abs > 2.0 * (pm + PATM_PA):
            qi = q_full_super * opening
        else:
            qi = valve_flow_m3s(q[K.Q_KV], opening, p1_abs, pm + PATM_PA, q[K.Q_TEMP], q[K.Q_RHO])
        rhs = pm + c_cav * (qi - extra)
        if rhs <= 0.0:
            pm = rhs
        else:
            s = 0.5 * (-b + math.sqrt(b2 + 4.0 * rhs))
            pm = s * s

    out[K.OUT_TRUE, k] = pm_sampled
    out[K.OUT_COMMAND, k] = command
    out[K.OUT_CURRENT, k] = current
    out[K.OUT_OPENING, k] = opening
    out[K.OUT_FLOW, k] = qi
    out[K.OUT_SUPPLY, k] = p1
    x[K.X_PM], x[K.X_Y], x[K.X_YDOT], x[K.X_Z] = pm, y, ydot, z
    x[K.X_QI], x[K.X_OPENING] = qi, opening
    x[K.X_INST_EXTRA], x[K.X_P1], x[K.X_DRIFT] = extra, p1_line, drift
    x[K.X_INDEX] = index + 1.0
    x[K.X_CMD_CEIL] = cmd_ceil
    x[K.X_CAUGHT] = caught
    return a_idx
