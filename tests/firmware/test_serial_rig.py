"""(f) The serial rig (``--target serial:PORT``) on the virtual board.

The virtual board (artmouth.firmware.virtual_board) is a separate process: the firmware's board-mode
engine (app.c, host library) on its own free-running clock (real time here: 25 000 periods/s) against
the simulated plant, behind a pseudo-terminal that the SerialRig opens with pyserial. A protocol run
over it must regulate, write the simulated rig's MCAP schema, and record the firmware's identity and
the link statistics; link faults must be detected, logged and end safe without hanging; bad input
(no port, not a board, protocol mismatch, settings hash mismatch, stale firmware) is one error line.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from fw_helpers import skip_unless

from artmouth.cli import main
from artmouth.firmware import wire as W

PROTOCOLS = Path(__file__).parent / "protocols"
HOLD = str(PROTOCOLS / "serial_hold.yaml")
SPEED = 1.0  # real time: the board's 25 kHz clock on the wall clock


@pytest.fixture(scope="module")
def tools():
    skip_unless("host-lib")
    from artmouth.firmware import build as fwbuild

    fwbuild.build("host-lib")


class VBoard:
    """A virtual board process; ``link`` is the device path to give to --target serial:."""

    def __init__(self, tmp: Path, *args: str, speed: float = SPEED):
        self.link = str(tmp / "board")
        self.status_path = tmp / "board.json"
        env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[2])}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "artmouth.cli", "firmware", "virtual-board", "--link", self.link, "--status",
             str(self.status_path), "--protocol", HOLD, "--seed", "4", "--speed", str(speed), *args],
            stdout=subprocess.PIPE, text=True, env=env, start_new_session=True)
        line = self._line(180.0)
        assert line.startswith("ready "), line

    def _line(self, timeout_s: float) -> str:
        import select

        stdout = self.proc.stdout
        assert stdout is not None  # Popen(stdout=PIPE)
        r, _, _ = select.select([stdout], [], [], timeout_s)
        assert r, "the virtual board did not answer in time"
        return stdout.readline().strip()

    def wait_running(self, timeout_s: float = 60.0) -> None:
        assert self._line(timeout_s) == "running"

    def status(self) -> dict:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            t0 = time.monotonic()
            self.proc.wait(120)  # a loaded machine: the process may wait long for a core
            print(f"virtual board ended {time.monotonic() - t0:.2f} s after SIGTERM")
        return json.loads(self.status_path.read_text())

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)


@pytest.fixture()
def board(tools, tmp_path):
    boards = []

    def start(*args, **kw):
        b = VBoard(tmp_path, *args, **kw)
        boards.append(b)
        return b

    yield start
    for b in boards:
        b.close()


def _run(target, out, *extra):
    return CliRunner().invoke(main, ["protocol", "run", HOLD, "--target", target, "-o", str(out), "--quiet", *extra])


def _events(run):
    ev = run.events()
    return {k: ev[ev["kind"] == k].to_dict("records") for k in set(ev["kind"])}


@pytest.mark.qemu
def test_a_protocol_run_over_serial_regulates_and_keeps_the_schema(board, tmp_path):
    """The ramp to 500 Pa and the hold on the virtual board: the hold within the simulated rig's own
    noise-limited accuracy (sim: mean 0.1 Pa, rms 1.4 Pa at this seed; the board's record is the float32
    reading of one period in ten, the same plant and noise), the same MCAP schema as --target sim, the
    firmware's identity and the link statistics in the metadata and the closing event."""
    from artmouth.firmware import build as fwbuild
    from artmouth.io import open_run

    b = board()
    r = _run(f"serial:{b.link}", tmp_path / "serial.mcap")
    assert r.exit_code == 0, r.output
    assert r.output.startswith("complete")
    st = b.status()
    print("virtual board:", {k: st[k] for k in ("periods", "wall_s", "periods_per_s", "max_lag_periods")})
    ser = open_run(tmp_path / "serial.mcap")
    r = _run("sim", tmp_path / "sim.mcap")
    assert r.exit_code == 0, r.output
    sim = open_run(tmp_path / "sim.mcap")
    cs, cm = ser.control(), sim.control()
    assert list(cs.columns) == list(cm.columns)  # the same schema; what the board cannot measure is NaN
    assert cs["pm_true_pa"].isna().all() and cs["opening"].isna().all() and cs["current_ma"].isna().all()
    hold = cs[(cs["t_s"] > 0.5) & (cs["t_s"] < 1.4) & (cs["target_pa"] == 500.0)]
    err = hold["pm_measured_pa"] - hold["target_pa"]
    print(f"hold on the board: {len(err)} samples, mean {err.mean():.3f} Pa, rms {np.sqrt((err ** 2).mean()):.3f} Pa")
    assert len(err) > 2000  # 0.9 s at 2.5 kHz
    assert abs(err.mean()) < 1.0 and np.sqrt((err ** 2).mean()) < 3.0
    assert ser.run_end["status"] == "complete"
    rig = ser.metadata["rig"]
    assert rig["kind"] == "serial" and rig["firmware"]["build_id"] == fwbuild.build_id()
    assert rig["firmware"]["board"] == "host" and rig["firmware"]["protocol_version"] == W.PROTOCOL_VERSION
    assert rig["stream"]["board_rate_hz"] == 25000.0 and rig["stream"]["record_rate_hz"] == 2500.0
    assert rig["stream"]["board_to_host_load"] < 0.8  # what the 921 600 baud VCP would carry
    fs = _events(ser)["fail_safe"][0]
    print("link:", fs["link"])
    assert fs["closed"] and fs["command_v"] == -10.0 and "confirmed by the firmware" in fs["closed_note"]
    link = fs["link"]
    assert link["crc_errors"] == 0 and link["resends"] == 0 and link["link_lost"] is None
    assert link["telemetry_samples"] == len(cs) and link["frames_sent"] > 100
    assert 0 < link["worst_latency_s"] < 1.0
    assert st["last_command_v"] == -10.0 and st["opening"] == 0.0  # the board ended at the fail-safe code
    assert st["stream"]["state"] == 0  # stopped by the host at the end
    # the whole trajectory ran on the board, its last lead_s (0.1 s in the ring when the host had sent it all)
    # included: the trajectory's part of the record lasts the trajectory, the valve still regulated to its end
    # the whole trajectory (1.5 s) ran on the board, its last lead_s (0.1 s, still in the ring when the host had
    # sent it all) included: every sample of its last 0.1 s regulated (once, before this was fixed, the fail-safe)
    last = cs[(cs["t_s"] > 1.4) & (cs["t_s"] < 1.499)]
    assert len(last) > 240 and (last["target_pa"] == 500.0).all() and (last["command_v"] > -10.0).all()


