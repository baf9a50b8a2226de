"""A QEMU mps2-an500 (Cortex-M7) process running the PIL firmware, and its byte transports.

- :class:`QemuUart`: UART0 on QEMU's stdio (``-display none -monitor none -serial stdio``); the
  transport a real board's USB-serial link is closest to;
- :class:`QemuSemihosting`: Arm semihosting file I/O on two host FIFOs (about 15x faster);
- :class:`HostAppTransport`: the same protocol engine in-process (host library), no QEMU.

QEMU runs in its own process group, pinned with ``taskset`` when asked, gets SIGTERM when the
host process dies (parent-death signal) and is killed on :meth:`close`, at interpreter exit and
when garbage collected: an orphaned QEMU cannot hold a pipe open and hang the next run.
"""

from __future__ import annotations

import atexit
import ctypes
import os
import select
import shutil
import signal
import subprocess
import tempfile
import time
import weakref
from pathlib import Path
from typing import IO, cast

from artmouth.errors import ArtmouthError
from artmouth.firmware import build as _build

MACHINE = "mps2-an500"
_LIVE: weakref.WeakSet[_QemuBase] = weakref.WeakSet()


def _pdeathsig() -> None:  # in the child, before exec
    try:
        ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except Exception:
        pass


def _kill_group(proc: subprocess.Popen, grace_s: float = 2.0) -> None:
    if proc.poll() is not None:
        return
    try:
        os.killpg(proc.pid, signal.SIGTERM)
    except ProcessLookupError:
        return
    try:
        proc.wait(grace_s)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.wait(5.0)


@atexit.register
def _kill_all() -> None:
    for q in list(_LIVE):
        q.close()


class _QemuBase:
    """Common process handling; subclasses set up the byte channel."""

    def __init__(self, elf: Path, *, cpu: int | None = 0, icount: bool = False, plugin: str | None = None,
                 extra_args: tuple[str, ...] = (), cwd: str | None = None):
        missing = _build.missing_tools("qemu")
        if missing:
            raise _build.ToolMissing(f"PIL in QEMU needs {', '.join(missing)}, not found: {_build.INSTALL_HINT}")
        self.elf = Path(elf)
        if not self.elf.is_file():
            raise ArtmouthError(f"firmware ELF {self.elf} not found: build it with make -C firmware pil")
        cmd = []
        if cpu is not None and shutil.which("taskset"):
            allowed = os.sched_getaffinity(0)
            if cpu not in allowed:  # e.g. a container whose cpuset does not include core 0
                cpu = min(allowed)
            cmd += ["taskset", "-c", str(cpu)]
        cmd += ["qemu-system-arm", "-M", MACHINE, "-display", "none", "-monitor", "none", "-kernel", str(self.elf)]
        if icount:
            cmd += ["-icount", "shift=0"]
        if plugin:
            cmd += ["-plugin", plugin]
        cmd += list(self._channel_args()) + list(extra_args)
        self.cmd = cmd
        self._stderr = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._stderr,
                                     start_new_session=True, preexec_fn=_pdeathsig, cwd=cwd)
        _LIVE.add(self)
        self._closed = False

    def _channel_args(self) -> tuple[str, ...]:
        raise NotImplementedError

    def stderr_text(self) -> str:
        self._stderr.seek(0)
        return self._stderr.read().decode(errors="replace")[-2000:]

    def _check_alive(self) -> None:
        if self.proc.poll() is not None:
            raise ArtmouthError(f"QEMU exited with code {self.proc.returncode}: {self.stderr_text()}")

    def _close_channel(self) -> None:
        pass

    def close(self) -> None:
        if getattr(self, "_closed", True):
            return
        self._closed = True
        self._close_channel()
        _kill_group(self.proc)
        # both are pipes (stdin=PIPE, stdout=PIPE in __init__), never None
        for f in (cast(IO[bytes], self.proc.stdin), cast(IO[bytes], self.proc.stdout)):
            try:
                f.close()
            except OSError:
                pass
        self._stderr.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:
            pass


