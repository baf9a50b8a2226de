"""Instrument models that plug into the (simulated) rig.

:class:`RecorderModel` is a jet-drive model of the alto recorder; the rig kernel
advances it with the compiled :func:`recorder_step`, and :func:`drive` runs it
standalone on a prescribed mouth pressure. The equations are in docs/recorder-equations.md.
"""

from artmouth.kernels.recorder import drive, recorder_step

from .recorder import (
    CONTROL_RATE_HZ,
    DEFAULT_ACOUSTIC_RATE_HZ,
    MIN_ACOUSTIC_RATE_HZ,
    Fingering,
    Geometry,
    Mode,
    RecorderModel,
    load_fingering,
    load_geometry,
    parse_fingering,
    parse_geometry,
)

__all__ = [
    "RecorderModel", "recorder_step", "drive", "Fingering", "Geometry", "Mode",
    "load_fingering", "load_geometry", "parse_fingering", "parse_geometry",
    "DEFAULT_ACOUSTIC_RATE_HZ", "MIN_ACOUSTIC_RATE_HZ", "CONTROL_RATE_HZ",
]
