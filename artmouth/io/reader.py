"""Read a run file: ``open_run(path) -> Run``.

The reader takes the MCAP summary (channels, schemas, chunk indexes, statistics)
from the Python ``mcap`` package, then reads and decompresses only the chunks
that hold the wanted topic and time window and parses their message records
directly (the generic ``iter_messages`` builds a heap entry per message, which
is slow for 120 000 telemetry messages): block messages by their layout
(:mod:`artmouth.io.block_records`), the file's records, chunks and indexes by
:mod:`artmouth.io.mcap_file`.  :meth:`Run.iter_file_blocks` reads a whole run's
blocks with each chunk decompressed once (the one-pass analysis,
:mod:`artmouth.io.run_stream`).  Message layouts are taken from the protobuf
schemas stored in the file, never assumed.

Times: ``t_s`` is time since the run start, ``index / rate`` for samples.
Windows are half-open, ``start_s <= t_s < end_s``.  Sample values come back in
their stored precision (float32).

A file without footer (a writer that was killed) is refused with
:class:`~artmouth.errors.InputFileError`; :func:`artmouth.io.recover` turns it
into a normal file.
"""

from __future__ import annotations

import json
import os
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from mcap.reader import SeekingReader

from artmouth.errors import InputFileError, ParameterError

from . import schemas as S

if TYPE_CHECKING:  # pandas is imported where a DataFrame is built (~0.5 s of CPU a command saves)
    import pandas as pd

from ._common import RECORDING_RECORD, RUN_END_RECORD, RUN_RECORD, block_times, decode_record, one_line, window_mask
from .block_records import BlockReader, message_payloads
from .mcap_file import (
    MAGIC,  # noqa: F401 (re-exported: the file's magic bytes)
    check_mcap,
    chunk_data,
    chunk_problem,
    cross_check,
    read_chunk,
    read_message_index,
    scan_chunk,
    summary_crc_problem,
)
from .recorded import RecordedRun

CHUNK_CACHE = 16  #: decompressed chunks a Run keeps (each ~1 MiB; a 5 s window of a 50 kHz run is ~10)


@dataclass(frozen=True)
class ChannelInfo:
    topic: str
    schema: str
    encoding: str
    messages: int
    sample_rate_hz: float | None
    signals: tuple[str, ...]

    def as_dict(self) -> dict:
        return {
            "topic": self.topic,
            "schema": self.schema,
            "encoding": self.encoding,
            "messages": self.messages,
            "sample_rate_hz": self.sample_rate_hz,
            "signals": list(self.signals),
        }


def open_run(path: str | os.PathLike) -> Run:
    """Open a finished (or recovered) run file; raises InputFileError otherwise."""
    return Run(path)


