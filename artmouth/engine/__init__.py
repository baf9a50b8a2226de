"""The run engine: ``run(plan, rig, subscribers)``, the one loop that advances a rig, and its subscribers."""

from artmouth.engine.core import (
    EXIT_ABORTED,
    EngineResult,
    SegmentResult,
    Start,
    Stop,
    Subscriber,
    run,
)
from artmouth.engine.subscribers import Collector, HalfStats, McapLog, Progress, Warnings

__all__ = ["EXIT_ABORTED", "EngineResult", "SegmentResult", "Start", "Stop", "Subscriber", "run",
           "Collector", "HalfStats", "McapLog", "Progress", "Warnings"]
