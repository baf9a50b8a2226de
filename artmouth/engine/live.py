"""Live view of a run: a Foxglove WebSocket server fed by an engine subscriber.

``artmouth protocol run FILE --live [--port 8765] [--host 127.0.0.1]`` adds a
:class:`LiveServer` to the run's subscribers. It serves, with the Foxglove SDK
(``foxglove-sdk``), the topics of the run file with the file's own schemas:

* ``/telemetry`` (``artmouth.Telemetry``, protobuf): the control signals (target and
  measured pressure, command, K-hat, ki, ...) and the tracking error, averaged per
  millisecond of run time (1 kHz), exactly as in the file;
* ``/events`` (``artmouth.Event``, JSON): segment starts and ends, faults, trips, ...;

and the live analysis (:mod:`artmouth.engine.analysis_subscriber`):

* ``/regime`` (``artmouth.Regime``, JSON): per detection frame (about 100 per second
  of run), the current regime (pipe mode, 0 = silent), theta and the frame's Pm;
* ``/regime/transitions`` (``artmouth.RegimeTransition``, JSON): each regime change.

A real rig runs in real time: 1000 telemetry and ~100 regime messages per second. A
simulation runs faster; then the telemetry is averaged over several milliseconds and
regime frames are skipped so that at most ``max_telemetry_hz`` and ``max_regime_hz``
messages leave per wall-clock second (a screen shows no more), which keeps the live
worker's share of the CPU small. Message log times are run times (ns since the run's
start, offset by the wall clock at the start) so that a plot's time axis is the run's.
Layout: ``layouts/artmouth.json``.

Pacing and waiting (``--realtime``, ``--speed X``, ``--wait-for-viewer``): a paced run
(:mod:`artmouth.engine.pacing`) tells the server its speed (``pace``), so the telemetry is
decimated by the known pace rather than a measured one: at real time, 1000 telemetry and one
regime message per detection frame go out per second of run. With ``wait_for_viewer`` the
server holds the run's start (:meth:`LiveServer.hold_start`, after the MCAP file is open and
before the first block, the watchdog not yet armed) until a client subscribes to one of its
channels, or SIGINT/SIGTERM (the run then ends ``interrupted``, its file finished), or
``viewer_timeout_s`` passes (:class:`ViewerTimeout`: one error line, exit 2).

The WebSocket subprotocol is the SDK's: foxglove-sdk 0.30 accepts ``foxglove.sdk.v1`` only
and refuses the legacy ``foxglove.websocket.v1`` (and a client offering none) with HTTP 400.
The SDK logs every refused handshake; here it is one warning per client host (a viewer that
retries from new ports every second would otherwise flood the terminal), naming the
subprotocol to use.

What never happens: slowing the control loop or losing logged data. The engine thread
only puts the block on a bounded queue (``put_nowait``; when the queue is full the
item is dropped and counted; the live analysis then restarts at the next block, keeping
the regime it knew); a worker
thread drains the queue, decimates, analyses and logs to the server, which keeps a
bounded backlog per client and drops its oldest messages for a slow one. The MCAP
file is written by its own subscriber, independently. Binding is loopback unless a
host is given explicitly.
"""

from __future__ import annotations

import json
import logging
import queue
import re
import sys
import threading
import time
from types import ModuleType
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from artmouth.engine.analysis_subscriber import AnalysisSubscriber
from artmouth.engine.core import Start, Stop, Subscriber
from artmouth.errors import ArtmouthError
from artmouth.signals import SignalBlock

if TYPE_CHECKING:
    from collections.abc import Callable

    from artmouth.acoustics.stream import LiveFrame, LiveTransition
    from artmouth.engine.interrupts import StopFlag

#: the WebSocket subprotocol the Foxglove SDK's server accepts (foxglove-sdk 0.30: this one only)
SUBPROTOCOL = "foxglove.sdk.v1"
LEGACY_SUBPROTOCOL = "foxglove.websocket.v1"  #: refused by foxglove-sdk 0.30 (HTTP 400)


