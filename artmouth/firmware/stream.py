"""The host side of board streaming (``docs/wire-protocol.md``, "Board streaming").

:class:`StreamLink` is a :class:`~artmouth.firmware.pil.FirmwareLink` whose frame pump routes the
stream's frames (TARGETS_ACK, TELEMETRY, the firmware's CRC/framing errors) to a
:class:`TargetStream` and counts a corrupted frame from the board instead of raising: the
request/reply calls (SETTINGS, CLOSE, GET_STATE, STOP) keep working while telemetry flows.

:class:`TargetStream` keeps the board's ring of target entries fed: entries are numbered from
the STREAM frame on, sent in TARGETS frames while the ring has room (the latest ack's head +
capacity), and resent from the first one the board reports missing (an ack whose ``next`` is
short of the frame's end, an error frame, or no ack within ``ack_timeout_s``, shorter than the
host's lead so that a lost last frame is resent before the ring runs dry). Telemetry must arrive
in order without a gap: a missing block (a frame from the board lost or corrupted) cannot be
asked again and raises :class:`StreamError`, as does a board silent for ``reply_timeout_s``.
"""

from __future__ import annotations

import time

import numpy as np

from artmouth.errors import ArtmouthError
from artmouth.firmware import wire as W
from artmouth.firmware.pil import FirmwareLink

ENTRIES_PER_FRAME = 16  #: target entries per TARGETS frame (200 payload bytes)
MAX_IN_FLIGHT = 8  #: TARGETS frames sent and not yet acknowledged


class StreamError(ArtmouthError):
    """The stream cannot go on (telemetry lost, no answer, the board restarted)."""


class StreamLink(FirmwareLink):
    """A FirmwareLink that hands stream frames to ``self.stream`` (a :class:`TargetStream`)."""

    stream: TargetStream | None = None
    corrupt_frames = 0  #: frames from the board that failed COBS or their CRC (counted, not raised)
    last_rx = 0.0  #: time.monotonic() of the last frame decoded

    read_slice_s = 0.05  #: short reads: the stream is fed between them

    def pump(self, timeout_s: float) -> int:
        """Read what arrives within ``timeout_s``; dispatch it. Returns the number of frames decoded."""
        try:
            blocks = self.reader.feed(self.t.read(timeout_s))
        except W.WireError:
            self.stats.framing_errors += 1
            self.corrupt_frames += 1
            return 0
        n = 0
        for block in blocks:
            try:
                ftype, seq, payload = W.decode_frame(block)
            except W.WireError as exc:
                if exc.code == W.E_CRC:
                    self.stats.crc_errors += 1
                else:
                    self.stats.framing_errors += 1
                self.corrupt_frames += 1
                continue
            n += 1
            self.stats.frames_received += 1
            self.last_rx = time.monotonic()
            s = self.stream
            if ftype in (W.TELEMETRY, W.TARGETS_ACK):
                if s is None:  # a stream the host gave up (or a board still streaming at connect)
                    continue
                if ftype == W.TELEMETRY:
                    s.on_telemetry(payload)
                else:
                    s.on_ack(seq, payload)
            elif ftype == W.ERROR and self._stream_error(W.decode_error(payload)):
                pass
            elif ftype == W.BANNER and s is not None and self.settings_hash is not None:
                self.stats.resets += 1
                raise StreamError("the board restarted (a boot banner mid-run): its settings and stream are gone")
            else:
                self._queue.append((ftype, seq, payload))
        return n


    def _stream_error(self, err: tuple[int, int, int]) -> bool:
        """An error frame that is the stream's business (handled here, True) or a request's (False)."""
        code, ref, _ = err
        if code == W.E_LINK_LOST:
            self.stats.error_frames += 1
            self.async_errors.append(err)
            return True
        if self.stream is not None and (code in (W.E_CRC, W.E_FRAMING, W.E_TOO_LONG) or ref == W.TARGETS):
            self.stats.error_frames += 1
            self.stream.on_error(err)
            return True
        return False


