"""The run engine: the one loop that drives a rig through a plan and streams documents.

``run(plan, rig, subscribers)`` is the only place where a rig is advanced. It
emits, in order, a :class:`Start` document, the signal blocks (each tagged with
its trajectory segment, ``None`` for the closing log), events (segment start and
end, injected faults, trips, warnings, the fail-safe state) and a :class:`Stop`
document. Whatever consumes a run (the MCAP log, statistics, a progress display,
an in-memory collector) is a :class:`Subscriber` (the bluesky pattern: a
RunEngine executes plans, callbacks consume documents).

The engine knows the rig only through :class:`artmouth.rig.interface.Rig` and the
capability protocols beside it (:class:`~artmouth.rig.interface.Presets`,
:class:`~artmouth.rig.interface.InjectsFaults`, :class:`~artmouth.rig.interface.KeepsAlive`),
checked with ``isinstance`` before the run starts: a plan that needs a capability the
rig has not is refused with nothing started. Its own
checks decide how a run ends: the rig's safety trip, the regulation-lost
monitor, the watchdog on a stalled loop, and SIGINT/SIGTERM through a
:class:`~artmouth.engine.interrupts.StopFlag` (a flag checked between start-up
stages and once per block, never an exception mid-clean-up). Whatever ends a
run, the clean-up runs whole: the fail-safe command, 0.1 s of blocks with the
valve in that state, a ``fail_safe`` event with the valve's *measured* state (a
valve that did not close makes the run ``aborted``), and the Stop document. The
Stop's status and the exit code always agree.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import numpy.typing as npt

from artmouth.engine import interrupts
from artmouth.engine.safety import FaultAction, FaultSchedule, TrackingMonitor, ValveFollowWatch, Watchdog
from artmouth.engine.stats import ErrorStats
from artmouth.errors import ArtmouthError, ParameterError
from artmouth.protocol.plan import CLOSING_TAIL_S, Plan, PlannedSegment
from artmouth.protocol.safety_notes import safety_notes, tracking_tolerance_pa
from artmouth.regulate.profiles import evaluate_command
from artmouth.rig.interface import InjectsFaults, KeepsAlive, Presets, Rig
from artmouth.signals import SignalBlock

if TYPE_CHECKING:
    from artmouth.protocol.schema import WaitUntilSettled

EXIT_ABORTED = 3  #: a run ended by the safety layer or the engine's checks
CLOSED_OPENING = 1e-6  #: a valve whose measured opening is at most this is closed


@dataclass(frozen=True)
class Start:
    """First document of a run."""

    metadata: dict[str, Any]  #: the run's self-description (protocol, resolved rig, controller, software, seed)
    plan: Plan
    control_rate_hz: float


@dataclass(frozen=True)
class Stop:
    """Last document of a run."""

    status: str  #: complete, interrupted or aborted
    reason: str
    duration_s: float  #: end of the trajectory part (s)
    end_s: float  #: end of the log, closing log included (s)
    exit_code: int


class Subscriber:
    """Consumer of a run's documents; every method is optional (no-ops here)."""

    def start(self, doc: Start) -> None:
        """The run starts (after the rig is ready, before the first block)."""

    def block(self, block: SignalBlock, segment: int | None) -> None:
        """One block of signals; ``segment`` is the trajectory segment's index, None for the closing log."""

    def event(self, kind: str, t_s: float, fields: dict[str, Any]) -> None:
        """Something happened at run time ``t_s`` (s)."""

    def checkpoint(self) -> None:
        """A segment ended: a good moment to make what was received durable."""

    def stop(self, doc: Stop) -> None:
        """The run ended (always called once the run has started)."""

    #: True: :meth:`hold_start` holds the run's start (a live view waiting for its viewer)
    holds_start = False

    def hold_start(self, keep_alive: Callable[[], None], stop: interrupts.StopFlag) -> None:
        """Hold the start after every subscriber started, before the first block (only when
        :attr:`holds_start`): return to start, or when ``stop`` is set (the run then ends
        ``interrupted``, its clean-up whole); raise to refuse it (a timeout). Call
        ``keep_alive()`` at least every 0.1 s (a board's link). The watchdog is not armed yet."""


@dataclass
class SegmentResult:
    """Tracking error of one trajectory segment (measured - target, Pa)."""

    index: int
    kind: str
    start_s: float
    start_index: int = 0  #: first control sample of the segment
    n_samples: int = 0
    duration_s: float = 0.0
    stats: ErrorStats = field(default_factory=ErrorStats)
    settled: bool | None = None  #: wait_until_settled only
    within_tolerance_samples: int = 0  #: wait_until_settled: current run of samples within tolerance

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"index": self.index, "type": self.kind, "start_s": self.start_s,
                             "duration_s": self.duration_s, "start_index": self.start_index,
                             "n_samples": self.n_samples}
        d.update({k: v for k, v in self.stats.to_dict().items() if k != "samples"})
        if self.settled is not None:
            d["settled"] = self.settled
        return d


