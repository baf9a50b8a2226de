"""Seeds: their range, and the generator state they give.

The compiled generator (xoshiro256**, :mod:`artmouth.kernels.random`) keeps its
whole state in a ``uint64[4]`` array that the caller keeps between blocks;
:func:`new_state` makes it from a seed with splitmix64.
"""

from __future__ import annotations

import numbers
from typing import cast

import numpy as np

from artmouth.errors import ParameterError

#: Seeds are integers in 0 .. SEED_MAX (2**63 - 1): every seed a user gives (protocol
#: ``seed``, ``--seed`` options) is checked against this range, so two different seeds
#: never silently give the same noise (the generator's state is 64-bit: 2**64 + 1 would be seed 1).
SEED_MAX = 2**63 - 1


def check_seed(name: str, value: object) -> int:
    """Return ``value`` as a seed, or raise :class:`~artmouth.errors.ParameterError` naming ``name``.

    Allowed: an integer (not a bool, not a float) in 0 .. :data:`SEED_MAX`.
    """
    # (typeshed's numbers.Integral has no __ge__, which 0 <= value falls back on: compared as the int it is)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not 0 <= cast(int, value) <= SEED_MAX:
        raise ParameterError(name, value, f"an integer in 0 .. {SEED_MAX} (2^63 - 1)")
    return int(value)


def new_state(seed: int) -> np.ndarray:
    """Return a fresh ``uint64[4]`` generator state from a seed in 0 .. :data:`SEED_MAX` (splitmix64)."""
    x = check_seed("seed", seed)
    out = np.empty(4, dtype=np.uint64)
    for k in range(4):
        x = (x + 0x9E3779B97F4A7C15) & 0xFFFFFFFFFFFFFFFF
        z = x
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & 0xFFFFFFFFFFFFFFFF
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & 0xFFFFFFFFFFFFFFFF
        out[k] = z ^ (z >> 31)
    return out
