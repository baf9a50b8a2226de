"""Read a run file: ``open_run(path) -> Run``.

The reader takes the MCAP summary (channels, schemas, chunk indexes, statistics)
from the Python ``mcap`` package, then reads and decompresses only the chunks
that hold the wanted topic and time window and parses their message records
directly (the generic ``iter_messages`` builds a heap entry per message, which
is slow for 120 000 telemetry messages).  Message layouts are taken from the
protobuf schemas stored in the file, never assumed.

Times: ``t_s`` is time since the run start, ``index / rate`` for samples.
Windows are half-open, ``start_s <= t_s < end_s``.  Sample values come back in
their stored precision (float32).

A file without footer (a writer that was killed) is refused with
:class:`~artmouth.errors.InputFileError`; :func:`artmouth.io.recover` turns it
into a normal file.
"""

from __future__ import annotations

import io
import json
import os
import struct
import zlib
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.reader import SeekingReader
from mcap.records import Chunk

from artmouth.errors import InputFileError, ParameterError

from . import schemas as S

if TYPE_CHECKING:  # pandas is imported where a DataFrame is built (~0.5 s of CPU a command saves)
    import pandas as pd

from ._common import RECORDING_RECORD, RUN_END_RECORD, RUN_RECORD, block_times, decode_record, one_line, window_mask
from .recorded import RecordedRun

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
CHUNK_CACHE = 16  #: decompressed chunks a Run keeps (each ~1 MiB; a 5 s window of a 50 kHz run is ~10)
_OP_MESSAGE = 0x05
_MSG_REC = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish
_REC_HEAD = struct.Struct("<BQ")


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


def check_mcap(path: Path) -> int:
    """Check that ``path`` exists and is a complete MCAP file; return its size."""
    name = str(path)
    if not path.exists():
        partial = path.with_name(path.name + ".partial")
        if partial.exists():
            raise InputFileError(f"{name}: no such file, but {str(partial)!r} exists (a run still writing, or a "
                                 f"killed one: `artmouth recover {partial} {name}` restores it)")
        raise InputFileError(f"{name}: no such file")
    if path.is_dir():
        raise InputFileError(f"{name}: is a directory, not an MCAP file")
    try:
        size = path.stat().st_size
        with open(path, "rb") as f:
            head = f.read(8)
            if size >= 16:
                f.seek(-8, io.SEEK_END)
            tail = f.read(8)
    except OSError as e:
        raise InputFileError(f"{name}: cannot read: {e.strerror or one_line(e)}") from None
    if size == 0:
        raise InputFileError(f"{name}: empty file (0 bytes), not an MCAP file")
    if head != MAGIC:
        raise InputFileError(f"{name}: not an MCAP file (bad magic bytes)")
    if size < 16 or tail != MAGIC:
        fixed = name[: -len(".partial")] if name.endswith(".partial") else "FIXED.mcap"
        raise InputFileError(
            f"{name}: truncated or unfinished MCAP file (no footer); "
            f"`artmouth recover {name} {fixed}` restores its complete chunks"
        )
    return size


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
                crc_problem = _summary_crc_problem(f, self.size_bytes)
                f.seek(0)
                reader = SeekingReader(f)
                summary = reader.get_summary()
                if summary is None:
                    raise ValueError("no summary section")
                records = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
                self._attachment_names = [a.name for a in summary.attachment_indexes]
                self.integrity: tuple[str, ...] = tuple(
                    ([crc_problem] if crc_problem else []) + _cross_check(f, summary, self.size_bytes))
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
                    _chunk_data(f, ci.chunk_start_offset)
                except Exception as e:  # noqa: BLE001 - any failure means a damaged chunk
                    bad.append({"offset": ci.chunk_start_offset,
                                "start_s": (ci.message_start_time - self.start_ns) / 1e9,
                                "end_s": (ci.message_end_time - self.start_ns) / 1e9,
                                "error": _chunk_problem(e)})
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
                    logs, offs = _read_message_index(f, ci.message_index_offsets[cid], cid, name)
                else:
                    logs, offs = _scan_chunk(data, cid)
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
            data = _read_chunk(f, offset, name)
            cache[offset] = data
            if len(cache) > CHUNK_CACHE:
                cache.popitem(last=False)
        else:
            cache.move_to_end(offset)
        return data

    def _messages(self, topic: str, lo: int | None, hi: int | None) -> list[tuple[int, int, memoryview]]:
        """``(log_time, sequence, data)`` of ``topic`` with ``lo <= log_time < hi``, sorted."""
        out = []
        unpack = _MSG_REC.unpack_from
        for data, offs, _ in self._chunk_hits(topic, lo, hi):
            mv = memoryview(data)
            for o in offs.tolist():
                op, length, _, seq, log, _ = unpack(data, o)
                if op != _OP_MESSAGE or o + 9 + length > len(data) or length < 22:
                    raise InputFileError(f"{self.path}: corrupt message record in {topic}")
                out.append((log, seq, mv[o + 31 : o + 9 + length]))
        out.sort(key=lambda m: (m[0], m[1]))
        return out

    def _decoded(self, topic: str, start_s, end_s, signals):
        """``(window, names, [(first_index, rate, arrays), ...])`` of the blocks that may
        overlap the window (not clipped yet)."""
        spec = self._specs.get(topic)
        names = _check_signals(signals, self.signals(topic), topic)
        margin = float((self.run_end or {}).get("max_block_s", 0.0)) or None
        start_s, end_s, lo, hi = self._window_ns(start_s, end_s, margin or 0.0)
        if margin is None:
            lo = None  # block length unknown: a block starting long before may reach into the window
        blocks = []
        if spec is not None:
            codec = S.BlockCodec(spec)
            for _, _, data in self._messages(topic, lo, hi):
                try:
                    first, rate, arrays = codec.decode(data)
                except S.WireError as e:
                    raise InputFileError(f"{self.path}: corrupt {topic} message ({e})") from None
                if rate > 0 and codec.signals and len(arrays[codec.signals[0]]):
                    blocks.append((first, rate, arrays))
        return (start_s, end_s), names, blocks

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


