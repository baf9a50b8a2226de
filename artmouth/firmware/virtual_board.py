"""A virtual board: the firmware's board-mode engine on its own period clock, on a pseudo-terminal.

A separate process runs ``firmware/src/app.c`` (board mode, from the host library through ctypes)
against the simulated plant (:mod:`artmouth.kernels.pil_plant`: ``sense`` gives the ADC reading of
a period, ``actuate`` steps the plant on the DAC command), and exposes the firmware's UART as a
pseudo-terminal (``os.openpty``): a :class:`~artmouth.firmware.serial_rig.SerialRig` opens the
slave device with pyserial like a board's USB serial port.

The periods follow the board's own clock, not the host's frames: ``speed`` x 25 000 periods per
wall-clock second (``speed`` 1 = real time), counted from the start. When the host is late the
target ring runs dry (underrun) exactly as on a board. When this process cannot keep up with its
clock (a loaded machine), it runs the periods due as fast as it can and counts the lag
(``max_lag_periods``); a lag beyond 1 000 periods (40 ms: the process was not scheduled) pauses its
clock instead of bursting through the backlog (``clock_pauses``, ``clock_paused_s``): the board is
then slower than nominal, never paced by the host.

Between batches of at most 64 periods (a board's main loop) it hands received bytes to the engine,
sends a full telemetry block and reports a lost link. Faults for tests (``--fault``):
``corrupt-rx:N`` / ``drop-rx:N`` corrupt or drop the N-th host frame (0-based),
``corrupt-telemetry:N`` corrupts the N-th TELEMETRY frame the board sends, ``corrupt-tx:N`` / ``drop-tx:N``
corrupt or lose the N-th frame of any type the board sends, ``settings-bit`` flips one bit of a
SETTINGS payload with its CRC-16 recomputed (only the settings hash can tell). The status file lists the type
of every host frame received and of every frame sent (``rx_types``, ``tx_types``), for a sweep that chooses
its frames by phase.

``artmouth firmware virtual-board --link /tmp/board [--protocol FILE] [--speed 1]`` (:func:`serve`)
prints ``ready <device>`` once the pseudo-terminal and the plant are ready (and ``running`` when a
stream starts); SIGTERM ends it and
writes ``--status FILE`` (JSON: periods run, rate, the plant's valve state, the stream counters).
"""

from __future__ import annotations

import json
import os
import select
import signal
import time
import tty

import numpy as np

BATCH = 64  #: periods between two passes of the "main loop"
MAX_LAG = 1000  #: periods (40 ms) the board catches up at most; beyond, its clock pauses (the process was starved)


def _frame_type(frame: bytes) -> int:
    """The type byte of a received frame (its COBS-encoded bytes, delimiter included); -1 if it does not decode."""
    from artmouth.firmware import wire as W

    try:
        return W.cobs_decode(frame.rstrip(b"\x00"))[0]
    except (W.WireError, IndexError):
        return -1


def _flip(frame: bytes) -> bytes:
    b = bytearray(frame)
    i = len(b) // 2
    b[i] ^= 0x02 if b[i] == 0x01 else 0x01  # never a new 0x00 (the delimiter)
    return bytes(b)