class ViewerTimeout(ArtmouthError):
    """--wait-for-viewer: no client subscribed within --viewer-timeout."""

REGIME_TOPIC = "/regime"
REGIME_TRANSITIONS_TOPIC = "/regime/transitions"
REGIME_SCHEMA = {
    "title": "artmouth.Regime",
    "description": "Live regime estimate of one analysis frame (causal; the offline analysis of "
                   "the file is the reference).",
    "type": "object",
    "properties": {
        "t_s": {"type": "number", "description": "frame centre, time since run start (s)"},
        "regime": {"type": "integer", "description": "pipe mode sounding, 0 = silent"},
        "theta": {"type": "number", "description": "dimensionless jet velocity Uj/(f1 W)"},
        "pm_pa": {"type": "number", "description": "mouth pressure averaged over the frame (Pa)"},
        "amplitude_pa": {"type": "number", "description": "amplitude of the regime's line (Pa)"},
    },
    "required": ["t_s", "regime", "theta"],
}
TRANSITION_SCHEMA = {
    "title": "artmouth.RegimeTransition",
    "description": "A regime change seen live (new regime steady for min_run_s), dated at its start.",
    "type": "object",
    "properties": {
        "t_s": {"type": "number"}, "from_regime": {"type": "integer"}, "to_regime": {"type": "integer"},
        "theta": {"type": "number"}, "pm_pa": {"type": "number"}, "direction": {"type": "string"},
    },
    "required": ["t_s", "from_regime", "to_regime", "theta"],
}


def _foxglove() -> ModuleType:
    try:
        import foxglove
    except ImportError:
        raise ArtmouthError("--live needs the Foxglove SDK: pip install foxglove-sdk") from None
    _quiet_sdk_log()
    return foxglove


class _OneLinePerClient(logging.Handler):
    """The Foxglove SDK's log (Python ``logging``, logger ``foxglove``) on stderr as ``warning: live view: ...``,
    one line per client at most: a viewer that leaves while messages go out to it makes the SDK log every
    failed send ("Broken pipe"), thousands of lines."""

    _CLIENT = re.compile(r"client (\[[^\]]*\]|[^\s\[\]:]+):(\d+)")

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.reported: set[str] = set()

    def emit(self, record: logging.LogRecord) -> None:
        try:
            message = " ".join(record.getMessage().split())
            m = self._CLIENT.search(message)
            if m is not None:
                # a refused handshake: once per host (a viewer retries from a new port every second);
                # anything else once per connection (host:port)
                # the SDK's refusal reads "...: handshake failed"; a dropped connection's "reset without
                # closing handshake" is not a refusal
                handshake = "handshake failed" in message.lower()
                key = f"handshake {m.group(1)}" if handshake else f"{m.group(1)}:{m.group(2)}"
                if key in self.reported:
                    return
                self.reported.add(key)
                if handshake:
                    message += (f" (this server accepts the WebSocket subprotocol {SUBPROTOCOL} only, not the "
                                f"legacy {LEGACY_SUBPROTOCOL}: use a Foxglove app that speaks {SUBPROTOCOL}; "
                                "further refusals from this host are not shown)")
            sys.stderr.write(f"warning: live view: {message}\n")
        except Exception:  # noqa: BLE001 - logging must never fail the server's thread
            self.handleError(record)


_SDK_LOG = _OneLinePerClient()


def _quiet_sdk_log() -> None:
    """Route the SDK's log through :class:`_OneLinePerClient` (once per process)."""
    logger = logging.getLogger("foxglove")
    if _SDK_LOG not in logger.handlers:
        logger.addHandler(_SDK_LOG)
        logger.propagate = False  # not also through the root logger's handlers (or Python's last resort)