class TargetStream:
    """Entries out (with resends), telemetry in; one instance per STREAM frame."""

    def __init__(self, link: StreamLink, capacity: int, reply_timeout_s: float, ack_timeout_s: float = 0.05):
        self.link = link
        link.stream = self
        link.last_rx = time.monotonic()
        self.capacity = capacity
        self.reply_timeout_s = reply_timeout_s  #: silence from the board (no frame at all) that ends the stream
        self.ack_timeout_s = ack_timeout_s  #: an unacknowledged targets frame older than this is sent again
        self._entries = np.empty(0, dtype=W.TARGET_ENTRY)  # entries base .. base + len - 1
        self.base = 0  # entries before it are in the ring or ran
        self.queued = 0  # entries handed in
        self.sent_upto = 0  # the next entry to send
        self.head = 0  # the next entry the board runs (latest ack: a lower bound)
        self.confirmed = 0  # entries before it are in the ring or ran (latest ack's ``next``)
        self._in_flight: list[tuple[int, int, float, int]] = []  # (seq, end, t_sent, generation)
        self._gen = 0
        self.last_ack: W.TargetsAck | None = None
        self.resends = 0  #: entries sent again
        self.resend_events = 0  #: times the host went back to resend
        self.lost_acks = 0  #: TARGETS frames whose own ack never came (a later ack covered them)
        self.errors: list[str] = []  #: what the stream recovered from, for the rig's log
        self.tm_next = 0  #: the next telemetry entry expected
        self._tm: list[np.ndarray] = []
        self.tm_first_t: float | None = None
        self._last_tm_t = time.monotonic()
        self.underruns = 0

    # ------------------------------------------------------------ out
    def queue(self, target_pa, excitation_v, ceiling_v) -> None:
        n = len(target_pa)
        e = np.empty(n, dtype=W.TARGET_ENTRY)
        e["target_pa"], e["excitation_v"], e["ceiling_v"] = target_pa, excitation_v, ceiling_v
        self._entries = np.concatenate([self._entries, e])
        self.queued += n

    def _forget(self) -> None:
        k = min(self.confirmed, self.sent_upto) - self.base
        if k > 0:
            self._entries = self._entries[k:]
            self.base += k

    def send_some(self) -> None:
        """Send what the ring has room for (at most MAX_IN_FLIGHT frames unacknowledged)."""
        limit = min(self.queued, self.head + self.capacity)
        while self.sent_upto < limit and len(self._in_flight) < MAX_IN_FLIGHT:
            a = self.sent_upto
            b = min(a + ENTRIES_PER_FRAME, limit)
            e = self._entries[a - self.base:b - self.base]
            seq = self.link.send(W.TARGETS, W.encode_targets(a, e["target_pa"], e["excitation_v"], e["ceiling_v"]))
            self._in_flight.append((seq, b, time.monotonic(), self._gen))
            self.sent_upto = b

    def _rewind(self, to: int, why: str) -> None:
        to = max(to, self.head, self.base)
        if to < self.sent_upto:
            self.resends += self.sent_upto - to
            self.resend_events += 1
            self.errors.append(f"{why}: entries {to}..{self.sent_upto - 1} sent again")
            self.sent_upto = to
        self._gen += 1
        self._in_flight.clear()

    # ------------------------------------------------------------ in
    def on_ack(self, seq: int, payload: bytes) -> None:
        a = W.decode_targets_ack(payload)
        self.last_ack = a
        self.head = max(self.head, a.head)
        self.confirmed = max(self.confirmed, a.next)
        self.underruns = a.underruns
        for i, (s, end, t_sent, gen) in enumerate(self._in_flight):
            if s == seq:
                dt = time.monotonic() - t_sent  # the frame's round trip: the link's latency
                st = self.link.stats
                st.round_trips += 1
                st.round_trip_s += dt
                st.worst_latency_s = max(st.worst_latency_s, dt)
                self.lost_acks += i  # the frames before it in flight: their acks were lost on the way
                del self._in_flight[:i + 1]
                if a.next < end and gen == self._gen:  # an earlier frame did not arrive
                    self._rewind(a.next, f"the board is missing entry {a.next}")
                break
        self._forget()

    def on_error(self, err: tuple[int, int, int]) -> None:
        code, ref, detail = err
        self._rewind(self.confirmed, f"board error frame: {W.error_message(code)}")

    def on_telemetry(self, payload: bytes) -> None:
        first, samples, _ = W.decode_telemetry(payload)
        if first != self.tm_next:
            if first < self.tm_next:
                return  # a duplicate: nothing new
            raise StreamError(f"telemetry of entries {self.tm_next}..{first - 1} lost (a frame from the board "
                              f"did not arrive, or failed its CRC): the record would have a hole")
        self._tm.append(samples.copy())
        self.tm_next += len(samples)
        self.head = max(self.head, self.tm_next)  # entries with telemetry have run: the ring has room again
        self._last_tm_t = time.monotonic()
        if self.tm_first_t is None:
            self.tm_first_t = self._last_tm_t

    def take(self) -> np.ndarray:
        """The telemetry received since the last call (a TELEMETRY_SAMPLE array)."""
        out = np.concatenate(self._tm) if self._tm else np.empty(0, dtype=W.TELEMETRY_SAMPLE)
        self._tm = []
        return out

    # ------------------------------------------------------------ both
    def pump(self, until, timeout_s: float) -> None:
        """Send and receive until ``until()`` holds; StreamError when the board stops answering."""
        deadline = time.monotonic() + timeout_s
        link = self.link
        while True:
            self.send_some()
            if until():
                return
            link.pump(0.002)  # read first: after the host itself was late, the acks are waiting
            now = time.monotonic()
            if now > deadline:
                raise StreamError(f"the board did not keep up within {timeout_s:g} s (ring head {self.head}, "
                                  f"{self.sent_upto} entries sent, telemetry up to {self.tm_next})")
            if now - link.last_rx > self.reply_timeout_s:
                raise StreamError(f"nothing from the board for {now - link.last_rx:.2f} s (reply timeout "
                                  f"{self.reply_timeout_s:g} s)")
            if self._in_flight and now - self._in_flight[0][2] > self.ack_timeout_s:
                link.stats.timeouts += 1
                self._rewind(self.confirmed, f"no ack within {self.ack_timeout_s:g} s")
            if self.tm_first_t is not None and now - self._last_tm_t > self.reply_timeout_s \
                    and self.head > self.tm_next + 2 * ENTRIES_PER_FRAME:
                raise StreamError(f"no telemetry for {now - self._last_tm_t:.2f} s while the board runs "
                                  f"(entry {self.head}, telemetry up to {self.tm_next})")