def _read_fd(fd: int, timeout_s: float) -> bytes:
    r, _, _ = select.select([fd], [], [], timeout_s)
    if not r:
        return b""
    data = os.read(fd, 65536)
    if not data:
        raise EOFError("the firmware's channel closed")
    return data


class QemuUart(_QemuBase):
    """UART0 on QEMU's stdio pipes."""

    def _channel_args(self):
        return ("-serial", "stdio")

    def write(self, data: bytes) -> None:
        self._check_alive()
        fd = cast(IO[bytes], self.proc.stdin).fileno()  # a pipe: stdin=PIPE
        view = memoryview(data)
        while view:
            n = os.write(fd, view)
            view = view[n:]

    def read(self, timeout_s: float) -> bytes:
        try:
            return _read_fd(cast(IO[bytes], self.proc.stdout).fileno(), timeout_s)  # a pipe: stdout=PIPE
        except EOFError:
            self._check_alive()
            raise


class QemuSemihosting(_QemuBase):
    """Arm semihosting file I/O on two FIFOs (``fw.in``, ``fw.out`` in a private directory)."""

    def __init__(self, elf: Path, *, open_timeout_s: float = 10.0, **kw):
        self._dir = tempfile.mkdtemp(prefix="artmouth-sh-")
        self._in = os.path.join(self._dir, "fw.in")
        self._out = os.path.join(self._dir, "fw.out")
        os.mkfifo(self._in)
        os.mkfifo(self._out)
        self._wfd = self._rfd = -1
        super().__init__(elf, cwd=self._dir, **kw)
        deadline = time.monotonic() + open_timeout_s
        while True:  # the firmware opens fw.in first: a non-blocking open for writing fails until then
            try:
                self._wfd = os.open(self._in, os.O_WRONLY | os.O_NONBLOCK)
                break
            except OSError as err:
                self._check_alive()
                if time.monotonic() > deadline:
                    self.close()
                    raise ArtmouthError("the semihosting firmware did not open its input FIFO") from err
                time.sleep(0.002)
        os.set_blocking(self._wfd, True)
        self._rfd = os.open(self._out, os.O_RDONLY | os.O_NONBLOCK)

    def _channel_args(self):
        return ("-semihosting-config", "enable=on,target=native", "-serial", "null")

    def write(self, data: bytes) -> None:
        view = memoryview(data)
        while view:
            n = os.write(self._wfd, view)
            view = view[n:]

    def read(self, timeout_s: float) -> bytes:
        r, _, _ = select.select([self._rfd], [], [], timeout_s)
        if not r:
            return b""
        try:
            data = os.read(self._rfd, 65536)
        except BlockingIOError:
            return b""
        if not data:  # no writer yet (before the firmware opened fw.out), or it closed
            self._check_alive()
            time.sleep(0.0005)
        return data

    def _close_channel(self) -> None:
        # close our write end first: the firmware's blocked SYS_READ returns EOF and it exits;
        # a blocked read would hold QEMU's global lock and delay SIGTERM
        for fd in (self._wfd, self._rfd):
            if fd >= 0:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self._wfd = self._rfd = -1
        try:
            self.proc.wait(1.0)
        except subprocess.TimeoutExpired:
            pass
        shutil.rmtree(self._dir, ignore_errors=True)


class HostAppTransport:
    """The firmware's protocol engine from the host library, in-process (no emulator)."""

    def __init__(self):
        from artmouth.firmware.hostlib import HostApp

        self._app = HostApp(lockstep=True)
        self._pending = bytearray(self._app.boot)

    def write(self, data: bytes) -> None:
        self._pending += self._app.feed(data)

    def tick(self, periods: int) -> None:
        self._pending += self._app.tick(periods)

    def read(self, timeout_s: float) -> bytes:
        out = bytes(self._pending)
        self._pending.clear()
        return out

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
