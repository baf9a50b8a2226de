"""What consumes a run: the MCAP log, statistics, progress, an in-memory collector, warnings.

Each is a :class:`~artmouth.engine.core.Subscriber` of the engine's documents.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from artmouth.engine.core import Start, Stop, Subscriber
from artmouth.engine.stats import ErrorStats
from artmouth.signals import SignalBlock

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes

    from artmouth.io import RunWriter


class McapLog(Subscriber):
    """Writes the run to one MCAP file (:class:`artmouth.io.RunWriter`), created at the Start document.

    ``acoustic=False`` drops the acoustic channel; ``signals`` keeps a subset of the
    control signals; the file is finished with the Stop document's status.
    """

    def __init__(self, path: str | Path, *, attachments: dict[str, bytes] | None = None, force: bool = False,
                 telemetry: bool = True, signals: Iterable[str] | None = None, acoustic: bool = True):
        self.path = Path(path)
        self.attachments, self.force, self.telemetry = attachments or {}, force, telemetry
        self.signals = None if signals is None else tuple(signals)
        self.acoustic = acoustic
        self.writer: RunWriter | None = None
        self.summary: dict[str, Any] = {}

    def start(self, doc: Start) -> None:
        from artmouth.io import RunWriter

        self.writer = RunWriter(self.path, doc.metadata, attachments=self.attachments, telemetry=self.telemetry,
                                force=self.force, control_signals=self.signals)

    def block(self, block: SignalBlock, segment: int | None) -> None:
        if not self.acoustic and block.acoustic:
            block = SignalBlock(block.start_index, block.control_rate_hz, block.control)
        cast("RunWriter", self.writer).write_block(block)  # the writer exists from the Start document on

    def event(self, kind: str, t_s: float, fields: dict[str, Any]) -> None:
        cast("RunWriter", self.writer).write_event(kind, t_s, **fields)

    def checkpoint(self) -> None:
        cast("RunWriter", self.writer).flush()

    def stop(self, doc: Stop) -> None:
        self.summary = cast("RunWriter", self.writer).finish(doc.status, doc.reason)

    @property
    def output(self) -> Path:
        """The finished file (the writer's final path)."""
        return self.writer.path if self.writer is not None else self.path


class Progress(Subscriber):
    """Calls ``on_progress(t_s, duration_s, stats)`` after every trajectory block (overall tracking error)."""

    def __init__(self, on_progress: Callable[[float, float, ErrorStats], None]):
        self.on_progress = on_progress
        self.stats = ErrorStats()
        self.total_s = 0.0

    def start(self, doc: Start) -> None:
        self.total_s = doc.plan.duration_s

    def block(self, block: SignalBlock, segment: int | None) -> None:
        if segment is None:
            return
        self.stats.add(block.control["pm_measured_pa"] - block.control["target_pa"])
        self.on_progress((block.start_index + block.n) / block.control_rate_hz, self.total_s, self.stats)


class HalfStats(Subscriber):
    """Tracking error over the second half of the trajectory, on the measured and the true pressure (Pa)."""

    def __init__(self) -> None:
        self.second_half, self.whole, self.true_second_half = ErrorStats(), ErrorStats(), ErrorStats()
        self._half = 0

    def start(self, doc: Start) -> None:
        self._half = int(round(doc.plan.duration_s * doc.control_rate_hz)) // 2

    def block(self, block: SignalBlock, segment: int | None) -> None:
        if segment is None:
            return
        c = block.control
        err = c["pm_measured_pa"] - c["target_pa"]
        self.whole.add(err)
        k = max(self._half - block.start_index, 0)
        if k < err.size:
            self.second_half.add(err[k:])
            self.true_second_half.add(c["pm_true_pa"][k:] - c["target_pa"][k:])

    def to_dict(self, duration_s: float, wall_s: float) -> dict[str, Any]:
        """Second-half statistics (measured), the whole run's, the true pressure's, and the speed."""
        d: dict[str, Any] = {"duration_s": duration_s, "wall_s": wall_s,
             "real_time_factor": duration_s / wall_s if wall_s > 0 else float("inf")}
        d.update({k: v for k, v in self.second_half.to_dict().items() if k != "samples"})
        d["whole_run"] = self.whole.to_dict()
        d["true_pressure_second_half"] = self.true_second_half.to_dict()
        return d


class Collector(Subscriber):
    """Keeps the run in memory: control signals (all, or ``signals``), acoustic pressure and events.

    ``closing=True`` keeps the closing log's blocks too. :meth:`arrays` concatenates.
    """

    def __init__(self, signals: Iterable[str] | None = None, closing: bool = False, acoustic: bool = False):
        self.signals = None if signals is None else list(signals)
        self.closing, self.acoustic = closing, acoustic
        self.blocks: list[SignalBlock] = []
        self.events: list[dict[str, Any]] = []
        self.stopped: Stop | None = None

    def block(self, block: SignalBlock, segment: int | None) -> None:
        if segment is None and not self.closing:
            return
        names = block.control if self.signals is None else ["target_pa", *self.signals]  # target_pa: the length
        keep = {k: block.control[k] for k in names}
        self.blocks.append(SignalBlock(block.start_index, block.control_rate_hz, keep, block.acoustic_start_index,
                                       block.acoustic_rate_hz, block.acoustic if self.acoustic else {}))

    def event(self, kind: str, t_s: float, fields: dict[str, Any]) -> None:
        self.events.append({"kind": kind, "t_s": t_s, **fields})

    def stop(self, doc: Stop) -> None:
        self.stopped = doc

    def to_pandas(self) -> pd.DataFrame:
        """The kept control signals, indexed by time (s)."""
        import pandas as pd

        return pd.DataFrame(self.arrays()).set_index("t_s")

    def plot(self, ax: Axes | None = None, signals: Iterable[str] = ("target_pa", "pm_measured_pa")) -> Axes:
        """Draw the kept signals against time; returns ``ax``."""
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure(figsize=(7, 3.5), layout="constrained").subplots()
        data = self.arrays()
        for name in signals:
            ax.plot(data["t_s"], data[name], label=name, lw=0.8)
        ax.set_xlabel("time (s)")
        ax.legend(fontsize=8)
        return ax

    def arrays(self) -> dict[str, np.ndarray]:
        """Control signals and ``t_s`` (s) as arrays; ``p_acoustic_pa`` when acoustic blocks were kept."""
        if not self.blocks:
            return {"t_s": np.empty(0)}
        names = list(self.blocks[0].control) if self.signals is None else self.signals
        out = {n: np.concatenate([b.control[n] for b in self.blocks]) for n in names}
        out["t_s"] = np.concatenate([b.t_s for b in self.blocks])
        if self.acoustic and self.blocks[0].acoustic:
            out["p_acoustic_pa"] = np.concatenate([b.acoustic["p_acoustic_pa"] for b in self.blocks])
        return out


class Warnings(Subscriber):
    """Calls ``on_warning(message)`` for every safety ``warning`` event: a safety field that switches a check
    off or defeats a trip (:mod:`artmouth.protocol.safety_notes`; the CLI prints them on stderr)."""

    def __init__(self, on_warning: Callable[[str], None], kinds: tuple[str, ...] = ("warning",)):
        self.on_warning, self.kinds = on_warning, kinds

    def event(self, kind: str, t_s: float, fields: dict[str, Any]) -> None:
        if kind in self.kinds and "message" in fields and str(fields.get("field", "")).startswith("safety."):
            self.on_warning(fields["message"])
