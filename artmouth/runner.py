"""Run a protocol file: plan it, build its rig, wire the subscribers, hand it to the engine.

The composition root of a protocol run (the ``artmouth protocol run`` command, the
Python API, the paper's experiments): :func:`run_protocol` resolves the output
path, makes the rig (:func:`artmouth.rig.factory.make_rig`) and the subscribers
(the MCAP log, progress, warnings, any extra), and calls
:func:`artmouth.engine.run`, the one run loop.
"""

from __future__ import annotations

import datetime as _dt
import platform
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np

import artmouth
from artmouth.engine import Collector, EngineResult, McapLog, Progress, SegmentResult, Subscriber, Warnings, run
from artmouth.engine.core import EXIT_ABORTED  # noqa: F401  (re-exported: the exit code of an aborted run)
from artmouth.engine.memory_log import MemoryLog, MemoryRun
from artmouth.engine.stats import ErrorStats
from artmouth.errors import ArtmouthError, ParameterError
from artmouth.firmware import targets as _firmware_targets  # noqa: F401  (registers pil, pil:uart, serial:PORT)
from artmouth.plant.parameters import RigParameters
from artmouth.protocol.loader import LoadedProtocol
from artmouth.protocol.plan import Plan, make_plan
from artmouth.rig.factory import make_rig
from artmouth.rig.interface import Stoppable
from artmouth.rng import check_seed
from artmouth.signals import SignalBlock


@dataclass
class RunResult:
    output: Path | None  #: the MCAP file (None for a run kept in memory)
    status: str  #: complete, interrupted or aborted
    reason: str
    duration_s: float
    wall_s: float
    segments: list[SegmentResult]
    seed: int
    exit_code: int = 0
    memory: MemoryRun | None = None  #: the run as its file would hold it (``record="memory"``)

    def to_pandas(self):
        """One row per segment: its type, start, duration and tracking error (measured - target, Pa)."""
        import pandas as pd

        return pd.DataFrame([s.to_dict() for s in self.segments]).set_index("index")

    def plot(self, ax=None):
        """Bar chart of each segment's mean and rms tracking error (Pa); returns ``ax``."""
        if ax is None:
            from matplotlib.figure import Figure

            ax = Figure(figsize=(6, 3.5), layout="constrained").subplots()
        df = self.to_pandas()
        x = np.arange(len(df))
        ax.bar(x - 0.2, df["mean_error_pa"], 0.4, label="mean error")
        ax.bar(x + 0.2, df["rms_error_pa"], 0.4, label="rms error")
        ax.set_xticks(x, [f"{i}:{t}" for i, t in zip(df.index, df["type"], strict=False)])
        ax.set_ylabel("measured - target (Pa)")
        ax.set_title(f"{self.output.name if self.output else 'in memory'}: {self.status}", fontsize=9)
        ax.legend(fontsize=8)
        return ax

    @property
    def size_bytes(self) -> int:
        return self.output.stat().st_size if self.output is not None and self.output.exists() else 0

    def to_dict(self) -> dict:
        return {"output": None if self.output is None else str(self.output), "size_bytes": self.size_bytes,
                "status": self.status, "reason": self.reason, "duration_s": self.duration_s, "wall_s": self.wall_s,
                "seed": self.seed, "segments": [s.to_dict() for s in self.segments]}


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


def run_metadata(loaded: LoadedProtocol, plan: Plan, rig, seed: int) -> dict:
    """The run's self-description, stored as MCAP metadata records."""
    import numba
    import scipy

    described = _describe_rig(plan, rig)
    instrument = dict(plan.instrument)
    if "instrument" in described:
        instrument.update(described.pop("instrument"))
    instrument.setdefault("model", plan.protocol.instrument.model)
    return {
        "protocol": {"name": loaded.name, "file": str(loaded.path), **plan.protocol.model_dump(mode="json")},
        "rig": described,
        "instrument": instrument,
        "controller": {"type": plan.protocol.controller.type, **plan.controller.to_dict(),
                       "model": described.get("controller_model")},
        "environment": plan.environment.to_dict(),
        "software": {"artmouth": artmouth.__version__, "python": platform.python_version(),
                     "numpy": np.__version__, "scipy": scipy.__version__, "numba": numba.__version__},
        "seed": seed,
        "start_time_utc": _dt.datetime.now(_dt.UTC).isoformat(),
        "operator": plan.protocol.metadata,
    }


def _describe_rig(plan: Plan, rig) -> dict:
    """The rig's self-description plus the plant variation (declared and drawn values) when one was drawn."""
    d = rig.describe()
    if plan.variation is not None:
        d["plant_variation"] = plan.variation.to_dict()
        d["declared_parameters"] = cast(RigParameters, plan.nominal_rig).to_dict()  # set with the variation
    return d


