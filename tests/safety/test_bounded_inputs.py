"""Bounded resources and clean errors where a user types a number or names a file (issue 27, item 7).

Each case: one ``error:`` line naming the option or file, the value and what is allowed, exit 2, no
traceback; or the run-ending and warning lines the issue asks for.
"""

import asyncio
import json
import socket
import struct
import threading
import time
import wave
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from corpus import make_good_run

from artmouth.cli import main

FS, F1 = 50_000, 392.0
PROTOCOLS = Path(__file__).parents[2] / "protocols"


def _cli(*argv):
    r = CliRunner().invoke(main, [str(a) for a in argv])
    assert r.exception is None or isinstance(r.exception, SystemExit), r.exc_info
    return r


def _one_error(r, *needles):
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert r.exit_code == 2, (r.exit_code, r.output)
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    assert "Traceback" not in r.output
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def _write_wav(path, seconds=0.5):
    """A 16-bit two-channel WAV (acoustic, mouth pressure) written with the stdlib."""
    t = np.arange(int(FS * seconds)) / FS
    x = np.stack([0.5 * np.sin(2 * np.pi * F1 * t), np.linspace(0.01, 0.3, t.size)], 1)
    with wave.open(str(path), "wb") as w:
        w.setnchannels(2)
        w.setsampwidth(2)
        w.setframerate(FS)
        w.writeframes((x * 32767).astype("<i2").tobytes())
    return path


@pytest.fixture(scope="module")
def run_file(tmp_path_factory):
    p = tmp_path_factory.mktemp("run") / "good.mcap"
    make_good_run(p)
    return p


# ---------------------------------------------------------------- analyze --window-periods
def test_window_periods_beyond_the_memory_bound_is_one_error(tmp_path):
    """Today: numpy tries to allocate 950 GiB (a traceback). The bound: 2^22 FFT points."""
    wav = _write_wav(tmp_path / "r.wav")
    line = _one_error(_cli("analyze", wav, "--f1", F1, "--W", 0.0045, "--window-periods", "1e9"),
                      "window_periods", "1000000000.0", "8220 periods", "memory bound")
    assert "50000 Hz" in line
    # the largest allowed window is accepted (then too long for this 0.5 s file: its own one-line error)
    r = _cli("analyze", wav, "--f1", F1, "--W", 0.0045, "--window-periods", "8220")
    assert "memory bound" not in r.output
    assert "memory bound" in _cli("analyze", "--help").output


# ---------------------------------------------------------------- a WAV cut short
def test_a_wav_shorter_than_its_header_is_refused(tmp_path, run_file):
    """Today: scipy warns, the first 0.3 s are analysed as the whole 0.5 s file, exit 0."""
    full = _write_wav(tmp_path / "full.wav").read_bytes()
    cut = tmp_path / "cut.wav"
    cut.write_bytes(full[:44 + 4 * 15_000])  # a whole number of frames: 15 000 of the 25 000 declared
    for argv in (["--f1", F1, "--W", 0.0045], ["--pm-from", run_file]):
        _one_error(_cli("analyze", cut, *argv), "cut.wav", "25000 frames", "15000 frames")


def test_wav_header_check_reads_rf64_sizes(tmp_path):
    """An RF64 file's data size is its ds64 chunk's (the 32-bit field says 0xFFFFFFFF)."""
    from artmouth.acoustics.readers import check_wav_length
    from artmouth.errors import InputFileError

    def rf64(n_frames, held_frames):
        fmt = struct.pack("<HHIIHH", 1, 1, FS, 2 * FS, 2, 16)
        data = b"\0\1" * held_frames
        ds64 = struct.pack("<QQQI", 0, 2 * n_frames, n_frames, 0)
        return (b"RF64" + struct.pack("<I", 0xFFFFFFFF) + b"WAVE" + b"ds64" + struct.pack("<I", len(ds64)) + ds64
                + b"fmt " + struct.pack("<I", len(fmt)) + fmt + b"data" + struct.pack("<I", 0xFFFFFFFF) + data)

    whole, short = tmp_path / "whole.wav", tmp_path / "short.wav"
    whole.write_bytes(rf64(1000, 1000))
    short.write_bytes(rf64(1000, 400))
    check_wav_length(whole)
    with pytest.raises(InputFileError, match="declares 1000 frames .* holds 400 frames"):
        check_wav_length(short)


# ---------------------------------------------------------------- analyze --pm-from: time spans
def _acoustic_csv(path, run_file, offset_s=0.0, keep=1.0, step=1):
    from artmouth.io import open_run

    a = open_run(run_file).acoustic()
    n = int(len(a) * keep)
    pd.DataFrame({"t_s": a["t_s"].to_numpy()[:n:step] + offset_s,
                  "p": a["p_acoustic_pa"].to_numpy()[:n:step]}).to_csv(path, index=False)
    return path