@dataclass
class EngineResult:
    """How a run ended, and its segments."""

    status: str
    reason: str
    duration_s: float
    wall_s: float
    segments: list[SegmentResult]
    exit_code: int = 0


class _Fanout:
    """Send every document to every subscriber, in order."""

    def __init__(self, subscribers: Iterable[Subscriber]):
        self.subs = list(subscribers)

    def block(self, block: SignalBlock, segment: int | None) -> None:
        for s in self.subs:
            s.block(block, segment)

    def event(self, kind: str, t_s: float, **fields: Any) -> None:
        for s in self.subs:
            s.event(kind, t_s, fields)

    def checkpoint(self) -> None:
        for s in self.subs:
            s.checkpoint()


def run(plan: Plan, rig: Rig, subscribers: Iterable[Subscriber] = (), *, metadata: dict[str, Any] | None = None,
        stop: interrupts.StopFlag | None = None) -> EngineResult:
    """Drive ``rig`` through ``plan``; stream the run to ``subscribers``; end safe.

    ``stop`` is the SIGINT/SIGTERM flag (default: the process's, installed for the run
    and its clean-up when nobody installed it). A signal before the first block raises
    :class:`~artmouth.engine.interrupts.Interrupted` with nothing started.
    """
    own = stop is None and not interrupts.STOP.installed
    stop = interrupts.STOP if stop is None else stop
    if own:
        stop.guard()
    try:
        rig.configure(plan.controller)
        start = plan.protocol.start
        if start is not None:
            if not isinstance(rig, Presets):
                raise ParameterError("start.equilibrium_pa", start.equilibrium_pa,
                                     "only on a simulated rig (a hardware rig starts from rest: use a hold)")
            rig.set_pressure(start.equilibrium_pa)
        _check_faults(plan, rig)
        rig.warm_up()  # compile, connect: before anything is written
        stop.check("while preparing the rig")
        subs = list(subscribers)
        started: list[Subscriber] = []
        doc = Start(metadata or {}, plan, rig.control_rate_hz)
        try:
            for s in subs:
                s.start(doc)
                started.append(s)
            _hold(subs, rig, stop)
        except BaseException as exc:
            rig.close_valve()
            why = str(exc) if isinstance(exc, ArtmouthError) else "a subscriber failed to start"
            for s in started:
                s.stop(Stop("aborted", why, 0.0, 0.0, EXIT_ABORTED))
            raise
        return _loop(plan, rig, _Fanout(subs), stop)
    finally:
        if own:
            stop.uninstall()


def _check_faults(plan: Plan, rig: Rig) -> None:
    """A plan's injected plant faults need a rig that takes them (:class:`InjectsFaults`); a ``stall`` is the
    engine's own (its loop stalls), on any rig."""
    if isinstance(rig, InjectsFaults):
        return
    for i, f in enumerate(plan.protocol.faults):
        if f.type != "stall":
            raise ParameterError(f"faults[{i}].type", f.type, f"only 'stall' on this rig ({type(rig).__name__} "
                                 "takes no injected faults: they act on a simulated plant)")


def _hold(subs: list[Subscriber], rig: Rig, stop: interrupts.StopFlag) -> None:
    """Let the subscribers that hold the start (:attr:`Subscriber.holds_start`) hold it. No block runs
    meanwhile: a simulated rig does not advance, a board waits for its first targets at the fail-safe
    command (its link watchdog waits too); a rig that :class:`KeepsAlive` keeps its link alive."""
    keep_alive: Callable[[], None] = rig.keep_alive if isinstance(rig, KeepsAlive) else (lambda: None)
    for s in subs:
        if s.holds_start and not stop.set:
            s.hold_start(keep_alive, stop)


