"""Running a protocol on a rig: blocks out to sinks, a safe state and a finished log at any end.

The run loop pulls the trajectory in blocks, drives the rig, and fans every
signal block out to the sinks (the MCAP writer, a progress display, the per-segment
regulation statistics). SIGINT and SIGTERM only set a flag
(:mod:`artmouth.engine.interrupts`), installed before the run starts and kept
until the file is finished: start-up stops at its next stage with nothing
written, the loop at its next block. Whatever ends a run (its end, a trip, an
abort, a signal, a crash), the clean-up runs whole: the fail-safe command, 0.1 s
of log with the valve in that state, a ``fail_safe`` event with the valve's
*measured* state (a valve that did not close makes the run ``aborted``), and the
finished file. The file's status and the exit code always agree.
"""

from __future__ import annotations

import datetime as _dt
import platform
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import artmouth
from artmouth.engine import interrupts
from artmouth.engine.safety import FaultAction, FaultSchedule, TrackingMonitor, Watchdog
from artmouth.engine.stats import ErrorStats
from artmouth.errors import ArtmouthError, ParameterError
from artmouth.protocol.loader import LoadedProtocol
from artmouth.protocol.plan import Plan, PlannedSegment, make_plan
from artmouth.regulate.commands import evaluate_command
from artmouth.rig.simulated import SimulatedRig
from artmouth.signals import SignalBlock

EXIT_ABORTED = 3  #: a run ended by the safety layer or the engine's checks

#: A valve is "closed" when its measured opening at the end of the closing log is at most this.
CLOSED_OPENING = 1e-6


@dataclass
class SegmentResult:
    index: int
    kind: str
    start_s: float
    start_index: int = 0  #: first control sample of the segment
    n_samples: int = 0
    duration_s: float = 0.0
    stats: ErrorStats = field(default_factory=ErrorStats)
    settled: bool | None = None  #: wait_until_settled only
    within_tolerance_samples: int = 0  #: wait_until_settled: current run of samples within tolerance

    def to_dict(self) -> dict:
        d = {"index": self.index, "type": self.kind, "start_s": self.start_s, "duration_s": self.duration_s,
             "start_index": self.start_index, "n_samples": self.n_samples}
        d.update({k: v for k, v in self.stats.to_dict().items() if k != "samples"})
        if self.settled is not None:
            d["settled"] = self.settled
        return d


@dataclass
class RunResult:
    output: Path
    status: str  #: complete, interrupted or aborted
    reason: str
    duration_s: float
    wall_s: float
    segments: list[SegmentResult]
    seed: int
    exit_code: int = 0

    @property
    def size_bytes(self) -> int:
        return self.output.stat().st_size if self.output.exists() else 0

    def to_dict(self) -> dict:
        return {"output": str(self.output), "size_bytes": self.size_bytes, "status": self.status,
                "reason": self.reason, "duration_s": self.duration_s, "wall_s": self.wall_s, "seed": self.seed,
                "segments": [s.to_dict() for s in self.segments]}


def output_path(plan: Plan, name: str, seed: int, override: str | Path | None) -> Path:
    """Output file from ``-o`` or the protocol's template ({name}, {timestamp}, {seed})."""
    if override is not None:
        return Path(override)
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    try:
        return Path(plan.protocol.recording.output.format(name=name, timestamp=stamp, seed=seed))
    except (KeyError, IndexError, ValueError) as exc:
        raise ParameterError("recording.output", plan.protocol.recording.output,
                             f"a template using only {{name}}, {{timestamp}}, {{seed}} ({exc})") from None


def build_rig(plan: Plan, seed: int) -> SimulatedRig:
    """The simulated rig of a plan, with its instrument model when the instrument sounds."""
    inst = plan.protocol.instrument
    instrument = None
    if inst.model == "recorder" and inst.acoustic:
        from artmouth.rig.instrument import make_instrument

        instrument = make_instrument(inst.fingering, inst.geometry, seed=seed,
                                     pm_max_pa=plan.protocol.safety.max_pressure_pa)
    rig = SimulatedRig(plan.rig, seed=seed, instrument=instrument)
    rig.configure(plan.controller)
    return rig


def run_metadata(loaded: LoadedProtocol, plan: Plan, rig: SimulatedRig, seed: int) -> dict:
    """The run's self-description, stored as MCAP metadata records."""
    import numba
    import scipy

    described = rig.describe()
    instrument = dict(plan.instrument)
    if "instrument" in described:
        instrument.update(described.pop("instrument"))
    instrument.setdefault("model", plan.protocol.instrument.model)
    return {
        "protocol": {"name": loaded.name, "file": str(loaded.path), **plan.protocol.model_dump(mode="json")},
        "rig": described,
        "instrument": instrument,
        "controller": {"type": plan.protocol.controller.type, **plan.controller.to_dict()},
        "software": {"artmouth": artmouth.__version__, "python": platform.python_version(),
                     "numpy": np.__version__, "scipy": scipy.__version__, "numba": numba.__version__},
        "seed": seed,
        "start_time_utc": _dt.datetime.now(_dt.timezone.utc).isoformat(),
        "operator": plan.protocol.metadata,
    }


