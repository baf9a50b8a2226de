"""Acoustic analysis of recorded pressures (paper section V).

Arrays in, data objects out: :func:`analyze` takes a :class:`Recording` and returns
an :class:`AnalysisResult` (mode amplitudes, theta, frame regimes, transitions,
hysteresis, whistle tones); :mod:`.plotting` draws them; :mod:`.cli` is the
``artmouth analyze`` command.
"""

from .analysis import AnalysisResult, analyze
from .recording import Recording
from .analysis_settings import AnalysisSettings

__all__ = ["AnalysisResult", "AnalysisSettings", "Recording", "analyze"]
