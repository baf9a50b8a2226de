"""A board running the firmware as a :class:`~artmouth.rig.interface.Rig`: ``--target serial:PORT``.

The board runs the control periods on its own 25 kHz timer with its own ADC and DAC; the host
streams the trajectory ahead into the firmware's ring of target entries and logs the telemetry
that comes back (:mod:`artmouth.firmware.stream`, ``docs/wire-protocol.md`` "Board streaming").
One entry and one telemetry sample cover ``decimation`` board periods (default 10: 2.5 kHz, what
a 921 600 baud link carries with margin), so this rig's ``control_rate_hz`` - the rate of the
blocks it exchanges and of the recorded signals - is the board's rate / decimation.

What the board measures is recorded: the target it used, Pm measured, the DAC command, K-hat,
ki. What it cannot measure - the true pressure, the valve current, opening and flow - is NaN in
the same MCAP schema. The valve counts as closed at the end only when the firmware confirms its
fail-safe state (the fail-safe DAC code with a latched close or trip); the opening is not measured.

Connecting checks everything before a run can start: the port exists and is a serial device, an
artmouth firmware answers HELLO, its protocol version and parameter counts are this host's, its
build id is the sources' (a board flashed from other sources is refused), then a STOP puts it in
the fail-safe state whatever it was doing. Link faults raise :class:`~artmouth.firmware.linked.LinkLost`
(exit code 3) after which the run ends aborted with the file finished; the board's own watchdog
(``link_timeout_s``) commands the fail-safe state when the host goes silent.
"""

from __future__ import annotations

import os
import select
import time
from typing import cast

import numpy as np

from artmouth.errors import ArtmouthError, ParameterError
from artmouth.firmware import build as fwbuild
from artmouth.firmware import wire as W
from artmouth.firmware.linked import FirmwareMismatch, LinkedRig, LinkLost, safety_params
from artmouth.firmware.pil import FirmwareError
from artmouth.firmware.stream import ENTRIES_PER_FRAME, StreamError, StreamLink, TargetStream
from artmouth.plant.flow_cap import unmeasured_supply_ceiling_v
from artmouth.plant.parameters import RigParameters
from artmouth.rig.simulated import SimulatedRig
from artmouth.signals import CONTROL_SIGNALS, SignalBlock

#: signals the board does not measure: NaN in the record
NOT_MEASURED = ("pm_true_pa", "current_ma", "opening", "flow_m3s")
BAUD = 921_600  #: the Nucleo's USART3 (ST-LINK virtual COM port), 8N1: 10 bits per byte


class NotABoard(ArtmouthError):
    """The port exists but no artmouth firmware answers on it."""


class SerialTransport:
    """A serial port (pyserial: opened raw, exclusive) read with select on its descriptor."""

    def __init__(self, port: str, baud: int = BAUD):
        import serial

        if not os.path.exists(port):
            raise ParameterError("--target", f"serial:{port}", "an existing serial port (no such device)")
        try:
            self.s = serial.Serial(port, baudrate=baud, timeout=0, write_timeout=2.0, exclusive=True)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise ArtmouthError(f"--target serial:{port}: cannot open it as a serial port: {exc}") from None
        self.fd = self.s.fileno()
        self.port = port

    def write(self, data: bytes) -> None:
        import serial

        try:
            self.s.write(data)
        except (serial.SerialException, OSError) as exc:
            raise EOFError(f"writing to {self.port}: {exc}") from None

    def read(self, timeout_s: float) -> bytes:
        r, _, _ = select.select([self.fd], [], [], max(timeout_s, 0.0))
        if not r:
            return b""
        try:
            data = os.read(self.fd, 65536)
        except BlockingIOError:
            return b""
        except OSError as exc:  # EIO: the other end (a USB device, a virtual board) went away
            raise EOFError(f"reading {self.port}: {exc}") from None
        if not data:
            raise EOFError(f"{self.port}: end of file (the device went away)")
        return data

    def reset_input(self) -> None:
        self.s.reset_input_buffer()

    def close(self) -> None:
        try:
            self.s.close()
        except Exception:  # noqa: BLE001
            pass