def _loop(plan: Plan, rig: Rig, out: _Fanout, stop: interrupts.StopFlag) -> EngineResult:
    rate = rig.control_rate_hz
    block_samples = max(int(round(plan.protocol.recording.block_ms * 1e-3 * rate)), 1)
    safety = plan.protocol.safety
    status, reason = "complete", ""
    segments: list[SegmentResult] = []
    t_run, n_run = 0.0, 0
    wall0 = time.perf_counter()
    peak = [0.0, 0.0]  # highest measured pressure (Pa) and when (s): the engine's view with interlocks off

    for note in safety_notes(plan):  # what the safety fields switch off or cannot trip: recorded, warned
        out.event(note.kind, 0.0, **note.event_fields())
    faults = FaultSchedule(list(plan.protocol.faults), rate)
    tolerance = tracking_tolerance_pa(plan)  # None: the regulation-lost monitor is off (off, or open loop)
    tracking = TrackingMonitor(tolerance or 0.0, safety.track_time_s, rate)
    # its compiled check is compiled (a cold cache: seconds on a loaded machine) or loaded now, before the
    # watchdog is armed: an empty block changes nothing in the monitor
    tracking.update(np.zeros(0), np.zeros(0))
    valve_follow = ValveFollowWatch(safety.track_time_s, rate, plan.rig.safety.stuck_command_v)
    abort: list[str] = []
    command = [c.model_dump() for c in plan.protocol.command]

    def stalled(idle_s: float) -> None:  # watchdog thread: the loop is not delivering blocks
        rig.close_valve()
        abort.append(f"watchdog: loop stalled for {idle_s:.1f} s, valve commanded to its fail-safe state")

    watchdog = Watchdog(safety.watchdog_s, stalled)  # armed from t = 0
    try:
        for planned in plan.segments:
            seg = SegmentResult(planned.index, planned.kind, t_run, start_index=n_run)
            segments.append(seg)
            out.event("segment_start", t_run, index=planned.index, type=planned.kind)
            done = False
            for block_target in _segment_blocks(planned, rate, block_samples):
                pos = 0
                while pos < block_target.size and not abort and not done and not stop.set:
                    for act in faults.due(n_run):
                        _apply_fault(rig, act, out, n_run / rate, stop)
                    if abort or stop.set:
                        break
                    nxt = faults.next_index()
                    m = block_target.size - pos if nxt is None else min(block_target.size - pos, nxt - n_run)
                    excitation = evaluate_command(command, (n_run + np.arange(m)) / rate) if command else None
                    block = rig.run_block(block_target[pos:pos + m], excitation)
                    watchdog.kick()
                    err = block.control["pm_measured_pa"] - block.control["target_pa"]
                    seg.stats.add(err)
                    valve_follow.update(block.control["opening"], block.control["command_v"])
                    if not safety.interlocks:
                        _track_peak(peak, block, rate)
                    out.block(block, planned.index)
                    pos += m
                    n_run += block.n
                    t_run = n_run / rate
                    tripped_now = _note_trip(rig, abort, out)
                    if not tripped_now and tolerance is not None and tracking.update(err, block.control["target_pa"]) \
                            and not abort:
                        moved = valve_follow.stuck()
                        why = (f"; the valve's opening has not moved while its command moved {moved:.2f} V: the "
                               "valve does not follow its command (stuck?), which no safety limit changes"
                               if moved is not None else _at_flow_limit(rig, block))
                        abort.append(f"regulation lost: {tracking.describe(tolerance, safety.track_time_s)} "
                                     f"at t = {t_run:.3f} s" + why)
                        out.event("regulation_lost", t_run, worst_error_pa=tracking.worst)
                    done = planned.settle is not None and _settle_check(seg, planned, err, rate)
                if done or abort or stop.set:
                    break
            if planned is plan.segments[-1] and not (abort or done or stop.set):  # what the rig still holds of it
                block = rig.finish()
                if block.n:
                    watchdog.kick()
                    seg.stats.add(block.control["pm_measured_pa"] - block.control["target_pa"])
                    if not safety.interlocks:
                        _track_peak(peak, block, rate)
                    out.block(block, planned.index)
                    n_run += block.n
                    t_run = n_run / rate
                    _note_trip(rig, abort, out)
            if planned.settle is not None and not seg.settled:
                seg.settled = False
                if not stop.set and not abort:
                    out.event("warning", t_run, message="not settled before timeout", segment=planned.index,
                              tolerance_pa=planned.settle.tolerance_pa)
            seg.n_samples = n_run - seg.start_index
            seg.duration_s = seg.n_samples / rate
            out.event("segment_end", t_run, index=planned.index, type=planned.kind,
                      **{k: v for k, v in seg.to_dict().items() if k not in ("index", "type")})
            out.checkpoint()
            if abort or stop.set:
                break
        if abort:
            status, reason = "aborted", abort[0]
    except BaseException as exc:  # an unexpected error: still end safe, the Stop sent, then re-raised
        status, reason = "aborted", f"{type(exc).__name__}: {exc}"
        raise
    finally:
        watchdog.stop()
        if abort and status == "complete":  # the watchdog fired while the loop was ending
            status, reason = "aborted", abort[0]
        if abort and abort[0].startswith("watchdog"):
            out.event("watchdog", t_run, reason=abort[0])
        t_end, valve, problem = _close_and_log(rig, out, n_run, rate)
        link = (valve or {}).get("link") or {}
        lost = link.get("link_lost")
        recovered = {k: link[k] for k in RECOVERED_LINK_FAULTS if link.get(k)}
        if recovered and not lost:  # faults the wire protocol recovered (resent, retried): nothing lost, counted
            out.event("link", t_end, recovered=True, **recovered)
        if lost and lost not in reason:  # the link went in the clean-up: the record's end is not what was planned
            problem = f"link lost during clean-up: {lost}" + (f"; {problem}" if problem else "")
            out.event("link", t_end, lost_during_cleanup=True, reason=lost)
        try:
            trip = rig.safety_status()
        except Exception:  # noqa: BLE001 - a rig that cannot say: its valve state has said what it could
            trip = None
        if trip is not None and not abort and status == "complete":  # the rig tripped in the clean-up itself
            tripped = (f"safety: {trip['reason']} ({trip['value']:.6g}) at t = {trip['t_s']:.5f} s, in the clean-up")
            if recovered:  # the link's own faults before it: what made the board trip
                tripped += " (after link faults: " + ", ".join(f"{k} {v}" for k, v in recovered.items()) + ")"
            out.event("safety_trip", trip["t_s"], reason=trip["reason"], value=trip["value"], in_cleanup=True)
            problem = tripped + (f"; {problem}" if problem else "")
        if problem:
            status, reason = ("aborted", problem) if status != "aborted" else (status, f"{reason}; {problem}")
        if valve is not None and not valve["closed"]:
            message = (f"the valve's fail-safe state is {valve['closed_note']}" if "closed_note" in valve else
                       f"the valve did not close: opening {valve['opening']:.4f} after the fail-safe command "
                       f"({valve['current_ma']:.1f} mA)")
            out.event("valve_not_closed", t_end, **valve)
            status, reason = ("aborted", message) if status != "aborted" else (status, f"{reason}; {message}")
        if not safety.interlocks and peak[0] > safety.max_pressure_pa and status == "complete":
            status, reason = "aborted", (f"safety.max_pressure_pa = {safety.max_pressure_pa:g} Pa exceeded with the "
                                         f"interlocks off ({peak[0]:.1f} Pa at t = {peak[1]:.3f} s)")
        if status == "complete" and stop.set:  # a signal before the Stop makes the run interrupted
            name = signal.Signals(cast(int, stop.signum)).name  # stop.set: a signal number is recorded
            status, reason = "interrupted", f"{name} received"
            out.event("interrupted", t_end, signal=name, signals_received=stop.count, at_s=t_run)
        exit_code = {"complete": 0, "aborted": EXIT_ABORTED}[status] if status != "interrupted" \
            else interrupts.exit_code(cast(int, stop.signum))
        final = Stop(status, reason, t_run, t_end, exit_code)
        for s in out.subs:
            s.stop(final)
    return EngineResult(status, reason, t_run, time.perf_counter() - wall0, segments, exit_code)


