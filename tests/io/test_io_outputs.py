"""Safe output files (artmouth.outputs) and the run writer's OUT.partial: contracts, no timing."""

import errno
import importlib
import os

import pytest
from fixtures.synthetic_blocks import synthetic_blocks

from artmouth.io import RunWriter, export, open_run, recover
from artmouth.outputs import (
    OutputBusyError,
    OutputExistsError,
    OutputFileError,
    OutputIsInputError,
    atomic_output,
    check_output,
)


def _run(path, seconds=0.2, **kw):
    w = RunWriter(path, {"seed": 1}, **kw)
    for b in synthetic_blocks(seconds, acoustic_rate_hz=0):
        w.write_block(b)
    return w


def test_atomic_output_renames_only_on_success(tmp_path):
    out = tmp_path / "o.txt"
    out.write_text("old\n")
    with pytest.raises(RuntimeError):
        with atomic_output(out, force=True) as tmp:
            tmp.write_text("half")
            raise RuntimeError("crash while writing")
    assert out.read_text() == "old\n" and not list(tmp_path.glob("*.partial"))
    with atomic_output(out, force=True) as tmp:
        assert tmp.parent == out.parent and tmp.name == "o.txt.partial"
        tmp.write_text("new\n")
    assert out.read_text() == "new\n" and not list(tmp_path.glob("*.partial"))


def test_two_writers_of_one_path_cannot_both_succeed(tmp_path):
    out = tmp_path / "o.txt"
    with atomic_output(out) as tmp:
        tmp.write_text("first\n")
        with pytest.raises(OutputBusyError, match="another command is writing"):
            with atomic_output(out):
                pass
    assert out.read_text() == "first\n"
    with pytest.raises(OutputExistsError):  # and the late one does not replace it afterwards either
        with atomic_output(out):
            pass


def test_a_file_that_appears_while_writing_is_not_replaced(tmp_path):
    out = tmp_path / "o.txt"
    with pytest.raises(OutputExistsError, match="appeared while writing"):
        with atomic_output(out) as tmp:
            tmp.write_text("mine\n")
            out.write_text("theirs\n")
    assert out.read_text() == "theirs\n"


def test_full_disk_is_one_error_naming_the_output(tmp_path):
    out = tmp_path / "o.csv"
    with pytest.raises(OutputFileError) as e:
        with atomic_output(out) as tmp:
            tmp.write_text("t_s\n")
            fd = os.open("/dev/full", os.O_WRONLY)  # a real ENOSPC, as a full disk gives
            try:
                os.write(fd, b"0.0\n")
            finally:
                os.close(fd)
    assert str(e.value) == f"cannot write -o {str(out)!r}: No space left on device"
    assert not out.exists() and not list(tmp_path.glob("*.partial"))


def test_export_on_a_full_disk(tmp_path, monkeypatch):
    src = tmp_path / "r.mcap"
    _run(src).finish()
    ex = importlib.import_module("artmouth.io.export")  # the module (artmouth.io.export is also the function)

    def full(path, windows, names):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(ex, "_csv", full)
    with pytest.raises(OutputFileError, match="x.csv.*No space left on device"):
        export(src, "csv", out=tmp_path / "x.csv")
    assert not (tmp_path / "x.csv").exists() and not list(tmp_path.glob("*.partial"))


def test_inputs_devices_directories_and_symlinks(tmp_path):
    src = tmp_path / "in.mcap"
    src.write_bytes(b"x")
    os.link(src, tmp_path / "hard")
    for same in (src, tmp_path / "sub" / ".." / "in.mcap", tmp_path / "hard"):
        (tmp_path / "sub").mkdir(exist_ok=True)
        with pytest.raises(OutputIsInputError):
            check_output(same, inputs=(src,), force=True)
    for dev in ("/dev/null", "/dev/full"):
        with pytest.raises(OutputFileError, match="not a regular file"):
            check_output(dev, force=True)
    with pytest.raises(OutputFileError, match="is a directory"):
        check_output(tmp_path, force=True)
    with pytest.raises(OutputFileError, match="does not exist"):
        check_output(tmp_path / "no" / "x")
    target = tmp_path / "target.txt"
    target.write_text("keep\n")
    link = tmp_path / "link.txt"
    link.symlink_to(target)
    with pytest.raises(OutputExistsError, match="symbolic link"):
        check_output(link)
    with atomic_output(link, force=True) as tmp:  # --force replaces the link, never its target
        tmp.write_text("new\n")
    assert not link.is_symlink() and link.read_text() == "new\n" and target.read_text() == "keep\n"


def test_run_writer_writes_partial_then_renames(tmp_path):
    out = tmp_path / "run.mcap"
    w = _run(out)
    assert w.partial_path == tmp_path / "run.mcap.partial" and w.partial_path.exists() and not out.exists()
    end = w.finish()
    assert end["path"] == str(out) and out.exists() and not w.partial_path.exists()
    assert open_run(out).status == "complete"


def test_run_writer_refuses_existing_output_and_a_second_writer(tmp_path):
    out = tmp_path / "run.mcap"
    _run(out).finish()
    before = out.read_bytes()
    with pytest.raises(OutputExistsError, match="--force"):
        RunWriter(out, {})
    w = _run(out, force=True)
    with pytest.raises(OutputBusyError, match=r"another run is writing it.*artmouth recover .*run.mcap.partial"):
        RunWriter(out, {}, force=True)
    assert out.read_bytes() == before  # replaced only when the new run is finished
    w.finish()
    assert out.read_bytes() != before and open_run(out).status == "complete"


def test_run_finished_while_another_file_appeared_stays_in_partial(tmp_path):
    out = tmp_path / "run.mcap"
    w = _run(out)
    out.write_text("someone else\n")
    with pytest.raises(OutputFileError, match=r"appeared while writing.*run.mcap.partial"):
        w.finish()
    assert out.read_text() == "someone else\n"
    assert open_run(w.partial_path).status == "complete"  # the finished run is kept, under its .partial name


def test_recover_a_partial_onto_its_final_name(tmp_path):
    out = tmp_path / "run.mcap"
    w = _run(out, seconds=1.0)
    w.flush(wait=True)
    data = w.partial_path.read_bytes()  # what a SIGKILL would leave
    w.finish()
    out.unlink()
    w.partial_path.write_bytes(data)
    res = recover(w.partial_path, out)  # the command the writer's message suggests
    assert res["status"] == "crashed" and open_run(out).control_arrays()["t_s"].size == 25_000
    assert w.partial_path.read_bytes() == data
    with pytest.raises(OutputExistsError):
        recover(w.partial_path, out)
    recover(w.partial_path, out, force=True)