class SerialRig(LinkedRig):
    """An artmouth board on a serial port.

    >>> rig = SerialRig("/dev/ttyACM0", RigParameters())
    >>> rig.connect()                       # HELLO, versions, build id, STOP: fail-safe
    >>> rig.configure(resolve_settings(controller_preset("adaptive"), RigParameters()))
    >>> rig.warm_up()   # SETTINGS + hash, STREAM
    >>> block = rig.run_block(np.full(250, 500.0))   # 250 entries of 10 board periods

    decimation: board periods per target entry and per telemetry sample; lead_s: targets kept in the ring
    ahead of the board (the host's slack; the record lags the targets by this much, so the engine's
    per-segment statistics shift by up to lead_s + one block at a segment boundary); prefill: entries in
    the ring before the board starts (default: the lead); link_timeout_s: the firmware's watchdog and
    its underrun limit; reply_timeout_s: how long the host waits for a reply, and the silence from the
    board that counts as a lost link (a targets frame without an ack is resent after half the lead).
    """

    kind = "serial"
    FAULT_LOG = "board fault: {name} at board period {index} (value {value:.6g})"
    link: StreamLink | None  # a board's link streams

    def __init__(self, port: str, params: RigParameters | None = None, seed: int = 0, *, decimation: int = 10,
                 prefill: int | None = None, link_timeout_s: float = 0.25, reply_timeout_s: float = 2.0,
                 connect_timeout_s: float = 2.0, baud: int = BAUD, check_build_id: bool = True, lead_s: float = 0.1):
        if not 1 <= int(decimation) <= 1000:
            raise ParameterError("decimation", decimation, "1 .. 1000 board periods per sample")
        self.port = port
        # the host side packs the settings (no faults: the plant is real); its plant never runs
        super().__init__(SimulatedRig(params, seed=seed), seed, link_timeout_s=link_timeout_s,
                         reply_timeout_s=reply_timeout_s)
        self.decimation = int(decimation)
        self.prefill = prefill
        self.lead_s = float(lead_s)
        self.connect_timeout_s = float(connect_timeout_s)
        self.baud = baud
        self.check_build_id = check_build_id
        self.transport: SerialTransport | None = None
        self.stream: TargetStream | None = None
        self.stream_ack: dict | None = None
        self._last = None  # the last telemetry sample
        self._underrun_samples = 0
        self._ceiling: float | None = None
        self._partial = np.empty(0, dtype=W.TELEMETRY_SAMPLE)
        self._hello_retries = 0
        self._safe_cmd = float(self.params.fail_safe_command_v)

    # ------------------------------------------------------------ the link
    def connect(self) -> W.Banner:
        """Open the port, shake hands (protocol version, parameter counts, build id), STOP: fail-safe."""
        if self.link is not None:
            return cast(W.Banner, self.banner)  # set with the link (a failed connect drops the link)
        self.transport = SerialTransport(self.port, self.baud)
        try:
            self.transport.reset_input()
            self.link = StreamLink(self.transport, timeout_s=self.reply_timeout_s)
            self.banner = self._hello()
            b = self.banner
            if self.check_build_id and b.build_id != fwbuild.build_id():
                raise FirmwareMismatch(f"--target serial:{self.port}: the board's firmware build {b.build_id} is not "
                                       f"these sources' {fwbuild.build_id()}: flash it (make -C firmware nucleo-h743)")
            status, fault = W.decode_status(self.link.request(W.STOP, b"", W.STOP_ACK))
            if status & W.ST_RUNNING:
                raise FirmwareError(f"the board still runs its controller after STOP (status 0x{status:x})")
            self._log(f"connected: {b.board} firmware {'.'.join(map(str, b.firmware_version))} build {b.build_id}, "
                      f"protocol {b.protocol_version} on {self.port}; stopped (fail-safe command)")
        except FirmwareError as exc:
            self._drop()
            raise FirmwareMismatch(f"--target serial:{self.port}: {exc}") from None
        except BaseException:
            self._drop()
            raise
        return self.banner

    def _hello(self) -> W.Banner:
        """HELLO until a BANNER answers (other bytes ignored: a board may be mid-stream)."""
        link = cast(StreamLink, self.link)  # set by connect() just before
        deadline = time.monotonic() + self.connect_timeout_s
        tries = 0
        while time.monotonic() < deadline:
            if tries:
                self._hello_retries += 1  # the one before got no banner (lost, corrupted, a board mid-stream)
            tries += 1
            seq = link.send(W.HELLO, W.encode_hello())
            t_end = min(deadline, time.monotonic() + 0.5)
            while time.monotonic() < t_end:
                link.pump(0.05)
                while link._queue:
                    ftype, rseq, payload = link._queue.pop(0)
                    if ftype == W.ERROR and W.decode_error(payload)[0] == W.E_VERSION:
                        raise FirmwareMismatch(f"--target serial:{self.port}: the board's firmware speaks protocol "
                                               f"{W.decode_error(payload)[2]}, this host {W.PROTOCOL_VERSION}: flash "
                                               f"the firmware of this version (make -C firmware nucleo-h743)")
                    if ftype == W.BANNER and rseq == seq:
                        b = W.decode_banner(payload)
                        if b.protocol_version != W.PROTOCOL_VERSION or (b.n_law, b.n_safety) != (W.N_LAW, W.N_SAFETY):
                            raise FirmwareMismatch(
                                f"--target serial:{self.port}: the board's firmware speaks protocol "
                                f"{b.protocol_version} with {b.n_law}/{b.n_safety} parameters, this host "
                                f"{W.PROTOCOL_VERSION} with {W.N_LAW}/{W.N_SAFETY}: flash the firmware of this version")
                        link.banner = b
                        return b
        raise NotABoard(f"--target serial:{self.port}: not an artmouth board (no answer to HELLO within "
                        f"{self.connect_timeout_s:g} s: another device, or the firmware is not flashed)")

    def _drop(self) -> None:
        t, self.transport = self.transport, None
        self.link = None
        if t is not None:
            t.close()

    def _send_stop(self) -> None:
        link = cast(StreamLink, self.link)  # the link is up
        link.stream = None
        link.request(W.STOP, b"", W.STOP_ACK)

    def _disconnect(self) -> None:
        self._drop()

    # ------------------------------------------------------------ Rig
    @property
    def _lead_entries(self) -> int:
        """Entries kept in the ring ahead of the board (``lead_s``): the host's slack against an underrun."""
        return max(int(round(self.lead_s * self.control_rate_hz)), 1)

    def configure(self, controller) -> None:
        """Resolved controller settings, packed for the board's rate; sent at warm-up with their hash checked."""
        with self._lock:
            if self.stream is not None and self._index > 0:
                raise ArtmouthError("new controller settings mid-run: not on a board (one configuration per run)")
            self._sim.configure(controller)
            self._armed = False

    def warm_up(self) -> None:
        """Connect, send the settings (hash echoed and checked), start the stream (the board waits for
        the prefill, at the fail-safe command)."""
        with self._lock:
            if self._dead is not None:
                raise LinkLost(f"the link to the board is gone: {self._dead}")
            self.connect()
            if self._armed:
                return
            sim = self._sim
            timeout = round(self.link_timeout_s * self.board_rate_hz) if self.link_timeout_s > 0 else 0
            link = cast(StreamLink, self.link)  # connected just above
            try:
                self.settings_hash = link.configure(sim._cp, safety_params(sim._q, link_timeout=float(timeout)))
                prefill = self.prefill or self._lead_entries  # <= the lead: the first blocks cannot wait for nothing
                ack = W.decode_stream_ack(link.request(W.STREAM, W.encode_stream(self.decimation, prefill),
                                                       W.STREAM_ACK))
            except FirmwareError as exc:
                self.stop()
                if exc.code in (W.E_SETTINGS_HASH, W.E_SETTINGS_INVALID, W.E_STREAM):
                    raise FirmwareMismatch(f"--target serial:{self.port}: {exc}") from None
                raise LinkLost(f"--target serial:{self.port}: the board stopped answering while it was set up: "
                               f"{exc}") from None
            self.stream_ack = ack
            self.stream = TargetStream(link, ack["capacity"], self.reply_timeout_s,
                                       ack_timeout_s=min(self.reply_timeout_s, 0.5 * self.lead_s))
            # the board's supply is not measured here: the cap holds at every supply the run can see
            self._ceiling = unmeasured_supply_ceiling_v(sim._q, self.params) if self.params.safety.interlocks \
                else float(self.params.dac.range_v)
            self._armed = True
            self._log(f"settings 0x{self.settings_hash:08x} accepted; stream: decimation {ack['decimation']}, "
                      f"ring {ack['capacity']} entries, prefill {ack['prefill']}")

    def run_block(self, target_pa: np.ndarray, excitation_v: np.ndarray | None = None) -> SignalBlock:
        """Stream these entries into the ring; return the telemetry that came back meanwhile (the samples of
        earlier entries: the ring keeps up to its capacity ahead). After a close it waits for all of it."""
        target = np.ascontiguousarray(target_pa, dtype=np.float64)
        n = target.shape[0]
        exc = np.zeros(n) if excitation_v is None else np.ascontiguousarray(excitation_v, dtype=np.float64)
        with self._lock:
            if self._dead is not None:  # the samples received before the link failed, then nothing
                tm, self._partial = self._partial, np.empty(0, dtype=W.TELEMETRY_SAMPLE)
                return self._block(tm)
            if not self._armed or self.stream is None:
                raise ArtmouthError("the serial rig is not ready: call warm_up() first")
            s = self.stream
            try:
                if self._close_pending:
                    self._close_now()
                s.queue(target, exc, np.full(n, self._ceiling))
                end = s.queued
                drain = self._closed
                if drain:  # flush the last telemetry block: entries beyond the record (the board is closed)
                    s.queue(np.zeros(2 * ENTRIES_PER_FRAME), np.zeros(2 * ENTRIES_PER_FRAME),
                            np.full(2 * ENTRIES_PER_FRAME, self._ceiling))
                budget = 5.0 + 2.0 * (n + s.capacity) * self.decimation / self.board_rate_hz
                lead = self._lead_entries
            except (StreamError, ArtmouthError, OSError, EOFError) as e:
                raise self._stream_lost(s, e) from None
            return self._pump_block(s, (lambda: s.sent_upto >= s.queued and s.tm_next >= end) if drain else
                                    (lambda: s.sent_upto >= end and s.tm_next >= end - lead), budget)

    def finish(self) -> SignalBlock:
        """The trajectory has been queued in full: wait until the board has run the entries still in its ring
        (the lead, ``lead_s``) and return their telemetry, before the close stops it."""
        with self._lock:
            s = self.stream
            if self._dead is not None or s is None or self._closed:
                return self._block(np.empty(0, dtype=W.TELEMETRY_SAMPLE))
            end = s.queued
            return self._pump_block(s, lambda: s.tm_next >= end,
                                    5.0 + 2.0 * s.capacity * self.decimation / self.board_rate_hz)

    def _pump_block(self, s: TargetStream, until, budget_s: float) -> SignalBlock:
        """Stream until ``until()`` (within ``budget_s``), then the telemetry received as a block; a failing
        stream is a lost link (:meth:`_stream_lost`)."""
        try:
            s.pump(until, budget_s)
            self._note_stream()
        except (StreamError, ArtmouthError, OSError, EOFError) as e:
            raise self._stream_lost(s, e) from None
        tm = s.take()
        self._scan(tm)
        return self._block(tm)

    def _stream_lost(self, s: TargetStream, e: BaseException) -> LinkLost:
        """The stream failed: the link is lost, its frames dropped from now on (no link left when stop() ran
        meanwhile), the telemetry received kept for the engine's closing block (nothing received is lost)."""
        reason = self._lose(f"{type(e).__name__}: {e} (entry {s.head})")
        if self.link is not None:
            self.link.stream = None
        self._partial = s.take()
        self._scan(self._partial)
        return LinkLost(f"link to the board lost at t = {self._index / self.control_rate_hz:.4f} s: {reason}; "
                        f"the board's watchdog commands the fail-safe state")

    def _note_stream(self) -> None:
        s = cast(TargetStream, self.stream)  # called while a block streams
        while s.errors:
            self._log("recovered: " + s.errors.pop(0))

    def _scan(self, tm: np.ndarray) -> None:
        """Faults and underruns in the telemetry; the first trip is recorded (with the firmware's state)."""
        if not tm.size:
            return
        self._last = tm[-1]
        under = int(np.count_nonzero(tm["status"] & W.ST_UNDERRUN))
        if under:
            self._underrun_samples += under
            self._log(f"ring underrun: {under} entries held the last setpoints (host late)")
        if self._fault is None:
            k = np.flatnonzero(tm["fault"])
            if k.size:
                self._record_fault(int(tm["fault"][k[0]]), (self._index + int(k[0])) * self.decimation)

    def _block(self, tm: np.ndarray) -> SignalBlock:
        n = tm.shape[0]
        nan = np.full(n, np.nan)
        sig = {"target_pa": tm["target_pa"], "pm_measured_pa": tm["measured_pa"], "command_v": tm["command_v"],
               "k_hat_kpa_per_v": tm["k_hat"], "ki_v_per_kpa_s": tm["ki"]}
        control = {k: (sig[k].astype(np.float64) if k in sig else nan.copy()) for k in CONTROL_SIGNALS}
        block = SignalBlock(self._index, self.control_rate_hz, control)
        self._index += n
        return block

    def _close_now(self) -> None:
        self._close_pending = False
        for attempt in range(3):
            try:
                cast(StreamLink, self.link).request(W.CLOSE, b"", W.CLOSE_ACK)  # called while connected
                self._closed = True
                self._log("close acknowledged: fail-safe command from the next period, latched")
                return
            except FirmwareError as e:
                self._log(f"CLOSE attempt {attempt + 1}: {e}")
            except (ArtmouthError, OSError, EOFError) as e:
                self._lose(f"no answer to CLOSE: {e}")
                return
            if self._dead is not None:
                break  # one try over a failed link
        self._lose("no answer to CLOSE")

    def _confirmed_fail_safe(self) -> tuple[bool, str]:
        """Whether the firmware confirms the fail-safe state: its last command at the fail-safe code with a
        latched close or trip; over a dead link, one HEARTBEAT is tried."""
        if self._dead is None and self._last is not None:
            st, cmd = int(self._last["status"]), float(self._last["command_v"])
            ok = cmd == np.float32(self._safe_cmd) and bool(st & (W.ST_CLOSED | W.ST_FAULT)) \
                and not st & W.ST_RUNNING
            return ok, (f"confirmed by the firmware (command {cmd:g} V, status 0x{st:x})" if ok else
                        f"the firmware reports command {cmd:g} V, status 0x{st:x}")
        if self.link is not None:
            try:
                hb = self.link.heartbeat()
                ok = bool(hb["status"] & (W.ST_CLOSED | W.ST_FAULT)) and not hb["status"] & W.ST_RUNNING
                return ok, f"the firmware answered after the link loss: status 0x{hb['status']:x}, fault {hb['fault']}"
            except (ArtmouthError, OSError, EOFError) as e:
                return False, (f"fail-safe not observed; board watchdog timeout {self.link_timeout_s:g} s (the board "
                               f"does not answer: {e}; its watchdog commands the fail-safe state after that silence)")
        return False, "not confirmed: not connected"

    def valve_state(self) -> dict:
        """The DAC command the firmware reports; the valve's current and opening are not measured on a board:
        ``closed`` is the firmware's confirmation of its fail-safe state."""
        closed, note = self._confirmed_fail_safe()
        cmd = float(self._last["command_v"]) if self._last is not None else float("nan")
        return {"command_v": cmd, "current_ma": float("nan"), "opening": float("nan"), "closed": closed,
                "closed_note": note, "opening_measured": False, "link": self.link_statistics(),
                "firmware": self.firmware_identity(), "stream": self.stream_description()}

    def flow_limit_command_v(self) -> float | None:
        return self._ceiling if self.params.safety.interlocks else None

    # ------------------------------------------------------------ description
    def _transport_identity(self) -> dict:
        return {"transport": "serial", "port": self.port, "baud": self.baud}

    def stream_description(self) -> dict:
        """Rates and the link budget: bytes per board period each way against the baud rate."""
        def wire(payload: int) -> int:  # type, seq, CRC; COBS's worst-case overhead; the delimiter
            raw = payload + W.HEADER_LEN + W.CRC_LEN
            return raw + 1 + raw // 254 + 1

        tm_frame = wire(8 + 16 * W.TELEMETRY_SAMPLE.itemsize)
        tg_frame = wire(8 + ENTRIES_PER_FRAME * W.TARGET_ENTRY.itemsize)
        ack = wire(W._TARGETS_ACK.size)
        up = (tm_frame / 16 + ack / ENTRIES_PER_FRAME) / self.decimation
        down = tg_frame / ENTRIES_PER_FRAME / self.decimation
        link = self.baud / 10.0
        return {"board_rate_hz": self.board_rate_hz, "decimation": self.decimation,
                "record_rate_hz": self.control_rate_hz, "ring_entries": (self.stream_ack or {}).get("capacity"),
                "prefill": (self.stream_ack or {}).get("prefill", self.prefill or self._lead_entries),
                "lead_s": self.lead_s,
                "board_to_host_bytes_per_period": up, "host_to_board_bytes_per_period": down,
                "link_bytes_per_s": link, "board_to_host_load": up * self.board_rate_hz / link,
                "host_to_board_load": down * self.board_rate_hz / link,
                "fits_link": max(up, down) * self.board_rate_hz / link <= 0.8, "not_measured": list(NOT_MEASURED)}

    def link_statistics(self) -> dict:
        d = self.link.stats.to_dict() if self.link is not None else {}
        s = self.stream
        if s is not None:
            d.update(resends=s.resends, resend_events=s.resend_events, lost_acks=s.lost_acks, underruns=s.underruns,
                     underrun_samples=self._underrun_samples, entries_sent=s.sent_upto,
                     telemetry_samples=s.tm_next)
        if self.link is not None:
            d["corrupt_frames"] = self.link.corrupt_frames
        d.update(samples=self._index, link_lost=self._dead, link_timeout_s=self.link_timeout_s,
                 reply_timeout_s=self.reply_timeout_s, hello_retries=self._hello_retries)
        return d

    def describe(self) -> dict:
        return {"kind": "serial", "seed": self.seed, "parameters": self.params.to_dict(),
                "firmware": self.firmware_identity(), "link": self.link_statistics(),
                "stream": self.stream_description()}


def make_serial_rig(plan, seed: int, target: str, instrument=None) -> SerialRig:
    """The board of ``--target serial:PORT``, connected and identified before anything is written."""
    port = target.split(":", 1)[1]
    if not port:
        raise ParameterError("--target", target, "serial:PORT, e.g. serial:/dev/ttyACM0")
    if plan.protocol.faults:  # refused before the port is opened: nothing starts
        f = plan.protocol.faults[0]
        raise ParameterError("faults[0].type", f.type, f"no injected faults on a board (--target {target}): "
                             "they act on the simulated plant; remove the faults section")
    if plan.variation is not None:  # a drawn plant is a simulated one: the board drives the lab's rig
        raise ParameterError("rig.plant_variation", plan.variation.seed,
                             f"no plant variation on a board (--target {target}): it regulates the real rig")
    rig = SerialRig(port, plan.rig, seed=seed)
    rig.connect()
    return rig