def run_protocol(loaded: LoadedProtocol, *, output: str | Path | None = None, seed: int | None = None,
                 force: bool = False, stop: interrupts.StopFlag | None = None,
                 on_progress: Callable[[float, float, ErrorStats], None] | None = None,
                 on_segment: Callable[[SegmentResult], None] | None = None,
                 on_warning: Callable[[str], None] | None = None,
                 extra_sinks: tuple[Callable[[SignalBlock], None], ...] = ()) -> RunResult:
    """Run a protocol on the simulated rig and log it to MCAP.

    on_progress(t_s, duration_s, stats) is called after every block; on_segment(result)
    when a segment ends; on_warning(message) for what the operator must know (e.g.
    interlocks off); every sink gets every block, the closing log's included.
    ``stop`` is the SIGINT/SIGTERM flag (default: the process's, installed for the
    run and its clean-up when the caller has not). A signal during start-up raises
    :class:`~artmouth.engine.interrupts.Interrupted` before anything is written.
    """
    from artmouth.io import RunWriter

    own_handlers = stop is None and not interrupts.STOP.installed
    stop = interrupts.STOP if stop is None else stop
    if own_handlers:
        stop.guard()
    try:
        plan = make_plan(loaded.protocol)
        seed = loaded.protocol.seed if seed is None else seed
        if seed < 0:
            raise ParameterError("--seed", seed, ">= 0")
        path = output_path(plan, loaded.name, seed, output)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ArtmouthError(f"cannot create the output directory {str(path.parent)!r}: {exc.strerror}") from None
        stop.check("while planning")
        rig = build_rig(plan, seed)
        _check_fault_supplies(plan, rig)
        rig.warm_up()  # compile (or load) the loop before any file exists
        stop.check("while compiling the loop")
        writer = RunWriter(path, run_metadata(loaded, plan, rig, seed),
                           attachments={loaded.path.name if loaded.path.suffix else "protocol.yaml":
                                        loaded.text.encode()},
                           telemetry=plan.protocol.recording.telemetry, force=force,
                           control_signals=None if plan.protocol.recording.signals == "all"
                           else tuple(plan.protocol.recording.signals))
        return _run(loaded, plan, rig, writer, seed, stop, on_progress, on_segment, on_warning, extra_sinks)
    finally:
        if own_handlers:
            stop.uninstall()


def _check_fault_supplies(plan: Plan, rig) -> None:
    """A supply step injected by the protocol must still let the valve close."""
    for k, f in enumerate(plan.protocol.faults):
        if f.type == "supply_drop":
            plan.rig.check_valve_closes(f.value, where=f"faults[{k}].value")


