"""A live view for people: pacing at the rig's speed, holding the start for a viewer, and one line per
refused client.

A raw WebSocket client (``websockets``, literal 127.0.0.1) speaks the Foxglove protocol: it subscribes to
every advertised channel and keeps each message's log time. The rates are read from those timestamps.
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import struct
import threading
import time

import numpy as np
import pytest

pytest.importorskip("foxglove")
websockets = pytest.importorskip("websockets")
from fixtures.foxglove_ws import messages  # noqa: E402 - after the skips

HOLD = """\
version: 1
description: a short hold for the live-view pacing tests
instrument: {model: recorder, fingering: G4, geometry: chamfered, acoustic: true}
controller: {type: adaptive-dither}
trajectory:
  - {type: hold, pressure_pa: 300.0, duration_s: DURATION}
recording: {acoustic: true}
safety: {max_pressure_pa: 1000.0, watchdog_s: WATCHDOG}
seed: 1
"""


def hold_protocol(directory, duration_s=2.0, watchdog_s=2.0):
    p = directory / "hold_live.yaml"
    p.write_text(HOLD.replace("DURATION", str(duration_s)).replace("WATCHDOG", str(watchdog_s)))
    return p


class Viewer:
    """A Foxglove WebSocket client in a thread: subscribes to every channel it is advertised (after
    ``delay_s``); ``got[topic]`` is the list of (log time ns, payload)."""

    def __init__(self, url: str, delay_s: float = 0.0, subprotocol: str = "foxglove.sdk.v1"):
        self.url, self.delay_s, self.subprotocol = url, delay_s, subprotocol
        self.got: dict[str, list[tuple[int, bytes]]] = {}
        self.subscribed_at: float | None = None
        self.done = threading.Event()
        self.thread = threading.Thread(target=lambda: asyncio.run(self._run()), daemon=True)
        self.thread.start()

    async def _run(self) -> None:
        async with websockets.connect(self.url, subprotocols=[self.subprotocol], max_size=None) as ws:
            subs: dict[int, str] = {}
            async for msg in messages(ws, self.done):
                if isinstance(msg, dict):
                    if msg.get("op") == "advertise":
                        await asyncio.sleep(self.delay_s)
                        new = []
                        for ch in msg["channels"]:
                            subs[len(subs) + 1] = ch["topic"]
                            new.append({"id": len(subs), "channelId": ch["id"]})
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                        self.subscribed_at = time.perf_counter()
                    continue
                if msg[0] == 1:  # message data: opcode, subscription id, log time (ns), payload
                    sid, log_ns = struct.unpack_from("<IQ", msg, 1)
                    if sid in subs:
                        self.got.setdefault(subs[sid], []).append((log_ns, msg[13:]))

    def close(self) -> None:
        self.done.set()
        self.thread.join(5)


def _wait_for_all(live, viewer, timeout_s=10.0) -> None:
    """Until every telemetry message the server published has arrived."""
    deadline = time.time() + timeout_s
    while time.time() < deadline and (live._worker.is_alive() or
                                      len(viewer.got.get("/telemetry", [])) < live.published["telemetry"]):
        time.sleep(0.05)


@pytest.mark.realtime
def test_realtime_run_paces_wall_time_and_messages_per_simulated_second(tmp_path):
    """--realtime: 2 s of run take 2 s (+ the 0.1 s closing log) of wall time, and the viewer gets 1000
    telemetry messages and one regime message per detection frame per second of run (10 %)."""
    from artmouth.engine.core import Subscriber
    from artmouth.engine.live import LiveServer
    from artmouth.engine.pacing import Pacer
    from artmouth.protocol.loader import load_protocol
    from artmouth.runner import run_protocol

    live = LiveServer(port=0, pace=1.0, wait_for_viewer=True, viewer_timeout_s=30.0)
    viewer = Viewer(live.url)
    first_block: list[float] = []

    class FirstBlock(Subscriber):
        def block(self, block, segment):
            if not first_block:
                first_block.append(time.perf_counter())

    try:
        res = run_protocol(load_protocol(hold_protocol(tmp_path, duration_s=2.0)), output=tmp_path / "run.mcap",
                           subscribers=(Pacer(1.0), live, FirstBlock()))
        _wait_for_all(live, viewer)
    finally:
        viewer.close()
        live.close()
    assert res.status == "complete" and live.error is None, (res.reason, live.error)
    # the start was held for the viewer: no block before it subscribed
    assert viewer.subscribed_at is not None and first_block[0] >= viewer.subscribed_at
    # wall time tracks simulated time: 2 s + 0.1 s closing log at real speed
    assert res.wall_s == pytest.approx(res.duration_s + 0.1, rel=0.10), res.wall_s
    tele = np.array([t for t, _ in viewer.got["/telemetry"]], np.int64)
    span_s = (tele[-1] - tele[0]) * 1e-9
    assert span_s == pytest.approx(2.1, abs=0.01)  # the run's 2 s and its 0.1 s closing log, in run time
    assert (len(tele) - 1) / span_s == pytest.approx(1000.0, rel=0.10)  # 1 kHz: every millisecond of run
    regime = np.array([t for t, _ in viewer.got["/regime"]], np.int64)
    frames_hz = live.frames_hz  # the analysis's hop: about 100 frames per second of run
    assert 50 <= frames_hz <= 200, frames_hz
    every = int(np.ceil(frames_hz / live.max_regime_hz))
    rate = (len(regime) - 1) / ((regime[-1] - regime[0]) * 1e-9)
    assert rate == pytest.approx(frames_hz / every, rel=0.10), (rate, frames_hz, every)


@pytest.mark.realtime
def test_speed_multiple_decimates_by_the_known_pace(tmp_path):
    """--speed 2: the wall time is half the run's (never less: pacing never runs ahead); telemetry averaged
    over 2 ms (500 per second of run, 1000 per wall second)."""
    from artmouth.engine.live import LiveServer
    from artmouth.engine.pacing import Pacer
    from artmouth.protocol.loader import load_protocol
    from artmouth.runner import run_protocol

    live = LiveServer(port=0, pace=2.0, wait_for_viewer=True, viewer_timeout_s=30.0, analysis=False)
    viewer = Viewer(live.url)
    try:
        res = run_protocol(load_protocol(hold_protocol(tmp_path, duration_s=3.0)), output=tmp_path / "run.mcap",
                           subscribers=(Pacer(2.0), live))
        _wait_for_all(live, viewer)
    finally:
        viewer.close()
        live.close()
    assert res.status == "complete"
    paced = (res.duration_s + 0.1) / 2.0
    assert paced * 0.99 <= res.wall_s <= paced * 1.10, res.wall_s
    tele = np.array([t for t, _ in viewer.got["/telemetry"]], np.int64)
    assert (len(tele) - 1) / ((tele[-1] - tele[0]) * 1e-9) == pytest.approx(500.0, rel=0.10)


@pytest.mark.realtime
def test_waiting_longer_than_the_watchdog_does_not_trip_it(tmp_path):
    """The stall watchdog (0.3 s here) is not armed while the start waits 1 s for the viewer."""
    from artmouth.engine.live import LiveServer
    from artmouth.protocol.loader import load_protocol
    from artmouth.runner import run_protocol

    live = LiveServer(port=0, wait_for_viewer=True, viewer_timeout_s=30.0, analysis=False)
    viewer = Viewer(live.url, delay_s=1.0)
    t0 = time.perf_counter()
    try:
        res = run_protocol(load_protocol(hold_protocol(tmp_path, duration_s=0.5, watchdog_s=0.3)),
                           output=tmp_path / "run.mcap", subscribers=(live,))
    finally:
        viewer.close()
        live.close()
    assert time.perf_counter() - t0 >= 1.0  # it did wait
    assert res.status == "complete", res.reason


@pytest.mark.realtime
def test_ctrl_c_while_waiting_ends_interrupted_with_the_file_finished(tmp_path):
    from artmouth.engine.interrupts import StopFlag
    from artmouth.engine.live import LiveServer
    from artmouth.io import open_run
    from artmouth.protocol.loader import load_protocol
    from artmouth.runner import run_protocol

    flag = StopFlag()
    flag.guard()
    live = LiveServer(port=0, wait_for_viewer=True, analysis=False)  # no timeout: only the signal ends it
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        res = run_protocol(load_protocol(hold_protocol(tmp_path)), output=tmp_path / "run.mcap",
                           subscribers=(live,), stop=flag)
    finally:
        timer.cancel()
        flag.uninstall()
        live.close()
    assert res.status == "interrupted" and res.exit_code == 130, (res.status, res.reason)
    assert res.duration_s == 0.0  # nothing of the trajectory ran
    run = open_run(tmp_path / "run.mcap")  # finished: readable, with its end
    kinds = list(run.events()["kind"])
    assert run.status == "interrupted" and "interrupted" in kinds and "fail_safe" in kinds, kinds


@pytest.mark.realtime
def test_no_viewer_in_time_is_one_error_line_exit_2(tmp_path):
    from click.testing import CliRunner

    from artmouth.cli import main
    from artmouth.io import open_run

    out = tmp_path / "r.mcap"
    res = CliRunner().invoke(main, ["protocol", "run", str(hold_protocol(tmp_path)), "-o", str(out), "--live",
                                    "--port", "0", "--wait-for-viewer", "--viewer-timeout", "0.5", "--quiet"])
    assert res.exit_code == 2, res.output
    errors = [line for line in res.output.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "--viewer-timeout 0.5 s: no Foxglove client subscribed" in errors[0], res.output
    assert "Traceback" not in res.output and str(out) in errors[0]
    assert open_run(out).status == "aborted"  # the file is finished and says why nothing ran


def test_viewer_options_need_their_companions(tmp_path):
    from click.testing import CliRunner

    from artmouth.cli import main

    p = str(hold_protocol(tmp_path))
    for args, name in ((["--wait-for-viewer"], "--wait-for-viewer"),
                       (["--live", "--viewer-timeout", "3"], "--viewer-timeout"),
                       (["--live", "--wait-for-viewer", "--viewer-timeout", "-1"], "--viewer-timeout"),
                       (["--live", "--wait-for-viewer", "--viewer-timeout", "nan"], "--viewer-timeout"),
                       (["--speed", "0"], "--speed"), (["--speed", "inf"], "--speed"),
                       (["--speed", "0.01"], "--speed"),  # a 40 ms block would wait 4 s > half the watchdog
                       (["--realtime", "--speed", "3"], "--speed")):
        res = CliRunner().invoke(main, ["protocol", "run", p, "-o", str(tmp_path / "x.mcap"), *args])
        assert res.exit_code == 2, (args, res.output)
        lines = res.output.strip().splitlines()
        assert lines[-1].startswith(f"error: {name}") and "Traceback" not in res.output, (args, res.output)
        assert not (tmp_path / "x.mcap").exists()


@pytest.mark.realtime
def test_a_refused_handshake_is_one_line_per_client(capfd):
    """Clients offering the legacy foxglove.websocket.v1 (or another subprotocol) are refused (HTTP 400) by
    foxglove-sdk 0.30; a client retrying from new ports is one warning naming the subprotocol, not a flood."""
    from artmouth.engine import live as L

    L._SDK_LOG.reported.clear()
    server = L.LiveServer(port=0, analysis=False)
    url = f"ws://127.0.0.1:{server.port}"

    async def attempt(sub):
        try:
            async with websockets.connect(url, subprotocols=[sub], open_timeout=5) as ws:
                return ws.subprotocol
        except websockets.InvalidStatus as e:
            return e.response.status_code

    try:
        refused = [asyncio.run(attempt(s)) for s in [L.LEGACY_SUBPROTOCOL] * 4 + ["bogus.v9"]]
        accepted = asyncio.run(attempt(L.SUBPROTOCOL))
        time.sleep(0.5)  # the SDK logs from its own thread
    finally:
        server.close()
    assert refused == [400] * 5 and accepted == L.SUBPROTOCOL
    err = capfd.readouterr().err
    lines = [line for line in err.splitlines() if "handshake" in line]
    assert len(lines) == 1, err
    assert lines[0].startswith("warning: live view:") and L.SUBPROTOCOL in lines[0] and "127.0.0.1" in lines[0]


def test_one_line_per_client_keys(capsys):
    """The log handler: handshake refusals once per host, other client messages once per connection."""
    import logging

    from artmouth.engine import live as L

    h = L._OneLinePerClient()
    rec = lambda msg: logging.LogRecord("foxglove", logging.ERROR, __file__, 1, msg, None, None)  # noqa: E731
    for port in (1000, 1001, 1002):
        h.emit(rec(f"Dropping client 10.0.0.2:{port}: handshake failed"))
    h.emit(rec("Dropping client [::1]:5: handshake failed"))
    for _ in range(3):
        h.emit(rec("Send failed to client 10.0.0.2:1000: Broken pipe"))
    h.emit(rec("Send failed to client 10.0.0.2:1001: Broken pipe"))
    h.emit(rec("server started"))
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 5, err
    assert sum("handshake" in e for e in err) == 2 and sum("Broken pipe" in e for e in err) == 2


@pytest.mark.realtime
def test_the_engine_keeps_the_link_alive_while_waiting_and_a_timeout_ends_every_subscriber():
    """The hold calls the rig's keep_alive() every 0.1 s; a refusal (the timeout) reaches every started
    subscriber as an aborted Stop with its reason, after the valve was commanded to its fail-safe state."""
    from artmouth.engine.core import Subscriber, run
    from artmouth.engine.live import LiveServer, ViewerTimeout
    from artmouth.experiments.plans import protocol_for
    from artmouth.protocol.plan import make_plan
    from artmouth.regulate import controller_preset
    from artmouth.regulate import targets as tg
    from artmouth.rig import RigParameters
    from artmouth.rig.factory import make_rig

    plan = make_plan(protocol_for(RigParameters(), controller_preset("adaptive"), tg.constant(100.0, 0.1)))
    rig = make_rig(plan, 0)
    kept: list[float] = []
    closed: list[bool] = []
    rig.keep_alive = lambda: kept.append(time.monotonic())
    close = rig.close_valve
    rig.close_valve = lambda: (closed.append(True), close())[1]

    class Last(Subscriber):
        doc = None
        blocks = 0

        def block(self, block, segment):
            self.blocks += 1

        def stop(self, doc):
            self.doc = doc

    last = Last()
    live = LiveServer(port=0, wait_for_viewer=True, viewer_timeout_s=0.6, analysis=False)
    try:
        with pytest.raises(ViewerTimeout, match="no Foxglove client subscribed"):
            run(plan, rig, [live, last])
    finally:
        live.close()
    assert 4 <= len(kept) <= 7, kept  # every 0.1 s over 0.6 s
    assert closed and last.blocks == 0
    assert last.doc.status == "aborted" and "--viewer-timeout 0.6 s" in last.doc.reason


@pytest.mark.slow
@pytest.mark.qemu
@pytest.mark.realtime
def test_a_pil_run_waits_longer_than_its_link_timeout_for_the_viewer(tmp_path):
    """The firmware in QEMU (semihosting, link timeout 2 s) holds 3 s for the viewer, then runs whole."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "firmware"))
    from fw_helpers import skip_unless

    from artmouth.engine.live import LiveServer
    from artmouth.protocol.loader import load_protocol
    from artmouth.runner import run_protocol

    skip_unless("pil-sh")
    live = LiveServer(port=0, wait_for_viewer=True, viewer_timeout_s=60.0, analysis=False)
    viewer = Viewer(live.url, delay_s=3.0)
    t0 = time.perf_counter()
    try:
        res = run_protocol(load_protocol(hold_protocol(tmp_path, duration_s=0.2)), output=tmp_path / "r.mcap",
                           target="pil", subscribers=(live,))
    finally:
        viewer.close()
        live.close()
    assert time.perf_counter() - t0 > 3.0
    assert res.status == "complete" and res.exit_code == 0, res.reason
