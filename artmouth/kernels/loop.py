"""The compiled closed loop: controller + simulated rig advanced together, and the plant's slot layout.

One call of :func:`run_block` advances a block of control periods. Per period (dt = 1/25 kHz), the
plant's stages being those of :mod:`artmouth.kernels.plant_period` (written once, shared with the
processor-in-the-loop plant :mod:`artmouth.kernels.pil_plant`):

1. the sensor's reading of the true mouth pressure (``sensor_reading``: gain and offset errors, white
   and turbulent noise, 16-bit ADC with saturation, any injected sensor fault);
2. the safety layer checks the reading (not a number, ADC at
   full scale, filtered pressure extrapolated by its rate over the valve's
   closing time above the maximum, filtered rate above the limit, a frozen
   reading); on a trip (or once the host commanded it) the fail-safe command
   (the amplifier's minimum current: closed at any supply pressure) is sent from
   that very period and the controller no longer runs; otherwise the controller
   computes the command (:func:`artmouth.kernels.law.controller_step`); the
   flow-limit interlock caps it at the command whose steady flow holds the maximum
   pressure (:func:`artmouth.plant.flow_cap.command_ceiling_v`), the armature
   governor (:mod:`artmouth.kernels.governor`) at what keeps the spool below that;
3. the DAC quantises and clamps it, the amplifier turns it into a coil current
   (``amplifier_current``: 20 mA/V around 200 mA, clipped to 0..400 mA);
4. the supply pressure P1 (``supply_pressure``, ``supply_drift``: line dynamics, sinusoidal and random drift) sets
   the opening current and friction width (``supply_settings``) and the interlock's cap
   (``flow_cap_command_v``);
5. the plant sub-steps on the held current (``plant_substep``: armature, friction play, valve
   flow law, the cavity's implicit balance), the instrument model
   (:func:`artmouth.kernels.recorder.recorder_step`) advanced at the acoustic rate on the mouth
   pressure, its flow entering the balance (``instrument_flow``) and its acoustic pressure
   written to ``acoustic_out``.

Everything the loop remembers is in the state arrays the caller keeps, so results
do not depend on how a run is cut into blocks.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from artmouth.kernels.governor import N_MODELS, advance, allowed_command, transitions
from artmouth.kernels.law import P_UMAX, S_K_HAT, S_KI, controller_step
from artmouth.kernels.layout import slot_count
from artmouth.kernels.plant_period import (
    amplifier_current,
    drive_constants,
    flow_cap_command_v,
    instrument_flow,
    plant_substep,
    quantise,
    sensor_constants,
    sensor_noise,
    sensor_reading,
    substep_constants,
    supply_drift,
    supply_pressure,
    supply_settings,
)
from artmouth.kernels.recorder import recorder_step

#: the converters' rounding, by the name the firmware's equality tests use
_quantise = quantise

# error_model="numpy" as in kernels/recorder.py: IEEE divisions without the per-division zero test
# (the same bits; docs/speed.md).

#: the plant's parameter array (float64), packed by artmouth.rig.simulated.pack_plant
N_PLANT_PARAMS = slot_count("Q_", [
    ('DT', 'control period (s)'),
    ('NSUB', 'plant sub-steps per control period'),
    ('DAC_LSB', 'DAC step (V)'),
    ('DAC_RANGE', 'DAC range +/- (V)'),
    ('AMP_GAIN', 'amplifier gain (mA/V)'),
    ('AMP_OFFSET', 'amplifier current at 0 V (mA)'),
    ('IMIN', 'amplifier minimum current (mA)'),
    ('IMAX', 'amplifier maximum current (mA)'),
    ('PHI00', 'armature ZOH transition matrix (per sub-step)'),
    ('PHI01', ''),
    ('PHI10', ''),
    ('PHI11', ''),
    ('GAM0', 'armature ZOH input vector (per sub-step)'),
    ('GAM1', ''),
    ('I_FULL', 'current of full opening (mA)'),
    ('I_OPEN_REF', 'opening current at the reference supply (mA)'),
    ('I_OPEN_SLOPE', 'its change per bar of P1 (mA/bar)'),
    ('HYST_REF', 'friction play width at the reference supply (mA)'),
    ('HYST_SLOPE', 'its change per bar of P1 (mA/bar)'),
    ('P1_REF', 'reference supply pressure (bar, relative)'),
    ('FRICTION', '1: friction play on'),
    ('KV', 'valve flow coefficient (m^3/h)'),
    ('TEMP', 'air temperature (K)'),
    ('RHO', 'ambient air density (kg/m^3)'),
    ('P1', 'supply pressure set value (bar, relative)'),
    ('FLUCT_AMP', 'sinusoidal supply fluctuation (bar)'),
    ('FLUCT_PERIOD', 'its period (s)'),
    ('DRIFT_RMS', 'random supply drift rms (bar)'),
    ('DRIFT_A', 'its one-pole coefficient'),
    ('INV_NU', '1 / cavity compliance (Pa/m^3)'),
    ('ALPHA', 'alpha of the quasi-static load (m^3/s/Pa^0.5)'),
    ('SENS_LSB', 'pressure ADC step (Pa)'),
    ('SENS_FS', 'pressure ADC full scale (Pa)'),
    ('WHITE', 'sensor white noise rms (Pa)'),
    ('TURB', 'turbulent noise rms at the reference flow (Pa)'),
    ('TURB_QREF', 'reference flow of the turbulent noise (m^3/s)'),
    ('TURB_A', 'one-pole coefficient of the turbulent noise'),
    ('NOISE', '1: sensor noises on'),
    ('SUPER_PER_PA', 'supercritical full-opening flow per Pa of absolute P1 (m^3/s/Pa)'),
    ('INST_ON', '1: an instrument model is attached and advanced in the loop'),
    ('INST_EVERY', 'plant sub-steps per acoustic sample'),
    ('ALPHA_INST', "the instrument's quasi-static alpha (part of Q_ALPHA) (m^3/s/Pa^0.5)"),
    ('SAFE_ON', '1: interlocks active'),
    ('SAFE_PMAX', 'trip above this filtered measured pressure (Pa)'),
    ('SAFE_RATE', 'trip above this |filtered rate| of the measured pressure (Pa/s)'),
    ('SAFE_A_P', 'one-pole coefficient of the pressure filter (0.2 ms)'),
    ('SAFE_A_R', 'one-pole coefficient of the rate filter (0.5 ms)'),
    ('STUCK_N', 'periods of an unchanged reading that make it "stuck"'),
    ('STUCK_V', 'command change during a frozen reading that proves it stuck (V)'),
    ('SENS_FAULT', 'injected sensor fault: 0 none, 1 dropout (NaN), 2 stuck, 3 saturated'),
    ('NOISE_GAIN', 'injected noise burst: multiplier of the sensor noise'),
    ('VALVE_STUCK', 'injected: 1 freezes the armature where it is'),
    ('SAFE_LEAD', 'anticipation of the overpressure trip (s): trips on pressure + rate * lead'),
    ('SUPPLY_A', 'one-pole coefficient of the supply line (P1 follows its set value)'),
    ('SAFE_A_RS', 'one-pole coefficient of the slow rate filter of the rate trip (10 ms)'),
    ('RATE_HZ', 'control rate, 1 / Q_DT (Hz)'),
    ('SAFE_CMD', "the fail-safe command (V): the DAC's most negative code, the amplifier's minimum current"),
    ('CEIL_FLOW', 'flow-limit interlock: the flow that holds max_pressure through the declared load (m^3/s)'),
    ('CTRL_UMAX', "the controller's own upper clamp (V); the interlock lowers it to the flow limit"),
    ('STICTION', 'break-away excess of the friction at the sticky spot (mA); 0: no stiction'),
    ('STICTION_SPOT', 'armature position of the sticky spot (mA)'),
    ('SENS_GAIN', "the pressure sensor's gain: reads SENS_GAIN * Pm + SENS_OFFSET (1: calibrated)"),
    ('SENS_OFFSET', "the pressure sensor's zero offset (Pa)"),
    ('CAP_KV', 'flow-limit interlock, declared and adverse: highest flow coefficient (m^3/h)'),
    ('CAP_I_OPEN_REF', '... lowest opening current at the reference supply (mA)'),
    ('CAP_I_OPEN_SLOPE', '... declared change of the opening current per bar of P1 (mA/bar)'),
    ('CAP_P1_REF', '... declared reference supply of the two values above (bar)'),
    ('CAP_I_FULL', '... declared current of full opening (mA)'),
    ('CAP_MARGIN', '... kept below the spool position that passes the capped flow (mA): the governor\'s models'),
    ('CAP_AMP_OFFSET', '... highest amplifier current at 0 V (mA)'),
    ('CAP_AMP_GAIN', '... declared amplifier gain (mA/V)'),
    ('CAP_P_BOUND', '... the pressure the capped flow holds through the declared load (Pa)'),
    ('CAP_LEAD_N', '... periods over which a rising supply is extrapolated (the armature settling time)'),
    ('SENS_ZERO', "the pre-run auto-zero's offset trim, subtracted ahead of the ADC (Pa)"),
    ('GOV_OMEGA_LO', 'armature governor (artmouth.kernels.governor): lowest declared resonance (rad/s)'),
    ('GOV_OMEGA_HI', '... highest declared resonance (rad/s)'),
    ('GOV_XI_LO', '... lowest declared damping'),
    ('GOV_XI_HI', '... highest declared damping'),
    ('PLAY_MIN_V', '... narrowest half play over the supply interval, in command volts (V)'),
    ('PLAY_MAX_V', '... widest half play plus stiction over the supply interval (V)'),
    ('GOV_INITIAL_V', '... the armature\'s position when the models were last settled (V), for the firmware'),
])
# <slots Q_> generated from the declaration above by python -m artmouth.kernels.layout
Q_DT = 0
Q_NSUB = 1
Q_DAC_LSB = 2
Q_DAC_RANGE = 3
Q_AMP_GAIN = 4
Q_AMP_OFFSET = 5
Q_IMIN = 6
Q_IMAX = 7
Q_PHI00 = 8
Q_PHI01 = 9
Q_PHI10 = 10
Q_PHI11 = 11
Q_GAM0 = 12
Q_GAM1 = 13
Q_I_FULL = 14
Q_I_OPEN_REF = 15
Q_I_OPEN_SLOPE = 16
Q_HYST_REF = 17
Q_HYST_SLOPE = 18
Q_P1_REF = 19
Q_FRICTION = 20
Q_KV = 21
Q_TEMP = 22
Q_RHO = 23
Q_P1 = 24
Q_FLUCT_AMP = 25
Q_FLUCT_PERIOD = 26
Q_DRIFT_RMS = 27
Q_DRIFT_A = 28
Q_INV_NU = 29
Q_ALPHA = 30
Q_SENS_LSB = 31
Q_SENS_FS = 32
Q_WHITE = 33
Q_TURB = 34
Q_TURB_QREF = 35
Q_TURB_A = 36
Q_NOISE = 37
Q_SUPER_PER_PA = 38
Q_INST_ON = 39
Q_INST_EVERY = 40
Q_ALPHA_INST = 41
Q_SAFE_ON = 42
Q_SAFE_PMAX = 43
Q_SAFE_RATE = 44
Q_SAFE_A_P = 45
Q_SAFE_A_R = 46
Q_STUCK_N = 47
Q_STUCK_V = 48
Q_SENS_FAULT = 49
Q_NOISE_GAIN = 50
Q_VALVE_STUCK = 51
Q_SAFE_LEAD = 52
Q_SUPPLY_A = 53
Q_SAFE_A_RS = 54
Q_RATE_HZ = 55
Q_SAFE_CMD = 56
Q_CEIL_FLOW = 57
Q_CTRL_UMAX = 58
Q_STICTION = 59
Q_STICTION_SPOT = 60
Q_SENS_GAIN = 61
Q_SENS_OFFSET = 62
Q_CAP_KV = 63
Q_CAP_I_OPEN_REF = 64
Q_CAP_I_OPEN_SLOPE = 65
Q_CAP_P1_REF = 66
Q_CAP_I_FULL = 67
Q_CAP_MARGIN = 68
Q_CAP_AMP_OFFSET = 69
Q_CAP_AMP_GAIN = 70
Q_CAP_P_BOUND = 71
Q_CAP_LEAD_N = 72
Q_SENS_ZERO = 73
Q_GOV_OMEGA_LO = 74
Q_GOV_OMEGA_HI = 75
Q_GOV_XI_LO = 76
Q_GOV_XI_HI = 77
Q_PLAY_MIN_V = 78
Q_PLAY_MAX_V = 79
Q_GOV_INITIAL_V = 80
# </slots Q_>

# fault codes (state X_FAULT)
FAULT_NONE, FAULT_OVERPRESSURE, FAULT_RATE, FAULT_NAN, FAULT_STUCK, FAULT_SATURATION = range(6)
FAULT_NAMES = ("none", "overpressure", "pressure rate", "sensor reading not a number",
               "sensor reading stuck", "sensor at full scale")

#: the plant's state array (float64), kept by the rig between blocks
N_PLANT_STATE = slot_count("X_", [
    ('Y', 'armature position, as an equivalent current (mA)'),
    ('YDOT', 'its rate (mA/s)'),
    ('Z', 'output of the friction play (mA)'),
    ('PM', 'true mouth pressure, relative (Pa)'),
    ('DRIFT', 'random drift of P1 (bar)'),
    ('TURB', 'unit-variance turbulence state'),
    ('INDEX', 'control periods since the run started'),
    ('QI', 'valve flow at the end of the last period (m^3/s)'),
    ('OPENING', 'valve opening at the end of the last period'),
    ('INST_EXTRA', 'instrument flow minus its quasi-static part, held between acoustic samples (m^3/s)'),
    ('FAULT', 'fault code that tripped the safety layer (FAULT_*), 0 while healthy'),
    ('FAULT_INDEX', 'control period of the trip'),
    ('FAULT_VALUE', 'the value that tripped it (Pa, Pa/s, ...)'),
    ('PF', 'measured pressure, filtered 0.2 ms (Pa)'),
    ('RATE', 'its rate, filtered 0.5 ms (Pa/s)'),
    ('STUCK_COUNT', 'periods the reading has not changed'),
    ('STUCK_LAST', 'the last reading (Pa)'),
    ('STUCK_CMD', 'command when the reading froze (V)'),
    ('HELD', 'reading held by an injected stuck-sensor fault (Pa)'),
    ('LAST_CMD', 'last command (V)'),
    ('P1', 'supply pressure of the line, following its set value Q_P1 (bar, relative)'),
    ('RATE_SLOW', 'rate of the measured pressure, filtered 10 ms (Pa/s), for the rate trip'),
    ('SAFE', '1 once the host commanded the fail-safe state (latched like a trip)'),
    ('CMD_CEIL', 'flow-limit interlock at the present supply pressure: highest command (V)'),
    ('P1_LAST', 'supply pressure of the previous period (bar), for the interlock\'s extrapolation'),
    ('GOV_Y0', 'armature governor: the four models\' positions (V) ...'),
    ('GOV_Y1', '...'),
    ('GOV_Y2', '...'),
    ('GOV_Y3', '...'),
    ('GOV_W0', '... and normalised velocities ydot / omega (V)'),
    ('GOV_W1', '...'),
    ('GOV_W2', '...'),
    ('GOV_W3', '...'),
    ('GOV_ZB', '... and the bound on the spool position (V)'),
    ('CAUGHT', 'friction play: 1 while its output is caught at the sticky spot (stiction), else 0'),
])
# <slots X_> generated from the declaration above by python -m artmouth.kernels.layout
X_Y = 0
X_YDOT = 1
X_Z = 2
X_PM = 3
X_DRIFT = 4
X_TURB = 5
X_INDEX = 6
X_QI = 7
X_OPENING = 8
X_INST_EXTRA = 9
X_FAULT = 10
X_FAULT_INDEX = 11
X_FAULT_VALUE = 12
X_PF = 13
X_RATE = 14
X_STUCK_COUNT = 15
X_STUCK_LAST = 16
X_STUCK_CMD = 17
X_HELD = 18
X_LAST_CMD = 19
X_P1 = 20
X_RATE_SLOW = 21
X_SAFE = 22
X_CMD_CEIL = 23
X_P1_LAST = 24
X_GOV_Y0 = 25
X_GOV_Y1 = 26
X_GOV_Y2 = 27
X_GOV_Y3 = 28
X_GOV_W0 = 29
X_GOV_W1 = 30
X_GOV_W2 = 31
X_GOV_W3 = 32
X_GOV_ZB = 33
X_CAUGHT = 34
# </slots X_>

# rows of the output array
OUT_TARGET, OUT_MEASURED, OUT_TRUE, OUT_COMMAND, OUT_CURRENT, OUT_OPENING, OUT_FLOW, OUT_KHAT, OUT_KI, OUT_SUPPLY = \
    range(10)
N_OUT = 10


@nb.njit(cache=True, error_model="numpy", nogil=True)
def run_block(q, x, cp, cs, rng, target_pa, excitation_v, out, ip, ist, irng, acoustic_out):
    """Advance ``len(target_pa)`` control periods.

    q, x: plant parameters and state; cp, cs: controller parameters and state;
    rng: uint64[4] generator state; target_pa, excitation_v: per-period inputs;
    out: float64[N_OUT, n] filled with the per-period signals (rows OUT_*);
    ip, ist, irng: the instrument model's parameters, state and generator
    (ignored when none is attached); acoustic_out: its acoustic pressure
    (n * sub-steps / Q_INST_EVERY samples).

    The plant's stages are :mod:`artmouth.kernels.plant_period`'s; the safety layer and the
    controller are this kernel's. The state the loop updates every period lives in local
    variables during the block (so that it stays in registers) and goes back to ``x`` at the end.
    """
    n = target_pa.shape[0]
    rate_hz = q[Q_RATE_HZ]
    noise = q[Q_NOISE] > 0.5
    safe_on = q[Q_SAFE_ON] > 0.5
    sens_lsb, sens_fs = q[Q_SENS_LSB], q[Q_SENS_FS]
    a_p, a_r, a_rs = q[Q_SAFE_A_P], q[Q_SAFE_A_R], q[Q_SAFE_A_RS]
    p_max, rate_max, lead = q[Q_SAFE_PMAX], q[Q_SAFE_RATE], q[Q_SAFE_LEAD]
    stuck_n, stuck_v = q[Q_STUCK_N], q[Q_STUCK_V]
    safe_cmd, ctrl_umax = q[Q_SAFE_CMD], q[Q_CTRL_UMAX]
    cmd_ceil = x[X_CMD_CEIL]
    safe = x[X_SAFE] > 0.5

    # state in registers for the block
    pm, y, ydot, z = x[X_PM], x[X_Y], x[X_YDOT], x[X_Z]
    qi, opening, turb = x[X_QI], x[X_OPENING], x[X_TURB]
    extra, p1_line, drift = x[X_INST_EXTRA], x[X_P1], x[X_DRIFT]
    fault, index = x[X_FAULT], x[X_INDEX]
    pf, rate, rate_slow = x[X_PF], x[X_RATE], x[X_RATE_SLOW]
    stuck_count, stuck_last, stuck_cmd = x[X_STUCK_COUNT], x[X_STUCK_LAST], x[X_STUCK_CMD]
    last_cmd, held = x[X_LAST_CMD], x[X_HELD]
    p1_cached = -1.0
    p1_last = x[X_P1_LAST]
    play_min, play_max, dac_lsb, dac_range = q[Q_PLAY_MIN_V], q[Q_PLAY_MAX_V], q[Q_DAC_LSB], q[Q_DAC_RANGE]
    phis = transitions(q[Q_GOV_OMEGA_LO], q[Q_GOV_OMEGA_HI], q[Q_GOV_XI_LO], q[Q_GOV_XI_HI], 1.0 / rate_hz)
    gy = x[X_GOV_Y0:X_GOV_Y0 + N_MODELS].copy()
    gw = x[X_GOV_W0:X_GOV_W0 + N_MODELS].copy()
    zb = x[X_GOV_ZB]
    p1_ceil = -1.0
    i_open = half_play = inv_span = p1_abs = q_full_super = 0.0
    a_idx = 0
    caught = x[X_CAUGHT]
    sensor, drive, substep = sensor_constants(q), drive_constants(q), substep_constants(q)
    for k in range(n):
        # 1. sensor (+ injected sensor faults)
        n1, n2 = sensor_noise(sensor, rng)
        measured, turb, held = sensor_reading(sensor, pm, qi, turb, held, n1, n2)

        # 2. safety layer
        if fault == 0.0 and safe_on:
            code = FAULT_NONE
            value = measured
            if math.isnan(measured):
                code = FAULT_NAN
            elif abs(measured) >= sens_fs - sens_lsb:
                code = FAULT_SATURATION
            else:
                if math.isnan(pf):  # first reading
                    pf = measured
                slope = a_p * (measured - pf) * rate_hz
                pf += a_p * (measured - pf)
                rate += a_r * (slope - rate)
                rate_slow += a_rs * (slope - rate_slow)
                if pf + (rate if rate > 0.0 else 0.0) * lead > p_max:  # the valve needs ~1 ms to close
                    code, value = FAULT_OVERPRESSURE, pf
                elif abs(rate_slow) > rate_max:
                    code, value = FAULT_RATE, rate_slow
                elif measured == stuck_last:
                    if math.isnan(stuck_cmd):
                        stuck_cmd = last_cmd  # the command when the reading froze
                    stuck_count += 1.0
                    if noise or math.isinf(stuck_cmd):  # a noisy reading, or one frozen since the command moved
                        if stuck_count >= stuck_n:
                            code = FAULT_STUCK
                    elif abs(last_cmd - stuck_cmd) > stuck_v:  # the command moved: count from now on
                        stuck_cmd = math.inf
                        stuck_count = 0.0
                else:
                    stuck_count = 0.0
                    stuck_last = measured
                    stuck_cmd = np.nan
            if code != FAULT_NONE:
                fault = code
                x[X_FAULT_INDEX] = index
                x[X_FAULT_VALUE] = value

        # controller (not after a trip or a host's close: the fail-safe command), DAC, amplifier
        target = target_pa[k]
        allowed = np.inf
        if safe_on:  # flow limit: no move carries the spool past its cap
            allowed, zb = allowed_command(gy, gw, zb, cmd_ceil, play_min, play_max, safe_cmd)
            if cmd_ceil >= dac_range:  # even the most adverse valve fully open holds the maximum: no cap
                allowed = np.inf
            cp[P_UMAX] = min(ctrl_umax, allowed)  # the controller does not wind up against it
        if fault == 0.0 and not safe:
            command = controller_step(cp, cs, target, measured, excitation_v[k])
        else:
            command = safe_cmd
        if command > allowed:
            command = allowed
        last_cmd = command
        command = quantise(command, dac_lsb, dac_range)
        if safe_on:
            advance(gy, gw, phis, command)
        current = amplifier_current(drive, command)

        # 3. supply pressure (line dynamics, fluctuation, drift) and what it sets (recomputed when it changes)
        p1, p1_line = supply_pressure(drive, p1_line, drift, index)
        drift = supply_drift(drive, drift, rng)
        if p1 != p1_cached:
            p1_cached = p1
            i_open, half_play, inv_span, p1_abs, q_full_super = supply_settings(q, p1)
        if safe_on and (p1 != p1_ceil or p1 != p1_last):  # flow limit from the supply (its sensor's reading)
            cmd_ceil = flow_cap_command_v(q, p1, p1_last)
            p1_ceil = p1
        p1_last = p1

        # 4. plant sub-steps
        pm_sampled = pm
        for j in range(substep.nsub):
            if substep.inst_on and j % substep.inst_every == 0:  # the instrument at the acoustic rate
                q_inst, acoustic_out[a_idx] = recorder_step(ip, ist, irng, pm)
                extra = instrument_flow(substep, q_inst, pm)
                a_idx += 1
            pm, y, ydot, z, caught, qi, opening = plant_substep(
                substep, current, i_open, half_play, inv_span, p1_abs, q_full_super, pm, y, ydot, z, caught, extra)

        out[OUT_TARGET, k] = target
        out[OUT_MEASURED, k] = measured
        out[OUT_TRUE, k] = pm_sampled
        out[OUT_COMMAND, k] = command
        out[OUT_CURRENT, k] = current
        out[OUT_OPENING, k] = opening
        out[OUT_FLOW, k] = qi
        out[OUT_KHAT, k] = cs[S_K_HAT]
        out[OUT_KI, k] = cs[S_KI]
        out[OUT_SUPPLY, k] = p1
        index += 1.0

    x[X_PM], x[X_Y], x[X_YDOT], x[X_Z] = pm, y, ydot, z
    x[X_QI], x[X_OPENING], x[X_TURB] = qi, opening, turb
    x[X_INST_EXTRA], x[X_P1], x[X_DRIFT] = extra, p1_line, drift
    x[X_FAULT], x[X_INDEX] = fault, index
    x[X_PF], x[X_RATE], x[X_RATE_SLOW] = pf, rate, rate_slow
    x[X_STUCK_COUNT], x[X_STUCK_LAST], x[X_STUCK_CMD] = stuck_count, stuck_last, stuck_cmd
    x[X_LAST_CMD], x[X_HELD] = last_cmd, held
    x[X_CMD_CEIL] = cmd_ceil
    x[X_P1_LAST] = p1_last
    x[X_GOV_Y0:X_GOV_Y0 + N_MODELS] = gy
    x[X_GOV_W0:X_GOV_W0 + N_MODELS] = gw
    x[X_GOV_ZB] = zb
    x[X_CAUGHT] = caught
