"""What the flow-limit interlock assumes of the valve: the declared rig at its most adverse.

The interlock never sees the valve it protects, only its declared parameters and their
declared tolerances (:data:`artmouth.plant.variation.TOLERANCES`). So that no valve within
those tolerances can let more than the capped flow through, it takes each one at the end
that opens the valve further: the highest flow coefficient, the lowest opening current,
the highest amplifier current at a given command; and for the armature governor
(:mod:`artmouth.kernels.governor`) the ends of the armature's resonance and damping, the
narrowest play (the spool is pushed up to the armature less half of it) and the widest
play plus stiction (the spool can stay that far above the armature). The bound
and its derivation: docs/flow-limit-bound.md.
"""

from __future__ import annotations

import math

import numpy as np

from artmouth.kernels import loop as K
from artmouth.kernels.governor import N_MODELS
from artmouth.plant.parameters import RigParameters
from artmouth.plant.variation import TOLERANCES, Tolerance

#: Over this time (s) a rising supply is extrapolated: the armature's settling time
#: (about 4 / (xi omega_r) = 9 ms at the lowest declared damping and frequency, of which
#: the first half-period, where the overshoot is, lasts about 2.3 ms).
SUPPLY_LEAD_S = 5e-3
#: The spool is capped this far (mA) below the position that passes the capped flow: the four corner
#: models of the governor bound the armatures between them only approximately (docs/flow-limit-bound.md).
GOVERNOR_MARGIN_MA = 0.5


def tolerance(key: str) -> Tolerance:
    """The declared tolerance of ``section.name`` (e.g. ``valve.kv``)."""
    return next(t for t in TOLERANCES if t.key == key)


def adverse(key: str, nominal: float, sign: float) -> float:
    """``nominal`` moved to the end of its declared tolerance in the direction of ``sign`` (+1 or -1)."""
    t = tolerance(key)
    if t.kind == "rel":
        return nominal * (1.0 + sign * t.tolerance)
    if t.kind == "abs":
        return nominal + sign * t.tolerance
    return nominal + (t.tolerance if sign > 0 else 0.0)  # "add": 0 .. +tolerance


def flow_limit_m3s(rig: RigParameters) -> float:
    """The capped flow: it holds ``safety.max_pressure_pa`` through the declared quasi-static load (m^3/s)."""
    return rig.load_alpha * math.sqrt(rig.safety.max_pressure_pa)


def pack_flow_cap(q: np.ndarray, declared: RigParameters) -> None:
    """Fill the interlock's slots (``Q_CAP_*``, ``Q_CEIL_FLOW``) of a plant array from the declared rig."""
    v, a = declared.valve, declared.amplifier
    q[K.Q_CEIL_FLOW] = flow_limit_m3s(declared)
    q[K.Q_CAP_P_BOUND] = declared.safety.max_pressure_pa
    q[K.Q_CAP_KV] = adverse("valve.kv", v.kv, +1.0)
    q[K.Q_CAP_I_OPEN_REF] = adverse("valve.i_open_ma", v.i_open_ma, -1.0)
    q[K.Q_CAP_I_OPEN_SLOPE] = v.i_open_slope_ma_per_bar
    q[K.Q_CAP_P1_REF] = v.p1_ref_rel_bar
    q[K.Q_CAP_I_FULL] = v.i_full_ma
    q[K.Q_CAP_MARGIN] = GOVERNOR_MARGIN_MA
    q[K.Q_CAP_AMP_OFFSET] = adverse("amplifier.offset_ma", a.offset_ma, +1.0)
    q[K.Q_CAP_AMP_GAIN] = a.gain_ma_per_v
    q[K.Q_CAP_LEAD_N] = round(SUPPLY_LEAD_S * declared.loop.control_rate_hz)
    omega = 2.0 * math.pi * v.armature_frequency_hz
    q[K.Q_GOV_OMEGA_LO] = adverse("valve.armature_frequency_hz", omega, -1.0)
    q[K.Q_GOV_OMEGA_HI] = adverse("valve.armature_frequency_hz", omega, +1.0)
    q[K.Q_GOV_XI_LO] = adverse("valve.armature_damping", v.armature_damping, -1.0)
    q[K.Q_GOV_XI_HI] = adverse("valve.armature_damping", v.armature_damping, +1.0)
    play_min, play_max = half_play_bounds_ma(declared)
    q[K.Q_PLAY_MIN_V] = play_min / a.gain_ma_per_v
    q[K.Q_PLAY_MAX_V] = play_max / a.gain_ma_per_v