def test_pm_from_a_run_that_does_not_overlap_the_recording(tmp_path, run_file):
    """Today: the CSV's clock is ignored and a recording made 100 s later is analysed, exit 0."""
    far = _acoustic_csv(tmp_path / "far.csv", run_file, offset_s=100.0)
    _one_error(_cli("analyze", far, "--pm-from", run_file), "--pm-from", "good.mcap", "far.csv",
               "do not overlap", "100..101 s")


def test_pm_from_a_duration_mismatch_is_one_warning(tmp_path, run_file):
    half = _acoustic_csv(tmp_path / "half.csv", run_file, keep=0.5)
    r = _cli("analyze", half, "--pm-from", run_file)
    assert r.exit_code == 0, r.output
    warnings = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(warnings) == 1 and warnings[0].startswith("warning: half.csv lasts 0.5 s"), r.stderr
    # another sample rate (every second sample) and the same span: no warning
    slow = _acoustic_csv(tmp_path / "slow.csv", run_file, step=2)
    r = _cli("analyze", slow, "--pm-from", run_file)
    assert r.exit_code == 0 and not r.stderr.strip(), r.output


# ---------------------------------------------------------------- identify: foreign inputs
def _foreign_mcap(path):
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(name="imu", encoding="jsonschema", data=b"{}")
        cid = w.register_channel(topic="/imu", message_encoding="json", schema_id=sid)
        for i in range(10):
            w.add_message(cid, log_time=i * 1000, data=b'{"a": 1}', publish_time=i * 1000)
        w.finish()
    return path


@pytest.mark.parametrize("kind", ["kv", "valve", "armature"])
def test_identify_a_foreign_mcap_or_an_npz_of_scalars(tmp_path, kind):
    """Today: kv and armature on a foreign MCAP, valve and armature on scalars trace back."""
    foreign = _foreign_mcap(tmp_path / "foreign.mcap")
    _one_error(_cli("identify", kind, foreign), "foreign.mcap", "no control samples")
    scalars = tmp_path / "scalars.npz"
    np.savez(scalars, **{k: np.float64(1.0) for k in ("t_s", "command_v", "flow_m3s", "pm_measured_pa",
                                                        "current_ma", "opening")})
    _one_error(_cli("identify", kind, scalars), "scalars.npz", "'t_s' is a scalar", "1-D array")
    words = tmp_path / "words.npz"
    np.savez(words, t_s=np.array(["a", "b"]), command_v=np.array(["a", "b"]))
    _one_error(_cli("identify", kind, words), "words.npz", "'t_s'", "<U1")


# ---------------------------------------------------------------- firmware verify --seconds
def test_verify_seconds_below_one_control_period_is_one_error():
    """Checked before the tools (so no QEMU is needed for it)."""
    _one_error(_cli("firmware", "verify", PROTOCOLS / "hold_500Pa.yaml", "--seconds", "1e-9", "--json"),
               "--seconds", "1e-09", "one control period", "4e-05 s")


@pytest.mark.qemu
def test_verify_json_is_strict_json(tmp_path):
    """Today: ``--seconds 1e-9`` runs, and its JSON holds NaN (not JSON). One control period: strict JSON."""
    r = _cli("firmware", "verify", PROTOCOLS / "hold_500Pa.yaml", "--seconds", "4e-5", "--json", "--no-count")
    assert r.exit_code in (0, 1), r.output
    d = json.loads(r.stdout, parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))
    assert d["trajectory_samples"] >= 1


def test_verify_json_writes_null_for_what_was_not_measured(monkeypatch):
    from artmouth.commands import firmware as fw

    def fake(*a, **k):
        return {"max_command_diff_lsb": 0.0, "mean_error_diff_pa": 0.0, "same_trip": True,
                "mean_error_sim_pa": float("nan"), "n": np.int64(3), "x": [np.float64("inf")]}

    monkeypatch.setattr(fw, "verify", fake)
    r = _cli("firmware", "verify", "hold_500Pa.yaml", "--json")
    d = json.loads(r.stdout, parse_constant=lambda c: pytest.fail(f"{c} in the JSON"))
    assert d["mean_error_sim_pa"] is None and d["n"] == 3 and d["x"] == [None]


