"""The simulated plant alone, stepped in two halves per control period, for processor-in-the-loop runs.

:func:`artmouth.kernels.loop.run_block` advances controller and plant together. When the
controller is the firmware (in QEMU, over a link), the host steps the plant around each
exchange: :func:`sense` is step 1 of that kernel (the sensor reading of the period, noise,
ADC and injected sensor faults), :func:`actuate` is steps 3-5 on the firmware's DAC command
(amplifier, supply line and the flow-limit ceiling it sets, the plant sub-steps with the
instrument model when one is attached). Both halves are compositions of the stages of
:mod:`artmouth.kernels.plant_period`, the very ones the loop calls, on the same parameter and
state arrays with the same random draws in the same order: with the same command a PIL run
reproduces the simulated rig bit for bit. The safety layer and the controller are the
firmware's; this kernel never runs them.
"""

from __future__ import annotations

import numba as nb

from artmouth.kernels import loop as K
from artmouth.kernels.plant_period import (
    amplifier_current,
    drive_constants,
    flow_cap_command_v,
    instrument_flow,
    plant_substep,
    sensor_constants,
    sensor_noise,
    sensor_reading,
    substep_constants,
    supply_drift,
    supply_pressure,
    supply_settings,
)
from artmouth.kernels.recorder import recorder_step


@nb.njit(cache=True)
def sense(q, x, rng):
    """The reading of the period (Pa; step 1 of the rig kernel); advances the sensor's noise state in ``x``."""
    c = sensor_constants(q)
    n1, n2 = sensor_noise(c, rng)
    measured, x[K.X_TURB], x[K.X_HELD] = sensor_reading(c, x[K.X_PM], x[K.X_QI], x[K.X_TURB], x[K.X_HELD], n1, n2)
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
    """Steps 3-5 of the rig kernel on the firmware's (quantised) DAC command (V) for one period.

    Fills rows OUT_TRUE, OUT_COMMAND, OUT_CURRENT, OUT_OPENING, OUT_FLOW, OUT_SUPPLY of column ``k`` of
    ``out``, updates ``x`` (the flow-limit ceiling X_CMD_CEIL of the next period included) and
    writes the instrument's acoustic samples from ``a_idx``; returns the next acoustic index.
    """
    drive, substep = drive_constants(q), substep_constants(q)
    current = amplifier_current(drive, command)
    p1, x[K.X_P1] = supply_pressure(drive, x[K.X_P1], x[K.X_DRIFT], x[K.X_INDEX])
    x[K.X_DRIFT] = supply_drift(drive, x[K.X_DRIFT], rng)
    i_open, half_play, inv_span, p1_abs, q_full_super = supply_settings(q, p1)
    if q[K.Q_SAFE_ON] > 0.5:
        x[K.X_CMD_CEIL] = flow_cap_command_v(q, p1, x[K.X_P1_LAST])
    x[K.X_P1_LAST] = p1
    out[K.OUT_TRUE, k] = x[K.X_PM]
    pm, y, ydot, z, caught = x[K.X_PM], x[K.X_Y], x[K.X_YDOT], x[K.X_Z], x[K.X_CAUGHT]
    qi, opening, extra = x[K.X_QI], x[K.X_OPENING], x[K.X_INST_EXTRA]
    for j in range(substep.nsub):
        if substep.inst_on and j % substep.inst_every == 0:  # the instrument at the acoustic rate
            q_inst, acoustic_out[a_idx] = recorder_step(ip, ist, irng, pm)
            extra = instrument_flow(substep, q_inst, pm)
            a_idx += 1
        pm, y, ydot, z, caught, qi, opening = plant_substep(
            substep, current, i_open, half_play, inv_span, p1_abs, q_full_super, pm, y, ydot, z, caught, extra)
    out[K.OUT_COMMAND, k] = command
    out[K.OUT_CURRENT, k] = current
    out[K.OUT_OPENING, k] = opening
    out[K.OUT_FLOW, k] = qi
    out[K.OUT_SUPPLY, k] = p1
    x[K.X_PM], x[K.X_Y], x[K.X_YDOT], x[K.X_Z], x[K.X_CAUGHT] = pm, y, ydot, z, caught
    x[K.X_QI], x[K.X_OPENING], x[K.X_INST_EXTRA] = qi, opening, extra
    x[K.X_INDEX] += 1.0
    return a_idx
