"""Run a campaign's points on Dask: a local cluster by default, or an existing scheduler unchanged.

Each pending point is one task (:func:`artmouth.campaign.task.run_point`); the
client sends the resolved protocol (a few kB) and gets back a small record. One run
at a time holds the directory (:mod:`.lock`). Points already done and valid are
skipped (no cluster is started when none is left); damaged ones (a result that does
not read back, an MCAP failing its integrity check) are redone and said so, failed
ones redone, and a point whose input files or versions changed since it ran (a new
hash) runs again, said so too. The local cluster listens on 127.0.0.1 only, without
a dashboard unless one is asked for. A worker lost mid-point has its task rescheduled
by Dask on another worker (``distributed.scheduler.allowed-failures`` times); a point
that still cannot finish is recorded as failed with the reason. On SIGINT/SIGTERM
(:data:`artmouth.engine.interrupts.STOP`, checked between results) the pending tasks
are cancelled: every finished point stays usable and the summary says how many remain.
"""

from __future__ import annotations

import logging
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from artmouth.errors import ArtmouthError

from . import store
from .lock import acquire
from .points import LoadedCampaign, Point
from .task import failure_record, run_point, write_result

CONNECT_TIMEOUT_S = 5.0  #: how long to try an existing scheduler before giving up (s)
POLL_S = 0.25  #: how often the loop looks for a signal while it waits for results (s)
LOOPBACK = "127.0.0.1"  #: where the local cluster listens


@dataclass
class CampaignSummary:
    """What a campaign run did."""

    out_dir: Path
    total: int
    skipped: int  #: already done and valid
    done: int  #: finished in this run
    failed: int  #: recorded as failed in this run
    remaining: int  #: not done when interrupted (what a rerun will run), counted from the files
    status: str  #: complete or interrupted
    wall_s: float
    cluster_s: float = 0.0  #: starting or reaching the cluster (s)
    workers: int = 0
    dashboard: str | None = None
    task_wall_s: list[float] = field(default_factory=list)  #: each finished task's own time on its worker (s)
    rss_mb: list[float] = field(default_factory=list)  #: worker memory after each point (MB)
    failures: list[tuple[int, str]] = field(default_factory=list)  #: (point, reason)
    damaged: list[tuple[int, str]] = field(default_factory=list)  #: (point, why) of done points found damaged
    stale: list[tuple[int, str]] = field(default_factory=list)  #: (point, what changed) of points done before

    @property
    def overhead_per_point_s(self) -> float | None:
        """Worker time not spent inside a point, per point run: (workers x wall after the cluster is up
        - sum of the tasks' own times) / points run: scheduling, serialisation, idle tail (s)."""
        n = len(self.task_wall_s)
        if not n or not self.workers:
            return None
        return (self.workers * (self.wall_s - self.cluster_s) - sum(self.task_wall_s)) / n


def _quiet_dask() -> None:
    for name in ("distributed", "distributed.nanny", "distributed.scheduler", "distributed.worker",
                 "distributed.core", "distributed.comm", "bokeh", "tornado"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


def connect(workers: int | None, scheduler: str | None, dashboard: str | None = None):
    """A Dask client: on ``scheduler`` (an address, unchanged) or on a new local cluster of ``workers``
    processes with one thread each (default: one per core), listening on 127.0.0.1 only, with a dashboard
    only at ``dashboard`` (HOST:PORT). Returns (client, cluster or None)."""
    import os

    from distributed import Client, LocalCluster

    _quiet_dask()
    if scheduler is not None:
        try:
            return Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S}s"), None
        except (OSError, TimeoutError, ValueError) as exc:
            raise ArtmouthError(f"--scheduler {scheduler}: cannot reach the Dask scheduler "
                                f"({type(exc).__name__}: {' '.join(str(exc).split()) or 'timed out'})") from None
    n = workers or os.cpu_count() or 1
    # the scheduler's HTTP routes (health, metrics) listen anyway: on loopback, a free port, without the dashboard
    cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host=LOOPBACK,
                           dashboard_address=dashboard or f"{LOOPBACK}:0",
                           scheduler_kwargs={"dashboard": dashboard is not None}, silence_logs=logging.CRITICAL)
    return Client(cluster), cluster


def check_scheduler(scheduler: str) -> None:
    """Refuse a malformed scheduler address before anything else (one line)."""
    from urllib.parse import urlparse

    u = urlparse(scheduler if "://" in scheduler else f"tcp://{scheduler}")
    if u.scheme not in ("tcp", "tls", "inproc", "ws", "wss") or not u.hostname:
        raise ArtmouthError(f"--scheduler {scheduler!r}: not a scheduler address (tcp://HOST:8786)")
    try:
        _ = u.port  # urlparse checks the port only when it is read
    except ValueError:
        raise ArtmouthError(f"--scheduler {scheduler!r}: bad port") from None


