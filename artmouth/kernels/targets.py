"""Compiled evaluation of a piecewise-linear pressure target on a block of sample indices."""

from __future__ import annotations

import numba as nb


@nb.njit(cache=True)
def fill_piecewise(times, values, start_index, rate_hz, out):
    """out[i] = target at t = (start_index + i) / rate_hz; same convention as ``at``."""
    n_knots = times.shape[0]
    j = 0
    for i in range(out.shape[0]):
        t = (start_index + i) / rate_hz
        if t >= times[n_knots - 1]:
            out[i] = values[n_knots - 1]
            continue
        while j < n_knots - 2 and t >= times[j + 1]:
            j += 1
        t0, t1 = times[j], times[j + 1]
        if t1 > t0:
            out[i] = values[j] + (t - t0) / (t1 - t0) * (values[j + 1] - values[j])
        else:
            out[i] = values[j + 1]
