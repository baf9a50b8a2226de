"""Corrupt, truncated and missing files: one-line InputFileError naming the file."""

import pytest
from io_helpers import write_run

from artmouth.errors import InputFileError
from artmouth.io import open_run


@pytest.mark.parametrize(
    "content, match",
    [
        (b"", "not an MCAP file"),
        (b"PK\x03\x04 a zip file perhaps", "not an MCAP file"),
        (bytes([137, 77, 67, 65, 80, 48, 13, 10]) + b"\x01" * 40, "truncated or unfinished"),
    ],
)
def test_bad_files(tmp_path, content, match):
    p = tmp_path / "bad.mcap"
    p.write_bytes(content)
    with pytest.raises(InputFileError, match=match) as e:
        open_run(p)
    assert str(p) in str(e.value) and "\n" not in str(e.value)


def test_missing_file_and_directory(tmp_path):
    with pytest.raises(InputFileError, match="missing.mcap: no such file"):
        open_run(tmp_path / "missing.mcap")
    with pytest.raises(InputFileError, match="is a directory"):
        open_run(tmp_path)


def test_damaged_summary(tmp_path):
    p = tmp_path / "s.mcap"
    write_run(p, 0.2, acoustic_rate_hz=0)
    data = bytearray(p.read_bytes())
    # footer: opcode, length, summary_start (u64) ... point summary_start into garbage
    footer = len(data) - 8 - 29
    data[footer + 9 : footer + 17] = (len(data) - 20).to_bytes(8, "little")
    p.write_bytes(bytes(data))
    with pytest.raises(InputFileError, match="s.mcap: corrupt MCAP file") as e:
        open_run(p)
    assert "\n" not in str(e.value)