@pytest.mark.qemu
@pytest.mark.realtime
@pytest.mark.slow
@pytest.mark.parametrize("fault,what", [("corrupt-rx:60", "error frame"), ("drop-rx:60", "")])
def test_a_lost_host_frame_is_resent(board, tmp_path, fault, what):
    """A targets frame corrupted on the way (the firmware's CRC check answers an error frame) or lost (the
    next ack shows the gap, or none comes): the entries are sent again, counted, and the run completes."""
    from artmouth.io import open_run

    b = board("--fault", fault)
    r = _run(f"serial:{b.link}", tmp_path / "r.mcap")
    assert r.exit_code == 0, r.output
    run = open_run(tmp_path / "r.mcap")
    link = _events(run)["fail_safe"][0]["link"]
    print(fault, link)
    assert link["resends"] > 0 and link["resend_events"] >= 1
    if what:
        assert link["error_frames"] >= 1
    assert run.run_end["status"] == "complete" and b.status()["rx_frames"] > 60


@pytest.mark.qemu
def test_a_corrupted_telemetry_frame_ends_the_run_safe(board, tmp_path):
    """A telemetry block cannot be asked again: its loss ends the run (exit 3) with the file finished, the
    CLOSE still heard by the board, which confirms its fail-safe state."""
    from artmouth.io import open_run

    b = board("--fault", "corrupt-telemetry:50")
    r = _run(f"serial:{b.link}", tmp_path / "r.mcap")
    assert r.exit_code == 3, r.output
    assert "telemetry of entries" in r.output and r.output.count("aborted:") == 1 and "error:" not in r.output
    run = open_run(tmp_path / "r.mcap")
    assert run.run_end["status"] == "aborted" and "telemetry" in run.run_end["reason"]
    fs = _events(run)["fail_safe"][0]
    assert fs["link"]["crc_errors"] + fs["link"]["framing_errors"] >= 1
    assert fs["closed"], fs["closed_note"]
    st = b.status()
    assert st["last_command_v"] == -10.0 and st["stream"]["closed"] == 1


