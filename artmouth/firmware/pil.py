"""Processor-in-the-loop driver: the host talks to the firmware one control period at a time.

:class:`FirmwareLink` speaks the wire protocol (handshake, settings with their hash,
exchange, heartbeat, close, stop) over any byte transport (:mod:`artmouth.firmware.qemu`).
:class:`PilController` is the lockstep loop: per control period it sends the simulated
measured pressure and receives the firmware's command; its :meth:`PilController.run_block`
is the shape a ``Rig`` implementation wraps (see ``firmware/README.md``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np

from artmouth.errors import ArtmouthError
from artmouth.firmware import wire as W

#: frames in flight at most (the PIL firmware's 1 kB receive ring holds 24 exchange frames)
MAX_WINDOW = 16


class FirmwareError(ArtmouthError):
    """The firmware answered with an error frame, refused settings, or did not answer."""

    def __init__(self, message: str, code: int | None = None):
        self.code = code
        super().__init__(message)


@dataclass
class LinkStats:
    frames_sent: int = 0
    frames_received: int = 0
    round_trips: int = 0
    round_trip_s: float = 0.0
    crc_errors: int = 0  #: frames from the firmware that failed their CRC (host side)
    framing_errors: int = 0  #: undecodable frames from the firmware (COBS, length)
    error_frames: int = 0  #: ERROR frames the firmware sent (e.g. its own CRC check of a host frame)
    timeouts: int = 0  #: replies that did not come in time
    resets: int = 0  #: boot banners after the settings: the firmware restarted
    worst_latency_s: float = 0.0  #: longest request -> reply round trip

    def to_dict(self) -> dict:
        return {"frames_sent": self.frames_sent, "frames_received": self.frames_received,
                "round_trips": self.round_trips, "crc_errors": self.crc_errors,
                "framing_errors": self.framing_errors, "error_frames": self.error_frames,
                "timeouts": self.timeouts, "resets": self.resets, "resends": 0,
                "worst_latency_s": self.worst_latency_s,
                "mean_latency_s": self.round_trip_s / self.round_trips if self.round_trips else 0.0}


class FirmwareLink:
    """The wire protocol over a transport with ``write(bytes)`` and ``read(timeout_s) -> bytes``."""

    def __init__(self, transport, timeout_s: float = 10.0):
        self.t = transport
        self.timeout_s = timeout_s
        self.seq = 0
        self.reader = W.FrameReader()
        self._queue: list[tuple[int, int, bytes]] = []
        self.banner: W.Banner | None = None
        self.settings_hash: int | None = None
        self.async_errors: list[tuple[int, int, int]] = []  #: unsolicited errors (code, type, detail), e.g. link lost
        self.stats = LinkStats()

    # ----------------------------------------------------------- framing
    read_slice_s = 0.5  #: longest single read while waiting for a frame (s)

    def _next_frame(self, timeout_s: float) -> tuple[int, int, bytes]:
        deadline = time.monotonic() + timeout_s
        while not self._queue:
            left = deadline - time.monotonic()
            if left <= 0:
                self.stats.timeouts += 1
                raise FirmwareError(f"no frame from the firmware within {timeout_s:g} s")
            self.pump(min(left, self.read_slice_s))
        return self._queue.pop(0)

    def pump(self, timeout_s: float) -> int:
        """Read what arrives within ``timeout_s`` into the frame queue; a bad frame raises
        :class:`FirmwareError` (lockstep: no period can be replayed). Returns the frames decoded."""
        n = 0
        try:
            blocks = self.reader.feed(self.t.read(timeout_s))
        except W.WireError as exc:
            self.stats.framing_errors += 1
            raise FirmwareError(f"bytes from the firmware: {exc}", exc.code) from None
        for block in blocks:
            try:
                frame = W.decode_frame(block)
            except W.WireError as exc:
                if exc.code == W.E_CRC:
                    self.stats.crc_errors += 1
                else:
                    self.stats.framing_errors += 1
                raise FirmwareError(f"frame from the firmware: {exc}", exc.code) from None
            self._queue.append(frame)
            self.stats.frames_received += 1
            n += 1
        return n

    def send(self, ftype: int, payload: bytes = b"") -> int:
        seq = self.seq
        self.seq = (self.seq + 1) & 0xFFFFFFFF
        self.t.write(W.encode_frame(ftype, seq, payload))
        self.stats.frames_sent += 1
        return seq

    def receive(self, expect_type: int, seq: int | None, timeout_s: float | None = None) -> bytes:
        """The payload of the reply of type ``expect_type`` to ``seq``; error frames raise."""
        while True:
            ftype, rseq, payload = self._next_frame(self.timeout_s if timeout_s is None else timeout_s)
            if ftype == W.ERROR:
                self.stats.error_frames += 1
                code, ref, detail = W.decode_error(payload)
                if code == W.E_LINK_LOST and (seq is None or rseq != seq):
                    self.async_errors.append((code, ref, detail))
                    continue
                raise FirmwareError(f"firmware error: {W.error_message(code)} (frame type 0x{ref:02x}, "
                                    f"seq {rseq}, detail {detail})", code)
            if ftype == W.BANNER and expect_type != W.BANNER:
                if self.settings_hash is not None:  # a boot banner after the settings: it restarted
                    self.stats.resets += 1
                    raise FirmwareError("the firmware restarted (a boot banner mid-run): its settings and "
                                        "state are gone", W.E_NOT_CONFIGURED)
                continue  # a late boot banner
            if ftype != expect_type or (seq is not None and rseq != seq):
                raise FirmwareError(f"unexpected {W.TYPE_NAMES.get(ftype, hex(ftype))} seq {rseq} while waiting "
                                    f"for {W.TYPE_NAMES.get(expect_type)} seq {seq}")
            return payload

    def request(self, ftype: int, payload: bytes, expect_type: int) -> bytes:
        t0 = time.perf_counter()
        seq = self.send(ftype, payload)
        out = self.receive(expect_type, seq)
        dt = time.perf_counter() - t0
        self.stats.round_trips += 1
        self.stats.round_trip_s += dt
        if dt > self.stats.worst_latency_s:
            self.stats.worst_latency_s = dt
        return out

    # ----------------------------------------------------------- protocol
    def wait_banner(self, timeout_s: float = 10.0) -> W.Banner:
        """The banner the firmware sends when it is ready."""
        self.banner = W.decode_banner(self.receive(W.BANNER, None, timeout_s))
        return self.banner

    def hello(self) -> W.Banner:
        b = W.decode_banner(self.request(W.HELLO, W.encode_hello(), W.BANNER))
        if b.protocol_version != W.PROTOCOL_VERSION:
            raise FirmwareError(f"firmware speaks protocol {b.protocol_version}, the host {W.PROTOCOL_VERSION}")
        if (b.n_law, b.n_safety) != (W.N_LAW, W.N_SAFETY):
            raise FirmwareError(f"firmware has {b.n_law}/{b.n_safety} parameters, the host {W.N_LAW}/{W.N_SAFETY}")
        self.banner = b
        return b

    def configure(self, law_params: np.ndarray, safety_params: np.ndarray) -> int:
        """Send the settings; the firmware echoes the hash it computed, which must be the host's."""
        host_hash = W.settings_hash(law_params, safety_params)
        fw_hash, accepted, reason = W.decode_settings_ack(
            self.request(W.SETTINGS, W.encode_settings(law_params, safety_params), W.SETTINGS_ACK))
        if fw_hash != host_hash:
            raise FirmwareError(f"settings hash: firmware computed 0x{fw_hash:08x}, host 0x{host_hash:08x}",
                                W.E_SETTINGS_HASH)
        if not accepted:
            raise FirmwareError(f"firmware refused the settings: {W.error_message(reason)}", reason)
        self.settings_hash = fw_hash
        return fw_hash

    def set_law_state(self, state: np.ndarray) -> None:
        self.request(W.SET_STATE, W.encode_law_state(state), W.STATE_SET_ACK)

    def get_state(self) -> dict:
        return W.decode_state(self.request(W.GET_STATE, b"", W.STATE))

    def exchange(self, target_pa: float, measured_pa: float, excitation_v: float, ceiling_v: float) -> W.Reply:
        return W.decode_exchange_reply(self.request(
            W.EXCHANGE, W.encode_exchange(target_pa, measured_pa, excitation_v, ceiling_v), W.EXCHANGE_REPLY))

    def heartbeat(self) -> dict:
        return W.decode_heartbeat_ack(self.request(W.HEARTBEAT, b"", W.HEARTBEAT_ACK))

    def close_valve(self) -> tuple[int, int]:
        return W.decode_status(self.request(W.CLOSE, b"", W.CLOSE_ACK))

    def stop(self) -> tuple[int, int]:
        return W.decode_status(self.request(W.STOP, b"", W.STOP_ACK))