def _note_trip(rig: Rig, abort: list[str], out: _Fanout) -> bool:
    """The rig's safety trip, if any and the first reason to end: the abort's reason and a ``safety_trip`` event."""
    trip = rig.safety_status()
    if trip is None or abort:
        return False
    abort.append(f"safety: {trip['reason']} ({trip['value']:.6g}) at t = {trip['t_s']:.5f} s, "
                 f"valve commanded to its fail-safe state")
    out.event("safety_trip", trip["t_s"], reason=trip["reason"], value=trip["value"])
    return True


def _track_peak(peak: list[float], block: SignalBlock, rate: float) -> None:
    pm = np.nan_to_num(block.control["pm_measured_pa"], nan=0.0)
    if pm.size and pm.max() > peak[0]:
        k = int(np.argmax(pm))
        peak[:] = float(pm[k]), (block.start_index + k) / rate


#: the link statistics (a firmware rig's ``valve_state()["link"]``) that count faults the wire protocol recovered
RECOVERED_LINK_FAULTS = ("crc_errors", "framing_errors", "error_frames", "timeouts", "resends", "resend_events",
                         "corrupt_frames", "hello_retries", "lost_acks")


def _close_and_log(rig: Rig, out: _Fanout, n_run: int,
                   rate: float) -> tuple[float, dict[str, Any] | None, str | None]:
    """Fail-safe command, 0.1 s of blocks in that state, the ``fail_safe`` event with the measured valve state.

    Returns the end of the log (s), the measured state (None if the rig could not be read) and what went wrong
    in the clean-up (None: nothing). A block that fails (a link lost at the closing log's first frame) is asked
    for once more: a rig whose link is gone runs its fail-safe state itself and hands over what it ran before
    the failure; if that fails too, the closing log's absence is an event and part of the reason.
    """
    rig.close_valve()
    n = int(round(CLOSING_TAIL_S * rate))
    problem = None
    got = 0
    for attempt in range(2):
        try:
            block = rig.run_block(np.zeros(n))
        except Exception as exc:  # noqa: BLE001 - the rig failed: once more, then state it
            if attempt:
                problem = f"the closing log is missing ({type(exc).__name__}: {exc})"
                out.event("closing_log_missing", n_run / rate, reason=problem)
            continue
        try:
            out.block(block, None)
        except Exception:  # noqa: BLE001 - a subscriber failed: keep what was logged
            pass
        n_run += block.n
        got = block.n
        if attempt and got < n:  # the link failed on the way: what came before is kept, the rest said missing
            problem = f"the closing log holds {got} of its {n} periods (the rest did not arrive)"
            out.event("closing_log_missing", n_run / rate, reason=problem, periods=got, expected=n)
        break
    t = n_run / rate
    try:
        valve = rig.valve_state()
    except Exception:  # noqa: BLE001
        out.event("fail_safe", t, measured=False)
        return t, None, problem
    if "closed" not in valve:  # a rig without an opening sensor (a board) says itself whether it confirmed it
        valve = {**valve, "closed": bool(valve["opening"] <= CLOSED_OPENING)}
    if problem is None and got < n and (valve.get("link") or {}).get("link_lost"):  # no board left to log it
        problem = f"the closing log holds {got} of its {n} periods (the link is lost)"
        out.event("closing_log_missing", t, reason=problem, periods=got, expected=n)
    out.event("fail_safe", t, measured=True, **valve)
    return t, valve, problem