class LiveServer(Subscriber):
    """Serves a run live over a Foxglove WebSocket (see the module docstring).

    The server starts at construction (so that its address can be shown before the
    run); ``port=0`` picks a free port (:attr:`port`). ``queue_items`` bounds what waits
    for the worker; ``dropped`` counts what a full queue refused. ``pace``: the run's known
    speed (run s per wall s, a paced run), else measured. ``wait_for_viewer``: hold the run's
    start until a client subscribes, at most ``viewer_timeout_s`` (s; None: no limit).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 8765, *, queue_items: int = 256,
                 backlog_messages: int = 4096, analysis: bool = True, name: str = "artmouth",
                 max_telemetry_hz: float = 1000.0, max_regime_hz: float = 100.0, pace: float | None = None,
                 wait_for_viewer: bool = False, viewer_timeout_s: float | None = None):
        fg = _foxglove()
        self._fg = fg
        self.host = host
        self.context = fg.Context()
        self._make_channels()
        self.subscribed = threading.Event()  #: set when a client first subscribes to a channel
        self.holds_start = bool(wait_for_viewer)
        self.viewer_timeout_s = viewer_timeout_s
        self.pace = pace
        try:
            self.server = fg.start_server(name=name, host=host, port=port, context=self.context,
                                          message_backlog_size=backlog_messages,
                                          server_listener=_Subscriptions(self.subscribed))
        except Exception as e:  # the SDK raises its own error types (address in use, ...)
            raise ArtmouthError(f"--live: cannot serve on {host}:{port}: {e}") from None
        self.port = int(self.server.port)
        #: ("start", Start), ("block", SignalBlock, segment), ("event", kind, t_s, fields), ("stop", Stop); None ends
        self.queue: queue.Queue[tuple[Any, ...] | None] = queue.Queue(maxsize=queue_items)
        self.dropped = 0
        self.published = {"telemetry": 0, "events": 0, "regime": 0, "transitions": 0}
        self.analysis = AnalysisSubscriber(self._on_frame, self._on_transition) if analysis else None
        self.max_telemetry_hz, self.max_regime_hz = max_telemetry_hz, max_regime_hz
        # worker batches: up to 2 s of run, waiting at most 50 ms of wall time for 1 s of it
        self.min_batch_s, self.max_batch_s, self.max_wait_s = 1.0, 2.0, 0.05
        self._wall0: tuple[float, float] | None = None  #: wall time and run time (s) of the first telemetry
        self._speed = 1.0 if pace is None else float(pace)  # run s per wall s (a simulation outruns real time)
        self._frame_count = 0
        self.frames_hz: float | None = None  #: detection frames per second of run (the live analysis's hop)
        self._t0_ns = 0
        self._worker: threading.Thread | None = None
        self.error: str | None = None

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    # ------------------------------------------------------------------ engine thread
    def hold_start(self, keep_alive: Callable[[], None], stop: StopFlag) -> None:
        """Wait until a client subscribes (or a signal arrives); :class:`ViewerTimeout` after
        ``viewer_timeout_s``. ``keep_alive`` is called every 0.1 s (a board's link)."""
        t0 = time.monotonic()
        last_kept = t0
        while not self.subscribed.wait(0.02) and not stop.set:
            now = time.monotonic()
            if self.viewer_timeout_s is not None and now - t0 >= self.viewer_timeout_s:
                raise ViewerTimeout(f"--viewer-timeout {self.viewer_timeout_s:g} s: no Foxglove client "
                                    f"subscribed to {self.url} in that time (subprotocol {SUBPROTOCOL}); "
                                    "nothing was run")
            if now - last_kept >= 0.1:
                keep_alive()
                last_kept = now

    def _put(self, item: tuple[Any, ...]) -> None:
        try:
            self.queue.put_nowait(item)
        except queue.Full:
            self.dropped += 1

    def _make_channels(self) -> None:
        """The channels, created before any viewer connects (a channel added while a
        client is connected can be advertised before the server accepts subscriptions
        to it); /telemetry has the schema of a file keeping every control signal."""
        from artmouth.io import schemas as S
        from artmouth.signals import CONTROL_SIGNALS

        fg = self._fg
        self._signals = tuple(CONTROL_SIGNALS)
        spec = S.telemetry_spec(self._signals)
        self._codec = S.TelemetryCodec(spec)
        self._channels = {
            "telemetry": fg.Channel(S.TELEMETRY_TOPIC, context=self.context, message_encoding="protobuf",
                                    schema=fg.Schema(name=spec.full_name, encoding="protobuf",
                                                     data=spec.descriptor_set())),
            "events": fg.Channel(S.EVENTS_TOPIC, context=self.context, message_encoding="json",
                                 schema=fg.Schema(name=S.EVENT_SCHEMA_NAME, encoding="jsonschema",
                                                  data=S.EVENT_JSON_SCHEMA)),
            "regime": fg.Channel(REGIME_TOPIC, context=self.context, schema=REGIME_SCHEMA),
            "transitions": fg.Channel(REGIME_TRANSITIONS_TOPIC, context=self.context,
                                      schema=TRANSITION_SCHEMA),
        }

    def start(self, doc: Start) -> None:
        self._t0_ns = time.time_ns()
        self._worker = threading.Thread(target=self._drain, name="artmouth-live", daemon=True)
        self._worker.start()
        self._put(("start", doc))

    def block(self, block: SignalBlock, segment: int | None) -> None:
        # a block is a value (a rig hands out new arrays per block, no subscriber writes
        # to them): passed on as it is, so the engine thread pays one put_nowait
        self._put(("block", block, segment))

    def event(self, kind: str, t_s: float, fields: dict[str, Any]) -> None:
        self._put(("event", kind, t_s, dict(fields)))

    def stop(self, doc: Stop) -> None:
        # the run has ended, the engine no longer waits on us: the end of the run and
        # the worker's sentinel wait (briefly) for room rather than being dropped
        for item in (("stop", doc), None):
            try:
                self.queue.put(item, timeout=1.0)
            except queue.Full:
                self.dropped += 1
        if self._worker is not None:
            self._worker.join(timeout=5.0)

    def close(self) -> None:
        """Stop serving (after the run, once a viewer has had the last messages)."""
        try:
            self.server.stop()
        except Exception:  # pragma: no cover - best effort at shutdown
            pass

    # ------------------------------------------------------------------ worker thread
    def _log_time(self, t_s: float) -> int:
        return self._t0_ns + int(round(t_s * 1e9))

    def _drain(self) -> None:
        pending = None
        while True:
            item = pending if pending is not None else self.queue.get()
            pending = None
            if item is None:
                return
            try:
                kind = item[0]
                if kind == "block":
                    # blocks waiting in the queue are joined: the work per call is what
                    # costs, so a worker that fell behind catches up
                    block, segment = item[1], item[2]
                    parts = [block]
                    # at least min_batch_s of run or max_wait_s of wall time per batch: the work
                    # per call is what costs; a real-time run waits at most max_wait_s
                    deadline = time.perf_counter() + self.max_wait_s
                    n_min = self.min_batch_s * block.control_rate_hz
                    n_max = self.max_batch_s * block.control_rate_hz
                    total = block.n
                    while block.n and total < n_max:
                        wait = deadline - time.perf_counter() if total < n_min else 0.0
                        try:
                            nxt = self.queue.get(timeout=wait) if wait > 0 else self.queue.get_nowait()
                        except queue.Empty:
                            break
                        if nxt is not None and nxt[0] == "block" and nxt[2] == segment and \
                                nxt[1].start_index == parts[-1].start_index + parts[-1].n and \
                                nxt[1].acoustic_rate_hz == block.acoustic_rate_hz:
                            parts.append(nxt[1])
                            total += nxt[1].n
                        else:
                            pending = nxt
                            break
                    block = _join(parts) if len(parts) > 1 else block
                    self._telemetry(block)
                    if self.analysis is not None:
                        self.analysis.block(block, segment)
                elif kind == "event":
                    _, k, t_s, fields = item
                    msg = {"kind": k, "t_s": float(t_s), **fields}
                    self._channels["events"].log(json.dumps(msg, default=str).encode(),
                                                 log_time=self._log_time(t_s))
                    self.published["events"] += 1
                elif kind == "start" and self.analysis is not None:
                    self.analysis.start(item[1])
                elif kind == "stop" and self.analysis is not None:
                    self.analysis.stop(item[1])
            except Exception as e:  # the live view must never end the run
                self.error = f"{type(e).__name__}: {e}"

    def _telemetry(self, block: SignalBlock) -> None:
        """Per-millisecond means of the block's control signals (the file's /telemetry);
        when the run goes faster than real time (a simulation), means over ``stride``
        ms so that at most ``max_telemetry_hz`` messages go out per wall second."""
        n = block.n
        if not n:
            return
        rate = block.control_rate_hz
        t_end = (block.start_index + n) / rate
        now = time.perf_counter()
        if self.pace is not None:  # a paced run: its speed is known
            pass
        elif self._wall0 is None:
            self._wall0 = (now, t_end)  # when the first block's data arrived: its end
        elif now > self._wall0[0]:
            self._speed = max(1.0, (t_end - self._wall0[1]) / (now - self._wall0[0]))
        stride = max(1, int(np.ceil(self._speed * 1000.0 / self.max_telemetry_hz)))
        i = block.start_index + np.arange(n)
        ms = np.floor(i * 1000.0 / rate).astype(np.int64)
        ms = ms[0] + ((ms - ms[0]) // stride) * stride  # bins of ``stride`` ms from the block's start
        starts = np.flatnonzero(np.r_[True, ms[1:] != ms[:-1]])
        counts = np.diff(np.r_[starts, n])
        values = {"t_s": ms[starts] / 1000.0}
        for k, v in block.control.items():
            values[k] = np.add.reduceat(np.asarray(v, np.float64), starts) / counts
        if "target_pa" in values and "pm_measured_pa" in values:
            values["error_pa"] = values["target_pa"] - values["pm_measured_pa"]
        data = self._codec.encode_many(values)
        size = self._codec.message_size
        ch = self._channels["telemetry"]
        for j, t in enumerate(values["t_s"]):
            ch.log(data[j * size:(j + 1) * size], log_time=self._log_time(t))
        self.published["telemetry"] += len(values["t_s"])

    def _on_frame(self, f: LiveFrame) -> None:
        self._frame_count += 1
        analysis = cast(AnalysisSubscriber, self.analysis)  # frames come from the live analysis
        frames_hz = 1.0 / max(analysis.analyzer.hop_s, 1e-6) if analysis.analyzer else 100.0
        self.frames_hz = frames_hz
        every = max(1, int(np.ceil(self._speed * frames_hz / self.max_regime_hz)))
        if self._frame_count % every:
            return
        self._channels["regime"].log({"t_s": f.t_s, "regime": int(f.regime), "theta": float(f.theta),
                                      "pm_pa": float(f.pm_pa), "amplitude_pa": float(f.amplitude_pa)},
                                     log_time=self._log_time(f.t_s))
        self.published["regime"] += 1

    def _on_transition(self, tr: LiveTransition) -> None:
        self._channels["transitions"].log(tr.to_dict(), log_time=self._log_time(tr.t_s))
        self.published["transitions"] += 1


class _Subscriptions:
    """The SDK's server listener (``foxglove.websocket.ServerListener``'s methods: the SDK calls each one
    that applies): sets ``event`` when a client subscribes to a channel; the rest are no-ops."""

    def __init__(self, event: threading.Event):
        self.event = event

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.event.set()

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        return None

    def on_client_advertise(self, client: Any, channel: Any) -> None:
        return None

    def on_client_unadvertise(self, client: Any, client_channel_id: int) -> None:
        return None

    def on_message_data(self, client: Any, client_channel_id: int, data: bytes) -> None:
        return None


def _join(parts: list[SignalBlock]) -> SignalBlock:
    """Consecutive blocks as one."""
    first = parts[0]
    control = {k: np.concatenate([p.control[k] for p in parts]) for k in first.control}
    acoustic = {k: np.concatenate([p.acoustic[k] for p in parts]) for k in first.acoustic}
    return SignalBlock(first.start_index, first.control_rate_hz, control, first.acoustic_start_index,
                       first.acoustic_rate_hz, acoustic)
