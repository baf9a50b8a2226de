"""The armature -> friction play -> opening chain on a recorded current, for the identification fit.

The armature's discretisation is the simulator's (:func:`artmouth.plant.armature.zoh_matrix`):
one model of eq. 5 in both.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True)
def simulate_armature(current, e, nsub, half_play, i_open, span, y0):
    """Opening per sample for a current held over ``nsub`` sub-steps of ZOH matrix ``e`` (3 x 3)."""
    n = current.shape[0]
    out = np.empty(n)
    y, yd, z = y0, 0.0, y0
    for k in range(n):
        c = current[k]
        for _ in range(nsub):
            yn = e[0, 0] * y + e[0, 1] * yd + e[0, 2] * c
            yd = e[1, 0] * y + e[1, 1] * yd + e[1, 2] * c
            y = yn
            if z < y - half_play:
                z = y - half_play
            elif z > y + half_play:
                z = y + half_play
        x = (z - i_open) / span
        out[k] = 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)
    return out