def _at_flow_limit(rig: Rig, block: SignalBlock) -> str:
    """Why the regulation may be lost: the command sits at the flow-limit interlock."""
    ceiling = rig.flow_limit_command_v()
    if ceiling is None or block.control["command_v"][-1] < ceiling - 1e-3:
        return ""
    return (f"; the command is at the flow-limit interlock ({ceiling:.3f} V: the flow that holds "
            f"safety.max_pressure_pa through the declared load): declare a leak (rig.load.leak_area_m2) or raise "
            f"safety.max_pressure_pa")


def _apply_fault(rig: Rig, act: FaultAction, out: _Fanout, t_s: float, stop: interrupts.StopFlag) -> None:
    """Start or end an injected fault on the rig and log it."""
    f = act.fault
    if f.type == "stall":  # the loop itself stalls (wall time): the watchdog must act; a signal ends it
        out.event("fault_injected", t_s, type=f.type, duration_s=f.duration_s)
        deadline = time.monotonic() + cast(float, f.duration_s)  # a stall has a duration (schema)
        while not stop.set and time.monotonic() < deadline:
            time.sleep(min(0.01, max(deadline - time.monotonic(), 0.0)))
        return
    injector = cast(InjectsFaults, rig)  # checked before the run started (_check_faults)
    if act.action == "inject":
        injector.inject(f.type, f.value)
        out.event("fault_injected", t_s, type=f.type, value=f.value, duration_s=f.duration_s)
    else:
        injector.clear(f.type)
        out.event("fault_cleared", t_s, type=f.type)


def _segment_blocks(planned: PlannedSegment, rate: float, block_samples: int) -> Iterator[npt.NDArray[np.float64]]:
    if planned.target is not None:
        yield from planned.target.blocks(rate, block_samples)
        return
    settle = cast("WaitUntilSettled", planned.settle)  # a segment without a target is a wait_until_settled
    n_max = int(round(settle.timeout_s * rate))
    for start in range(0, n_max, block_samples):
        yield np.full(min(block_samples, n_max - start), planned.hold_pa)


def _settle_check(seg: SegmentResult, planned: PlannedSegment, err: np.ndarray, rate: float) -> bool:
    """Track the run of samples within tolerance; True once it spans the window."""
    settle = cast("WaitUntilSettled", planned.settle)  # called for wait_until_settled segments only
    tol = settle.tolerance_pa
    bad = np.flatnonzero(np.abs(err) > tol)
    run_ = err.size - 1 - bad[-1] if bad.size else seg.within_tolerance_samples + err.size
    seg.within_tolerance_samples = run_
    if run_ >= settle.window_s * rate:
        seg.settled = True
        return True
    return False
