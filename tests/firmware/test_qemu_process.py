"""QEMU's process handling: it starts as asked, speaks, dies with one clear error, and is gone after close.

The process-group helpers are checked on ordinary Python processes (no emulator needed);
the rest runs the PIL firmware in qemu-system-arm (marker ``qemu``).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import weakref
from pathlib import Path

import pytest
from fw_helpers import skip_unless

from artmouth.errors import ArtmouthError
from artmouth.firmware import build as fwbuild
from artmouth.firmware import qemu
from artmouth.firmware import wire as W
from artmouth.firmware.pil import FirmwareLink


def _group_gone(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return True
    return False


def _python(code: str, **kw) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, **kw)
    assert p.stdout is not None and p.stdout.readline() == "ready\n"  # its handlers are in place
    return p


# ------------------------------------------------------------------ process groups, without QEMU
def test_kill_group_escalates_to_sigkill_when_sigterm_is_ignored():
    p = _python("import signal, time\nsignal.signal(signal.SIGTERM, signal.SIG_IGN)\nprint('ready', flush=True)\n"
                "time.sleep(60)", start_new_session=True)
    t0 = time.monotonic()
    qemu._kill_group(p, grace_s=0.3)
    assert p.returncode == -signal.SIGKILL
    assert 0.3 <= time.monotonic() - t0 < 5.0  # the grace period, then no more
    assert _group_gone(p.pid)


def test_kill_group_stops_a_process_that_heeds_sigterm_and_is_then_a_no_op():
    p = _python("import time\nprint('ready', flush=True)\ntime.sleep(60)", start_new_session=True)
    qemu._kill_group(p)
    assert p.returncode == -signal.SIGTERM and _group_gone(p.pid)
    qemu._kill_group(p)  # already reaped: nothing to signal, no error
    assert p.returncode == -signal.SIGTERM


def test_kill_group_signals_nothing_when_the_process_leads_no_group():
    p = _python("import time\nprint('ready', flush=True)\ntime.sleep(60)")  # in the test's own group
    try:
        qemu._kill_group(p, grace_s=0.1)  # no group with its pid: nothing signalled (never the test's own group)
        assert p.poll() is None
    finally:
        p.kill()
        p.wait()


def test_read_fd_waits_returns_data_and_raises_at_end_of_stream():
    r, w = os.pipe()
    try:
        t0 = time.monotonic()
        assert qemu._read_fd(r, 0.05) == b""  # nothing within the timeout
        assert time.monotonic() - t0 >= 0.05
        os.write(w, b"\x01frame")
        assert qemu._read_fd(r, 1.0) == b"\x01frame"
        os.close(w)
        w = -1
        with pytest.raises(EOFError, match="channel closed"):
            qemu._read_fd(r, 1.0)
    finally:
        os.close(r)
        if w >= 0:
            os.close(w)


def test_pdeathsig_asks_for_sigterm_and_never_fails(monkeypatch):
    calls = []

    class Libc:
        def prctl(self, *args):
            calls.append(args)

    monkeypatch.setattr(qemu.ctypes, "CDLL", lambda name: Libc())
    qemu._pdeathsig()
    assert calls == [(1, signal.SIGTERM)]  # PR_SET_PDEATHSIG

    def broken(name):
        raise OSError("no libc")

    monkeypatch.setattr(qemu.ctypes, "CDLL", broken)
    qemu._pdeathsig()  # in a child before exec: never raises


def test_a_child_started_with_pdeathsig_gets_sigterm_when_its_parent_dies():
    code = ("import ctypes\nv = ctypes.c_int()\nctypes.CDLL(None).prctl(2, ctypes.byref(v))\n"  # PR_GET_PDEATHSIG
            "print(v.value)")
    out = subprocess.run([sys.executable, "-c", code], preexec_fn=qemu._pdeathsig, capture_output=True, text=True,
                         check=True).stdout
    assert int(out) == signal.SIGTERM


# ------------------------------------------------------------------ QEMU
@pytest.fixture(scope="module")
def pil_sh_elf():
    skip_unless("pil-sh")
    return fwbuild.build("pil-sh")


def _banner(transport) -> W.Banner:
    link = FirmwareLink(transport, timeout_s=10.0)
    link.wait_banner()
    return link.hello()


@pytest.mark.qemu
def test_a_missing_elf_is_one_clear_error_and_starts_nothing(tmp_path, monkeypatch):
    import psutil

    monkeypatch.setattr(qemu, "_LIVE", weakref.WeakSet())
    before = {c.pid for c in psutil.Process().children(recursive=True)}
    for cls in (qemu.QemuUart, qemu.QemuSemihosting):
        with pytest.raises(ArtmouthError) as e:
            cls(tmp_path / "missing.elf")
        assert not isinstance(e.value, fwbuild.ToolMissing)
        assert str(e.value) == f"firmware ELF {tmp_path / 'missing.elf'} not found: build it with make -C firmware pil"
    assert len(qemu._LIVE) == 0
    assert not [c for c in psutil.Process().children(recursive=True)
                if c.pid not in before and "qemu" in c.name()]


@pytest.mark.qemu
def test_uart_qemu_boots_speaks_and_is_gone_after_close(pil_elf):
    with qemu.QemuUart(pil_elf, cpu=10_000, icount=True) as q:  # a core outside the allowed set
        allowed = os.sched_getaffinity(0)
        assert q.cmd[:3] == ["taskset", "-c", str(min(allowed))]
        assert q.cmd[q.cmd.index("-icount") + 1] == "shift=0"
        assert q.cmd[q.cmd.index("-kernel") + 1] == str(pil_elf) and q.cmd[-2:] == ["-serial", "stdio"]
        assert _banner(q).board == "mps2-an500"
        assert q in qemu._LIVE and q.proc.poll() is None
        assert q.read(0.02) == b""  # nothing asked, nothing said
        assert "error" not in q.stderr_text().lower()
        pid = q.proc.pid
    assert q.proc.poll() is not None and _group_gone(pid)
    assert q.proc.stdin.closed and q.proc.stdout.closed
    q.close()  # twice: a no-op


@pytest.mark.qemu
def test_interpreter_exit_hook_closes_every_live_qemu(pil_elf, monkeypatch):
    monkeypatch.setattr(qemu, "_LIVE", weakref.WeakSet())  # only this test's QEMUs
    qs = [qemu.QemuUart(pil_elf, cpu=None) for _ in range(2)]  # cpu=None: not pinned
    assert qs[0].cmd[0] == "qemu-system-arm" and set(qemu._LIVE) == set(qs)
    assert all(q.proc.poll() is None for q in qs)
    qemu._kill_all()
    for q in qs:
        assert q._closed and q.proc.poll() is not None and _group_gone(q.proc.pid)


@pytest.mark.qemu
def test_a_qemu_that_dies_at_start_is_one_error_with_its_stderr(pil_elf, tmp_path):
    plugin = str(tmp_path / "no-such-plugin.so")
    q = qemu.QemuUart(pil_elf, cpu=None, plugin=plugin)
    try:
        assert q.cmd[q.cmd.index("-plugin") + 1] == plugin
        q.proc.wait(10.0)
        with pytest.raises(ArtmouthError, match=r"^QEMU exited with code 1: .*Could not load plugin .*no-such-plugin"):
            q.write(b"\x00")
        with pytest.raises(ArtmouthError, match=r"^QEMU exited with code 1"):
            q.read(1.0)  # the end of its stdout is the same error, not an empty read forever
    finally:
        q.close()


@pytest.mark.qemu
def test_the_base_class_has_no_channel_and_a_half_built_one_closes(pil_elf):
    with pytest.raises(NotImplementedError):
        qemu._QemuBase(pil_elf)
    half = qemu.QemuUart.__new__(qemu.QemuUart)  # as __del__ meets an object whose __init__ raised
    half.close()
    half.__del__()


@pytest.mark.qemu
def test_semihosting_qemu_speaks_over_fifos_and_removes_them(pil_sh_elf):
    with qemu.QemuSemihosting(pil_sh_elf, cpu=0) as q:
        fifo_dir = Path(q._dir)
        assert sorted(p.name for p in fifo_dir.iterdir()) == ["fw.in", "fw.out"]
        assert "-semihosting-config" in q.cmd
        assert _banner(q).board == "mps2-an500-sh"
        assert q.read(0.02) == b""
        pid = q.proc.pid
    assert q.proc.poll() is not None and _group_gone(pid)
    assert not fifo_dir.exists()
    assert (q._wfd, q._rfd) == (-1, -1)


@pytest.mark.qemu
def test_semihosting_read_after_the_firmware_ended_is_one_error(pil_sh_elf):
    q = qemu.QemuSemihosting(pil_sh_elf, cpu=0)
    try:
        _banner(q)
        os.close(q._wfd)  # the firmware's input ends: it exits
        q._wfd = -1
        deadline = time.monotonic() + 10.0
        with pytest.raises(ArtmouthError, match="^QEMU exited with code"):
            while time.monotonic() < deadline:
                q.read(0.1)
    finally:
        q.close()


@pytest.mark.qemu
def test_semihosting_with_a_firmware_that_never_opens_its_fifo(pil_elf, monkeypatch):
    """The UART build never opens fw.in: a timeout naming it, QEMU killed, the FIFOs removed."""
    made, procs = [], []
    real_mkdtemp, real_popen = qemu.tempfile.mkdtemp, qemu.subprocess.Popen

    def mkdtemp(**kw):
        made.append(real_mkdtemp(**kw))
        return made[-1]

    def popen(cmd, *a, **kw):
        proc = real_popen(cmd, *a, **kw)
        if "qemu-system-arm" in cmd:  # (the toolchain checks run processes too)
            procs.append(proc)
        return proc

    monkeypatch.setattr(qemu.tempfile, "mkdtemp", mkdtemp)
    monkeypatch.setattr(qemu.subprocess, "Popen", popen)
    with pytest.raises(ArtmouthError, match="^the semihosting firmware did not open its input FIFO$"):
        qemu.QemuSemihosting(pil_elf, cpu=None, open_timeout_s=0.2)
    (proc,) = procs
    assert proc.poll() is not None and _group_gone(proc.pid)
    assert not Path(made[0]).exists()


@pytest.mark.host_cc
def test_host_app_transport_speaks_the_protocol_without_qemu(hostlib):
    with qemu.HostAppTransport() as t:
        banner = _banner(t)
        assert (banner.n_law, banner.n_safety) == (W.N_LAW, W.N_SAFETY)
        assert t.read(0.0) == b""  # what was pending is read once
