"""A small, seedable random-number generator usable inside numba kernels.

Compiled loops need noise whose stream does not depend on how a run is cut into
blocks and that belongs to one rig (not to numba's global state). The generator
is xoshiro256** (Blackman & Vigna); its whole state is a ``uint64[4]`` array that
the caller keeps between blocks (made by :func:`artmouth.rng.new_state`). Normal
deviates use the Marsaglia polar method without caching the second deviate, so
the state stays the four words only.
"""

from __future__ import annotations

import numba as nb
import numpy as np

_MASK53 = np.float64(1.0 / 9007199254740992.0)  # 2**-53


@nb.njit(cache=True, inline="always")
def _rotl(x, k):
    return (x << np.uint64(k)) | (x >> np.uint64(64 - k))


@nb.njit(cache=True)
def next_u64(s):
    """Advance the state ``s`` (uint64[4]) and return the next 64-bit word."""
    result = _rotl(s[1] * np.uint64(5), 7) * np.uint64(9)
    t = s[1] << np.uint64(17)
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], 45)
    return result


@nb.njit(cache=True)
def uniform(s):
    """Uniform deviate in [0, 1) with 53 random bits."""
    return np.float64(next_u64(s) >> np.uint64(11)) * _MASK53


@nb.njit(cache=True)
def normal(s):
    """Standard normal deviate (Marsaglia polar method)."""
    while True:
        u = 2.0 * uniform(s) - 1.0
        v = 2.0 * uniform(s) - 1.0
        r = u * u + v * v
        if 0.0 < r < 1.0:
            return u * np.sqrt(-2.0 * np.log(r) / r)


@nb.njit(cache=True)
def normal_pair(s):
    """Two independent standard normal deviates from one polar-method draw."""
    while True:
        u = 2.0 * uniform(s) - 1.0
        v = 2.0 * uniform(s) - 1.0
        r = u * u + v * v
        if 0.0 < r < 1.0:
            f = np.sqrt(-2.0 * np.log(r) / r)
            return u * f, v * f