@pytest.mark.qemu
@pytest.mark.realtime
@pytest.mark.slow
def test_the_board_killed_mid_run_is_a_link_loss(board, tmp_path, monkeypatch):
    """The board process dies mid-run: the host sees the port go away, the run ends aborted (exit 3), the
    file finished with every telemetry sample received before the loss, the valve's state honestly not
    confirmed. The board is killed once the host has received 0.4 s of telemetry (1000 samples at 2.5 kHz),
    whatever the machine's load: a wall-clock delay would say nothing of how much the host had read."""
    import threading

    from artmouth.firmware.serial_rig import SerialRig
    from artmouth.io import open_run

    rigs = []
    warm_up = SerialRig.warm_up

    def watched_warm_up(self):
        rigs.append(self)
        self.link_timeout_s = 2.0  # a host paused by a loaded machine must not trip the board before the kill
        warm_up(self)

    monkeypatch.setattr(SerialRig, "warm_up", watched_warm_up)
    received = 1000

    def kill_when_received():
        b.wait_running()
        t0 = time.monotonic()
        while time.monotonic() - t0 < 30.0:
            s = rigs[0].stream if rigs else None
            if s is not None and s.tm_next >= received:
                break
            time.sleep(0.002)
        b.proc.kill()

    b = board()
    killer = threading.Thread(target=kill_when_received)
    killer.start()
    t0 = time.monotonic()
    r = _run(f"serial:{b.link}", tmp_path / "r.mcap")
    killer.join()
    assert time.monotonic() - t0 < 60  # bounded: no hang
    assert r.exit_code == 3, r.output
    assert "link to the board lost" in r.output
    run = open_run(tmp_path / "r.mcap")
    assert run.run_end["status"] == "aborted" and "link" in run.run_end["reason"]
    fs = _events(run)["fail_safe"][0]
    assert not fs["closed"] and "fail-safe not observed; board watchdog timeout" in fs["closed_note"]
    n = len(run.control())
    print(f"received before the loss: {fs['link']['telemetry_samples']} samples; in the file: {n}")
    assert n == fs["link"]["telemetry_samples"] == run.run_end["control_samples"]  # nothing received is lost
    assert n >= received


def _cli(target, out, *extra):
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[2])}
    return subprocess.Popen([sys.executable, "-m", "artmouth.cli", "protocol", "run", HOLD, "--target", target,
                             "-o", str(out), "--quiet", *extra], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, env=env)


