"""Recover the readable part of a run file whose writer died (SIGKILL, power, crash).

Such a file has no summary and no footer; the seeking reader cannot open it.
:func:`recover` reads it front to back like a non-seeking reader, record by
record, and stops at the first record that is cut off or malformed.  Every
schema, channel, metadata record, attachment and every message of every
complete chunk (decompressed and CRC-checked) is kept; a chunk that fails its
CRC is skipped and counted.  The result is rewritten as a normal indexed file
by the same writer as a live run.

Holes: the control samples (25 kHz, index on a regular grid from 0) are followed
block by block; a jump in the index -- a skipped corrupt chunk, blocks missing
from the file, or the end of the data before the end the original ``run_end``
recorded -- is a gap.  Each gap (``start_s``, ``end_s``, ``duration_s``,
``control_samples`` lost, ``cause``) is listed in ``run_end["gaps"]`` and written
as a ``data_gap`` event on ``/events`` at its start.  The recovered ``run_end``:

* the original's, unchanged, when nothing of the data was lost (e.g. only the
  summary section was damaged);
* ``status = "crashed"`` when the writer died (no ``run_end``) and what came back
  is whole up to where it stops;
* ``status = "recovered"`` when the data have a hole (or a finished run lost a
  chunk), never its original ``complete``: ``original_status`` keeps what it was
  (``crashed`` if it had no ``run_end``), ``original_run_end`` the original record.

The last two carry ``recovered = true`` and counts recomputed from the recovered
blocks, so the file agrees with itself.  A file with nothing to recover (no
readable message, or a complete and sound file) is refused with
:class:`~artmouth.errors.InputFileError`, leaving no output.
"""

from __future__ import annotations

import io
import os
import struct
import zlib
from pathlib import Path

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.records import Attachment, Channel, Chunk, Message, Metadata, Schema

from artmouth import outputs
from artmouth.errors import InputFileError

from . import schemas as S
from ._common import RUN_END_RECORD, decode_record, dumps, encode_record
from ._mcapw import MAGIC, McapFileWriter
from .gaps import GapTracker, gap_text
from .reader import open_run

_OP = {
    "header": 0x01,
    "footer": 0x02,
    "schema": 0x03,
    "channel": 0x04,
    "message": 0x05,
    "chunk": 0x06,
    "attachment": 0x09,
    "metadata": 0x0C,
    "data_end": 0x0F,
}


def _records(data: bytes):
    """(opcode, body) of the records packed in ``data`` (a chunk's content)."""
    pos, n = 0, len(data)
    while pos + 9 <= n:
        op, length = struct.unpack_from("<BQ", data, pos)
        if pos + 9 + length > n:
            raise ValueError("record beyond chunk end")
        yield op, data[pos + 9 : pos + 9 + length]
        pos += 9 + length
    if pos != n:
        raise ValueError("trailing bytes in chunk")


def _stream(broken: Path, counts: dict):
    """Yield ``(kind, record)`` from the file until the first damaged record."""
    size = broken.stat().st_size
    with open(broken, "rb") as f:
        if size == 0:
            raise InputFileError(f"{broken}: empty file (0 bytes), nothing to recover")
        if f.read(8) != MAGIC:
            raise InputFileError(f"{broken}: not an MCAP file (bad magic bytes)")
        pos = 8
        while pos + 9 <= size:
            op, length = struct.unpack("<BQ", f.read(9))
            if pos + 9 + length > size:
                counts["truncated_at"] = pos
                return
            body = f.read(length)
            pos += 9 + length
            try:
                if op == _OP["chunk"]:
                    chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
                    try:
                        if chunk.compression == "zstd":
                            raw = zstandard.ZstdDecompressor().decompress(
                                chunk.data, max_output_size=chunk.uncompressed_size
                            )
                        elif chunk.compression == "":
                            raw = chunk.data
                        else:
                            import lz4.frame

                            raw = lz4.frame.decompress(chunk.data)
                        if chunk.uncompressed_crc and zlib.crc32(raw) != chunk.uncompressed_crc:
                            raise ValueError("CRC mismatch")
                        inner = [(iop, ibody) for iop, ibody in _records(raw)]
                    except Exception:  # noqa: BLE001 - a damaged chunk is skipped, not fatal
                        counts["chunks_corrupt"] += 1
                        yield "corrupt_chunk", pos - 9 - length
                        continue
                    counts["chunks"] += 1
                    for iop, ibody in inner:
                        rec = _parse(iop, ibody)
                        if rec is not None:
                            yield rec
                elif op in (_OP["footer"], _OP["data_end"]):
                    counts["complete"] = True
                    return  # the data section is over: the rest is the summary
                else:
                    rec = _parse(op, body)
                    if rec is not None:
                        yield rec
            except Exception:  # noqa: BLE001 - malformed record: stop here
                counts["truncated_at"] = pos - 9 - length
                return
        if pos < size:
            counts["truncated_at"] = pos


