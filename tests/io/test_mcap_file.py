"""The MCAP file layer under the reader: bad files refused by name, chunks of every compression read and
checked, message records found with and without a message index, damaged indexes refused."""

import struct

import numpy as np
import pytest
from mcap.writer import CompressionType, IndexType, Writer

from artmouth.errors import InputFileError
from artmouth.io import mcap_file as M
from artmouth.io.reader import open_run


def _plain_mcap(path, compression=CompressionType.NONE, index_types=IndexType.ALL, n=20):
    """An MCAP file of ``n`` raw messages on one channel (log times 1000 + 10 i ns), not an artmouth run."""
    with open(path, "wb") as f:
        w = Writer(f, compression=compression, index_types=index_types, chunk_size=256)
        w.start("test", "artmouth-tests")
        sid = w.register_schema("raw", "", b"")
        cid = w.register_channel("/raw", "application/octet-stream", sid)
        for i in range(n):
            w.add_message(cid, log_time=1000 + 10 * i, data=bytes([i]) * 7, publish_time=1000 + 10 * i)
        w.finish()
    return cid


def test_check_mcap_refuses_each_kind_of_bad_file(tmp_path):
    cases = {"missing": None, "dir": "dir", "empty": b"", "magic": b"not an mcap file at all",
             "truncated": M.MAGIC + b"\x01" * 40}
    for name, content in cases.items():
        p = tmp_path / f"{name}.mcap"
        if content == "dir":
            p.mkdir()
        elif content is not None:
            p.write_bytes(content)
        with pytest.raises(InputFileError) as e:
            M.check_mcap(p)
        assert str(p) in str(e.value)
    (tmp_path / "run.mcap.partial").write_bytes(b"x")
    with pytest.raises(InputFileError, match="recover"):
        M.check_mcap(tmp_path / "run.mcap")


@pytest.mark.parametrize("compression", [CompressionType.NONE, CompressionType.LZ4, CompressionType.ZSTD])
def test_chunks_of_each_compression_are_read_and_scanned(tmp_path, compression):
    path = tmp_path / "plain.mcap"
    cid = _plain_mcap(path, compression)
    run = open_run(path)
    assert run.integrity == ()
    logs_all = []
    with open(path, "rb") as f:
        for ci in run._chunks:
            data = M.chunk_data(f, ci.chunk_start_offset)
            logs, offs = M.scan_chunk(data, cid)
            ilogs, ioffs = M.read_message_index(f, ci.message_index_offsets[cid], cid, str(path))
            np.testing.assert_array_equal(logs, ilogs)
            np.testing.assert_array_equal(offs, ioffs)
            logs_all += logs.tolist()
    assert logs_all == [1000 + 10 * i for i in range(20)]
    assert run.corrupt_chunks() == []


def test_a_damaged_chunk_or_index_is_named(tmp_path):
    path = tmp_path / "plain.mcap"
    cid = _plain_mcap(path, CompressionType.NONE)
    run = open_run(path)
    ci = run._chunks[0]
    raw = bytearray(path.read_bytes())
    raw[ci.chunk_start_offset + 9 + 40] ^= 0xFF  # a byte of the first chunk's records: its CRC fails
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(raw))
    chunks = open_run(bad).corrupt_chunks()
    assert [c["offset"] for c in chunks] == [ci.chunk_start_offset] and "CRC" in chunks[0]["error"]
    with open(bad, "rb") as f:
        with pytest.raises(InputFileError, match="corrupt chunk"):
            M.read_chunk(f, ci.chunk_start_offset, str(bad))
        with pytest.raises(ValueError, match="expected a chunk record"):
            M.chunk_data(f, 0 + 8)  # the header record, not a chunk
        with pytest.raises(InputFileError, match="corrupt message index"):
            M.read_message_index(f, ci.chunk_start_offset, cid, str(bad))  # a chunk is not an index
    off = ci.message_index_offsets[cid]
    raw = bytearray(path.read_bytes())
    raw[off + 9:off + 11] = struct.pack("<H", cid + 1)  # the index names another channel
    (tmp_path / "index.mcap").write_bytes(bytes(raw))
    with open(tmp_path / "index.mcap", "rb") as f, pytest.raises(InputFileError, match="corrupt message index"):
        M.read_message_index(f, off, cid, "index.mcap")


def test_a_damaged_summary_is_reported(tmp_path):
    path = tmp_path / "plain.mcap"
    _plain_mcap(path)
    size = path.stat().st_size
    with open(path, "rb") as f:
        assert M.summary_crc_problem(f, size) is None
    raw = bytearray(path.read_bytes())
    start = struct.unpack_from("<Q", raw, size - 8 - 20)[0]  # the footer's summary_start
    raw[start + 12] ^= 0xFF
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(raw))
    with open(bad, "rb") as f:
        assert M.summary_crc_problem(f, size) == "summary CRC mismatch"
