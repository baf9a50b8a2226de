"""The bad-output corpus: a command never writes onto its input, over an existing file (without
--force), onto a device, through a symlink, or into a place it cannot write; and never exports a
run whose summary is damaged. Each case: one ``error:`` line naming the path, exit 2, no
traceback, every pre-existing file unchanged (checked by the shared runner).
"""

import os
import struct

import pytest
from corpus import both_ways, run_bad_input_case

from artmouth.errors import InputFileError
from artmouth.io import open_run

PROTOCOL = ("version: 1\ninstrument: {model: recorder, acoustic: false}\n"
            "trajectory:\n  - {type: hold, pressure_pa: 100, duration_s: 0.2}\n")
RUN = {"r.mcap": "@run"}
PROTO = {"p.yaml": PROTOCOL}
EXISTING = {"r.mcap": "@run", "old.csv": "t_s\n0\n", "old.mcap": "@run", "old.json": "{}\n",
            "old.png": b"\x89PNG not really"}


def _export(out, *extra):
    return ["export", "{dir}/r.mcap", "--to", "csv", "-o", out, *extra]


CASES = [
    # id, args, files, substrings of the one error line
    # -- the output is an input of the same command (resolved paths / same inode, --force or not)
    ("export onto its input", _export("{dir}/r.mcap"), RUN, ["{dir}/r.mcap", "input"]),
    ("export onto its input, other spelling", _export("{dir}/./sub/../r.mcap", "--force"),
     {**RUN, "sub/keep": "x"}, ["r.mcap", "input"]),
    ("analyze --json onto its input", ["analyze", "{dir}/r.mcap", "--json", "{dir}/r.mcap"], RUN,
     ["{dir}/r.mcap", "input"]),
    ("recover onto its input", ["recover", "{dir}/r.mcap", "{dir}/r.mcap"], RUN, ["{dir}/r.mcap", "input"]),
    ("recover a .partial onto itself", ["recover", "{dir}/r.mcap.partial", "{dir}/r.mcap.partial", "--force"],
     {"r.mcap.partial": "@truncated"}, ["{dir}/r.mcap.partial", "input"]),
    ("protocol run -o onto the protocol file", ["protocol", "run", "{dir}/p.yaml", "-o", "{dir}/p.yaml"], PROTO,
     ["{dir}/p.yaml", "input"]),
    ("protocol run --json-summary onto the protocol file",
     ["protocol", "run", "{dir}/p.yaml", "-o", "{dir}/o.mcap", "--json-summary", "{dir}/p.yaml"], PROTO,
     ["{dir}/p.yaml", "input"]),
    # -- an existing output is not replaced without --force
    ("export over an existing file", _export("{dir}/old.csv"), EXISTING, ["{dir}/old.csv", "exists", "--force"]),
    ("recover over an existing file", ["recover", "{dir}/r.mcap", "{dir}/old.mcap"], EXISTING,
     ["{dir}/old.mcap", "exists"]),
    ("analyze --json over an existing file", ["analyze", "{dir}/r.mcap", "--json", "{dir}/old.json"], EXISTING,
     ["{dir}/old.json", "exists"]),
    ("protocol run over an existing run", ["protocol", "run", "{dir}/p.yaml", "-o", "{dir}/old.mcap"],
     {**PROTO, **EXISTING}, ["{dir}/old.mcap", "exists"]),
    ("protocol run --json-summary over an existing file",
     ["protocol", "run", "{dir}/p.yaml", "-o", "{dir}/o.mcap", "--json-summary", "{dir}/old.json"],
     {**PROTO, **EXISTING}, ["{dir}/old.json", "exists"]),
    ("report transition over an existing figure", ["report", "transition", "{dir}/r.mcap", "-o", "{dir}/old.png"],
     EXISTING, ["{dir}/old.png", "exists"]),
    ("design bode over an existing figure", ["design", "bode", "-o", "{dir}/old.png"], EXISTING,
     ["{dir}/old.png", "exists"]),
    ("reproduce into a directory that holds files", ["reproduce", "-o", "{dir}"], EXISTING,
     ["{dir}", "not empty", "--force"]),
    # -- another writer holds the output (or a crashed one left its .partial)
    ("export while another writes the same file", _export("{dir}/new.csv"), {**RUN, "new.csv.partial": "busy"},
     ["{dir}/new.csv.partial", "another command"]),
    ("protocol run while another run writes the same file", ["protocol", "run", "{dir}/p.yaml", "-o", "{dir}/o.mcap"],
     {**PROTO, "o.mcap.partial": "@truncated"}, ["{dir}/o.mcap.partial", "another run", "artmouth recover"]),
    # -- full disk, devices
    ("export to /dev/full", _export("/dev/full"), RUN, ["/dev/full", "not a regular file"]),
    ("export to /dev/full with --force", _export("/dev/full", "--force"), RUN, ["/dev/full", "not a regular file"]),
    ("export to /dev/null", _export("/dev/null"), RUN, ["/dev/null", "not a regular file"]),
    ("recover to /dev/full", ["recover", "{dir}/r.mcap", "/dev/full"], RUN, ["/dev/full"]),
    ("analyze --json to /dev/full", ["analyze", "{dir}/r.mcap", "--json", "/dev/full"], RUN, ["/dev/full"]),
    ("protocol run to /dev/full", ["protocol", "run", "{dir}/p.yaml", "-o", "/dev/full", "--force"], PROTO,
     ["/dev/full"]),
    ("export to a directory", _export("{dir}/sub"), {**RUN, "sub/keep": "x"}, ["{dir}/sub", "directory"]),
    ("recover to a directory", ["recover", "{dir}/r.mcap", "{dir}/sub", "--force"], {**RUN, "sub/keep": "x"},
     ["{dir}/sub", "directory"]),
    ("protocol run to a directory", ["protocol", "run", "{dir}/p.yaml", "-o", "{dir}/sub"],
     {**PROTO, "sub/keep": "x"}, ["{dir}/sub", "directory"]),
    # -- a missing parent directory
    ("export into a missing directory", _export("{dir}/no/x.csv"), RUN, ["{dir}/no", "does not exist"]),
    ("export into /proc", _export("/proc/artmouth/x.csv"), RUN, ["/proc/artmouth"]),
    ("export onto a /proc file", _export("/proc/version", "--force"), RUN, ["/proc/version"]),
    ("recover into /proc", ["recover", "{dir}/r.mcap", "/proc/artmouth/x.mcap"], RUN, ["/proc/artmouth"]),
    ("analyze --figures into /proc", ["analyze", "{dir}/r.mcap", "--figures", "/proc/artmouth"], RUN,
     ["/proc/artmouth"]),
]