def _parse(op: int, body: bytes):
    s = ReadDataStream(io.BytesIO(body))
    if op == _OP["schema"]:
        return "schema", Schema.read(s)
    if op == _OP["channel"]:
        return "channel", Channel.read(s)
    if op == _OP["message"]:
        return "message", Message.read(s, len(body))
    if op == _OP["metadata"]:
        return "metadata", Metadata.read(s)
    if op == _OP["attachment"]:
        return "attachment", Attachment.read(s)
    return None  # header, indexes, statistics, unknown: rebuilt or not needed


def recover(broken: str | os.PathLike, fixed: str | os.PathLike, *, force: bool = False) -> dict:
    """Rewrite the readable part of ``broken`` into a normal indexed file ``fixed``.

    ``broken`` may be the ``OUT.partial`` a killed run left.  ``fixed`` must not be
    ``broken``; an existing ``fixed`` is refused unless ``force`` (see :mod:`artmouth.outputs`).

    Returns counts: ``chunks`` kept, ``chunks_corrupt`` skipped, ``messages`` per
    topic, ``dropped_messages`` (unknown channel), ``complete`` (the original was
    finished), ``truncated_at`` (byte offset of the first damaged record or None),
    ``status`` of the recovered run, ``gaps`` in its control data (see the module).
    Raises :class:`InputFileError` when there is nothing to recover.
    """
    broken, fixed = Path(broken), Path(fixed)
    if not broken.exists():
        raise InputFileError(f"{broken}: no such file")
    if broken.is_dir():
        raise InputFileError(f"{broken}: is a directory, not an MCAP file")
    with outputs.atomic_output(fixed, inputs=(broken,), force=force, what="FIXED") as tmp:
        counts, by_topic, dropped, status, gaps = _rewrite(broken, tmp)
        _check_something_recovered(broken, counts, by_topic, dropped)
    return {
        "broken": str(broken),
        "fixed": str(fixed),
        **counts,
        "messages": dict(sorted(by_topic.items())),
        "dropped_messages": dropped,
        "status": status,
        "gaps": gaps,
        "size_bytes": fixed.stat().st_size,
    }


def _check_something_recovered(broken: Path, counts: dict, by_topic: dict, dropped: int) -> None:
    """Refuse a file with no readable message, and a complete file whose data and summary are sound."""
    if not by_topic:
        if counts["chunks_corrupt"]:
            why = f"all {counts['chunks_corrupt']} of its chunks are corrupt"
        elif counts["truncated_at"] is not None:
            why = f"it is cut at byte {counts['truncated_at']}, before its first complete chunk"
        else:
            why = "it holds no message"
        raise InputFileError(f"{broken}: nothing to recover: {why}")
    if not counts["complete"] or counts["chunks_corrupt"] or counts["truncated_at"] is not None or dropped:
        return
    try:
        run = open_run(broken)
    except InputFileError:
        return  # the summary section or the footer is damaged: the rebuilt file is the fix
    if not run.integrity:
        raise InputFileError(f"{broken}: nothing to recover: the file is complete and sound (status {run.status}, "
                             f"{run.duration_s:g} s, {counts['chunks']} chunks checked); read it as it is")