def with_options(loaded: LoadedProtocol, *, plant_variation: int | None = None,
                 calibration: str | None = None) -> LoadedProtocol:
    """``loaded`` with its ``rig.plant_variation`` and ``controller.calibration`` replaced by the options given."""
    import dataclasses

    p = loaded.protocol
    if plant_variation is not None:
        p = p.model_copy(update={"rig": p.rig.model_copy(update={"plant_variation": check_seed(
            "--plant-variation", plant_variation)})})
    if calibration is not None:
        p = p.model_copy(update={"controller": p.controller.model_copy(update={"calibration": str(calibration)})})
    return dataclasses.replace(loaded, protocol=p)


def run_protocol(loaded: LoadedProtocol, *, output: str | Path | None = None, seed: int | None = None,
                 force: bool = False, target: str = "sim", stop=None,
                 on_progress: Callable[[float, float, ErrorStats], None] | None = None,
                 on_warning: Callable[[str], None] | None = None,
                 extra_sinks: tuple[Callable[[SignalBlock], None], ...] = (),
                 subscribers: tuple[Subscriber, ...] = (), record: str = "mcap", plan: Plan | None = None) -> RunResult:
    """Run a protocol on a rig (default: the simulated one) and log it to MCAP.

    on_progress(t_s, duration_s, stats) after every block; on_warning(message) for what
    the operator must know (interlocks off); every ``extra_sinks`` callable gets every
    block, the closing log's included; ``subscribers`` get every document.
    ``record="memory"`` writes no file: the result's ``memory`` holds what the file would
    (the analysis signals only, :class:`artmouth.engine.memory_log.MemoryLog`).
    ``plan``: the plan of ``loaded`` when the caller has made it already (the command: one plan per run);
    None: it is made here.
    """
    if record not in ("mcap", "memory"):
        raise ParameterError("record", record, "'mcap' or 'memory'")
    plan = plan_of(loaded, plan)
    seed = check_seed("--seed", loaded.protocol.seed if seed is None else seed)
    rec = plan.protocol.recording
    signals = None if rec.signals == "all" else rec.signals
    if record == "mcap":
        path = output_path(plan, loaded.name, seed, output)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise ArtmouthError(f"cannot create the output directory {str(path.parent)!r}: {exc.strerror}") from None
    rig = make_rig(plan, seed, target)
    log: McapLog | MemoryLog
    if record == "mcap":
        attachment = loaded.path.name if loaded.path.suffix else "protocol.yaml"
        log = McapLog(path, attachments={attachment: loaded.text.encode()},
                      force=force, telemetry=rec.telemetry, acoustic=rec.acoustic, signals=signals)
    else:
        log = MemoryLog(signals=signals, acoustic=rec.acoustic)
    subs: list[Subscriber] = [log, *subscribers]
    if on_progress is not None:
        subs.append(Progress(on_progress))
    if on_warning is not None:
        subs.append(Warnings(on_warning))
    subs += [_Sink(f) for f in extra_sinks]
    try:
        result = run(plan, rig, subs, metadata=run_metadata(loaded, plan, rig, seed), stop=stop)
    finally:
        if isinstance(rig, Stoppable):  # a hardware or emulated rig: its clean stop (a board's STOP, QEMU ended)
            rig.stop()
    if record == "memory":
        return RunResult(None, result.status, result.reason, result.duration_s, result.wall_s, result.segments,
                         seed, result.exit_code, memory=cast(MemoryLog, log).run)
    return RunResult(cast(McapLog, log).output, result.status, result.reason, result.duration_s, result.wall_s,
                     result.segments, seed, result.exit_code)


class _Sink(Subscriber):
    """A plain callable fed every block."""

    def __init__(self, fn: Callable[[SignalBlock], None]):
        self.fn = fn

    def block(self, block: SignalBlock, segment: int | None) -> None:
        self.fn(block)


def run_plan(plan: Plan, *, seed: int = 0, signals=None, closing: bool = False, acoustic: bool = False,
             subscribers: tuple[Subscriber, ...] = (), target: str = "sim") -> tuple[EngineResult, Collector]:
    """Run a plan on a fresh rig and keep it in memory (the paper's experiments, tests, benches)."""
    rig = make_rig(plan, seed, target)
    keep = Collector(signals, closing=closing, acoustic=acoustic)
    result = run(plan, rig, [keep, *subscribers], metadata={"seed": seed, "rig": _describe_rig(plan, rig)})
    return result, keep


def plan_of(loaded: LoadedProtocol, plan: Plan | None = None) -> Plan:
    """The plan of ``loaded``: ``plan`` when given (it must be made from ``loaded``'s protocol), else a new one."""
    if plan is None:
        return make_plan(loaded.protocol)
    if plan.protocol is not loaded.protocol:
        raise ValueError("the plan given was not made from this protocol (make_plan(loaded.protocol))")
    return plan


def dry_run(loaded: LoadedProtocol, plan: Plan | None = None) -> dict:
    """What a run would do, without a rig: duration, ranges, expected output size (``plan``: as for
    :func:`run_protocol`)."""
    plan = plan_of(loaded, plan)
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