def _run(loaded, plan, rig, writer, seed, stop, on_progress, on_segment, on_warning, extra_sinks) -> RunResult:
    """The run loop and its clean-up (see the module docstring)."""
    rate = rig.control_rate_hz
    block_samples = max(int(round(plan.protocol.recording.block_ms * 1e-3 * rate)), 1)
    keep_acoustic = plan.protocol.recording.acoustic
    status, reason = "complete", ""
    segments: list[SegmentResult] = []
    overall = ErrorStats()
    t_run, n_run = 0.0, 0
    wall0 = time.perf_counter()
    safety = plan.protocol.safety
    peak_measured = [0.0, 0.0]  # Pa, s

    def push(block: SignalBlock, seg: SegmentResult | None) -> np.ndarray:
        err = block.control["pm_measured_pa"] - block.control["target_pa"]
        if seg is not None:
            seg.stats.add(err)
            overall.add(err)
        if not safety.interlocks:  # nothing trips: the engine still sees a run that exceeds the limit
            pm = np.nan_to_num(block.control["pm_measured_pa"], nan=0.0)
            if pm.size and pm.max() > peak_measured[0]:
                k = int(np.argmax(pm))
                peak_measured[:] = float(pm[k]), (block.start_index + k) / rate
        writer.write_block(block if keep_acoustic else SignalBlock(block.start_index, block.control_rate_hz,
                                                                   block.control))
        for sink in extra_sinks:
            sink(block)
        return err

    if not safety.interlocks:
        message = ("interlocks are off (safety.interlocks: false): no trip will close the valve; a run that "
                   f"exceeds max_pressure_pa = {safety.max_pressure_pa:g} Pa ends aborted")
        writer.write_event("warning", 0.0, message=message, interlocks=False)
        if on_warning is not None:
            on_warning(message)
    faults = FaultSchedule(list(plan.protocol.faults), rate)
    tracking = TrackingMonitor(safety.track_error_pa, safety.track_time_s, rate)
    abort: list[str] = []  # reason of an abort decided by the safety checks
    command = [c.model_dump() for c in plan.protocol.command]
    closed_loop = not plan.controller.open_loop  # the regulation-lost monitor needs a regulation

    def stalled(idle_s: float) -> None:  # watchdog thread: the loop is not delivering blocks
        rig.close_valve()
        abort.append(f"watchdog: loop stalled for {idle_s:.1f} s, valve commanded to its fail-safe state")

    watchdog = Watchdog(safety.watchdog_s, stalled)  # armed from t = 0
    try:
        for planned in plan.segments:
            seg = SegmentResult(planned.index, planned.kind, t_run, start_index=n_run)
            segments.append(seg)
            writer.write_event("segment_start", t_run, index=planned.index, type=planned.kind)
            done = False
            for block_target in _segment_blocks(planned, rate, block_samples):
                pos = 0
                while pos < block_target.size and not abort and not done and not stop.set:
                    for act in faults.due(n_run):
                        _apply_fault(rig, act, writer, n_run / rate, stop)
                    if abort or stop.set:
                        break
                    nxt = faults.next_index()
                    m = block_target.size - pos if nxt is None else min(block_target.size - pos, nxt - n_run)
                    excitation = None
                    if command:
                        excitation = evaluate_command(command, (n_run + np.arange(m)) / rate)
                    block = rig.run_block(block_target[pos:pos + m], excitation)
                    watchdog.kick()
                    err = push(block, seg)
                    pos += m
                    n_run += block.n
                    t_run = n_run / rate
                    trip = rig.safety_status()
                    if trip is not None and not abort:
                        abort.append(f"safety: {trip['reason']} ({trip['value']:.6g}) at t = {trip['t_s']:.5f} s, "
                                     f"valve commanded to its fail-safe state")
                        writer.write_event("safety_trip", trip["t_s"], reason=trip["reason"], value=trip["value"])
                    elif closed_loop and tracking.update(err, block.control["target_pa"]) and not abort:
                        abort.append(f"regulation lost: |error| above max({safety.track_error_pa:g} Pa, 10 % of "
                                     f"target) for {safety.track_time_s:g} s (worst {tracking.worst:.1f} Pa) "
                                     f"at t = {t_run:.3f} s" + _at_flow_limit(rig, block))
                        writer.write_event("regulation_lost", t_run, worst_error_pa=tracking.worst)
                    done = planned.settle is not None and _settle_check(seg, planned, err, rate)
                if on_progress is not None:
                    on_progress(t_run, plan.duration_s, overall)
                if done or abort or stop.set:
                    break
            if planned.settle is not None and not seg.settled:
                seg.settled = False
                if not stop.set and not abort:
                    writer.write_event("warning", t_run, message="not settled before timeout",
                                       segment=planned.index, tolerance_pa=planned.settle.tolerance_pa)
            seg.n_samples = n_run - seg.start_index
            seg.duration_s = seg.n_samples / rate
            writer.write_event("segment_end", t_run, index=planned.index, type=planned.kind,
                               **{k: v for k, v in seg.to_dict().items() if k not in ("index", "type")})
            writer.flush()
            if on_segment is not None:
                on_segment(seg)
            if abort or stop.set:
                break
        if abort:
            status, reason = "aborted", abort[0]
    except BaseException as exc:  # an unexpected error: still end safe, file finished, then re-raise
        status, reason = "aborted", f"{type(exc).__name__}: {exc}"
        raise
    finally:
        watchdog.stop()
        if abort and status == "complete":  # the watchdog fired while the loop was ending
            status, reason = "aborted", abort[0]
        if abort and abort[0].startswith("watchdog"):
            writer.write_event("watchdog", t_run, reason=abort[0])
        t_end, valve = _close_and_log(rig, writer, push, n_run, rate)  # the file goes on to t_end
        if valve is not None and not valve["closed"]:
            message = (f"the valve did not close: opening {valve['opening']:.4f} after the fail-safe command "
                       f"({valve['current_ma']:.1f} mA)")
            writer.write_event("valve_not_closed", t_end, **valve)
            if status != "aborted":
                status, reason = "aborted", message
            else:
                reason = f"{reason}; {message}"
        if not safety.interlocks and peak_measured[0] > safety.max_pressure_pa and status == "complete":
            status, reason = "aborted", (f"max_pressure_pa = {safety.max_pressure_pa:g} Pa exceeded with the "
                                         f"interlocks off ({peak_measured[0]:.1f} Pa at t = {peak_measured[1]:.3f} s)")
        if status == "complete" and stop.set:  # a signal before the file is finished ends the run as interrupted
            name = signal.Signals(stop.signum).name
            status, reason = "interrupted", f"{name} received"
            writer.write_event("interrupted", t_end, signal=name, signals_received=stop.count, at_s=t_run)
        writer.finish(status, reason)
    exit_code = {"complete": 0, "aborted": EXIT_ABORTED}[status] if status != "interrupted" \
        else interrupts.exit_code(stop.signum)
    return RunResult(writer.path, status, reason, t_run, time.perf_counter() - wall0, segments, seed, exit_code)