# ---------------------------------------------------------------- protocol run: an aborted run
def test_a_run_ended_by_a_link_loss_prints_aborted(tmp_path, monkeypatch):
    """The engine ends the run (file finished, status aborted), then re-raises the link loss: today this
    printed ``error: ...`` (exit 3); it is an aborted run, printed ``aborted: ...``, exit 3."""
    from artmouth import runner
    from artmouth.firmware.rig import LinkLost
    from artmouth.io import open_run

    make = runner.make_rig

    def lossy(plan, seed, target="sim"):
        rig = make(plan, seed, target)
        blocks = iter(range(10**9))
        run_block = rig.run_block

        def run_block_then_lose(*a, **k):
            if next(blocks) == 5:
                raise LinkLost("link to the board lost at t = 0.1 s: no frame from the firmware")
            return run_block(*a, **k)

        rig.run_block = run_block_then_lose
        return rig

    monkeypatch.setattr(runner, "make_rig", lossy)
    out = tmp_path / "lost.mcap"
    r = _cli("protocol", "run", PROTOCOLS / "hold_500Pa.yaml", "-o", out, "--quiet")
    assert r.exit_code == 3, r.output
    assert "error:" not in r.output
    assert [ln for ln in r.stdout.splitlines() if ln.startswith("aborted: ")] == \
        ["aborted: link to the board lost at t = 0.1 s: no frame from the firmware"], r.output
    assert open_run(out).run_end["status"] == "aborted"


def test_the_flow_limit_advice_names_the_protocol_field():
    from artmouth.engine.core import _at_flow_limit
    from artmouth.signals import SignalBlock

    class Rig:
        def flow_limit_command_v(self):
            return 4.0

    block = SignalBlock(0, 25_000.0, {"command_v": np.full(10, 4.0)})
    text = _at_flow_limit(Rig(), block)
    assert text.count("safety.max_pressure_pa") == 2 and " max_pressure_pa" not in text, text


# ---------------------------------------------------------------- the live server: clients that leave
async def _subscribe_then_vanish(url, n_messages=20):
    import websockets

    ws = await websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None)
    address = "{}:{}".format(*ws.local_address[:2])
    while True:
        msg = json.loads(await ws.recv())
        if msg.get("op") == "advertise":
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": i + 1, "channelId": c["id"]} for i, c in enumerate(msg["channels"])]}))
            break
    got = 0
    while got < n_messages:
        if not isinstance(await ws.recv(), str):
            got += 1
    sock = ws.transport.get_extra_info("socket")
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))  # a reset, no close handshake
    ws.transport.abort()
    return address


@pytest.mark.realtime
def test_live_server_prints_one_line_per_client_that_leaves(capsys):
    """Today: every failed send to a gone client is a line ("Broken pipe"), hundreds per client."""
    pytest.importorskip("foxglove")
    pytest.importorskip("websockets")
    from artmouth.engine.live import LiveServer

    live = LiveServer(port=0, analysis=False)
    stop = threading.Event()
    channel = live._channels["events"]

    def pump():
        while not stop.is_set():
            for _ in range(200):
                channel.log(b'{"kind": "x", "t_s": 0}' * 50)
            time.sleep(0.001)

    pumper = threading.Thread(target=pump, daemon=True)
    pumper.start()
    try:
        addresses = asyncio.run(_gather(live.url))
        # keep sending until the server has noticed every client (one line each), then some more
        deadline = time.monotonic() + 20
        seen = ""
        while time.monotonic() < deadline and not all(a in seen for a in addresses):
            time.sleep(0.05)
            seen += capsys.readouterr().err
        time.sleep(0.5)
    finally:
        stop.set()
        pumper.join(5)
        live.close()
    seen += capsys.readouterr().err
    lines = [ln for ln in seen.splitlines() if ln.strip()]
    assert all(a in seen for a in addresses), seen
    for a in addresses:
        assert sum(a in ln for ln in lines) == 1, (a, "\n".join(lines[:10]), len(lines))
    assert len(lines) == len(addresses) and all(ln.startswith("warning: live view: ") for ln in lines), lines


async def _gather(url):
    return [await _subscribe_then_vanish(url) for _ in range(3)]


def test_the_sdk_log_is_one_line_per_client(capsys):
    """The SDK's records (its Python logger ``foxglove...``, as the Rust side sends them): 500 failed sends to
    one gone client are one ``warning:`` line; another client gets its own line."""
    pytest.importorskip("foxglove")
    import logging

    from artmouth.engine.live import LiveServer

    live = LiveServer(port=0, analysis=False)
    try:
        log = logging.getLogger("foxglove.websocket.connected_client.poller")
        for _ in range(500):
            log.error("Error sending message to client 127.0.0.1:40001: IO error: Broken pipe (os error 32)")
        log.error("Error receiving from client [::1]:40002: IO error: Connection reset by peer (os error 104)")
        log.error("Error receiving from client 127.0.0.1:40001: WebSocket protocol error: Connection reset")
    finally:
        live.close()
    lines = capsys.readouterr().err.splitlines()
    assert lines == ["warning: live view: Error sending message to client 127.0.0.1:40001: IO error: Broken pipe "
                     "(os error 32)", "warning: live view: Error receiving from client [::1]:40002: IO error: "
                     "Connection reset by peer (os error 104)"], lines
