"""artmouth.firmware.linkfaults on a recording transport (no QEMU): what each fault kind does to the bytes."""

import pytest

from artmouth.firmware import wire as W
from artmouth.firmware.linkfaults import KINDS, FaultyTransport


class Recorder:
    """A transport that records what is written and hands out queued reads."""

    def __init__(self, reads=()):
        self.written, self.reads = [], list(reads)

    def write(self, data: bytes) -> None:
        self.written.append(data)

    def read(self, timeout_s: float) -> bytes:
        return self.reads.pop(0) if self.reads else b""

    def close(self) -> None:
        pass


def _frames(n):
    return [W.encode_frame(W.EXCHANGE, k, bytes(8)) for k in range(n)]


def test_drop_and_corrupt_act_on_that_host_frame_only():
    frames = _frames(3)
    t = FaultyTransport(Recorder(), "drop", at_frame=1)
    for f in frames:
        t.write(f)
    assert t.t.written == [frames[0], frames[2]] and t.injected_at is not None
    t = FaultyTransport(Recorder(), "corrupt", at_frame=1)
    for f in frames:
        t.write(f)
    assert t.t.written[0] == frames[0] and t.t.written[2] == frames[2] and t.t.written[1] != frames[1]
    assert t.t.written[1].endswith(b"\x00") and t.t.written[1].count(b"\x00") == 1  # still one framed frame
    with pytest.raises(W.WireError):
        W.decode_frame(t.t.written[1])


def test_drop_reply_loses_the_next_board_frame_even_split_across_reads():
    board = _frames(2)
    first, second = board
    reads = [first[:5], first[5:] + second]  # the lost frame arrives in two pieces, the next one behind it
    t = FaultyTransport(Recorder(reads), "drop_reply", at_frame=0)
    t.write(_frames(1)[0])
    assert t.read(0.1) == b"" and t.read(0.1) == second
    assert t.dropped_reply == first


def test_corrupt_reply_flips_a_byte_of_the_next_read_and_keeps_the_delimiters():
    reply = _frames(1)[0]
    t = FaultyTransport(Recorder([reply]), "corrupt_reply", at_frame=0)
    t.write(_frames(1)[0])
    got = t.read(0.1)
    assert got != reply and len(got) == len(reply) and got.count(b"\x00") == reply.count(b"\x00")


def test_unknown_kinds_and_a_reset_without_its_socket_are_refused():
    assert "drop_reply" in KINDS
    with pytest.raises(ValueError, match="link fault kind"):
        FaultyTransport(Recorder(), "scramble", at_frame=0)
    with pytest.raises(ValueError, match="QMP"):
        FaultyTransport(Recorder(), "reset", at_frame=0)


def test_stall_waits_before_that_frame_and_the_wrapper_forwards_the_rest():
    import time

    rec = Recorder()
    rec.process = "qemu"  # an attribute of the wrapped transport
    t = FaultyTransport(rec, "stall", at_frame=0, stall_s=0.05)
    t0 = time.monotonic()
    t.write(_frames(1)[0])
    assert time.monotonic() - t0 >= 0.05 and rec.written and t.process == "qemu"
    t.close()


def test_qmp_command_speaks_the_handshake_and_passes_arguments(tmp_path):
    import json
    import socket
    import threading

    from artmouth.firmware.linkfaults import qmp_command

    path = str(tmp_path / "qmp")
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(path)
    server.listen(1)
    seen = []

    def serve():
        conn, _ = server.accept()
        with conn:
            f = conn.makefile("rwb")
            f.write(b'{"QMP": {"version": {}}}\r\n')
            f.flush()
            for _ in range(2):
                msg = json.loads(f.readline())
                seen.append(msg)
                f.write(b'{"event": "NOISE"}\r\n')  # an event first: skipped
                f.write(json.dumps({"return": "0x20000000: 0x00000000 0xc0240000"}).encode() + b"\r\n")
                f.flush()

    th = threading.Thread(target=serve)
    th.start()
    answer = qmp_command(path, "human-monitor-command", timeout_s=5.0, arguments={"command-line": "xp /2wx 0x0"})
    th.join(5)
    server.close()
    assert seen[0] == {"execute": "qmp_capabilities"}
    assert seen[1] == {"execute": "human-monitor-command", "arguments": {"command-line": "xp /2wx 0x0"}}
    assert answer["return"].startswith("0x20000000")