@pytest.mark.parametrize("name,args,files,needles,how", both_ways(CASES, [c[0] for c in CASES]))
def test_bad_output(tmp_path, good_run, name, args, files, needles, how):
    run_bad_input_case(tmp_path, good_run, args, files, 2, needles, how=how)


@pytest.mark.subprocess
def test_export_onto_a_hard_link_of_its_input(tmp_path, good_run):
    (tmp_path / "r.mcap").write_bytes(good_run)
    os.link(tmp_path / "r.mcap", tmp_path / "h.csv")
    run_bad_input_case(tmp_path, good_run, _export("{dir}/h.csv", "--force"), {}, 2, ["{dir}/h.csv", "input"])


@pytest.mark.subprocess
def test_export_onto_a_symlink_to_its_input(tmp_path, good_run):
    (tmp_path / "r.mcap").write_bytes(good_run)
    (tmp_path / "l.csv").symlink_to(tmp_path / "r.mcap")
    run_bad_input_case(tmp_path, good_run, _export("{dir}/l.csv", "--force"), {}, 2, ["{dir}/l.csv", "input"])


@pytest.mark.subprocess
def test_export_through_a_symlink_is_refused_without_force(tmp_path, good_run):
    (tmp_path / "r.mcap").write_bytes(good_run)
    (tmp_path / "target.csv").write_text("keep me\n")
    (tmp_path / "l.csv").symlink_to(tmp_path / "target.csv")
    run_bad_input_case(tmp_path, good_run, _export("{dir}/l.csv"), {}, 2, ["{dir}/l.csv", "symbolic link"])
    assert (tmp_path / "l.csv").is_symlink()


