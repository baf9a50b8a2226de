"""The MCAP file itself, below the reader: its magic and footer, the summary's CRC and cross-checks,
chunks read and decompressed (size and CRC checked), message indexes, and the record headers.

Shared by :class:`artmouth.io.reader.Run` and its bulk block reading (:mod:`artmouth.io.block_records`).
Offsets are bytes from the file's start; times are MCAP log times (ns).
"""

from __future__ import annotations

import io
import struct
import zlib
from pathlib import Path

import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.records import Chunk

from artmouth.errors import InputFileError

from ._common import one_line

MAGIC = bytes([137, 77, 67, 65, 80, 48, 13, 10])
OP_MESSAGE = 0x05
MSG_REC = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish
REC_HEAD = struct.Struct("<BQ")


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


_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary_start, summary_offset_start, summary_crc


def summary_crc_problem(f, size: int) -> str | None:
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


def cross_check(f, summary, size: int) -> list[str]:
    """Chunk index and statistics against the records actually in the file (no decompression)."""
    problems = []
    data_chunks, pos = [], 8
    while pos + 9 <= size:  # walk the data section's record headers
        f.seek(pos)
        op, length = REC_HEAD.unpack(f.read(9))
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


def chunk_data(f, offset: int) -> bytes:
    """The records of the chunk at ``offset``, decompressed and checked (size, CRC); raises on damage."""
    f.seek(offset)
    op, length = REC_HEAD.unpack(f.read(9))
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


def chunk_problem(e: Exception) -> str:
    return f"{type(e).__name__}: {one_line(e)}"


def read_chunk(f, offset: int, name: str) -> bytes:
    try:
        return chunk_data(f, offset)
    except Exception as e:  # noqa: BLE001 - any failure means a damaged chunk
        raise InputFileError(f"{name}: corrupt chunk at offset {offset} ({chunk_problem(e)}); "
                             f"`artmouth recover {name} FIXED.mcap` keeps the rest and marks the gap") from None


def read_message_index(f, offset: int, cid: int, name: str):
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


def scan_chunk(data: bytes, cid: int):
    logs, offs = [], []
    pos, n = 0, len(data)
    while pos + 9 <= n:
        op, length = REC_HEAD.unpack_from(data, pos)
        if op == OP_MESSAGE and pos + 31 <= n:
            _, _, c, _, log, _ = MSG_REC.unpack_from(data, pos)
            if c == cid:
                logs.append(log)
                offs.append(pos)
        pos += 9 + length
    return np.asarray(logs, np.uint64), np.asarray(offs, np.uint64)