class Run(RecordedRun):
    """A run file opened for reading (see :func:`open_run`), a :class:`~artmouth.io.recorded.RecordedRun`.

    ``integrity`` lists what is wrong with the summary section (its CRC, and its
    chunk index and statistics cross-checked against the data section); empty for
    a sound file.  :meth:`check_integrity` raises on any of it.
    """

    def __init__(self, path: str | os.PathLike):
        self.path = Path(path)
        self.size_bytes = check_mcap(self.path)
        name = str(self.path)
        crc_problem = None
        try:
            with open(self.path, "rb") as f:
                crc_problem = summary_crc_problem(f, self.size_bytes)
                f.seek(0)
                reader = SeekingReader(f)
                summary = reader.get_summary()
                if summary is None:
                    raise ValueError("no summary section")
                records = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
                self._attachment_names = [a.name for a in summary.attachment_indexes]
                self.integrity: tuple[str, ...] = tuple(
                    ([crc_problem] if crc_problem else []) + cross_check(f, summary, self.size_bytes))
        except InputFileError:
            raise
        except Exception as e:  # noqa: BLE001 - any parse failure means a corrupt file
            what = crc_problem or f"{type(e).__name__}: {one_line(e)}"
            raise InputFileError(f"{name}: corrupt MCAP file ({what}); "
                                 f"`artmouth recover {name} FIXED.mcap` rebuilds it from its data") from None
        self._summary = summary
        # the chunk indexes in file order, and their time spans as arrays: a window's chunks are found in
        # one numpy pass (a 1 h run has ~7000 chunks and is read in ~3000 windows)
        self._chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
        try:
            self._chunk_t0 = np.array([c.message_start_time for c in self._chunks], np.int64)
            self._chunk_t1 = np.array([c.message_end_time for c in self._chunks], np.int64)
        except OverflowError:  # a chunk time past 2^63 ns (292 years): a damaged chunk index
            raise InputFileError(f"{name}: corrupt MCAP file (a chunk index's time is past 2^63 ns); "
                                 f"`artmouth recover {name} FIXED.mcap` rebuilds it from its data") from None
        # the last few decompressed chunks: successive windows and the two topics read side by side
        # share their chunks (bounded: CHUNK_CACHE chunks of ~1 MiB)
        self._chunk_cache: OrderedDict[int, bytes] = OrderedDict()
        self._block_readers: dict[tuple, BlockReader] = {}
        self.metadata: dict = decode_record(records.get(RUN_RECORD, {}))
        self.recording: dict = decode_record(records.get(RECORDING_RECORD, {}))
        rec_end = records.get(RUN_END_RECORD)
        self.run_end: dict | None = decode_record(rec_end) if rec_end is not None else None
        stats = summary.statistics
        default_start = stats.message_start_time if stats is not None else 0
        self.start_ns: int = int(self.recording.get("start_ns", default_start))
        self._topics = {ch.topic: ch for ch in summary.channels.values()}
        self._specs: dict[str, S.MessageSpec] = {}
        for topic, ch in self._topics.items():
            schema = summary.schemas.get(ch.schema_id)
            if schema is not None and schema.encoding == "protobuf":
                try:
                    self._specs[topic] = S.MessageSpec.from_descriptor_set(schema.data, schema.name)
                except Exception as e:  # noqa: BLE001 - WireError, or garbage from a damaged summary
                    why = "; ".join(self.integrity) or f"{type(e).__name__}: {one_line(e)}"
                    raise InputFileError(f"{name}: bad schema {schema.name!r} on {topic} ({why}); "
                                         f"`artmouth recover {name} FIXED.mcap` rebuilds it from its data") from None

    # ------------------------------------------------------------------ summary
    @property
    def status(self) -> str:
        """``complete`` / ``interrupted`` / ``aborted`` as the run ended; for a file rebuilt by
        ``artmouth recover``: ``crashed`` (the writer died, the data are whole up to where they stop)
        or ``recovered`` (the data have a hole: see :attr:`gaps`)."""
        if self.run_end is None:
            return "crashed"
        return str(self.run_end.get("status", "unknown"))

    @property
    def gaps(self) -> list[dict]:
        """Holes ``artmouth recover`` found in the data (``start_s``, ``end_s``, ``duration_s``,
        ``control_samples``, ``cause``); empty for a file as its writer finished it."""
        gaps = (self.run_end or {}).get("gaps")
        return list(gaps) if isinstance(gaps, list) else []

    def corrupt_chunks(self) -> list[dict]:
        """Read every chunk (decompress, CRC): one dict per unreadable one, ``offset`` (byte),
        ``start_s`` / ``end_s`` (the span of its messages, s since the run start) and ``error``."""
        bad = []
        with open(self.path, "rb") as f:
            for ci in sorted(self._summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
                try:
                    chunk_data(f, ci.chunk_start_offset)
                except Exception as e:  # noqa: BLE001 - any failure means a damaged chunk
                    bad.append({"offset": ci.chunk_start_offset,
                                "start_s": (ci.message_start_time - self.start_ns) / 1e9,
                                "end_s": (ci.message_end_time - self.start_ns) / 1e9,
                                "error": chunk_problem(e)})
        return bad

    @property
    def duration_s(self) -> float:
        if self.run_end is not None and "duration_s" in self.run_end:
            return float(self.run_end["duration_s"])
        stats = self._summary.statistics
        if stats is None or stats.message_count == 0:
            return 0.0
        return max(0.0, (stats.message_end_time - self.start_ns) / 1e9)

    def channels(self) -> list[ChannelInfo]:
        stats = self._summary.statistics
        counts = stats.channel_message_counts if stats is not None else {}
        out = []
        for cid, ch in sorted(self._summary.channels.items()):
            schema = self._summary.schemas.get(ch.schema_id)
            rate = ch.metadata.get("sample_rate_hz")
            spec = self._specs.get(ch.topic)
            signals: tuple[str, ...] = ()
            if spec is not None:
                signals = tuple(f.name for f in spec.fields if f.name not in ("start_index", "sample_rate_hz", "t_s"))
            out.append(
                ChannelInfo(
                    topic=ch.topic,
                    schema=schema.name if schema is not None else "",
                    encoding=ch.message_encoding,
                    messages=int(counts.get(cid, 0)),
                    sample_rate_hz=float(rate) if rate else None,
                    signals=signals,
                )
            )
        return out

    def signals(self, topic: str = S.CONTROL_TOPIC) -> tuple[str, ...]:
        """Signal names stored on a block topic (``/control`` or ``/acoustic``)."""
        spec = self._specs.get(topic)
        if spec is None:
            defaults = {S.CONTROL_TOPIC: S.control_spec(), S.ACOUSTIC_TOPIC: S.acoustic_spec()}
            spec = defaults.get(topic)
            if spec is None:
                return ()
        return tuple(f.name for f in spec.array_fields)

    def attachments(self) -> dict[str, bytes]:
        with open(self.path, "rb") as f:
            return {a.name: a.data for a in SeekingReader(f).iter_attachments()}

    # ------------------------------------------------------------------ raw messages
    def _window_ns(self, start_s, end_s, margin_s: float = 0.0):
        start_s, end_s = _check_window(start_s, end_s)
        lo = None if start_s is None else max(0, self.start_ns + int(np.floor((start_s - margin_s) * 1e9)) - 1)
        hi = None if end_s is None else self.start_ns + int(np.ceil(end_s * 1e9)) + 1
        return start_s, end_s, lo, hi

    def _chunk_hits(self, topic: str, lo: int | None, hi: int | None):
        """Per chunk holding ``topic`` in the window: ``(data, offsets, log_times)``.

        ``offsets`` are the message records of ``topic`` with ``lo <= log < hi``,
        taken from the chunk's message index (or found by scanning the records
        when the file has no message index), in log-time order.
        """
        ch = self._topics.get(topic)
        if ch is None:
            return
        cid = ch.id
        name = str(self.path)
        sel = np.ones(len(self._chunks), bool)
        if lo is not None:
            sel &= self._chunk_t1 >= lo
        if hi is not None:
            sel &= self._chunk_t0 < hi
        with open(self.path, "rb") as f:
            for k in np.flatnonzero(sel).tolist():
                ci = self._chunks[k]
                if ci.message_index_offsets and cid not in ci.message_index_offsets:
                    continue
                data = self._chunk(f, ci.chunk_start_offset, name)
                if ci.message_index_offsets:
                    logs, offs = read_message_index(f, ci.message_index_offsets[cid], cid, name)
                else:
                    logs, offs = scan_chunk(data, cid)
                if len(offs) and int(offs.max()) + 31 > len(data):
                    raise InputFileError(f"{name}: corrupt message index of chunk at offset {ci.chunk_start_offset}")
                keep = np.ones(len(logs), bool)
                if lo is not None:
                    keep &= logs >= lo
                if hi is not None:
                    keep &= logs < hi
                if keep.any():
                    yield data, offs[keep], logs[keep]

    def _chunk(self, f, offset: int, name: str) -> bytes:
        """The decompressed records of the chunk at ``offset`` (from the small cache when it was just read)."""
        cache = self._chunk_cache
        data = cache.get(offset)
        if data is None:
            data = read_chunk(f, offset, name)
            cache[offset] = data
            if len(cache) > CHUNK_CACHE:
                cache.popitem(last=False)
        else:
            cache.move_to_end(offset)
        return data

    def _messages(self, topic: str, lo: int | None, hi: int | None) -> list[tuple[int, int, memoryview]]:
        """``(log_time, sequence, data)`` of ``topic`` with ``lo <= log_time < hi``, sorted."""
        out: list[tuple[int, int, memoryview]] = []
        where = f"{self.path}: {topic}"
        for data, offs, _ in self._chunk_hits(topic, lo, hi):
            mv = memoryview(data)
            out.extend((log, seq, mv[p0:p1]) for log, seq, p0, p1 in message_payloads(data, offs, where))
        out.sort(key=lambda m: (m[0], m[1]))
        return out

    def block_reader(self, topic: str, signals) -> BlockReader | None:
        """The bulk decoder of ``topic``'s blocks for ``signals`` (the topic's first signal added, in the
        schema's order: it gives a block's length); None when the topic has no protobuf schema."""
        spec = self._specs.get(topic)
        if spec is None:
            return None
        codec = S.BlockCodec(spec)
        want = set(signals) | set(codec.signals[:1])
        names = tuple(k for k in codec.signals if k in want)
        key = (topic, names)
        if key not in self._block_readers:
            self._block_readers[key] = BlockReader(codec, names)
        return self._block_readers[key]

    def _decoded(self, topic: str, start_s, end_s, signals):
        """``(window, names, [(first_index, rate, arrays), ...])`` of the blocks that may
        overlap the window (not clipped yet)."""
        names = _check_signals(signals, self.signals(topic), topic)
        margin = float((self.run_end or {}).get("max_block_s", 0.0)) or None
        start_s, end_s, lo, hi = self._window_ns(start_s, end_s, margin or 0.0)
        if margin is None:
            lo = None  # block length unknown: a block starting long before may reach into the window
        blocks = []
        reader = self.block_reader(topic, names)
        if reader is not None:
            where = f"{self.path}: {topic}"
            msgs: list[tuple[int, int, bytes, int, int]] = []
            for data, offs, _ in self._chunk_hits(topic, lo, hi):
                msgs.extend((log, seq, data, p0, p1) for log, seq, p0, p1 in message_payloads(data, offs, where))
            msgs.sort(key=lambda m: (m[0], m[1]))
            for _, _, data, p0, p1 in msgs:
                block = self._block(reader, topic, data, p0, p1)
                if block is not None:
                    blocks.append(block)
        return (start_s, end_s), names, blocks

    def _block(self, reader: BlockReader, topic: str, data: bytes, p0: int, p1: int):
        """One block ``(first, rate, arrays)`` decoded; None for an empty one (or one without a rate)."""
        try:
            first, rate, arrays = reader.decode(data, p0, p1)
        except S.WireError as e:
            raise InputFileError(f"{self.path}: corrupt {topic} message ({e})") from None
        if rate > 0 and reader.names and len(arrays[reader.names[0]]):
            return first, rate, arrays
        return None

    def iter_file_blocks(self, signals: dict[str, tuple[str, ...]]):
        """Every block of the topics in ``signals`` (topic -> the signals wanted), chunk by chunk in file
        order, each chunk decompressed once (the next ones in a thread meanwhile): ``(topic, first_index,
        rate_hz, {signal: array})``, a chunk's blocks of one topic in log-time order, empty blocks left out.
        Blocks are not clipped or reordered across chunks: a reader of a whole run checks their indexes."""
        from .block_records import iter_chunks

        readers = {t: r for t in signals if (r := self.block_reader(t, signals[t])) is not None}
        ids = {self._topics[t].id: t for t in readers if t in self._topics}
        name = str(self.path)
        for data, found in iter_chunks(self.path, name, self._chunks, set(ids)):
            for cid, (_, offs) in sorted(found.items()):
                topic = ids[cid]
                for _, _, p0, p1 in message_payloads(data, offs, f"{name}: {topic}"):
                    block = self._block(readers[topic], topic, data, p0, p1)
                    if block is not None:
                        yield (topic, *block)

    def block_ends(self, topic: str):
        """``(first block, last block)`` of ``topic`` as ``(first_index, rate_hz, samples)``, from its first
        and last chunks (in file order; None when the topic has no block there)."""
        ch = self._topics.get(topic)
        reader = self.block_reader(topic, ())
        if ch is None or reader is None:
            return None
        holding = [ci for ci in self._chunks if ch.id in ci.message_index_offsets]
        if not holding:
            return None
        ends = []
        name = str(self.path)
        with open(self.path, "rb") as f:
            for ci, pick in ((holding[0], 0), (holding[-1], -1)):
                data = self._chunk(f, ci.chunk_start_offset, name)
                logs, offs = read_message_index(f, ci.message_index_offsets[ch.id], ch.id, name)
                if not len(offs) or int(offs.max()) + 31 > len(data):
                    return None
                _, _, p0, p1 = list(message_payloads(data, offs, f"{name}: {topic}"))[pick]
                block = self._block(reader, topic, data, p0, p1)
                if block is None:
                    return None
                ends.append((block[0], block[1], len(block[2][reader.names[0]])))
        return ends[0], ends[1]

    def iter_blocks(self, topic: str = S.CONTROL_TOPIC, start_s=None, end_s=None, signals=None):
        """Yield ``(t_s, {signal: array}, rate_hz)`` per block, clipped to the window.

        The window's chunks are held in memory while iterating: to stream a long
        run, iterate over successive windows (as :func:`artmouth.io.export` does).
        """
        (start_s, end_s), names, blocks = self._decoded(topic, start_s, end_s, signals)
        for first, rate, arrays in blocks:
            n = len(next(iter(arrays.values())))
            t = (first + np.arange(n)) / rate
            i0 = 0 if start_s is None else int(np.searchsorted(t, start_s, "left"))
            i1 = n if end_s is None else int(np.searchsorted(t, end_s, "left"))
            if i1 > i0:
                yield t[i0:i1], {k: arrays[k][i0:i1] for k in names}, rate

    def _arrays(self, topic, start_s, end_s, signals) -> dict[str, np.ndarray]:
        (start_s, end_s), names, blocks = self._decoded(topic, start_s, end_s, signals)
        spec = self._specs.get(topic)
        dtypes = {f.name: f.dtype for f in spec.array_fields} if spec else {}
        if not blocks:
            return {"t_s": np.empty(0), **{k: np.empty(0, dtypes.get(k, np.float32)) for k in names}}
        firsts = np.array([b[0] for b in blocks], np.int64)
        rates = np.array([b[1] for b in blocks])
        counts = np.array([len(next(iter(b[2].values()))) for b in blocks], np.int64)
        t = block_times(firsts, rates, counts)
        keep = window_mask(t, start_s, end_s)
        out = {"t_s": t[keep]}
        for k in names:
            out[k] = np.concatenate([b[2][k] for b in blocks])[keep]
        return out

    # ------------------------------------------------------------------ public data
    def control_arrays(self, start_s=None, end_s=None, signals=None) -> dict[str, np.ndarray]:
        """``{"t_s": float64, signal: float32, ...}`` for the window (all signals by default)."""
        return self._arrays(S.CONTROL_TOPIC, start_s, end_s, signals)

    def control(self, start_s=None, end_s=None, signals=None) -> pd.DataFrame:
        import pandas as pd

        return pd.DataFrame(self.control_arrays(start_s, end_s, signals), copy=False)

    def acoustic_arrays(self, start_s=None, end_s=None) -> dict[str, np.ndarray]:
        return self._arrays(S.ACOUSTIC_TOPIC, start_s, end_s, None)

    def acoustic(self, start_s=None, end_s=None) -> pd.DataFrame:
        """``t_s``, ``p_acoustic_pa``; empty when the rig had no acoustic signal."""
        import pandas as pd

        return pd.DataFrame(self.acoustic_arrays(start_s, end_s), copy=False)

    def telemetry_arrays(self, start_s=None, end_s=None, signals=None) -> dict[str, np.ndarray]:
        spec = self._specs.get(S.TELEMETRY_TOPIC) or S.telemetry_spec()
        codec = S.TelemetryCodec(spec)
        available = tuple(f for f in codec.fields if f != "t_s")
        names = _check_signals(signals, available, S.TELEMETRY_TOPIC)
        start_s, end_s, lo, hi = self._window_ns(start_s, end_s)
        size = codec.message_size
        parts = []
        for data, offs, _ in self._chunk_hits(S.TELEMETRY_TOPIC, lo, hi):
            u8 = np.frombuffer(data, np.uint8)
            lengths = u8[offs[:, None].astype(np.int64) + np.arange(1, 9)].copy().view("<u8").ravel()
            if (lengths == 22 + size).all():  # every message has the writer's fixed layout
                raw = u8[offs[:, None].astype(np.int64) + 31 + np.arange(size)]
                parts.append(codec.decode_fixed(raw))
            else:
                mv = memoryview(data)
                datas = [mv[o + 31 : o + 9 + int(n)] for o, n in zip(offs.tolist(), lengths.tolist(), strict=False)]
                parts.append(codec.decode_many(datas))
        if parts:
            vals = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
        else:
            vals = {f: np.empty(0, codec.spec.field(f).dtype) for f in codec.fields}
        order = np.argsort(vals["t_s"], kind="stable")
        vals = {k: v[order] for k, v in vals.items()}
        t = vals["t_s"]
        keep = window_mask(t, start_s, end_s)
        return {"t_s": t[keep], **{k: vals[k][keep] for k in names}}

    def telemetry(self, start_s=None, end_s=None, signals=None) -> pd.DataFrame:
        """1 kHz means: ``t_s`` (start of each ms), ``error_pa`` and every control signal."""
        import pandas as pd

        return pd.DataFrame(self.telemetry_arrays(start_s, end_s, signals), copy=False)

    def events(self) -> pd.DataFrame:
        """One row per event: ``t_s``, ``kind`` and the union of the event fields."""
        import pandas as pd

        rows = []
        for _, _, data in self._messages(S.EVENTS_TOPIC, None, None):
            try:
                rows.append(json.loads(bytes(data)))
            except ValueError as e:
                raise InputFileError(f"{self.path}: corrupt /events message ({one_line(e)})") from None
        df = pd.DataFrame(rows)
        if df.empty:
            return pd.DataFrame({"t_s": pd.Series(dtype=float), "kind": pd.Series(dtype=object)})
        cols = ["t_s", "kind"] + [c for c in df.columns if c not in ("t_s", "kind")]
        return df[cols].sort_values("t_s", kind="stable").reset_index(drop=True)

    def check_integrity(self) -> None:
        """Raise :class:`InputFileError` (one line) if the summary section is damaged."""
        if self.integrity:
            raise InputFileError(
                f"{self.path}: damaged summary section ({'; '.join(self.integrity)}): what it indexes may be "
                f"incomplete; `artmouth recover {self.path} FIXED.mcap` rebuilds it from the data")

    def describe(self) -> dict:
        """Everything ``artmouth inspect`` shows, as plain JSON types."""
        return {
            "path": str(self.path),
            "size_bytes": self.size_bytes,
            "integrity": list(self.integrity),
            "status": self.status,
            "gaps": self.gaps,
            "duration_s": self.duration_s,
            "start_ns": self.start_ns,
            "start_time_utc": self.recording.get("start_time_utc"),
            "channels": [c.as_dict() for c in self.channels()],
            "attachments": list(self._attachment_names),
            "metadata": self.metadata,
            "recording": self.recording,
            "run_end": self.run_end,
        }

    def __repr__(self) -> str:
        return f"Run({str(self.path)!r}, status={self.status!r}, duration_s={self.duration_s:.3f})"


def _check_window(start_s, end_s):
    if start_s is not None:
        start_s = float(start_s)
        if not np.isfinite(start_s) or start_s < 0:
            raise ParameterError("start", start_s, "a finite time >= 0 s")
    if end_s is not None:
        end_s = float(end_s)
        if not np.isfinite(end_s) or end_s < 0:
            raise ParameterError("end", end_s, "a finite time >= 0 s")
    if start_s is not None and end_s is not None and start_s > end_s:
        raise ParameterError("start", start_s, f"<= end ({end_s} s)")
    return start_s, end_s


def _check_signals(signals, available, topic) -> tuple[str, ...]:
    if signals is None:
        return tuple(available)
    if isinstance(signals, str):
        signals = [signals]
    signals = tuple(signals)
    for s in signals:
        if s not in available:
            raise ParameterError("signal", s, f"one of {', '.join(available)} on {topic}")
    return signals
