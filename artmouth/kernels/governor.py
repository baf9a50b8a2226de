"""The armature governor of the flow-limit interlock: no commanded move can carry the spool past the cap.

Capping the command is not enough: the armature is an underdamped second-order system
(eq. 5, damping about 0.3), so a fast rise of the command overshoots its steady position
by up to half the step, and the friction play can hold the spool above the armature. The
governor keeps four models of the armature, at the corners of its declared tolerances
(resonance omega_r and damping xi each at both ends), driven by the very commands sent,
in normalised coordinates (position y in command volts, w = ydot / omega_r). A model
held at the command u from now on never rises above u + sqrt((y - u)^2 + w^2) (its
energy only decays), so the governor allows the largest u for which that peak stays at
or below the cap c of every model:

    u <= (c + y) / 2 - w^2 / (2 (c - y))        (y < c; else only the fail-safe command)

Holding the previous command always satisfies it (recursive feasibility), so the cap
holds for ever, whatever the controller asks.

The spool follows the armature through the play: it rises only when pushed (to the
armature minus half the play) and stays within half the play plus the stiction above
it. ``zb`` bounds the spool from the models' positions: once the cap on the spool has
fallen below that bound (a rising supply), the armature is capped lower, by the widest
play, until the bound is back under the cap.

Transitions are the exact zero-order hold by a 12-term Taylor series of exp(A h), with
A h of norm omega_r h ~ 0.06: only + and *, so the firmware's C computes the very same
numbers (firmware/src/governor.c). Derivation and checks: docs/flow-limit-bound.md.
"""

from __future__ import annotations

import numba as nb
import numpy as np

N_MODELS = 4
TAYLOR_TERMS = 12


@nb.njit(cache=True)
def transition(omega, xi, h):
    """exp(A h) of the normalised armature, A = omega [[0, 1], [-1, -2 xi]]: (p00, p01, p10, p11)."""
    a00, a01, a10, a11 = 0.0, omega * h, -(omega * h), -(2.0 * xi * omega * h)
    # running term T = (A h)^k / k!, sum S
    t00, t01, t10, t11 = 1.0, 0.0, 0.0, 1.0
    s00, s01, s10, s11 = 1.0, 0.0, 0.0, 1.0
    for k in range(1, TAYLOR_TERMS + 1):
        n00 = (t00 * a00 + t01 * a10) / k
        n01 = (t00 * a01 + t01 * a11) / k
        n10 = (t10 * a00 + t11 * a10) / k
        n11 = (t10 * a01 + t11 * a11) / k
        t00, t01, t10, t11 = n00, n01, n10, n11
        s00 += t00
        s01 += t01
        s10 += t10
        s11 += t11
    return s00, s01, s10, s11


@nb.njit(cache=True)
def transitions(omega_lo, omega_hi, xi_lo, xi_hi, h):
    """The four corner models' transitions, one row each: (omega_lo, xi_lo), (omega_lo, xi_hi), (omega_hi, ...)."""
    out = np.empty((N_MODELS, 4))
    i = 0
    for omega in (omega_lo, omega_hi):
        for xi in (xi_lo, xi_hi):
            p00, p01, p10, p11 = transition(omega, xi, h)
            out[i, 0], out[i, 1], out[i, 2], out[i, 3] = p00, p01, p10, p11
            i += 1
    return out


@nb.njit(cache=True)
def allowed_command(gy, gw, zb, spool_cap, play_min, play_max, safe_cmd):
    """Highest command (V) the governor allows this period, and the spool bound ``zb`` updated.

    ``gy``, ``gw``: the models' positions (V) and normalised velocities; ``spool_cap``: the
    flow-limit cap on the spool (V, the interlock's ceiling); ``play_min``: the narrowest
    half play (V); ``play_max``: the widest half play plus stiction (V).
    """
    y_top = gy[0]
    for m in range(1, N_MODELS):
        if gy[m] > y_top:
            y_top = gy[m]
    if y_top - play_min > zb:  # the spool is pushed no higher than the armature less half the play ...
        zb = y_top - play_min
    if y_top + play_max < zb:  # ... and stays within half the play (plus stiction) above it
        zb = y_top + play_max
    cap = spool_cap + play_min if zb <= spool_cap else spool_cap - play_max
    allowed = np.inf
    for m in range(N_MODELS):
        d = cap - gy[m]
        if d <= 0.0:
            return safe_cmd, zb
        u = 0.5 * (cap + gy[m]) - gw[m] * gw[m] / (2.0 * d)
        if u < allowed:
            allowed = u
    if allowed < safe_cmd:
        allowed = safe_cmd
    return allowed, zb


@nb.njit(cache=True)
def advance(gy, gw, phis, command):
    """Advance every model by one period on the command sent (V)."""
    for m in range(N_MODELS):
        e = gy[m] - command
        w = gw[m]
        gy[m] = command + (phis[m, 0] * e + phis[m, 1] * w)
        gw[m] = phis[m, 2] * e + phis[m, 3] * w
