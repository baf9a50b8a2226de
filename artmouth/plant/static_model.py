"""Quasi-static operating points of the simulated rig (no friction, no noise).

These are the equilibria of the model: at rest the valve flow equals the load
flow (eq. 12), Qi = alpha sqrt(Pm). They give the controller its reference values
(opening offset V0, K at the reference point, the floor of K_hat, tau/K) and the
linear models their operating points (eq. 17-19).
"""

from __future__ import annotations

import math

from artmouth.plant.parameters import RigParameters


def opening_command_v(rig: RigParameters) -> float:
    """DAC command at which the valve starts to open, V0 (V)."""
    i_open = rig.valve.opening_current_ma(rig.supply.p1_rel_bar)
    return (i_open - rig.amplifier.offset_ma) / rig.amplifier.gain_ma_per_v


def valve_gain_m3s_per_v(rig: RigParameters) -> float:
    """Ksv: slope of the static valve characteristic, flow per volt (m^3/s/V)."""
    i_open = rig.valve.opening_current_ma(rig.supply.p1_rel_bar)
    return rig.max_flow_m3s() / (rig.valve.i_full_ma - i_open) * rig.amplifier.gain_ma_per_v


def load_flow_m3s(rig: RigParameters, pm_pa: float) -> float:
    """Quasi-static load flow Ql = alpha sqrt(Pm) (m^3/s), eq. 14."""
    return rig.load_alpha * math.sqrt(max(pm_pa, 0.0))


def opening_for_pressure(rig: RigParameters, pm_pa: float) -> float:
    """Valve opening x that holds Pm at equilibrium (supercritical valve)."""
    return load_flow_m3s(rig, pm_pa) / rig.max_flow_m3s()


def command_for_pressure(rig: RigParameters, pm_pa: float) -> float:
    """DAC command (V) that holds Pm at equilibrium without friction."""
    return opening_command_v(rig) + load_flow_m3s(rig, pm_pa) / valve_gain_m3s_per_v(rig)


def k_static_kpa_per_v(rig: RigParameters, pm_pa: float) -> float:
    """K = Pm / (Vdac - V0) at equilibrium (kPa/V), the quantity of eq. 24."""
    return pm_pa * 1e-3 / (command_for_pressure(rig, pm_pa) - opening_command_v(rig))


def process_gain_pa_s_per_m3(rig: RigParameters, pm_pa: float) -> float:
    """Differential flow resistance ri = 2 sqrt(Pm0) / alpha (Pa s/m^3), eq. 17."""
    return 2.0 * math.sqrt(pm_pa) / rig.load_alpha


def process_time_constant_s(rig: RigParameters, pm_pa: float) -> float:
    """Time constant tau = nu ri of the mouth + instrument process (s), eq. 18."""
    return rig.nu_m3_per_pa * process_gain_pa_s_per_m3(rig, pm_pa)


def tau_per_k_s_v_per_kpa(rig: RigParameters) -> float:
    """tau / K = 2 nu / Ksv (s V/kPa): turns an estimate of K into the process pole."""
    return 2.0 * rig.nu_m3_per_pa * 1e3 / valve_gain_m3s_per_v(rig)
