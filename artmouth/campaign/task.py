"""One point on a worker: plan, run through the engine, analyse, write its result file.

:func:`run_point` is what a Dask worker executes. Its argument and its return value
are small (the resolved protocol in, a few dozen numbers out): the signals stay in
the point's MCAP file in the campaign directory (``keep: mcap``) or, when only the
analysis is kept, in the worker's memory for the point's analysis
(:class:`artmouth.engine.memory_log.MemoryLog`: what the file would hold, bit for
bit, without writing and reading it back), never in the scheduler. The result
file ``points/<hash>.json`` is written last and atomically, so a point is done
exactly when it exists and reads back; a point whose run or analysis fails writes
the same file with ``status: failed`` and the reason (failures are data).
"""

from __future__ import annotations

import json
import math
import os
import socket
import time
import traceback
import uuid
from pathlib import Path
from typing import TYPE_CHECKING, cast

from .points import POINT_FORMAT

if TYPE_CHECKING:
    from artmouth.engine.memory_log import MemoryRun

#: Units of the quantities (theta is dimensionless).
UNITS = {"theta_up": "", "theta_down": "", "pressure_up_pa": "Pa", "pressure_down_pa": "Pa", "width": "",
         "whistle_tones": "count", "whistle_theta_min": "", "whistle_theta_max": "", "whistle_level_db": "dB",
         "whistle_mode": "", "rms_error_pa": "Pa", "mean_error_pa": "Pa", "max_abs_error_pa": "Pa",
         "true_rms_error_pa": "Pa", "max_theta_jitter": ""}


def result_path(out_dir: str | Path, hash_: str) -> Path:
    return Path(out_dir) / "points" / f"{hash_}.json"


def mcap_path(out_dir: str | Path, hash_: str) -> Path:
    return Path(out_dir) / "points" / f"{hash_}.mcap"


def _q(name: str, value, uncertainty=None, key: str = "") -> dict:
    v = float(value) if value is not None else math.nan
    u = float(uncertainty) if uncertainty is not None else math.nan
    return {"quantity": f"{name}[{key}]" if key else name, "value": v, "uncertainty": u,
            "unit": UNITS.get(name, "")}


def quantities(run, analyses: list[str]) -> list[dict]:
    """The numbers a point keeps from its :class:`artmouth.report.loaded_run.RunAnalysis`, each with its
    standard uncertainty (NaN where the analysis gives none)."""
    from artmouth.report.compare import pair_summaries

    out: list[dict] = []
    pairs = pair_summaries(run.result)
    if "thresholds" in analyses:
        for p in pairs:
            for d in ("up", "down"):
                t = getattr(p, d)
                if t is not None:
                    out.append(_q(f"theta_{d}", t.theta, t.theta_uncertainty, p.key))
                    out.append(_q(f"pressure_{d}_pa", t.pressure_pa, t.pressure_uncertainty_pa, p.key))
    if "widths" in analyses:
        for p in pairs:
            if p.width is not None:
                out.append(_q("width", p.width, p.width_uncertainty, p.key))
    if "whistle_tones" in analyses:
        tones = run.result.whistle_tones
        out.append(_q("whistle_tones", len(tones)))
        for d in ("up", "down"):
            these = [w for w in tones if w.direction == d]
            if these:
                loudest = max(these, key=lambda w: w.level_db_re_main)
                out += [_q("whistle_theta_min", loudest.theta_min, key=d),
                        _q("whistle_theta_max", loudest.theta_max, key=d),
                        _q("whistle_level_db", loudest.level_db_re_main, key=d),
                        _q("whistle_mode", loudest.mode, key=d)]
    if "regulation" in analyses:
        r = run.regulation
        out += [_q("rms_error_pa", r.rms_error_pa), _q("mean_error_pa", r.mean_error_pa),
                _q("max_abs_error_pa", r.max_abs_error_pa), _q("true_rms_error_pa", r.true_rms_error_pa),
                _q("max_theta_jitter", r.max_theta_jitter)]
    return out


def write_result(out_dir: str | Path, record: dict) -> None:
    """Write ``points/<hash>.json`` atomically (temporary file, then rename)."""
    path = result_path(out_dir, record["hash"])
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(record, indent=1, allow_nan=True))
    os.replace(tmp, path)


def failure_record(spec: dict, reason: str, **extra) -> dict:
    return {"format": POINT_FORMAT, "hash": spec["hash"], "index": spec["index"], "values": spec["values"],
            "status": "failed", "reason": " ".join(str(reason).split()), "quantities": [],
            "host": socket.gethostname(), "pid": os.getpid(), **extra, **provenance(spec)}


def provenance(spec: dict) -> dict:
    """What a result file repeats of the manifest (its header and the point's entry), to rebuild it."""
    return {k: spec[k] for k in ("campaign", "entry") if k in spec}