_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary_start, summary_offset_start, summary_crc


def _summary_crc_problem(f, size: int) -> str | None:
    """Check the footer's CRC of the summary section; a message, or None when it matches (or is 0)."""
    f.seek(size - 8 - _FOOTER.size)
    op, length, start, _, crc = _FOOTER.unpack(f.read(_FOOTER.size))
    if op != 0x02 or length != 20:
        return "bad footer record"
    end = size - 8 - 4  # up to and including the footer's summary_offset_start
    if crc == 0 or start == 0:
        return None
    if not 8 <= start <= end:
        return "footer points outside the file"
    f.seek(start)
    got, todo = 0, end - start
    while todo > 0:
        data = f.read(min(todo, 1 << 20))
        if not data:
            break
        got = zlib.crc32(data, got)
        todo -= len(data)
    return None if got == crc else "summary CRC mismatch"


def _cross_check(f, summary, size: int) -> list[str]:
    """Chunk index and statistics against the records actually in the file (no decompression)."""
    problems = []
    data_chunks, pos = [], 8
    while pos + 9 <= size:  # walk the data section's record headers
        f.seek(pos)
        op, length = _REC_HEAD.unpack(f.read(9))
        if op == 0x0F or op == 0x02:  # DataEnd (or a footer: no summary)
            break
        if pos + 9 + length > size:
            problems.append(f"record at offset {pos} runs past the end of the file")
            break
        if op == 0x06:
            data_chunks.append(pos)
        pos += 9 + length
    indexed = sorted(ci.chunk_start_offset for ci in summary.chunk_indexes)
    if indexed != data_chunks:
        missing = len(set(data_chunks) - set(indexed))
        extra = len(set(indexed) - set(data_chunks))
        problems.append(f"chunk index lists {len(indexed)} chunks, the data holds {len(data_chunks)}"
                        + (f" ({missing} not indexed)" if missing else "")
                        + (f" ({extra} indexed chunks not found)" if extra else ""))
    stats = summary.statistics
    if stats is None:
        return problems
    if stats.chunk_count != len(indexed):
        problems.append(f"statistics count {stats.chunk_count} chunks, the chunk index {len(indexed)}")
    if stats.message_count != sum(stats.channel_message_counts.values()):
        problems.append("statistics message counts do not add up")
    counts: dict[int, int] = {}
    for ci in summary.chunk_indexes:
        for cid, off in ci.message_index_offsets.items():
            if not 0 < off < size - 15:
                problems.append(f"message index offset {off} outside the file")
                return problems
            f.seek(off)
            iop, _, c, n = struct.unpack("<BQHI", f.read(15))
            if iop != 0x07 or c != cid:
                problems.append(f"no message index at offset {off}")
                return problems
            counts[cid] = counts.get(cid, 0) + n // 16
    if counts and any(counts.get(c, 0) != n for c, n in stats.channel_message_counts.items()):
        problems.append(f"statistics count {stats.message_count} messages, the message indexes "
                        f"{sum(counts.values())}")
    return problems