@pytest.mark.qemu
@pytest.mark.realtime
@pytest.mark.slow
def test_a_stalled_host_trips_the_board(board, tmp_path):
    """The host process stopped (SIGSTOP) for 0.8 s, longer than the link timeout (0.25 s): the ring runs dry
    and the board's watchdog latches "link lost" with the fail-safe command; the host, resumed, reads the trip
    from the telemetry and ends the run aborted with the file finished."""
    from artmouth.io import open_run

    b = board()
    p = _cli(f"serial:{b.link}", tmp_path / "r.mcap")
    b.wait_running()
    time.sleep(0.4)
    os.kill(p.pid, signal.SIGSTOP)
    time.sleep(0.8)
    os.kill(p.pid, signal.SIGCONT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 3, (out, err)
    run = open_run(tmp_path / "r.mcap")
    assert run.run_end["status"] == "aborted"
    assert "link lost" in run.run_end["reason"] or "ran out" in run.run_end["reason"], run.run_end["reason"]
    ev = _events(run)
    assert ev["safety_trip"] and ev["fail_safe"][0]["closed"]
    st = b.status()
    assert st["stream"]["fault"] in (6, 7) and st["last_command_v"] == -10.0
    assert ev["fail_safe"][0]["link"]["underruns"] > 0 or st["stream"]["fault"] == 6


@pytest.mark.qemu
@pytest.mark.realtime
@pytest.mark.subprocess
@pytest.mark.slow
def test_ctrl_c_ends_interrupted_with_the_board_at_the_fail_safe_code(board, tmp_path):
    from artmouth.io import open_run

    b = board()
    p = _cli(f"serial:{b.link}", tmp_path / "r.mcap")
    b.wait_running()
    time.sleep(0.3)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, (out, err)
    assert out.startswith("interrupted")
    run = open_run(tmp_path / "r.mcap")
    assert run.run_end["status"] == "interrupted"
    fs = _events(run)["fail_safe"][0]
    assert fs["closed"] and fs["command_v"] == -10.0
    st = b.status()
    assert st["last_command_v"] == -10.0 and st["stream"]["closed"] == 1 and st["opening"] == 0.0


# ---------------------------------------------------------------- bad input: one error line, exit 2
def _one_error(r, needle):
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.output
    assert "Traceback" not in r.output


@pytest.mark.qemu
def test_no_such_port(tools, tmp_path):
    _one_error(_run("serial:/dev/no-such-tty", tmp_path / "r.mcap"), "serial:/dev/no-such-tty")
    assert not (tmp_path / "r.mcap").exists()


@pytest.mark.qemu
def test_a_file_that_is_not_a_serial_port(tools, tmp_path):
    f = tmp_path / "plain.txt"
    f.write_text("hello")
    _one_error(_run(f"serial:{f}", tmp_path / "r.mcap"), "cannot open it as a serial port")


@pytest.mark.qemu
@pytest.mark.realtime
@pytest.mark.slow
def test_a_port_that_is_not_an_artmouth_board(tools, tmp_path):
    """A pseudo-terminal where something else sits (it echoes nothing useful): no answer to HELLO."""
    import tty

    master, slave = os.openpty()
    tty.setraw(slave)
    os.write(master, b"garbage \x00 from another device\r\n")
    try:
        t0 = time.monotonic()
        _one_error(_run(f"serial:{os.ttyname(slave)}", tmp_path / "r.mcap"), "not an artmouth board")
        assert time.monotonic() - t0 < 30
    finally:
        os.close(master)
        os.close(slave)
    assert not (tmp_path / "r.mcap").exists()


@pytest.mark.qemu
def test_a_firmware_of_another_protocol_version(board, tmp_path):
    """A firmware compiled with another protocol version answers HELLO with ERROR VERSION."""
    fw = Path(__file__).parents[2] / "firmware"
    r = subprocess.run(["make", "-C", str(fw), "B=build/proto9", "EXTRA_CFLAGS=-DAM_PROTOCOL_VERSION=9", "host-lib"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    b = board("--lib", str(fw / "build/proto9/host/libartmouth_fw.so"))
    _one_error(_run(f"serial:{b.link}", tmp_path / "r.mcap"), "speaks protocol 9")


@pytest.mark.qemu
def test_a_settings_hash_mismatch(board, tmp_path):
    """The settings altered on the way with a valid CRC-16: only the echoed hash tells; nothing runs, the
    board is stopped at the fail-safe command."""
    b = board("--fault", "settings-bit")
    _one_error(_run(f"serial:{b.link}", tmp_path / "r.mcap"), "settings hash")
    st = b.status()
    assert st["stream"]["state"] == 0 and st["last_command_v"] == -10.0


@pytest.mark.qemu
def test_a_board_flashed_from_other_sources(board, tmp_path, monkeypatch):
    from artmouth.firmware import build as fwbuild

    b = board()
    monkeypatch.setattr(fwbuild, "build_id", lambda fw_dir=None: "0123456789abcdef")
    _one_error(_run(f"serial:{b.link}", tmp_path / "r.mcap"), "flash it")


@pytest.mark.qemu
def test_a_protocol_with_injected_faults_is_refused(tools, tmp_path):
    r = CliRunner().invoke(main, ["protocol", "run", str(PROTOCOLS / "trip_overpressure.yaml"), "--target",
                                  "serial:/dev/whatever", "-o", str(tmp_path / "r.mcap"), "--quiet"])
    _one_error(r, "no injected faults on a board")


@pytest.mark.qemu
def test_a_plant_variation_is_refused_on_a_board(tools, tmp_path):
    """A drawn plant is a simulated one: on a board it would only mislabel the run."""
    r = CliRunner().invoke(main, ["protocol", "run", "hold_500Pa.yaml", "--target", "serial:/dev/whatever",
                                  "--plant-variation", "3", "-o", str(tmp_path / "r.mcap"), "--quiet"])
    _one_error(r, "no plant variation on a board")
    assert not (tmp_path / "r.mcap").exists()


def test_the_serial_rig_is_a_rig():
    from artmouth.firmware.serial_rig import SerialRig
    from artmouth.rig.interface import Rig

    rig = SerialRig("/dev/null-not-opened")
    assert isinstance(rig, Rig) and rig.transport is None  # nothing opened before connect
    assert rig.control_rate_hz == 2500.0 and rig.board_rate_hz == 25000.0
    rig.close_valve()  # not connected: nothing to send, never raises
    assert rig.describe()["kind"] == "serial" and rig.safety_status() is None
