"""A campaign on a real Dask cluster: `dask scheduler` and `dask worker` started as separate processes on
127.0.0.1 and used unchanged through --scheduler; one worker killed mid-campaign, every point still done."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

HERE = Path(__file__).parent
ROOT = HERE.parents[1]
DASK = Path(sys.executable).with_name("dask")

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(not DASK.exists(),
                                 reason="the `dask` command is missing: pip install 'dask[distributed]'")]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for(pred, timeout_s, what):
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout_s:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.2)


def _listening(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


@pytest.fixture
def cluster(tmp_path):
    """(address, [worker processes]): a scheduler and two single-thread workers without nanny (a killed
    worker stays dead), each a separate process."""
    port = _free_port()
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    log = open(tmp_path / "dask.log", "w")
    procs = [subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], env=env, stdout=log, stderr=log)]
    try:
        _wait_for(lambda: _listening(port), 60, "the scheduler")
        address = f"tcp://127.0.0.1:{port}"
        workers = [subprocess.Popen([str(DASK), "worker", address, "--nthreads", "1", "--no-nanny",
                                     "--no-dashboard", "--host", "127.0.0.1", "--name", f"w{k}"],
                                    env=env, stdout=log, stderr=log) for k in range(2)]
        procs += workers
        from distributed import Client

        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        log.close()


def _campaign(tmp_path, seeds) -> Path:
    shutil.copy(HERE / "short_ramp.yaml", tmp_path / "short_ramp.yaml")
    f = tmp_path / "c.yaml"
    f.write_text(f"version: 1\nprotocol: short_ramp.yaml\naxes:\n  - {{path: seed, values: {list(seeds)}}}\n")
    return f


def _done(out: Path) -> list[dict]:
    if not (out / "points").is_dir():
        return []
    recs = []
    for p in (out / "points").glob("*.json"):
        try:
            recs.append(json.loads(p.read_text()))
        except ValueError:
            pass
    return [r for r in recs if r["status"] == "done"]


@pytest.mark.subprocess
def test_campaign_through_an_existing_scheduler_with_a_worker_killed(tmp_path, cluster):
    address, workers = cluster
    f = _campaign(tmp_path, range(1, 7))
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.Popen([sys.executable, "-m", "artmouth.cli", "campaign", "run", str(f), "-o", str(out),
                            "--scheduler", address], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
    try:
        _wait_for(lambda: len(_done(out)) >= 1, 300, "the first point")
        finished_before = len(_done(out))
        victim = workers[0]
        victim.send_signal(signal.SIGKILL)  # mid-campaign: the worker dies with its point
        victim.wait(timeout=30)
        stdout, stderr = run.communicate(timeout=600)
    finally:
        if run.poll() is None:
            run.kill()
    assert finished_before < 6
    assert run.returncode == 0, (stdout, stderr)
    assert "6 points: 0 already done, 6 run, 0 failed" in stdout, stdout
    df = pd.read_parquet(out / "results.parquet")
    assert df["point"].nunique() == 6 and set(df["status"]) == {"done"}
    up = df[df["quantity"] == "theta_up[1<->2]"]["value"]
    assert len(up) == 6 and ((up > 10.6) & (up < 11.6)).all()
    # the points ran in the workers' processes, not in the client's; after the kill only the survivor ran
    pids = {r["pid"] for r in _done(out)}
    assert run.pid not in pids and workers[1].pid in pids
    assert workers[1].poll() is None  # the cluster is left as it was found (the survivor still up)
    # what the killed worker's attempt left is gone: one result per point, nothing partial
    assert sorted(p.suffix for p in (out / "points").iterdir()) == [".json"] * 6
