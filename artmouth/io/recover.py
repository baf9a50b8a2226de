"""Recover the readable part of a run file whose writer died (SIGKILL, power, crash).

Such a file has no summary and no footer; the seeking reader cannot open it.
:func:`recover` reads it front to back like a non-seeking reader, record by
record, and stops at the first record that is cut off or malformed.  Every
schema, channel, metadata record, attachment and every message of every
complete chunk (decompressed and CRC-checked) is kept; a chunk that fails its
CRC is skipped and counted.  The result is rewritten as a normal indexed file
by the same writer as a live run.  When the original had no ``run_end`` record,
one is added with ``status = "crashed"`` and ``recovered = true`` and counts
recomputed from the recovered blocks.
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
from ._common import RUN_END_RECORD, decode_record, encode_record
from ._mcapw import MAGIC, McapFileWriter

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
    ``status`` of the recovered run.
    """
    broken, fixed = Path(broken), Path(fixed)
    if not broken.exists():
        raise InputFileError(f"{broken}: no such file")
    if broken.is_dir():
        raise InputFileError(f"{broken}: is a directory, not an MCAP file")
    with outputs.atomic_output(fixed, inputs=(broken,), force=force, what="FIXED") as tmp:
        counts, by_topic, dropped, status = _rewrite(broken, tmp)
    return {
        "broken": str(broken),
        "fixed": str(fixed),
        **counts,
        "messages": dict(sorted(by_topic.items())),
        "dropped_messages": dropped,
        "status": status,
        "size_bytes": fixed.stat().st_size,
    }


def _rewrite(broken: Path, tmp: Path):
    """Stream ``broken`` into a new indexed file ``tmp``; returns ``(counts, by_topic, dropped, status)``."""
    counts = {"chunks": 0, "chunks_corrupt": 0, "complete": False, "truncated_at": None}
    by_topic: dict[str, int] = {}
    dropped = 0
    with open(tmp, "wb") as out:
        w = McapFileWriter(out)
        schema_map, channel_map, topics = {}, {}, {}
        schemas_by_id: dict[int, Schema] = {}
        run_end = None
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
            if kind == "schema":
                if rec.id not in schema_map:
                    schemas_by_id[rec.id] = rec
                    schema_map[rec.id] = w.register_schema(rec.name, rec.encoding, rec.data)
            elif kind == "channel":
                if rec.id in channel_map:
                    continue
                channel_map[rec.id] = w.register_channel(
                    rec.topic, rec.message_encoding, schema_map.get(rec.schema_id, 0), rec.metadata
                )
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
                w.add_message(cid, rec.log_time, rec.data, rec.sequence)
                topic = topics[rec.channel_id]
                by_topic[topic] = by_topic.get(topic, 0) + 1
                _tally(ctrl, topic, codecs.get(rec.channel_id), rec.data)
            elif kind == "metadata":
                if rec.name == RUN_END_RECORD:
                    run_end = rec
                    continue  # written last, after the data
                w.add_metadata(rec.name, rec.metadata)
            elif kind == "attachment":
                w.add_attachment(rec.log_time, rec.create_time, rec.name, rec.media_type, rec.data)
        w.finalize_chunk()
        if run_end is not None:
            w.add_metadata(RUN_END_RECORD, run_end.metadata)
            status = str(decode_record(run_end.metadata).get("status", "unknown"))
        else:
            rate = ctrl["rate"]
            status = "crashed"
            w.add_metadata(
                RUN_END_RECORD,
                encode_record(
                    {
                        "status": "crashed",
                        "reason": "writer did not finish; recovered by `artmouth recover`",
                        "recovered": True,
                        "recovered_from": broken.name,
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
                    },
                    "run_end",
                ),
            )
        w.finish()
    return counts, by_topic, dropped, status


def _tally(acc: dict, topic: str, codec, data: bytes) -> None:
    if topic == S.TELEMETRY_TOPIC:
        acc["telemetry_messages"] += 1
        return
    if topic == S.EVENTS_TOPIC:
        acc["events"] += 1
        return
    if codec is None:
        return
    try:
        first, rate, arrays = codec.decode(data)
    except S.WireError:
        return
    n = len(next(iter(arrays.values()))) if arrays else 0
    if rate <= 0:
        return
    acc["max_block_s"] = max(acc["max_block_s"], n / rate)
    if topic == S.CONTROL_TOPIC:
        acc["blocks"] += 1
        acc["control_samples"] += n
        acc["end_index"] = max(acc["end_index"], first + n)
        acc["rate"] = rate
    else:
        acc["acoustic_samples"] += n