def check_dashboard(address: str) -> None:
    """Refuse a malformed --dashboard address (HOST:PORT, port 0-65535) in one line."""
    host, sep, port = address.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ArtmouthError(f"--dashboard {address!r}: not HOST:PORT (e.g. 127.0.0.1:8787; port 0-65535)")


def _dashboard(client, asked: str | None) -> str | None:
    """The Dask dashboard's address, or why there is none (off unless asked for; it needs bokeh)."""
    import importlib.util

    if cluster_is_local(client) and asked is None:
        return None
    if cluster_is_local(client) and importlib.util.find_spec("bokeh") is None:
        return "none (the Dask dashboard needs bokeh: pip install bokeh)"
    return getattr(client, "dashboard_link", None) or "none"


def cluster_is_local(client) -> bool:
    return client.cluster is not None


def pending_points(loaded: LoadedCampaign, out_dir: Path, damaged: list | None = None) -> list[Point]:
    """Points not done and valid, longest first (the slowest start first; the tail stays short); each done
    point found damaged is appended to ``damaged`` as (index, why)."""
    todo = []
    for p in loaded.points:
        state, why = store.verify_point(out_dir, p, loaded.campaign.keep)
        if state != "done":
            todo.append(p)
        if state == "damaged" and damaged is not None:
            damaged.append((p.index, why))
    return sorted(todo, key=lambda p: -p.duration_s)


def stale_points(loaded: LoadedCampaign, out_dir: Path, todo: list[Point]) -> list[tuple[int, str]]:
    """(index, what changed) of the pending points the previous manifest lists, with the same axis values,
    under another hash whose result is done: their inputs or versions changed since they ran."""
    try:
        old = store.read_manifest(out_dir)
    except ArtmouthError:
        return []
    by_values = {store.values_key(e.get("values", {})): e for e in old.get("points", []) if isinstance(e, dict)}
    out = []
    for p in todo:
        e = by_values.get(store.values_key(p.values))
        if e is None or e.get("hash") == p.hash:
            continue
        rec = store.read_result(out_dir, str(e.get("hash")))
        if rec is None or rec["status"] != "done":
            continue
        out.append((p.index, store.what_changed(old.get("versions"), e.get("inputs"), p)))
    return out


def spec_of(loaded: LoadedCampaign, point: Point, out_dir: Path) -> dict:
    return {"index": point.index, "hash": point.hash, "values": point.values, "name": loaded.base_name,
            "protocol": point.protocol, "out_dir": str(out_dir.resolve()), "keep": loaded.campaign.keep,
            "analyses": list(loaded.campaign.analyses), "campaign": store.manifest_header(loaded),
            "entry": store.manifest_entry(point)}


def run_campaign(loaded: LoadedCampaign, out_dir: str | Path, *, workers: int | None = None,
                 scheduler: str | None = None, stop=None, force: bool = False, break_lock: bool = False,
                 dashboard: str | None = None,
                 on_start: Callable[[int, int, str | None], None] | None = None,
                 on_point: Callable[[dict, int, int], None] | None = None,
                 on_warning: Callable[[str], None] | None = None) -> CampaignSummary:
    """Run every pending point of ``loaded`` into ``out_dir``, holding its lock.

    on_start(pending, workers, dashboard) once the cluster is up; on_point(record, finished, pending) after
    each point; on_warning(line) for what the user should know (a lock taken over, a damaged manifest or
    point, points rerun because their inputs changed). ``stop``: a flag with ``.set`` (SIGINT/SIGTERM),
    polled between results. ``force``: run into a directory of another campaign; ``break_lock``: take the
    lock of another run; ``dashboard``: HOST:PORT of the local cluster's dashboard (default none).
    """
    out_dir = Path(out_dir)
    if scheduler is not None:
        check_scheduler(scheduler)
    if dashboard is not None:
        if scheduler is not None:
            raise ArtmouthError("--dashboard: not with --scheduler (the scheduler has its own dashboard)")
        check_dashboard(dashboard)
    store.check_directory(out_dir, loaded, force)  # before anything is written
    created = not out_dir.exists()
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        lock = acquire(out_dir, break_lock=break_lock, campaign=loaded.name)
    except BaseException:
        if created:
            out_dir.rmdir()
        raise
    warn = on_warning or (lambda _line: None)
    try:
        if lock.took_over is not None:
            who = f"host {lock.took_over.get('host')}, pid {lock.took_over.get('pid')}"
            warn(f"{out_dir}: broke the lock of another run ({who}; --break-lock)" if break_lock else
                 f"{out_dir}: took over the lock of a run that is gone ({who})")
        for line in store.check_directory(out_dir, loaded, force):  # again, now that no other run can change it
            warn(line)
        return _run_locked(loaded, out_dir, workers, scheduler, stop, dashboard, on_start, on_point, warn)
    finally:
        lock.release()
        if created and not any(out_dir.iterdir()):  # nothing was written (an unreachable scheduler)
            out_dir.rmdir()


