"""Open-loop command profiles (V): held, ramped and chirped DAC commands.

Identification experiments drive the valve directly; a profile is a list of
segments, each a mapping:

- ``{"type": "hold", "command_v", "duration_s"}``,
- ``{"type": "ramp", "from_v", "to_v", "duration_s"}``,
- ``{"type": "chirp", "bias_v", "amplitude_v", "f0_hz", "f1_hz", "duration_s"}`` (logarithmic sweep).

In a protocol the same list is the ``command`` section: the whole command with the
open-loop controller, an additive excitation otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from artmouth.errors import ParameterError


def segment_duration(seg: dict) -> float:
    d = seg.get("duration_s")
    if not isinstance(d, (int, float)) or not math.isfinite(d) or d <= 0:
        raise ParameterError("command segment duration_s", d, "a finite duration > 0 s")
    return float(d)


def evaluate_command(segments: Sequence[dict], t_s: np.ndarray) -> np.ndarray:
    """Command (V) of a segment list at times ``t_s``; holds the last value afterwards.

    Segments: ``{"type": "hold", "command_v", "duration_s"}``,
    ``{"type": "ramp", "from_v", "to_v", "duration_s"}``,
    ``{"type": "chirp", "bias_v", "amplitude_v", "f0_hz", "f1_hz", "duration_s"}`` (logarithmic sweep).
    """
    t = np.asarray(t_s, dtype=float)
    out = np.zeros_like(t)
    start = 0.0
    last = 0.0
    for seg in segments:
        d = segment_duration(seg)
        m = (t >= start) & (t < start + d)
        tau = t[m] - start
        kind = seg.get("type")
        if kind == "hold":
            out[m] = last = float(seg["command_v"])
        elif kind == "ramp":
            out[m] = seg["from_v"] + (seg["to_v"] - seg["from_v"]) * tau / d
            last = float(seg["to_v"])
        elif kind == "chirp":
            f0, f1 = float(seg["f0_hz"]), float(seg["f1_hz"])
            k = math.log(f1 / f0) / d
            phase = 2 * math.pi * f0 * (np.exp(k * tau) - 1.0) / k
            out[m] = seg["bias_v"] + seg["amplitude_v"] * np.sin(phase)
            last = float(seg["bias_v"])
        else:
            raise ParameterError("command segment type", kind, "hold, ramp or chirp")
        start += d
    out[t >= start] = last
    return out


def profile_duration(segments: Sequence[dict]) -> float:
    """Total duration of a command profile (s)."""
    return float(sum(segment_duration(s) for s in segments))