def _chunk_data(f, offset: int) -> bytes:
    """The records of the chunk at ``offset``, decompressed and checked (size, CRC); raises on damage."""
    f.seek(offset)
    op, length = _REC_HEAD.unpack(f.read(9))
    if op != 0x06:
        raise ValueError(f"expected a chunk record, found opcode {op:#x}")
    chunk = Chunk.read(ReadDataStream(io.BytesIO(f.read(length))))
    if chunk.compression == "zstd":
        data = zstandard.ZstdDecompressor().decompress(chunk.data, max_output_size=chunk.uncompressed_size)
    elif chunk.compression == "":
        data = chunk.data
    elif chunk.compression == "lz4":
        import lz4.frame

        data = lz4.frame.decompress(chunk.data)
    else:
        raise ValueError(f"unsupported compression {chunk.compression!r}")
    if len(data) != chunk.uncompressed_size:
        raise ValueError("uncompressed size mismatch")
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise ValueError("CRC mismatch")
    return data


def _chunk_problem(e: Exception) -> str:
    return f"{type(e).__name__}: {one_line(e)}"


def _read_chunk(f, offset: int, name: str) -> bytes:
    try:
        return _chunk_data(f, offset)
    except Exception as e:  # noqa: BLE001 - any failure means a damaged chunk
        raise InputFileError(f"{name}: corrupt chunk at offset {offset} ({_chunk_problem(e)}); "
                             f"`artmouth recover {name} FIXED.mcap` keeps the rest and marks the gap") from None


def _read_message_index(f, offset: int, cid: int, name: str):
    f.seek(offset)
    head = f.read(15)
    if len(head) != 15:
        raise InputFileError(f"{name}: corrupt message index at offset {offset}")
    op, length, c, n = struct.unpack("<BQHI", head)
    if op != 0x07 or c != cid or n % 16 or n + 6 != length:
        raise InputFileError(f"{name}: corrupt message index at offset {offset}")
    pairs = np.frombuffer(f.read(n), "<u8")
    if len(pairs) * 8 != n:
        raise InputFileError(f"{name}: corrupt message index at offset {offset}")
    pairs = pairs.reshape(-1, 2)
    order = np.argsort(pairs[:, 0], kind="stable")
    return pairs[order, 0], pairs[order, 1]


def _scan_chunk(data: bytes, cid: int):
    logs, offs = [], []
    pos, n = 0, len(data)
    while pos + 9 <= n:
        op, length = _REC_HEAD.unpack_from(data, pos)
        if op == _OP_MESSAGE and pos + 31 <= n:
            _, _, c, _, log, _ = _MSG_REC.unpack_from(data, pos)
            if c == cid:
                logs.append(log)
                offs.append(pos)
        pos += 9 + length
    return np.asarray(logs, np.uint64), np.asarray(offs, np.uint64)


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
