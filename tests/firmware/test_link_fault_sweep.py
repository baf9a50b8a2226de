"""A fixed subset of the link-fault sweep (bench/bench_link_faults.py, issue 27 item 4) on the emulated firmware:
every kind at the clean-up's first frames (the CLOSE and the closing log's first EXCHANGE) and at the handshake's
SETTINGS. The whole sweep (every handshake and clean-up frame, the run's segment ends and 20 drawn frames) is the
bench.

A board frame that arrives a byte or a few per read (a loaded UART) must still be the one ``corrupt_reply``
corrupts: the injector once flipped a byte only of a read longer than 4 bytes, so on a loaded machine the fault
slid past the reply it was meant for (at the closing log's last EXCHANGE: onto nothing, and the sweep saw a
"complete" run with no fault injected)."""

import sys
from pathlib import Path

import pytest
from fw_helpers import skip_unless

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository: bench.*
from artmouth.firmware import wire as W  # noqa: E402  (after the path above, with the bench)
from artmouth.firmware.linkfaults import FaultyTransport  # noqa: E402  (after the path above, with the bench)
from bench import bench_link_faults as sweep  # noqa: E402  (needs the path above)

SECONDS = 0.2


class OneByteReads:
    """A transport that hands the board's bytes out one per read (as a loaded UART can), writes recorded."""

    def __init__(self, board: bytes):
        self.board = bytearray(board)
        self.written: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.written.append(data)

    def read(self, timeout_s: float) -> bytes:
        out = bytes(self.board[:1])
        del self.board[:1]
        return out

    def close(self) -> None:
        pass


def _board_frames(first_seq: int, n: int) -> list[bytes]:
    return [W.encode_frame(W.EXCHANGE_REPLY, first_seq + k, bytes(range(1, 25))) for k in range(n)]


@pytest.mark.parametrize("split", ["one byte per read", "whole", "three pieces"])
def test_corrupt_reply_corrupts_the_reply_to_that_frame_however_it_is_split(split):
    replies = _board_frames(7, 2)
    if split == "one byte per read":
        t = FaultyTransport(OneByteReads(b"".join(replies)), "corrupt_reply", at_frame=1)
        reads = lambda: t.read(0.01)  # noqa: E731
    else:
        first, second = replies
        pieces = [first + second] if split == "whole" else [first[:2], first[2:9], first[9:] + second]
        t = FaultyTransport(OneByteReads(b""), "corrupt_reply", at_frame=1)
        t.t.read = lambda timeout_s: pieces.pop(0) if pieces else b""
        reads = lambda: t.read(0.01)  # noqa: E731
    host = [W.encode_frame(W.EXCHANGE, k, bytes(8)) for k in range(2)]
    t.write(host[0])
    t.write(host[1])  # the faulted frame: the board's next frame is the one corrupted
    reader, blocks = W.FrameReader(), []
    for _ in range(200):
        blocks += reader.feed(reads())
    assert len(blocks) == 2 and t.corrupted_reply == replies[0][:-1]
    with pytest.raises(W.WireError):
        W.decode_frame(blocks[0])
    assert W.decode_frame(blocks[1])[1] == 8  # the frame behind it untouched
    assert t.t.written == host


@pytest.mark.parametrize("data", [b"\x00\x00", b""])
def test_corrupt_reply_lets_delimiters_and_empty_reads_pass(data):
    t = FaultyTransport(OneByteReads(b""), "corrupt_reply", at_frame=0)
    t.write(W.encode_frame(W.EXCHANGE, 0, b""))
    t.t.read = lambda timeout_s: data
    assert t.read(0.01) == b"" and t.corrupted_reply is None  # held until a frame comes (nothing lost)
    reply = _board_frames(0, 1)[0]
    t.t.read = lambda timeout_s: reply
    got = t.read(0.01)
    assert got.startswith(data) and len(got) == len(data) + len(reply) and got[len(data):] != reply


@pytest.fixture(scope="module")
def frames():
    skip_unless("pil-sh")
    from artmouth.firmware import build as fwbuild

    fwbuild.build("pil-sh")
    types, _ = sweep.census(SECONDS, "semihosting")
    close = types.index(W.CLOSE)
    last = max(i for i, t in enumerate(types) if t == W.EXCHANGE)
    return {"settings": types.index(W.SETTINGS), "close": close, "closing exchange": close + 1,
            "last closing exchange": last}


@pytest.mark.qemu
@pytest.mark.slow
@pytest.mark.parametrize("kind", ["corrupt", "corrupt_reply", "drop", "drop_reply"])
@pytest.mark.parametrize("where", ["close", "closing exchange"])
def test_a_link_fault_in_the_clean_up_aborts_naming_it_with_the_closing_log(frames, kind, where):
    status, reason, observed, log, names, _ = sweep.fault_run(kind, frames[where], SECONDS, "semihosting")
    print(f"{kind} at the {where} (frame {frames[where]}): {status}, {log}: {reason[:100]}")
    assert status == "aborted" and "link lost during clean-up" in reason and names
    assert observed and log == "present"


@pytest.mark.qemu
@pytest.mark.slow
@pytest.mark.parametrize("kind", ["corrupt", "drop_reply"])
def test_a_link_fault_in_the_handshake_refuses_to_start(frames, kind):
    status, reason, observed, log, _, _ = sweep.fault_run(kind, frames["settings"], SECONDS, "semihosting")
    assert status == "refused" and log == "no run", reason


@pytest.mark.qemu
@pytest.mark.slow
@pytest.mark.realtime
def test_over_uart_the_boards_own_watchdog_is_seen_to_close_the_valve():
    """A host frame lost mid-run over UART0: the host plant gets the fail-safe command at once; the board's own
    output, its DAC register read through QEMU's monitor, reaches the fail-safe command by the board's link
    watchdog, and the run's fail_safe event says so."""
    skip_unless("pil")
    from artmouth.firmware import build as fwbuild

    fwbuild.build("pil")
    types, _ = sweep.census(0.1, "uart")
    frame = types.index(W.EXCHANGE) + 1000
    status, reason, observed, log, names, board = sweep.fault_run("drop", frame, 0.1, "uart")
    assert status == "aborted" and names and log == "present", reason
    assert observed and board["observed"] is True and board["dac_v"] == -10.0, board


@pytest.mark.qemu
@pytest.mark.slow
def test_corrupt_reply_at_the_last_closing_exchange_aborts_when_the_bytes_trickle(frames, monkeypatch):
    """The sweep's FAIL row, made deterministic: the board's bytes one per read, the closing log's last
    EXCHANGE's reply corrupted: the run is aborted (link lost during clean-up), never "complete"."""
    from artmouth.firmware import qemu as Q

    whole = Q.QemuSemihosting.read

    def trickle(self, timeout_s):
        held = getattr(self, "_trickle", b"") or whole(self, timeout_s)
        self._trickle = held[1:]
        return held[:1]

    monkeypatch.setattr(Q.QemuSemihosting, "read", trickle)
    last = frames["last closing exchange"]
    status, reason, observed, log, names, _ = sweep.fault_run("corrupt_reply", last, SECONDS, "semihosting")
    assert status == "aborted" and "link lost during clean-up" in reason and names, reason
    assert observed and log == "present"
