"""The valve's armature (paper eq. 5): its exact zero-order-hold discretisation, the one model of it.

x'' = w^2 (i - x) - 2 xi w x', with x and i as equivalent currents (mA). The
simulated rig advances it with this matrix, and the identification fit simulates
it with the same one.
"""

from __future__ import annotations

import math
from typing import cast

import numpy as np
import numpy.typing as npt
import scipy.linalg


def zoh_matrix(frequency_hz: float, damping: float, h_s: float) -> npt.NDArray[np.float64]:
    """3 x 3 matrix advancing (x, x', i) over ``h_s`` with i held: rows 0-1 are [Phi | Gamma]."""
    w = 2.0 * math.pi * frequency_hz
    a = np.array([[0.0, 1.0, 0.0], [-w * w, -2.0 * damping * w, w * w], [0.0, 0.0, 0.0]])
    return cast("npt.NDArray[np.float64]", scipy.linalg.expm(a * h_s))  # scipy has no type stubs
