"""The read side of a recorded run, declared once: what an analysis, a report or a replay may ask of one.

:class:`RecordedRun` is implemented by :class:`artmouth.io.reader.Run` (an MCAP file opened for
reading) and by :class:`artmouth.engine.memory_log.MemoryRun` (the same run kept in memory, the
file never written); both declare it as a base class, so a run from either answers the same
calls with the same signatures (``tests/architecture/test_rig_capabilities.py`` holds them to it).
Times are seconds since the run's start (``t_s``, index / rate); windows are half-open,
``start_s <= t_s < end_s``; samples come back in the file's precision (float32).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from artmouth.io.schemas import CONTROL_TOPIC

if TYPE_CHECKING:
    import pandas as pd


@runtime_checkable
class RecordedRun(Protocol):
    """A recorded run: its metadata, how it ended, and its control and acoustic signals."""

    metadata: dict[str, Any]  #: the run's self-description (protocol, rig, controller, software, seed)
    run_end: dict[str, Any] | None  #: how the run ended (``status``, ``reason``, ``duration_s``); None: crashed

    @property
    def status(self) -> str:
        """``complete`` / ``interrupted`` / ``aborted``; ``crashed`` without an end record."""

    @property
    def duration_s(self) -> float:
        """The trajectory's duration (s)."""

    def signals(self, topic: str = CONTROL_TOPIC) -> tuple[str, ...]:
        """The signals stored on ``topic`` (``/control``, ``/acoustic``)."""

    def control_arrays(self, start_s: float | None = None, end_s: float | None = None,
                       signals: Iterable[str] | None = None) -> dict[str, np.ndarray]:
        """``{"t_s": float64, signal: float32, ...}`` of the control signals in the window."""

    def control(self, start_s: float | None = None, end_s: float | None = None,
                signals: Iterable[str] | None = None) -> pd.DataFrame:
        """:meth:`control_arrays` as a DataFrame."""

    def acoustic_arrays(self, start_s: float | None = None, end_s: float | None = None) -> dict[str, np.ndarray]:
        """``{"t_s", "p_acoustic_pa"}`` in the window; empty arrays when the rig had no acoustic signal."""

    def acoustic(self, start_s: float | None = None, end_s: float | None = None) -> pd.DataFrame:
        """:meth:`acoustic_arrays` as a DataFrame."""

    def events(self) -> pd.DataFrame:
        """One row per event, ``t_s`` and ``kind`` first (``segment_start``/``segment_end`` with ``index``);
        a run kept in memory holds the segment events only."""