def _damaged(tmp_path, good_run: bytes) -> bytes:
    """The run with one flipped byte in its chunk index: it still parses, so only the checks catch it."""
    start = struct.unpack_from("<Q", good_run, len(good_run) - 8 - 29 + 9)[0]
    probe = tmp_path / "probe.mcap"
    for offset in range(start, len(good_run) - 8):
        bad = bytearray(good_run)
        bad[offset] ^= 0xFF
        probe.write_bytes(bytes(bad))
        try:
            if open_run(probe).integrity:
                probe.unlink()
                return bytes(bad)
        except InputFileError:
            pass
    raise AssertionError("no parseable damage")


@pytest.mark.subprocess
def test_export_of_a_corrupted_summary(tmp_path, good_run):
    files = {"bad.mcap": _damaged(tmp_path, good_run)}
    run_bad_input_case(tmp_path, good_run, ["export", "{dir}/bad.mcap", "--to", "csv", "-o", "{dir}/x.csv"], files,
                       2, ["{dir}/bad.mcap", "damaged summary", "artmouth recover"])
    assert not (tmp_path / "x.csv").exists()


# A full disk at any stage: the child's writes fail with ENOSPC past AM_FULL_AFTER bytes (MCAP
# writers) or at the end of a CSV (a hook loaded through PYTHONPATH, inherited by the corpus runner).
FULL_DISK_HOOK = """\
import errno, importlib, os
if os.environ.get("AM_FULL_AFTER"):
    limit = int(os.environ["AM_FULL_AFTER"])

    def _full():
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    from artmouth.io import _mcapw
    _real_write = _mcapw.McapFileWriter._write

    def _write(self, data):
        if self._pos + len(data) > limit:
            _full()
        _real_write(self, data)

    _mcapw.McapFileWriter._write = _write
    ex = importlib.import_module("artmouth.io.export")
    _real_csv = ex._csv

    def _csv(path, windows, names):
        _real_csv(path, windows, names)
        _full()

    ex._csv = _csv
"""

FULL_CASES = [
    ("protocol run, disk full at start", 500, ["protocol", "run", "{dir}/p.yaml", "-o", "{dir}/o.mcap"], PROTO,
     ["{dir}/o.mcap", "No space left on device"]),
    ("protocol run, disk full mid-run", 300_000, ["protocol", "run", "{dir}/p.yaml", "-o", "{dir}/o.mcap", "--quiet"],
     {"p.yaml": PROTOCOL.replace("duration_s: 0.2", "duration_s: 5")},
     ["{dir}/o.mcap", "No space left on device", "o.mcap.partial"]),
    ("recover, disk full", 1000, ["recover", "{dir}/r.mcap", "{dir}/o.mcap"], RUN,
     ["{dir}/o.mcap", "No space left on device"]),
    ("export, disk full", 0, _export("{dir}/o.mcap"), RUN, ["{dir}/o.mcap", "No space left on device"]),
]


@pytest.mark.subprocess
@pytest.mark.parametrize("name,limit,args,files,needles", FULL_CASES, ids=[c[0] for c in FULL_CASES])
def test_full_disk_at_any_stage(tmp_path, good_run, monkeypatch, name, limit, args, files, needles):
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(FULL_DISK_HOOK)
    monkeypatch.setenv("PYTHONPATH", str(hook))
    monkeypatch.setenv("AM_FULL_AFTER", str(limit))
    run_bad_input_case(tmp_path, good_run, args, files, 2, needles)
    assert not (tmp_path / "o.mcap").exists()  # never a file under the final name
    partials = list(tmp_path.glob("*.partial"))
    assert partials == ([tmp_path / "o.mcap.partial"] if "mid-run" in name else [])
