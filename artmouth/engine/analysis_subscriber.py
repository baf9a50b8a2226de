"""The streaming acoustic analysis as an engine subscriber (a thin adapter).

:class:`AnalysisSubscriber` feeds every block's acoustic pressure and measured mouth
pressure to an :class:`artmouth.acoustics.stream.StreamAnalyzer` (bounded state:
``keep_result=False``) and hands on the live values: ``on_frame(LiveFrame)`` for
each detection frame (current regime, theta, Pm) and ``on_transition(LiveTransition)``
for each regime change, with run times (s). The instrument (f1, W, rho, pipe modes)
comes from the run's metadata; a run without an acoustic signal or without those
data is left alone (``active`` is False). All the computation is in
:mod:`artmouth.acoustics.stream`; this module only wires documents to it.

It runs on the thread that calls it: the engine's, or (for the live view,
:mod:`artmouth.engine.live`) a worker thread fed from a bounded queue. A gap in the
blocks (a block the live view dropped) restarts the analyser at the next block.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from artmouth.acoustics.control_variable import resolve_instrument
from artmouth.acoustics.stream import LiveFrame, LiveTransition, StreamAnalyzer
from artmouth.engine.core import Start, Stop, Subscriber
from artmouth.signals import SignalBlock

if TYPE_CHECKING:
    from artmouth.acoustics.analysis_settings import AnalysisSettings


def _instrument(metadata: dict[str, Any]) -> dict[str, Any] | None:
    """The StreamAnalyzer's instrument arguments, as the offline analysis resolves them
    (:func:`artmouth.acoustics.control_variable.resolve_instrument`); None without theta (no f1 or W)."""
    inst = resolve_instrument(metadata)
    if not inst.f1_hz or not inst.W_m:
        return None
    return {"f1_hz": float(inst.f1_hz), "W_m": float(inst.W_m), "rho_kg_m3": inst.rho_kg_m3,
            "mode_frequencies_hz": inst.mode_frequencies_hz}


class AnalysisSubscriber(Subscriber):
    """Live regime and theta of a run (see the module docstring)."""

    def __init__(self, on_frame: Callable[[LiveFrame], None] | None = None,
                 on_transition: Callable[[LiveTransition], None] | None = None,
                 settings: AnalysisSettings | None = None):
        self.on_frame, self.on_transition, self.settings = on_frame, on_transition, settings
        self.instrument: dict[str, Any] | None = None
        self.analyzer: StreamAnalyzer | None = None
        self.active = False
        self.transitions: list[LiveTransition] = []
        self.last: LiveFrame | None = None
        self.restarts = 0
        self._next = (0, 0)  # expected control and acoustic start indices
        self._t0 = 0.0

    def start(self, doc: Start) -> None:
        self.instrument = _instrument(doc.metadata)
        self.active = self.instrument is not None

    def _restart(self, block: SignalBlock) -> None:
        self.analyzer = StreamAnalyzer(block.acoustic_rate_hz, block.control_rate_hz,
                                       settings=self.settings, keep_result=False,
                                       initial_regime=self.last.regime if self.last else 0,
                                       **cast("dict[str, Any]", self.instrument))  # set: the run is active
        # the two streams start together: at the later of the two first samples
        t_ct = block.start_index / block.control_rate_hz
        t_ac = block.acoustic_start_index / block.acoustic_rate_hz
        self._t0 = max(t_ct, t_ac)
        self._skip = (int(round((self._t0 - t_ct) * block.control_rate_hz)),
                      int(round((self._t0 - t_ac) * block.acoustic_rate_hz)))

    def block(self, block: SignalBlock, segment: int | None) -> None:
        if not self.active or block.acoustic_rate_hz <= 0 or segment is None:
            return
        ac = block.acoustic.get("p_acoustic_pa")
        pm = block.control.get("pm_measured_pa")
        if ac is None or pm is None or not len(ac):
            return
        if self.analyzer is None or (block.start_index, block.acoustic_start_index) != self._next:
            if self.analyzer is not None:
                self.restarts += 1
            self._restart(block)
        else:
            self._skip = (0, 0)
        self._next = (block.start_index + len(pm), block.acoustic_start_index + len(ac))
        sc, sa = self._skip
        analyzer = cast(StreamAnalyzer, self.analyzer)  # made by _restart when it was None
        analyzer.feed_acoustic(np.asarray(ac[sa:], np.float64))
        analyzer.feed_mouth(np.asarray(pm[sc:], np.float64))
        frames, transitions = analyzer.poll()
        for f in frames:
            f = LiveFrame(f.t_s + self._t0, f.pm_pa, f.theta, f.regime, f.amplitude_pa)
            self.last = f
            if self.on_frame is not None:
                self.on_frame(f)
        for tr in transitions:
            tr = LiveTransition(tr.t_s + self._t0, tr.from_regime, tr.to_regime, tr.theta, tr.pm_pa,
                                tr.direction)
            self.transitions.append(tr)
            if self.on_transition is not None:
                self.on_transition(tr)

    def stop(self, doc: Stop) -> None:
        self.analyzer = None