class PilController:
    """The firmware as the controller of a loop the host closes, one frame per control period.

    >>> link = FirmwareLink(QemuUart(build("pil")))
    >>> pil = PilController(link, law_params, safety_params)      # handshake + settings
    >>> out = pil.run_block(target_pa, measured_pa)                # replay recorded readings
    >>> out = pil.run_block(target_pa, plant)                      # or close the loop on a plant
    """

    def __init__(self, link: FirmwareLink, law_params: np.ndarray, safety_params: np.ndarray,
                 law_state: np.ndarray | None = None, wait_banner: bool = True):
        self.link = link
        if wait_banner:
            link.wait_banner()
        self.banner = link.hello()
        self.settings_hash = link.configure(law_params, safety_params)
        if law_state is not None:
            link.set_law_state(law_state)
        self.index = 0

    def run_block(self, target_pa: np.ndarray,
                  measured_pa: np.ndarray | Callable[[int, float], float],
                  excitation_v: np.ndarray | None = None,
                  ceiling_v: float | np.ndarray = 10.0, window: int = 1) -> dict:
        """Advance ``len(target_pa)`` control periods in lockstep.

        measured_pa: the readings (replay), or ``plant(k, last_command_v) -> reading`` called once
        per period before the frame is sent (closed loop; the plant advances by one period on the
        command the firmware returned for the previous one). ``window`` > 1 keeps that many frames
        in flight (replay only). Returns the per-period command_v, k_hat, ki, status, fault.
        """
        target = np.ascontiguousarray(target_pa, dtype=np.float64)
        n = target.shape[0]
        exc = np.zeros(n) if excitation_v is None else np.ascontiguousarray(excitation_v, dtype=np.float64)
        ceil = np.broadcast_to(np.asarray(ceiling_v, dtype=np.float64), (n,))
        out: dict[str, np.ndarray] = {"command_v": np.empty(n), "k_hat": np.empty(n), "ki": np.empty(n),
               "status": np.empty(n, dtype=np.uint16), "fault": np.empty(n, dtype=np.uint8),
               "measured_pa": np.empty(n)}
        plant = measured_pa if callable(measured_pa) else None
        meas = None if plant else np.ascontiguousarray(measured_pa, dtype=np.float64)
        if plant is not None and window != 1:
            raise ValueError("a closed loop needs window=1 (the reading depends on the last command)")
        if not 1 <= window <= MAX_WINDOW:
            raise ValueError(f"window must be 1..{MAX_WINDOW} (the firmware's receive ring holds ~24 frames)")
        link = self.link
        last = float("nan")
        pending: list[tuple[int, int]] = []  # (k, seq)

        def collect():
            k, seq = pending.pop(0)
            r = W.decode_exchange_reply(link.receive(W.EXCHANGE_REPLY, seq))
            out["command_v"][k], out["k_hat"][k], out["ki"][k] = r.command_v, r.k_hat, r.ki
            out["status"][k], out["fault"][k] = r.status, r.fault
            return r.command_v

        for k in range(n):
            m = plant(self.index + k, last) if plant else cast(np.ndarray, meas)[k]  # meas is set without a plant
            out["measured_pa"][k] = m
            seq = link.send(W.EXCHANGE, W.encode_exchange(target[k], m, exc[k], ceil[k]))
            pending.append((k, seq))
            if len(pending) >= window:
                last = collect()
        while pending:
            collect()
        self.index += n
        return out

    def close_valve(self) -> None:
        self.link.close_valve()

    def stop(self) -> None:
        self.link.stop()
