"""Link faults between the host and the emulated firmware, for tests and demonstrations.

:class:`FaultyTransport` wraps a byte transport (:mod:`artmouth.firmware.qemu`) and, at the
host's ``at_frame``-th frame (0-based, every frame counts: HELLO, SETTINGS, ... EXCHANGE):

- ``corrupt``: flips one byte of that host frame (the firmware's CRC check fails: ERROR CRC);
- ``corrupt_reply``: flips the middle byte of the next frame the firmware sends (the host's CRC or COBS check
  fails); the frame's bytes are held back until its delimiter has arrived, so the fault lands in that frame
  however the transport splits it into reads (a loaded UART delivers it a byte or two per read);
- ``drop_reply``: loses the next frame the firmware sends after that host frame (a board frame lost: the
  host's reply timeout, or a gap in what it receives);
- ``drop``: does not send that frame (no reply comes: the host's reply timeout);
- ``stall``: the host stops for ``stall_s`` before sending it (the firmware's link watchdog, on a
  transport where its SysTick runs while it waits: UART0);
- ``reset``: resets the emulated board first (QEMU's ``system_reset`` over QMP, the reset button):
  the firmware reboots, sends its banner and forgets its settings.

Pass it as ``PilRig(wrap_transport=lambda t: FaultyTransport(t, "drop", at_frame=1000))``; for
``reset`` give the rig ``qemu_args=qmp_args(path)`` and the transport ``qmp=path``.
"""

from __future__ import annotations

import json
import socket
import time
from typing import cast

KINDS = ("corrupt", "corrupt_reply", "drop", "drop_reply", "stall", "reset")


def qmp_args(path: str) -> tuple[str, ...]:
    """QEMU arguments for a QMP control socket at ``path``."""
    return ("-qmp", f"unix:{path},server=on,wait=off")


def qmp_command(path: str, command: str, timeout_s: float = 5.0, arguments: dict | None = None) -> dict:
    """Run one QMP command (after the capabilities handshake), with its ``arguments``; returns its answer."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(timeout_s)
        s.connect(path)
        f = s.makefile("rwb")
        json.loads(f.readline())  # greeting
        for cmd, args in (("qmp_capabilities", None), (command, arguments)):
            msg: dict = {"execute": cmd} if args is None else {"execute": cmd, "arguments": args}
            f.write(json.dumps(msg).encode() + b"\r\n")
            f.flush()
            while True:
                msg = json.loads(f.readline())
                if "return" in msg or "error" in msg:
                    break
        return msg


def _flip(data: bytes, at: int) -> bytes:
    b = bytearray(data)
    at = min(max(at, 0), len(b) - 1)
    while at < len(b) and b[at] == 0:  # never touch a delimiter
        at += 1
    if at >= len(b):
        return bytes(b)
    b[at] ^= 0x02 if b[at] == 0x01 else 0x01  # never make a new 0x00
    return bytes(b)


class FaultyTransport:
    """A transport that injects one link fault (see the module's docstring)."""

    def __init__(self, transport, kind: str, at_frame: int, *, stall_s: float = 1.0, qmp: str | None = None):
        if kind not in KINDS:
            raise ValueError(f"link fault kind {kind!r}: one of {', '.join(KINDS)}")
        if kind == "reset" and not qmp:
            raise ValueError("a reset needs the QMP socket path (qmp=...)")
        self.t, self.kind, self.at_frame, self.stall_s, self.qmp = transport, kind, at_frame, stall_s, qmp
        self.frames = 0
        self.injected_at: float | None = None  #: time.monotonic() of the injection
        self._corrupt_next_read = False
        self._held = b""  # corrupt_reply: the bytes of the next board frame received so far (held back)
        self.corrupted_reply: bytes | None = None  #: corrupt_reply: the board frame corrupted (its bytes before)
        self._drop_next_frame = False  # drop_reply: discard bytes up to and including the next delimiter
        self.dropped_reply: bytes | None = None  #: drop_reply: the board frame lost (its bytes)

    def write(self, data: bytes) -> None:
        k = self.frames
        self.frames += 1
        if k == self.at_frame and self.injected_at is None:
            self.injected_at = time.monotonic()
            if self.kind == "corrupt":
                data = _flip(data, len(data) // 2)
            elif self.kind == "drop":
                return
            elif self.kind == "stall":
                time.sleep(self.stall_s)
            elif self.kind == "reset":
                qmp_command(cast(str, self.qmp), "system_reset")  # a reset has qmp (checked in __init__)
                time.sleep(0.2)  # the firmware reboots (and sends its banner) before this frame
            elif self.kind == "corrupt_reply":
                self._corrupt_next_read = True
            elif self.kind == "drop_reply":
                self._drop_next_frame = True
                self.dropped_reply = b""
        self.t.write(data)

    def read(self, timeout_s: float) -> bytes:
        data = self.t.read(timeout_s)
        if self._corrupt_next_read and data:
            data = self._corrupt_frame(data)
        if self._drop_next_frame and data:
            end = data.find(b"\x00")
            if end < 0:  # the frame goes on in the next read
                self.dropped_reply = cast(bytes, self.dropped_reply) + data
                return b""
            self.dropped_reply = cast(bytes, self.dropped_reply) + data[:end + 1]
            self._drop_next_frame = False
            data = data[end + 1:]
        return data

    def _corrupt_frame(self, data: bytes) -> bytes:
        """corrupt_reply: ``data`` with the next board frame's middle byte flipped once the whole frame is there
        (delimiters before it pass); until its delimiter comes, its bytes are held back (``b""`` returned)."""
        held = self._held + data
        start = len(held) - len(held.lstrip(b"\x00"))
        end = held.find(b"\x00", start) if start < len(held) else -1
        if end < 0:  # the frame goes on in the next read
            self._held = held
            return b""
        self._held, self._corrupt_next_read = b"", False
        frame = held[start:end]
        self.corrupted_reply = frame
        return held[:start] + _flip(frame, len(frame) // 2) + held[end:]

    def close(self) -> None:
        self.t.close()

    def __getattr__(self, name):  # the wrapped transport's process, stderr, ...
        return getattr(self.t, name)