class VirtualBoard:
    """The board-mode firmware engine + the simulated plant behind a pseudo-terminal."""

    def __init__(self, rig_params=None, seed: int = 0, instrument=None, speed: float = 1.0,
                 lib: str | None = None, faults: tuple[str, ...] = ()):
        from artmouth.firmware import hostlib
        from artmouth.kernels import loop as K
        from artmouth.rig.simulated import SimulatedRig

        self.app = hostlib.HostApp(lockstep=False, path=lib)
        self.plant = SimulatedRig(rig_params, seed=seed, instrument=instrument)
        self.K = K
        self.rate_hz = self.plant.control_rate_hz * float(speed)
        self.speed = float(speed)
        self.faults = {}
        for f in faults:
            kind, _, n = f.partition(":")
            if kind not in ("corrupt-rx", "drop-rx", "corrupt-telemetry", "corrupt-tx", "drop-tx",
                            "settings-bit"):
                raise ValueError(f"--fault {f!r}: corrupt-rx:N, drop-rx:N, corrupt-telemetry:N, corrupt-tx:N, "
                                 "drop-tx:N or settings-bit")
            if n and not n.isdigit():
                raise ValueError(f"--fault {f!r}: N must be a frame index, a whole number >= 0")
            self.faults[kind] = int(n) if n else -1
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)  # no echo, no line discipline: bytes as on a UART
        os.set_blocking(self.master, False)
        self.device = os.ttyname(self.slave)
        self._rx = bytearray()
        self._tx = bytearray(self.app.boot)  # the boot banner, sent when the loop starts
        self.rx_frames = self.tx_frames = 0  # host frames received, telemetry frames sent
        self.board_frames = 0  # frames of any type sent
        self.rx_types: list[int] = []
        self.tx_types: list[int] = []
        self.running = False
        self.periods = 0
        self.max_lag = 0
        self.pauses, self.paused_s = 0, 0.0  # clock pauses: this process could not run (a loaded machine)
        self.last_command_v = float("nan")
        self.t0 = time.perf_counter()
        self._out = np.empty((K.N_OUT, 1))
        self._ac = np.empty(256)
        self._warm()

    def _warm(self) -> None:
        """Compile the plant kernels on copies (nothing of the plant moves)."""
        from artmouth.kernels import pil_plant as PK

        p = self.plant
        q, x, rng = p._q.copy(), p._x.copy(), p._rng.copy()
        PK.sense(q, x, rng)
        PK.actuate(q, x, rng, -10.0, self._out, 0, p._ip, p._ist.copy(), p._irng.copy(), self._ac, 0)

    # ---------------------------------------------------------------- bytes
    def _host_frames(self, data: bytes) -> bytes:
        """Complete host frames (delimiters included) with the receive-side faults applied."""
        from artmouth.firmware import wire as W

        self._rx += data
        out = bytearray()
        while True:
            i = self._rx.find(0)
            if i < 0:
                return bytes(out)
            frame = bytes(self._rx[:i + 1])
            del self._rx[:i + 1]
            k = self.rx_frames
            self.rx_frames += 1
            self.rx_types.append(_frame_type(frame))
            if self.faults.get("drop-rx") == k:
                continue
            if self.faults.get("corrupt-rx") == k:
                frame = _flip(frame)
            elif "settings-bit" in self.faults and len(frame) > 400:
                try:
                    t, seq, payload = W.decode_frame(frame)
                except W.WireError:
                    t = None
                if t == W.SETTINGS:
                    b = bytearray(payload)
                    b[4] ^= 0x01  # the lowest bit of the first law parameter; the CRC-16 is recomputed
                    frame = W.encode_frame(t, seq, bytes(b))
            out += frame

    def _send(self, data: bytes, telemetry: bool = False) -> None:
        if not data:
            return
        if telemetry:
            if self.faults.get("corrupt-telemetry") == self.tx_frames:
                data = _flip(data[:-1]) + b"\x00"
            self.tx_frames += 1
        out = bytearray()
        for frame in data.split(b"\x00")[:-1]:
            k = self.board_frames
            self.board_frames += 1
            self.tx_types.append(_frame_type(frame))
            if self.faults.get("drop-tx") == k:
                continue
            out += (_flip(frame) if self.faults.get("corrupt-tx") == k else frame) + b"\x00"
        self._tx += bytes(out)

    def _flush(self) -> None:
        while self._tx:
            try:
                n = os.write(self.master, self._tx)
            except BlockingIOError:
                return  # the host reads slowly: the rest goes out in the next pass (a board's TX ring)
            del self._tx[:n]

    # ---------------------------------------------------------------- clock
    def _periods(self, n: int) -> None:
        from artmouth.kernels import pil_plant as PK

        p, app, out, ac = self.plant, self.app, self._out, self._ac
        q, x, rng, ip, ist, irng = p._q, p._x, p._rng, p._ip, p._ist, p._irng
        sense, actuate, period = PK.sense, PK.actuate, app.period
        cmd = self.last_command_v
        for _ in range(n):
            cmd = period(sense(q, x, rng))
            actuate(q, x, rng, cmd, out, 0, ip, ist, irng, ac, 0)
        self.last_command_v = cmd
        self.periods += n

    def step(self, max_wait_s: float = 0.002) -> None:
        """One pass of the main loop: the periods due by the clock, then bytes in and out."""
        due = int((time.perf_counter() - self.t0) * self.rate_hz) - self.periods
        if due > MAX_LAG:  # this process was not scheduled: the board's clock paused, it does not burst
            slip = (due - MAX_LAG) / self.rate_hz
            self.t0 += slip
            self.paused_s += slip
            self.pauses += 1
            due = MAX_LAG
        if due > 0:
            self.max_lag = max(self.max_lag, due)
            self._periods(min(due, BATCH))
            self._send(self.app.tick(0))
            self._send(self.app.poll(), telemetry=True)
            if not self.running and self.app.stream_info()["state"] == 2:
                self.running = True
                print("running", flush=True)  # the stream started (tests wait for it)
        wait = 0.0 if due > BATCH else min(max_wait_s, 1.0 / self.rate_hz)
        r, _, _ = select.select([self.master], [], [], wait)
        if r:
            try:
                data = os.read(self.master, 65536)
            except (BlockingIOError, OSError):
                data = b""
            if data:
                self._send(self.app.feed(self._host_frames(data)))
        self._flush()

    # ---------------------------------------------------------------- state
    def status(self) -> dict:
        K, x = self.K, self.plant._x
        wall = time.perf_counter() - self.t0 + self.paused_s  # the wall clock since the start
        return {"device": self.device, "periods": self.periods, "wall_s": wall,
                "periods_per_s": self.periods / wall if wall > 0 else 0.0, "speed": self.speed,
                "nominal_periods_per_s": self.rate_hz, "max_lag_periods": self.max_lag,
                "clock_pauses": self.pauses, "clock_paused_s": self.paused_s,
                "last_command_v": self.last_command_v, "opening": float(x[K.X_OPENING]),
                "pm_true_pa": float(x[K.X_PM]), "rx_frames": self.rx_frames, "tx_frames": self.tx_frames,
                "rx_types": list(self.rx_types), "tx_types": list(self.tx_types), "board_frames": self.board_frames,
                "stream": self.app.stream_info()}


def serve(board: VirtualBoard, link: str | None = None, status: str | None = None) -> None:
    """Run ``board`` until SIGTERM/SIGINT: a symlink at ``link`` to its device, the final state to ``status``."""
    if link:
        if os.path.lexists(link):
            os.unlink(link)
        os.symlink(board.device, link)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    print(f"ready {board.device}", flush=True)
    board.t0 = time.perf_counter()
    try:
        while not stop:
            board.step()
    finally:
        if status:
            tmp = status + ".tmp"
            with open(tmp, "w") as f:
                json.dump(board.status(), f)
            os.replace(tmp, status)
        if link and os.path.islink(link):
            os.unlink(link)
