"""The run engine: ``run(plan, rig, subscribers)``, the one loop that advances a rig, and its subscribers.

The names are loaded on first use (PEP 562): a command that only needs :mod:`artmouth.engine.interrupts`
(every command: the CLI installs its signal handlers from there) does not import the compiled loop.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from artmouth.engine.core import EXIT_ABORTED, EngineResult, SegmentResult, Start, Stop, Subscriber, run
    from artmouth.engine.subscribers import Collector, HalfStats, McapLog, Progress, Warnings

_WHERE = {**dict.fromkeys(("EXIT_ABORTED", "EngineResult", "SegmentResult", "Start", "Stop", "Subscriber", "run"),
                          "artmouth.engine.core"),
          **dict.fromkeys(("Collector", "HalfStats", "McapLog", "Progress", "Warnings"), "artmouth.engine.subscribers")}

__all__ = ["EXIT_ABORTED", "EngineResult", "SegmentResult", "Start", "Stop", "Subscriber", "run",
           "Collector", "HalfStats", "McapLog", "Progress", "Warnings"]


def __getattr__(name: str) -> object:
    module = _WHERE.get(name)
    if module is None:  # a sub-module (``artmouth.engine.core``) reached as an attribute
        try:
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError:
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value
