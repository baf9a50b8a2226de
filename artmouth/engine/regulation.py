"""A regulation run: a target followed on a rig, streamed in blocks.

The ``artmouth regulate`` command and the Python experiments use it.
Memory does not grow with the run length: blocks go to the callbacks and are
dropped; only the error statistics accumulate.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

import numpy as np

from artmouth.engine.stats import ErrorStats
from artmouth.regulate.targets import PiecewiseLinear
from artmouth.rig.base import Rig
from artmouth.signals import SignalBlock

BlockCallback = Callable[[SignalBlock], None]

#: Default block: 40 ms at 25 kHz.
DEFAULT_BLOCK_SAMPLES = 1000


@dataclass
class RegulationSummary:
    """Tracking error of a run: over its second half (steady part) and over the whole run."""

    duration_s: float
    wall_s: float
    second_half: ErrorStats = field(default_factory=ErrorStats)
    whole: ErrorStats = field(default_factory=ErrorStats)
    true_second_half: ErrorStats = field(default_factory=ErrorStats)
    interrupted: bool = False  #: a signal ended the run early

    def to_dict(self) -> dict:
        d = {"duration_s": self.duration_s, "wall_s": self.wall_s,
             "real_time_factor": self.duration_s / self.wall_s if self.wall_s > 0 else float("inf")}
        d.update({k: v for k, v in self.second_half.to_dict().items() if k != "samples"})
        d["whole_run"] = self.whole.to_dict()
        d["true_pressure_second_half"] = self.true_second_half.to_dict()
        return d


def run_regulation(rig: Rig, target: PiecewiseLinear, *, block_samples: int = DEFAULT_BLOCK_SAMPLES,
                   callbacks: Iterable[BlockCallback] = (), excitation_v: Callable[[np.ndarray], np.ndarray] | None = None,
                   stop=None) -> RegulationSummary:
    """Follow ``target`` on ``rig``; call each callback with every block; close the valve at the end.

    ``excitation_v``, if given, maps the block's times (s) to an additive command (V).
    ``stop`` (a :class:`~artmouth.engine.interrupts.StopFlag`), if given, is checked once
    per block: a signal ends the run early (``summary.interrupted``), valve closed.
    The summary's main statistics are over the second half of the run, on the
    measured pressure (what a hardware rig reports too).
    """
    target.check_limit(rig.max_pressure_pa)
    callbacks = list(callbacks)
    rate = rig.control_rate_hz
    n_total = target.n_samples(rate)
    half = n_total // 2
    summary = RegulationSummary(duration_s=n_total / rate, wall_s=0.0)
    t0 = time.perf_counter()
    start = 0
    try:
        for block_target in target.blocks(rate, block_samples):
            exc = None if excitation_v is None else excitation_v((start + np.arange(block_target.size)) / rate)
            block = rig.run_block(block_target, exc)
            err = block.control["pm_measured_pa"] - block.control["target_pa"]
            summary.whole.add(err)
            k = max(half - start, 0)
            if k < err.size:
                summary.second_half.add(err[k:])
                summary.true_second_half.add(block.control["pm_true_pa"][k:] - block.control["target_pa"][k:])
            for cb in callbacks:
                cb(block)
            start += block_target.size
            if stop is not None and stop.set:
                summary.interrupted = True
                break
    finally:
        rig.close_valve()
        summary.wall_s = time.perf_counter() - t0
    return summary


def collect(rig: Rig, target: PiecewiseLinear, *, block_samples: int = DEFAULT_BLOCK_SAMPLES,
            signals: Iterable[str] | None = None, **kwargs) -> tuple[RegulationSummary, dict[str, np.ndarray]]:
    """Run and keep the signals in memory (for tests, benches and short analyses)."""
    parts: list[SignalBlock] = []
    summary = run_regulation(rig, target, block_samples=block_samples, callbacks=[parts.append], **kwargs)
    names = list(signals) if signals is not None else list(parts[0].control) if parts else []
    data = {name: np.concatenate([b.control[name] for b in parts]) for name in names}
    data["t_s"] = np.concatenate([b.t_s for b in parts]) if parts else np.empty(0)
    return summary, data