def half_play_bounds_ma(declared: RigParameters) -> tuple[float, float]:
    """Narrowest half play, and widest half play plus the largest stiction (mA), over every supply
    from 0 to the highest the run can see (the play's width is linear in P1, so the ends bound it)."""
    v = declared.valve
    if not v.friction:
        return 0.0, 0.0
    lo_ref = adverse("valve.hysteresis_ma", v.hysteresis_ma, -1.0)
    hi_ref = adverse("valve.hysteresis_ma", v.hysteresis_ma, +1.0)
    ends = (0.0, declared.supply_bound_bar)
    narrow = min(max(lo_ref + v.hysteresis_slope_ma_per_bar * (p - v.p1_ref_rel_bar), 0.0) for p in ends)
    wide = max(max(hi_ref + v.hysteresis_slope_ma_per_bar * (p - v.p1_ref_rel_bar), 0.0) for p in ends)
    return 0.5 * narrow, 0.5 * wide + adverse("valve.stiction_ma", v.stiction_ma, +1.0)


def settle_governor(x: np.ndarray, q: np.ndarray, command_v: float) -> None:
    """The governor's models at rest at ``command_v`` (V), the spool anywhere within the play of it."""
    x[K.X_GOV_Y0:K.X_GOV_Y0 + N_MODELS] = command_v
    x[K.X_GOV_W0:K.X_GOV_W0 + N_MODELS] = 0.0
    x[K.X_GOV_ZB] = command_v + q[K.Q_PLAY_MAX_V]
    q[K.Q_GOV_INITIAL_V] = command_v


def command_ceiling_v(declared: RigParameters, p1_rel_bar: float | None = None) -> float | None:
    """The interlock's command ceiling (V) at a steady supply ``p1_rel_bar`` (default: the nominal
    P1); None when even full opening of the most adverse valve holds the maximum pressure."""
    q = np.zeros(K.N_PLANT_PARAMS)
    q[K.Q_TEMP], q[K.Q_RHO], q[K.Q_DAC_RANGE] = declared.supply.temperature_k, declared.rho, declared.dac.range_v
    pack_flow_cap(q, declared)
    p1 = declared.supply.p1_rel_bar if p1_rel_bar is None else p1_rel_bar
    ceiling = float(K.flow_cap_command_v(q, p1, p1))
    return None if ceiling >= declared.dac.range_v else ceiling


def nominal_reach_pa(declared: RigParameters, p1_rel_bar: float | None = None) -> float | None:
    """Highest steady mouth pressure (Pa) the declared rig itself reaches under the interlock at a steady
    supply (default: the nominal P1): its armature at the governor's steady limit (the spool's cap plus the
    narrowest half play), its spool pushed up to the armature less its own half play. None without a cap."""
    from artmouth.constants import PATM_PA
    from artmouth.kernels.valve import valve_flow_m3s

    q = np.zeros(K.N_PLANT_PARAMS)
    q[K.Q_TEMP], q[K.Q_RHO], q[K.Q_DAC_RANGE] = declared.supply.temperature_k, declared.rho, declared.dac.range_v
    pack_flow_cap(q, declared)
    p1 = declared.supply.p1_rel_bar if p1_rel_bar is None else p1_rel_bar
    cap = float(K.flow_cap_command_v(q, p1, p1))
    if cap >= declared.dac.range_v:
        return None
    v, a = declared.valve, declared.amplifier
    armature = a.offset_ma + a.gain_ma_per_v * (cap + q[K.Q_PLAY_MIN_V])
    spool = armature - (0.5 * v.hysteresis_width_ma(p1) if v.friction else 0.0)
    i_open = v.opening_current_ma(p1)
    opening = min(max((spool - i_open) / (v.i_full_ma - i_open), 0.0), 1.0)
    pm = declared.safety.max_pressure_pa
    for _ in range(50):  # the flow depends on Pm when subcritical: a fixed point
        flow = valve_flow_m3s(v.kv, opening, p1 * 1e5 + PATM_PA, pm + PATM_PA, declared.supply.temperature_k,
                              declared.rho)
        pm = (flow / declared.load_alpha) ** 2
    return float(pm)


def unmeasured_supply_ceiling_v(q: np.ndarray, declared: RigParameters, steps: tuple[float, ...] = ()) -> float:
    """The interlock's cap (V) for a rig whose supply is not measured (a board on the lab's rig): the lowest
    cap over every supply the run can see (:meth:`RigParameters.supply_interval_bar`, 64 points; the cap is
    not monotone in P1 when the opening current's slope and the flow's pull apart)."""
    lo, hi = declared.supply_interval_bar(steps)
    return float(min(K.flow_cap_command_v(q, p, p) for p in np.linspace(lo, hi, 64)))
