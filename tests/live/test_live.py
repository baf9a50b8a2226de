"""The live view (artmouth/engine/live.py): a WebSocket client speaking the Foxglove
protocol connects during a real run, subscribes, and receives pressure telemetry
(the file's artmouth.Telemetry schema, decoded with it), events and live regimes."""

import asyncio
import json
import struct
import threading

import numpy as np
import pytest

pytest.importorskip("foxglove")
websockets = pytest.importorskip("websockets")
from fixtures.foxglove_ws import messages  # noqa: E402 - after the skips

SHORT = """\
version: 1
description: short up/down ramp for the live-view test
instrument: {model: recorder, fingering: G4, geometry: chamfered, acoustic: true}
controller: {type: adaptive-dither}
trajectory:
  - {type: hold, pressure_pa: 10.0, duration_s: 0.5}
  - {type: up_down_ramp, low_pa: 10.0, high_pa: 320.0, up_s: RAMP, down_s: RAMP}
recording: {acoustic: true}
safety: {max_pressure_pa: 1000.0, max_rate_pa_s: 100.0}
seed: 1
"""


def short_protocol(directory, ramp_s=5.0):
    p = directory / "short_live.yaml"
    p.write_text(SHORT.replace("RAMP", str(ramp_s)))
    return p


async def _client(url, got, subscribed, done):
    async with websockets.connect(url, subprotocols=["foxglove.sdk.v1"], max_size=None) as ws:
        channels, subs = {}, {}
        async for raw in messages(ws, done, poll_s=0.2):
            if isinstance(raw, dict):
                msg = raw
                if msg.get("op") == "status" and "Unknown channel" in msg.get("message", ""):
                    await asyncio.sleep(0.05)  # advertised a moment before it accepts subscriptions
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                        {"id": sid, "channelId": ch["id"]} for sid, ch in subs.items()
                        if str(ch["id"]) == msg["message"].rsplit(":", 1)[-1].strip()]}))
                if msg.get("op") == "advertise":
                    new = []
                    for ch in msg["channels"]:
                        channels[ch["id"]] = ch
                        sid = len(subs) + 1
                        subs[sid] = ch
                        new.append({"id": sid, "channelId": ch["id"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                    if {c["topic"] for c in subs.values()} >= {"/telemetry", "/regime", "/events"}:
                        subscribed.set()
                continue
            if raw[0] == 1:  # message data: opcode, subscription id, log time (ns), payload
                sid, log_ns = struct.unpack_from("<IQ", raw, 1)
                ch = subs.get(sid)
                if ch is not None:
                    got.setdefault(ch["topic"], []).append((log_ns, bytes(raw[13:]), ch))


@pytest.mark.realtime
def test_client_receives_pressure_regime_and_events_during_a_run(tmp_path):
    from artmouth.engine.live import LiveServer
    from artmouth.io import schemas as S
    from artmouth.protocol.loader import load_protocol
    from artmouth.runner import run_protocol

    live = LiveServer(port=0)
    assert live.host == "127.0.0.1"  # loopback unless asked
    got, subscribed, done = {}, threading.Event(), threading.Event()
    t = threading.Thread(target=lambda: asyncio.run(_client(live.url, got, subscribed, done)), daemon=True)
    t.start()
    try:
        from artmouth.engine.core import Subscriber

        class WaitForViewer(Subscriber):
            """Channels are advertised at the run's start: let the client subscribe
            before the first block (a viewer that comes late just misses the beginning)."""

            def start(self, doc):
                assert subscribed.wait(10.0), "the client did not subscribe"

        res = run_protocol(load_protocol(short_protocol(tmp_path)), output=tmp_path / "run.mcap",
                           subscribers=(live, WaitForViewer()))
        assert res.status == "complete" and res.exit_code == 0
        import time

        # the server sends asynchronously: wait until every message it published has
        # arrived (the run's last telemetry is published at its end, a moment ago)
        deadline = time.time() + 10
        while time.time() < deadline and (
                live._worker.is_alive() or len(got.get("/regime/transitions", [])) < 1
                or len(got.get("/telemetry", [])) < live.published["telemetry"]):
            time.sleep(0.1)
    finally:
        done.set()
        t.join(5)
        live.close()
    assert live.error is None, live.error
    assert {"/telemetry", "/regime", "/events"} <= got.keys(), got.keys()
    # pressure, decoded with the schema the server advertised (the file's)
    tele = got["/telemetry"]
    ch = tele[0][2]
    assert ch["schemaName"] == "artmouth.Telemetry" and ch["encoding"] == "protobuf"
    spec = S.MessageSpec.from_descriptor_set(__import__("base64").b64decode(ch["schema"]), "artmouth.Telemetry")
    codec = S.TelemetryCodec(spec)
    values = codec.decode_many([m for _, m, _ in tele])
    # 1 kHz of run time, averaged further when the simulation outruns real time
    assert len(values["t_s"]) == live.published["telemetry"], (len(values["t_s"]), live.published)
    assert len(values["t_s"]) > 200 and values["t_s"][-1] > 10 and np.all(np.diff(values["t_s"]) >= 0), \
        (values["t_s"][-1], live.dropped)
    assert np.nanmax(values["pm_measured_pa"]) > 250 and np.nanmax(values["target_pa"]) > 300
    assert np.nanmedian(np.abs(values["error_pa"])) < 5
    # the live analysis: the recorder sounds, regime 1 then 2, with theta
    regimes = [json.loads(m) for _, m, _ in got["/regime"]]
    assert {1, 2} <= {r["regime"] for r in regimes}
    assert max(r["theta"] for r in regimes) > 10
    changes = [json.loads(m) for _, m, _ in got["/regime/transitions"]]
    assert (0, 1) in {(c["from_regime"], c["to_regime"]) for c in changes}
    events = [json.loads(m)["kind"] for _, m, _ in got["/events"]]
    assert events, "no event received"
    # nothing logged was lost: the file is complete whatever the viewer did
    from artmouth.io import open_run

    run = open_run(tmp_path / "run.mcap")
    assert run.status == "complete"


def test_full_queue_drops_live_items_never_blocks():
    from artmouth.engine.live import LiveServer
    from artmouth.signals import CONTROL_SIGNALS, SignalBlock

    live = LiveServer(port=0, queue_items=2)
    try:
        live._signals = tuple(CONTROL_SIGNALS)  # no worker started: the queue only fills
        blk = SignalBlock(0, 25_000.0, {k: np.zeros(10) for k in CONTROL_SIGNALS})
        for _ in range(50):
            live.block(blk, 0)
        assert live.queue.qsize() == 2 and live.dropped == 48
    finally:
        live.close()


def test_layout_plots_what_the_live_server_publishes():
    """layouts/artmouth.json: every series and table names a served topic and a field of
    its schema (pressure, error, regime, events)."""
    from pathlib import Path

    from artmouth.engine import live as L
    from artmouth.io import schemas as S

    layout = json.loads((Path(__file__).resolve().parents[2] / "layouts" / "artmouth.json").read_text())
    refs = []

    def walk(x):
        if isinstance(x, dict):
            for k, v in x.items():
                if k in ("value", "topicPath") and isinstance(v, str) and v.startswith("/"):
                    refs.append(v)
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)

    walk(layout)
    fields = {"/telemetry": {f.name for f in S.telemetry_spec().fields},
              "/regime": set(L.REGIME_SCHEMA["properties"]),
              "/regime/transitions": set(L.TRANSITION_SCHEMA["properties"]), "/events": None}
    assert {"/telemetry.target_pa", "/telemetry.pm_measured_pa", "/telemetry.error_pa", "/regime.regime",
            "/events"} <= set(refs)
    for r in refs:
        topic, _, field = r.partition(".") if not r.startswith("/regime/") else (r, "", "")
        assert topic in fields, r
        if field:
            assert field in fields[topic], r


@pytest.mark.realtime
def test_protocol_run_live_option(tmp_path):
    from click.testing import CliRunner

    from artmouth.commands.protocol import protocol

    res = CliRunner().invoke(protocol, ["run", str(short_protocol(tmp_path, ramp_s=3.5)), "-o",
                                        str(tmp_path / "r.mcap"), "--live", "--port", "0", "--quiet"])
    assert res.exit_code == 0, res.output
    assert "live: ws://127.0.0.1:" in res.output and "complete" in res.output
