"""A run kept in memory with the run reader's interface: what :class:`McapLog` would write, without the file.

:class:`MemoryLog` keeps the content the MCAP file of the same run would hold, read back:
every block (the closing log's included), the signals in the file's precision (float32),
times as sample index / rate (as :class:`artmouth.io.reader.Run` computes them), the
metadata through the same JSON round trip. Its :attr:`MemoryLog.run` answers the
declared :class:`~artmouth.io.recorded.RecordedRun` interface like an opened file, so an
analysis of it gives the numbers the analysis of the file gives, bit for bit
(``tests/campaign/test_memory_run.py``). A campaign point that keeps only its analysis
runs with it: no writer thread, no encoding, no read-back.

Only the control signals named in ``keep`` are held (the analysis needs ``target_pa``,
``pm_measured_pa`` and ``pm_true_pa``): memory is 4 bytes per sample and kept signal
(a 240 s run at 25 kHz and 50 kHz acoustic: about 120 MB).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from artmouth.engine.core import Start, Stop, Subscriber
from artmouth.io._common import block_times, decode_record, encode_record, window_mask
from artmouth.io.recorded import RecordedRun
from artmouth.signals import ACOUSTIC_SIGNALS, CONTROL_SIGNALS, SignalBlock

if TYPE_CHECKING:
    import pandas as pd

#: What the acoustic analysis and the regulation quality read from a run.
ANALYSIS_SIGNALS = ("target_pa", "pm_measured_pa", "pm_true_pa")


class _Channel:
    """Blocks of one topic: (first index, rate, {signal: float32 array})."""

    def __init__(self, names: tuple[str, ...]):
        self.names = names
        self.blocks: list[tuple[int, float, dict[str, np.ndarray]]] = []

    def add(self, first: int, rate: float, arrays: dict[str, np.ndarray]) -> None:
        if rate > 0 and self.names and len(arrays[self.names[0]]):
            self.blocks.append((first, rate, {k: np.asarray(arrays[k], np.float32) for k in self.names}))

    def arrays(self, names: tuple[str, ...], start_s: float | None = None,
               end_s: float | None = None) -> dict[str, np.ndarray]:
        """The blocks' samples with ``start_s <= t_s < end_s`` (either bound None: open); only the blocks
        that overlap the window are concatenated, so reading a long run window by window stays linear."""
        blocks = [b for b in self.blocks
                  if (end_s is None or b[0] / b[1] < end_s)
                  and (start_s is None or (b[0] + len(b[2][self.names[0]])) / b[1] >= start_s)]
        if not blocks:
            return {"t_s": np.empty(0), **{k: np.empty(0, np.float32) for k in names}}
        firsts = np.array([b[0] for b in blocks], np.int64)
        rates = np.array([b[1] for b in blocks])
        counts = np.array([len(b[2][self.names[0]]) for b in blocks], np.int64)
        return _window({"t_s": block_times(firsts, rates, counts),
                        **{k: np.concatenate([b[2][k] for b in blocks]) for k in names}}, start_s, end_s)


class MemoryRun(RecordedRun):
    """The read side of a :class:`MemoryLog`: a :class:`~artmouth.io.recorded.RecordedRun`, as
    :class:`artmouth.io.reader.Run` is (what analyses ask of a run), and :meth:`close` to free it."""

    def __init__(self, metadata: dict[str, Any], stored: tuple[str, ...], control: _Channel, acoustic: _Channel):
        self.metadata = metadata
        self._stored, self._control, self._acoustic = stored, control, acoustic
        self.run_end: dict[str, Any] | None = None
        self._segments: dict[int, list[float]] = {}  # trajectory segment index -> [start_s, end_s]

    def events(self) -> pd.DataFrame:
        """The segment starts and ends the file's ``/events`` would hold (``t_s``, ``kind``, ``index``), from
        the blocks' segment indices; the file's other events (faults, trips) are not kept in memory."""
        import pandas as pd

        rows = [(t, kind, float(i)) for i, (a, b) in sorted(self._segments.items())
                for t, kind in ((a, "segment_start"), (b, "segment_end"))]
        return pd.DataFrame(rows, columns=["t_s", "kind", "index"]).sort_values("t_s", kind="stable") \
            .reset_index(drop=True)

    @property
    def status(self) -> str:
        return "crashed" if self.run_end is None else str(self.run_end["status"])

    @property
    def duration_s(self) -> float:
        return 0.0 if self.run_end is None else float(self.run_end["duration_s"])

    def signals(self, topic: str = "/control") -> tuple[str, ...]:
        """The control signals the file would store (``/acoustic``: the acoustic ones)."""
        return tuple(ACOUSTIC_SIGNALS) if topic == "/acoustic" else self._stored

    def control_arrays(self, start_s: float | None = None, end_s: float | None = None,
                       signals: Iterable[str] | None = None) -> dict[str, np.ndarray]:
        names = self._control.names if signals is None else tuple(signals)
        missing = [k for k in names if k not in self._control.names]
        if missing:
            raise KeyError(f"not kept in memory: {missing} (kept: {list(self._control.names)})")
        return self._control.arrays(names, start_s, end_s)

    def control(self, start_s: float | None = None, end_s: float | None = None,
                signals: Iterable[str] | None = None) -> pd.DataFrame:
        import pandas as pd

        return pd.DataFrame(self.control_arrays(start_s, end_s, signals), copy=False)

    def acoustic_arrays(self, start_s: float | None = None, end_s: float | None = None) -> dict[str, np.ndarray]:
        return self._acoustic.arrays(self._acoustic.names, start_s, end_s)

    def acoustic(self, start_s: float | None = None, end_s: float | None = None) -> pd.DataFrame:
        import pandas as pd

        return pd.DataFrame(self.acoustic_arrays(start_s, end_s), copy=False)

    def close(self) -> None:
        self._control.blocks.clear()
        self._acoustic.blocks.clear()


def _window(a: dict[str, np.ndarray], start_s: float | None, end_s: float | None) -> dict[str, np.ndarray]:
    keep = window_mask(a["t_s"], start_s, end_s)
    return a if isinstance(keep, slice) else {k: v[keep] for k, v in a.items()}


class MemoryLog(Subscriber):
    """Keeps a run as its MCAP file would hold it (see the module docstring); ``run`` after the Start document.

    ``signals``/``acoustic``: the recording's choices, as given to :class:`McapLog` (``target_pa`` and
    ``pm_measured_pa`` are always stored); ``keep``: the stored control signals actually held in memory.
    """

    def __init__(self, *, signals: Iterable[str] | None = None, acoustic: bool = True,
                 keep: Iterable[str] = ANALYSIS_SIGNALS):
        wanted = set(CONTROL_SIGNALS) if signals is None else {"target_pa", "pm_measured_pa", *signals}
        self.stored = tuple(k for k in CONTROL_SIGNALS if k in wanted)
        self.held = tuple(k for k in self.stored if k in set(keep))
        self.acoustic = acoustic
        self.run: MemoryRun | None = None
        self._end_index = 0
        self._rate = 0.0

    def start(self, doc: Start) -> None:
        self.run = MemoryRun(decode_record(encode_record(doc.metadata, "metadata")), self.stored,
                             _Channel(self.held), _Channel(tuple(ACOUSTIC_SIGNALS) if self.acoustic else ()))

    def block(self, block: SignalBlock, segment: int | None) -> None:
        n = len(block.control.get("target_pa", ()))
        if n:
            self._end_index = max(self._end_index, block.start_index + n)
            self._rate = block.control_rate_hz
        run = cast(MemoryRun, self.run)  # made by the Start document
        if n and segment is not None and block.control_rate_hz > 0:
            span = run._segments.setdefault(int(segment), [block.start_index / block.control_rate_hz, 0.0])
            span[1] = (block.start_index + n) / block.control_rate_hz
        run._control.add(block.start_index, block.control_rate_hz, block.control)
        if self.acoustic and block.acoustic:
            run._acoustic.add(block.acoustic_start_index, block.acoustic_rate_hz, block.acoustic)

    def stop(self, doc: Stop) -> None:
        cast(MemoryRun, self.run).run_end = {"status": doc.status, "reason": doc.reason,
                                             "duration_s": self._end_index / self._rate if self._rate else 0.0}