def _rewrite(broken: Path, tmp: Path):
    """Stream ``broken`` into a new indexed file ``tmp``; returns ``(counts, by_topic, dropped, status, gaps)``."""
    counts = {"chunks": 0, "chunks_corrupt": 0, "complete": False, "truncated_at": None}
    by_topic: dict[str, int] = {}
    dropped = 0
    tracker = GapTracker()
    with open(tmp, "wb") as out:
        w = McapFileWriter(out)
        schema_map, channel_map, topics = {}, {}, {}
        schemas_by_id: dict[int, Schema] = {}
        run_end = None
        events: dict = {"channel": None, "last_log": 0}
        ctrl = {
            "blocks": 0,
            "control_samples": 0,
            "acoustic_samples": 0,
            "end_index": 0,
            "rate": 0.0,
            "max_block_s": 0.0,
            "telemetry_messages": 0,
            "events": 0,
        }
        codecs = {}
        w.start(library="artmouth recover")
        for kind, rec in _stream(broken, counts):
            if kind == "corrupt_chunk":
                tracker.corrupt(rec)
            elif kind == "schema":
                if rec.id not in schema_map:
                    schemas_by_id[rec.id] = rec
                    schema_map[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
            elif kind == "channel":
                if rec.id in channel_map:
                    continue
                if rec.topic == S.EVENTS_TOPIC and events["channel"] is not None:
                    channel_map[rec.id] = events["channel"]  # already registered for a gap event
                else:
                    channel_map[rec.id] = w.register_channel(
                        rec.topic, rec.message_encoding, schema_map.get(rec.schema_id, 0), rec.metadata
                    )
                    if rec.topic == S.EVENTS_TOPIC:
                        events["channel"] = channel_map[rec.id]
                topics[rec.id] = rec.topic
                schema = schemas_by_id.get(rec.schema_id)
                if (
                    schema is not None
                    and schema.encoding == "protobuf"
                    and rec.topic in (S.CONTROL_TOPIC, S.ACOUSTIC_TOPIC)
                ):
                    try:
                        codecs[rec.id] = S.BlockCodec(S.MessageSpec.from_descriptor_set(schema.data, schema.name))
                    except S.WireError:
                        pass
            elif kind == "message":
                cid = channel_map.get(rec.channel_id)
                if cid is None:
                    dropped += 1
                    continue
                topic = topics[rec.channel_id]
                block = _tally(ctrl, topic, codecs.get(rec.channel_id), rec.data)
                if block is not None:
                    found = tracker.block(block[0], block[1], block[2], rec.log_time)
                    if found is not None:
                        _gap_event(w, events, ctrl, *found)
                if topic == S.EVENTS_TOPIC:
                    events["last_log"] = max(events["last_log"], rec.log_time)
                w.add_message(cid, rec.log_time, rec.data, rec.sequence)
                by_topic[topic] = by_topic.get(topic, 0) + 1
            elif kind == "metadata":
                if rec.name == RUN_END_RECORD:
                    run_end = rec
                    continue  # written last, after the data
                w.add_metadata(rec.name, rec.metadata)
            elif kind == "attachment":
                w.add_attachment(rec.log_time, rec.create_time, rec.name, rec.media_type, rec.data)
        original = decode_record(run_end.metadata) if run_end is not None else None
        if original is not None:
            found = tracker.end(_recorded_end_index(original, tracker.rate))
            if found is not None:
                _gap_event(w, events, ctrl, *found)
        w.finalize_chunk()
        gaps = tracker.gaps
        if run_end is not None and original is not None and not gaps and not counts["chunks_corrupt"]:
            w.add_metadata(RUN_END_RECORD, run_end.metadata)  # nothing of the data lost: the original's word
            status = str(original.get("status", "unknown"))
        else:
            status = "recovered" if gaps or original is not None else "crashed"
            w.add_metadata(RUN_END_RECORD, encode_record(_recovered_end(broken, status, original, ctrl, counts, gaps),
                                                         "run_end"))
        w.finish()
    return counts, by_topic, dropped, status, gaps


def _recorded_end_index(original: dict, rate: float) -> int:
    """One past the last control sample the original ``run_end`` recorded (0 if it says nothing)."""
    try:
        return round(float(original.get("duration_s", 0.0)) * rate)
    except (TypeError, ValueError):
        return 0


def _gap_event(w: McapFileWriter, events: dict, ctrl: dict, gap: dict, log_ns: int) -> None:
    """Write a ``data_gap`` event at the gap's start (registering ``/events`` if the file had none)."""
    if events["channel"] is None:
        sid = w.register_schema(S.EVENT_SCHEMA_NAME, "jsonschema", S.EVENT_JSON_SCHEMA)
        events["channel"] = w.register_channel(S.EVENTS_TOPIC, "json", sid, {})
    body = dumps({"kind": "data_gap", "t_s": gap["start_s"], **{k: v for k, v in gap.items() if k != "start_s"}})
    log = max(log_ns, events["last_log"])  # /events stays in log-time order; t_s is exact
    w.add_message(events["channel"], log, body.encode(), ctrl["events"])
    events["last_log"] = log
    ctrl["events"] += 1


def _recovered_end(broken: Path, status: str, original: dict | None, ctrl: dict, counts: dict, gaps: list) -> dict:
    """The ``run_end`` record of a recovered file: ``crashed`` (whole up to where it stops) or ``recovered``."""
    rate = ctrl["rate"]
    if status == "crashed":
        reason = "writer did not finish; recovered by `artmouth recover`"
    elif gaps:
        reason = f"data lost ({gap_text(gaps)}); recovered by `artmouth recover`"
    else:
        reason = f"{counts['chunks_corrupt']} corrupt chunk(s) skipped; recovered by `artmouth recover`"
    record = {
        "status": status,
        "reason": reason,
        "recovered": True,
        "recovered_from": broken.name,
        "original_status": original.get("status", "unknown") if original is not None else "crashed",
        "gaps": gaps,
        "blocks": ctrl["blocks"],
        "control_samples": ctrl["control_samples"],
        "acoustic_samples": ctrl["acoustic_samples"],
        "telemetry_messages": ctrl["telemetry_messages"],
        "events": ctrl["events"],
        "control_rate_hz": rate,
        "duration_s": ctrl["end_index"] / rate if rate else 0.0,
        "max_block_s": ctrl["max_block_s"],
        "chunks_recovered": counts["chunks"],
        "chunks_corrupt": counts["chunks_corrupt"],
    }
    if original is not None:
        record["original_run_end"] = original
    return record


def _tally(acc: dict, topic: str, codec, data: bytes) -> tuple[int, int, float] | None:
    """Count one message; returns ``(first_index, samples, rate)`` of a control block."""
    if topic == S.TELEMETRY_TOPIC:
        acc["telemetry_messages"] += 1
        return None
    if topic == S.EVENTS_TOPIC:
        acc["events"] += 1
        return None
    if codec is None:
        return None
    try:
        first, rate, arrays = codec.decode(data)
    except S.WireError:
        return None
    n = len(next(iter(arrays.values()))) if arrays else 0
    if rate <= 0:
        return None
    acc["max_block_s"] = max(acc["max_block_s"], n / rate)
    if topic == S.CONTROL_TOPIC:
        acc["blocks"] += 1
        acc["control_samples"] += n
        acc["end_index"] = max(acc["end_index"], first + n)
        acc["rate"] = rate
        return first, n, rate
    acc["acoustic_samples"] += n
    return None