def _run_locked(loaded, out_dir: Path, workers, scheduler, stop, dashboard, on_start, on_point, warn):
    from distributed import wait

    t0 = time.perf_counter()
    damaged: list[tuple[int, str]] = []
    todo = pending_points(loaded, out_dir, damaged)
    summary = CampaignSummary(out_dir, len(loaded.points), len(loaded.points) - len(todo), 0, 0, 0, "complete", 0.0)
    summary.damaged, summary.stale = damaged, stale_points(loaded, out_dir, todo)
    for index, why in damaged:
        warn(f"point {index} was done but {why}: it is run again")
    if summary.stale:
        shown = "; ".join(f"point {i}: {why}" for i, why in summary.stale[:3]) + \
            ("; ..." if len(summary.stale) > 3 else "")
        warn(f"{len(summary.stale)} point(s) done before are stale and run again ({shown}); their old results "
             "stay in points/")
    if not todo:
        store.write_manifest(out_dir, loaded)
        store.write_table(out_dir)
        summary.wall_s = time.perf_counter() - t0
        return summary
    # before anything is written: an unreachable scheduler writes nothing
    client, cluster = connect(workers, scheduler, dashboard)
    try:
        store.write_manifest(out_dir, loaded)
        for p in todo:
            store.clear_point(out_dir, p)
        summary.workers = len(client.scheduler_info().get("workers", {})) or (workers or 0)
        summary.dashboard = _dashboard(client, dashboard)
        summary.cluster_s = time.perf_counter() - t0
        if on_start is not None:
            on_start(len(todo), summary.workers, summary.dashboard)
        run_id = uuid.uuid4().hex[:8]  # this run's task keys: unique on a shared scheduler
        futures = {client.submit(run_point, spec_of(loaded, p, out_dir), key=f"campaign-point-{p.hash}-{run_id}",
                                 pure=False): p for p in todo}
        pending = set(futures)
        finished = 0
        while pending:
            if stop is not None and stop.set:
                client.cancel(list(pending))
                summary.status = "interrupted"
                summary.remaining = len(pending)
                break
            try:
                done, pending = wait(pending, timeout=POLL_S, return_when="FIRST_COMPLETED")
            except TimeoutError:  # nothing finished meanwhile: look at the flag again
                continue
            pending = set(pending)
            for fut in done:
                point = futures[fut]
                record = _record(fut, loaded, point, out_dir)
                finished += 1
                if record["status"] == "done":
                    summary.done += 1
                    summary.task_wall_s.append(float(record.get("wall_s", 0.0)))
                    if record.get("rss_mb") is not None:
                        summary.rss_mb.append(float(record["rss_mb"]))
                else:
                    summary.failed += 1
                    summary.failures.append((point.index, record.get("reason", "")))
                    if "wall_s" in record:
                        summary.task_wall_s.append(float(record["wall_s"]))
                if on_point is not None:
                    on_point(record, finished, len(todo))
        summary.wall_s = time.perf_counter() - t0
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    if summary.status == "interrupted":  # a point may have finished on its worker after the cancel: count the files
        summary.remaining = sum(not store.is_done(out_dir, p, loaded.campaign.keep) for p in loaded.points)
    else:  # every task has ended: what attempts on dead workers left goes
        for p in todo:
            store.remove_leftovers(out_dir, p)
    store.write_table(out_dir)
    return summary


def _record(fut, loaded: LoadedCampaign, point: Point, out_dir: Path) -> dict:
    """The finished task's record; a task that raised (a worker killed too often) is recorded as failed."""
    try:
        if fut.status == "finished":
            return fut.result()
        exc = fut.exception()
    except Exception as err:  # noqa: BLE001 - whatever Dask reports, the point is data
        exc = err
    reason = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
    if type(exc).__name__ == "KilledWorker":
        reason = f"the worker running it died (Dask KilledWorker): {reason}"
    record = failure_record(spec_of(loaded, point, out_dir), reason)
    write_result(out_dir, record)
    return record
