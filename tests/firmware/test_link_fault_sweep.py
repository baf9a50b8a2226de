"""A fixed subset of the link-fault sweep (bench/bench_link_faults.py, issue 27 item 4) on the emulated firmware:
every kind at the clean-up's first frames (the CLOSE and the closing log's first EXCHANGE) and at the handshake's
SETTINGS. The whole sweep (every handshake and clean-up frame, the run's segment ends and 20 drawn frames) is the
bench."""

import sys
from pathlib import Path

import pytest
from fw_helpers import skip_unless

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository: bench.*
from artmouth.firmware import wire as W  # noqa: E402  (after the path above, with the bench)
from bench import bench_link_faults as sweep  # noqa: E402  (needs the path above)

SECONDS = 0.2


@pytest.fixture(scope="module")
def frames():
    skip_unless("pil-sh")
    from artmouth.firmware import build as fwbuild

    fwbuild.build("pil-sh")
    types, _ = sweep.census(SECONDS, "semihosting")
    close = types.index(W.CLOSE)
    return {"settings": types.index(W.SETTINGS), "close": close, "closing exchange": close + 1}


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
