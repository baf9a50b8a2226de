"""Campaign integrity in whole runs on a local Dask cluster (slow tier): an edited geometry reruns its
point, a second run on a running campaign's directory is refused and the first loses nothing, the local
cluster listens on loopback only and opens no dashboard unless asked."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from artmouth.campaign import driver
from artmouth.campaign.points import load_campaign
from artmouth.cli import main
from artmouth.paths import data_dir

HERE = Path(__file__).parent

pytestmark = pytest.mark.slow


def _run(f: Path, out: Path, *extra: str):
    return CliRunner().invoke(main, ["campaign", "run", str(f), "-o", str(out), "--quiet", "--workers", "1", *extra])


def test_an_edited_geometry_reruns_only_its_point(tmp_path):
    geo = tmp_path / "geo.yaml"
    shutil.copy(data_dir() / "geometries" / "chamfered.yaml", geo)
    shutil.copy(HERE / "short_ramp.yaml", tmp_path / "short_ramp.yaml")
    f = tmp_path / "c.yaml"
    f.write_text(f"version: 1\nprotocol: short_ramp.yaml\nanalyses: [thresholds]\naxes:\n"
                 f"  - {{path: instrument.geometry, values: ['{geo}', chamfered]}}\n")
    out = tmp_path / "out"
    r = _run(f, out)
    # the copy and the shipped file have the same bytes: one point, run once
    assert r.exit_code == 0 and "1 points: 0 already done, 1 run" in r.output and "1 duplicate" in r.output, r.output
    geo.write_text(geo.read_text().replace("discharge_coefficient: ", "discharge_coefficient: 0.6 #", 1))
    r = _run(f, out)
    assert r.exit_code == 0 and "2 points: 1 already done, 1 run, 0 failed" in r.output, r.output
    stale = [ln for ln in r.output.splitlines() if "stale" in ln]
    assert len(stale) == 1 and stale[0].startswith("warning: 1 point(s) done before are stale") \
        and f"instrument.geometry file {geo} changed" in stale[0], r.output
    df = pd.read_parquet(out / "results.parquet")
    assert set(df["status"]) == {"done"} and df["point"].nunique() == 2
    # point 1 (the shipped file) has the old bytes: the stale result of point 0 is its result now
    assert len(list((out / "points").glob("*.json"))) == 2


def test_a_second_run_while_the_first_runs_is_refused_and_nothing_is_lost(tmp_path):
    """The second run starts once the first one's cluster is up and its lock held (on_start): it is
    refused in one line, the first finishes every point."""
    shutil.copy(HERE / "short_ramp.yaml", tmp_path / "short_ramp.yaml")
    f = tmp_path / "c.yaml"
    f.write_text("version: 1\nprotocol: short_ramp.yaml\nanalyses: [thresholds]\naxes:\n"
                 "  - {path: seed, values: [1, 2]}\n")
    out = tmp_path / "out"
    second = []

    def start_the_second(pending, workers, dashboard):
        second.append(_run(f, out))

    summary = driver.run_campaign(load_campaign(f), out, workers=1, on_start=start_the_second)
    [r] = second
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "another campaign run is using it" in lines[0], r.output
    assert summary.done == 2 and summary.failed == 0
    df = pd.read_parquet(out / "results.parquet")
    assert set(df["status"]) == {"done"} and set(df["point"]) == {0, 1}
    assert not (out / "campaign.lock").exists()
    r = _run(f, out)
    assert r.exit_code == 0 and "2 already done, 0 run" in r.output, r.output


def _listening(pids: set[int]) -> list[str]:
    import psutil

    out = []
    for c in psutil.net_connections(kind="inet"):
        if c.status == psutil.CONN_LISTEN and c.pid in pids:
            out.append(c.laddr.ip)
    return out


def _tree() -> set[int]:
    import psutil

    me = psutil.Process()
    return {me.pid} | {c.pid for c in me.children(recursive=True)}


@pytest.mark.parametrize("dashboard", [None, "127.0.0.1:0"])
def test_local_cluster_listens_on_loopback_only(dashboard):
    import psutil

    try:
        psutil.net_connections(kind="inet")
    except psutil.AccessDenied:
        pytest.skip("psutil cannot list this machine's sockets")
    before = set(_listening(_tree()))
    client, cluster = driver.connect(1, None, dashboard)
    try:
        info = client.scheduler_info()
        addresses = [info["address"]] + list(info["workers"]) + [w.get("nanny") for w in info["workers"].values()]
        assert all(a.startswith("tcp://127.0.0.1:") for a in addresses if a), addresses
        ips = set(_listening(_tree())) - before
        assert ips and ips <= {"127.0.0.1"}, ips
        shown = driver._dashboard(client, dashboard)
        if dashboard is None:  # the scheduler's HTTP routes listen (loopback, checked above), no dashboard
            assert shown is None
            assert info.get("services", {}).get("dashboard") != 8787, info.get("services")
        else:
            assert shown is not None
    finally:
        client.close()
        cluster.close()
