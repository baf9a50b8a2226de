"""Servo-valve flow law (paper eq. 3 and 4), usable in Python and in compiled loops.

The datasheet formula is dimensionally sensible only with pressures in bar
(absolute), the flow in m^3/h at normal conditions and rho the normal density
1.293 kg/m^3 (modelling notes). Here it returns the volume flow in m^3/s at the
ambient density ``rho_ambient`` (the density of the air in the mouth), so that
the mouth's mass balance reads dPm/dt = (Qi - Ql) / nu.

    supercritical (P1 > 2 P2):  Q = 257 kv x P1 / sqrt(T rho_N)
    subcritical   (P1 <= 2 P2): Q = 514 kv x sqrt(P2 (P1 - P2) / (T rho_N))

Both branches meet at P1 = 2 P2. Reverse flow (P2 > P1) is not possible through
this valve and gives 0.
"""

from __future__ import annotations

import math

import numba as nb

from artmouth.constants import M3H_PER_M3S, PA_PER_BAR, RHO_NORMAL


@nb.njit(cache=True)
def valve_flow_m3s(kv, opening, p1_abs_pa, p2_abs_pa, temperature_k, rho_ambient):
    """Volume flow through the valve (m^3/s at ambient density).

    kv: flow coefficient (m^3/h); opening: x in [0, 1]; p1_abs_pa, p2_abs_pa:
    absolute upstream and downstream pressures (Pa); temperature_k: T (K).
    """
    if opening <= 0.0 or p1_abs_pa <= p2_abs_pa:
        return 0.0
    p1 = p1_abs_pa / PA_PER_BAR
    p2 = p2_abs_pa / PA_PER_BAR
    root = math.sqrt(temperature_k * RHO_NORMAL)
    if p1 > 2.0 * p2:
        q_normal_m3h = 257.0 * kv * opening * p1 / root
    else:
        q_normal_m3h = 514.0 * kv * opening * math.sqrt(p2 * (p1 - p2)) / root
    return q_normal_m3h / M3H_PER_M3S * (RHO_NORMAL / rho_ambient)