def run_point(spec: dict) -> dict:
    """Run one point (``spec``: index, hash, values, name, protocol, out_dir, keep, analyses, and the manifest's
    campaign header and entry the result repeats); returns its record.

    Never raises for a failure of the point itself: the record says ``failed`` and why. A run stopped by
    a signal (Ctrl-C reaching the worker) writes no result: the point is left for a rerun.
    """
    t0, c0 = time.perf_counter(), time.thread_time()
    out_dir = Path(spec["out_dir"])
    mcap = mcap_path(out_dir, spec["hash"])
    attempt = attempt_path(out_dir, spec["hash"])
    try:
        record = _run(spec, attempt, mcap, t0)
    except KeyboardInterrupt:  # Ctrl-C reached the worker too: the point is not data, it is left to a rerun
        attempt.unlink(missing_ok=True)
        raise
    except Exception as exc:  # noqa: BLE001 - a failing point is data, the campaign goes on
        where = traceback.extract_tb(exc.__traceback__)[-1]
        record = failure_record(spec, f"{type(exc).__name__}: {exc}", wall_s=time.perf_counter() - t0,
                                where=f"{Path(where.filename).name}:{where.lineno}")
        _settle(attempt, mcap, keep=spec["keep"] == "mcap")
    record["cpu_s"] = time.thread_time() - c0  # CPU time of the task's thread: cpu_s / wall_s is its share of a core
    if record["status"] == "interrupted":  # a signal stopped the run (valve closed, file finished): no result
        attempt.unlink(missing_ok=True)
        return record
    write_result(out_dir, record)
    return record


def attempt_path(out_dir: str | Path, hash_: str) -> Path:
    """This attempt's own MCAP name (``<hash>.<host>-<pid>-<nonce>.mcap``): a retry after a worker died
    never meets the partial file the dead attempt left under the point's name."""
    return Path(out_dir) / "points" / f"{hash_}.{socket.gethostname()}-{os.getpid()}-{uuid.uuid4().hex[:6]}.mcap"


def _settle(attempt: Path, mcap: Path, keep: bool) -> None:
    """The attempt's finished file becomes the point's MCAP (``keep``) or is removed."""
    if keep and attempt.exists():
        os.replace(attempt, mcap)
    else:
        attempt.unlink(missing_ok=True)


def _run(spec: dict, attempt: Path, mcap: Path, t0: float) -> dict:
    from artmouth.protocol.loader import LoadedProtocol, parse_protocol
    from artmouth.report.loaded_run import analyse_run, load_run
    from artmouth.runner import run_protocol

    from .points import Point, protocol_text

    point = Point(spec["index"], spec["values"], spec["protocol"], spec["hash"], 0.0, {})
    protocol = parse_protocol(spec["protocol"], f"point {spec['index']}")
    loaded = LoadedProtocol(spec["name"], Path(f"{spec['name']}.yaml"), protocol_text(point), protocol)
    keep_mcap = spec["keep"] == "mcap"
    if keep_mcap:  # the file is the point's record: written, then read back for the analysis
        attempt.parent.mkdir(parents=True, exist_ok=True)
        result = run_protocol(loaded, output=attempt, force=True)
    else:  # only the analysis is kept: the run stays in memory as its file would hold it (no writer, no read-back)
        result = run_protocol(loaded, record="memory")
    t_run = time.perf_counter()
    run_info = {"status": result.status, "duration_s": result.duration_s, "sim_wall_s": result.wall_s,
                "size_bytes": result.size_bytes}
    if result.status == "interrupted":
        return {"hash": spec["hash"], "index": spec["index"], "status": "interrupted", "reason": result.reason}
    if result.status != "complete":
        _settle(attempt, mcap, keep=keep_mcap)
        return failure_record(spec, f"run {result.status}: {result.reason}", run=run_info,
                              wall_s=time.perf_counter() - t0)
    label = f"point{spec['index']}"
    if keep_mcap:
        analysed = load_run(attempt, label=label)
    else:
        try:
            analysed = analyse_run(cast("MemoryRun", result.memory), Path(label), label=label)
        finally:
            cast("MemoryRun", result.memory).close()  # record="memory": the run is in memory
    qs = quantities(analysed, spec["analyses"])
    del analysed
    _settle(attempt, mcap, keep=keep_mcap)
    t1 = time.perf_counter()
    return {"format": POINT_FORMAT, "hash": spec["hash"], "index": spec["index"], "values": spec["values"],
            "status": "done", "reason": "", "quantities": qs,
            "run": {**run_info, "mcap": mcap.name if keep_mcap else None},
            "wall_s": t1 - t0, "run_wall_s": t_run - t0, "analysis_wall_s": t1 - t_run,
            "host": socket.gethostname(), "pid": os.getpid(), "rss_mb": _rss_mb(), **provenance(spec)}


def _rss_mb() -> float:
    """The worker process's resident memory after the point (MB); NaN without psutil."""
    try:
        import psutil
    except ImportError:  # pragma: no cover - distributed depends on psutil
        return math.nan
    return psutil.Process().memory_info().rss / 1e6
