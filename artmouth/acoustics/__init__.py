"""Acoustic analysis of recorded pressures (paper section V).

Arrays in, data objects out: :func:`analyze` takes a :class:`Recording` and returns
an :class:`AnalysisResult` (mode amplitudes, theta, frame regimes, transitions,
hysteresis, whistle tones); :mod:`.plotting` draws them; :mod:`artmouth.commands.analyze` is the
``artmouth analyze`` command.
"""

from .analysis import AnalysisResult, analyze
from .analysis_settings import AnalysisSettings
from .recording import Recording

__all__ = ["AnalysisResult", "AnalysisSettings", "Recording", "analyze"]