#: Whatever ends a run, the log goes on this long with the valve in its fail-safe state (s).
CLOSING_TAIL_S = 0.1


def _close_and_log(rig, writer, push, n_run: int, rate: float) -> tuple[float, dict | None]:
    """Fail-safe command, 0.1 s of log in that state, the ``fail_safe`` event with the measured valve state.

    Returns the run's end time (s) and the measured state (None if the rig could not be read).
    """
    rig.close_valve()
    n = int(round(CLOSING_TAIL_S * rate))
    try:
        block = rig.run_block(np.zeros(n))
        push(block, None)
        n_run += n
    except Exception:  # noqa: BLE001 - the rig or the writer is what failed: keep the file as it is
        pass
    t = n_run / rate
    try:
        valve = rig.valve_state()
    except Exception:  # noqa: BLE001
        writer.write_event("fail_safe", t, measured=False)
        return t, None
    valve = {**valve, "closed": bool(valve["opening"] <= CLOSED_OPENING)}
    writer.write_event("fail_safe", t, measured=True, **valve)
    return t, valve


def _at_flow_limit(rig, block: SignalBlock) -> str:
    """Why the regulation may be lost: the command sits at the flow-limit interlock."""
    ceiling = rig.flow_limit_command_v()
    if ceiling is None or block.control["command_v"][-1] < ceiling - 1e-3:
        return ""
    return (f"; the command is at the flow-limit interlock ({ceiling:.3f} V: the flow that holds max_pressure_pa "
            f"through the declared load): declare a leak (rig.load.leak_area_m2) or raise max_pressure_pa")


def _apply_fault(rig, act: FaultAction, writer, t_s: float, stop: interrupts.StopFlag) -> None:
    """Start or end an injected fault on the rig and log it."""
    f = act.fault
    if f.type == "stall":  # the loop itself stalls (wall time): the watchdog must act; a signal ends it
        writer.write_event("fault_injected", t_s, type=f.type, duration_s=f.duration_s)
        deadline = time.monotonic() + f.duration_s
        while not stop.set and time.monotonic() < deadline:
            time.sleep(min(0.01, max(deadline - time.monotonic(), 0.0)))
        return
    if act.action == "inject":
        rig.inject(f.type, f.value)
        writer.write_event("fault_injected", t_s, type=f.type, value=f.value, duration_s=f.duration_s)
    else:
        rig.clear(f.type)
        writer.write_event("fault_cleared", t_s, type=f.type)


def _segment_blocks(planned: PlannedSegment, rate: float, block_samples: int):
    if planned.target is not None:
        yield from planned.target.blocks(rate, block_samples)
        return
    n_max = int(round(planned.settle.timeout_s * rate))
    for start in range(0, n_max, block_samples):
        yield np.full(min(block_samples, n_max - start), planned.hold_pa)


def _settle_check(seg: SegmentResult, planned: PlannedSegment, err: np.ndarray, rate: float) -> bool:
    """Track the run of samples within tolerance; True once it spans the window."""
    tol = planned.settle.tolerance_pa
    bad = np.flatnonzero(np.abs(err) > tol)
    run = err.size - 1 - bad[-1] if bad.size else seg.within_tolerance_samples + err.size
    seg.within_tolerance_samples = run
    if run >= planned.settle.window_s * rate:
        seg.settled = True
        return True
    return False


def dry_run(loaded: LoadedProtocol) -> dict:
    """What a run would do, without a rig: duration, ranges, expected output size."""
    plan = make_plan(loaded.protocol)
    lo, hi = plan.pressure_range_pa
    theta = plan.theta_range()
    return {
        "protocol": loaded.name,
        "file": str(loaded.path),
        "description": loaded.protocol.description,
        "duration_s": plan.duration_s,
        "min_duration_s": plan.min_duration_s,
        "pressure_range_pa": [lo, hi],
        "theta_range": list(theta) if theta else None,
        "segments": [{"index": s.index, "type": s.kind, "duration_s": s.duration_s} for s in plan.segments],
        "controller": plan.protocol.controller.type,
        "instrument": {k: plan.instrument.get(k) for k in ("model", "fingering", "geometry", "f1_hz", "W_m")
                       if k in plan.instrument},
        "acoustic_rate_hz": plan.instrument.get("acoustic_rate_hz", 0.0),
        "expected_size_bytes": plan.expected_size_bytes(),
        "seed": loaded.protocol.seed,
    }

