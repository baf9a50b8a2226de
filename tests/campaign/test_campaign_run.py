"""Running campaigns: the tidy table read back, resume, damaged points redone, failures as data, Ctrl-C."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from artmouth.cli import main

HERE = Path(__file__).parent
ROOT = HERE.parents[1]


def _campaign(tmp_path, axes: str, keep: str = "analysis", name: str = "c") -> Path:
    shutil.copy(HERE / "short_ramp.yaml", tmp_path / "short_ramp.yaml")
    f = tmp_path / f"{name}.yaml"
    f.write_text(f"version: 1\nprotocol: short_ramp.yaml\nkeep: {keep}\naxes:\n{axes}")
    return f


def _run(f, out, *extra):
    t0 = time.perf_counter()
    r = CliRunner().invoke(main, ["campaign", "run", str(f), "-o", str(out), "--quiet", *extra])
    return r, time.perf_counter() - t0


def test_run_resume_and_table(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1, 2]}\n")
    out = tmp_path / "out"
    r, first = _run(f, out, "--workers", "1")
    assert r.exit_code == 0, r.output
    assert "2 points: 0 already done, 2 run, 0 failed" in r.output
    df = pd.read_parquet(out / "results.parquet")
    assert set(df["point"]) == {0, 1} and set(df["status"]) == {"done"}
    assert list(df.columns[:3]) == ["point", "hash", "seed"]
    # the first regime change of the short ramp, going up: late on a 3 s ramp (83 Pa/s) against the
    # calibrated 120 s ramp's 10.59, as a delayed bifurcation is; each threshold with a finite uncertainty
    up = df[df["quantity"] == "theta_up[1<->2]"]
    assert len(up) == 2 and up["uncertainty"].notna().all() and (up["uncertainty"] > 0).all()
    assert ((up["value"] > 10.6) & (up["value"] < 11.6)).all(), up["value"]
    down = df[df["quantity"] == "theta_down[1<->2]"]
    assert ((down["value"] > 8.0) & (down["value"] < 8.9)).all(), down["value"]
    width = df[df["quantity"] == "width[1<->2]"].set_index("point")["value"]
    assert width.to_dict() == pytest.approx(
        (up.set_index("point")["value"] - down.set_index("point")["value"]).to_dict())
    # the table is the points' own result files
    for rec_file in (out / "points").glob("*.json"):
        rec = json.loads(rec_file.read_text())
        rows = df[df["hash"] == rec["hash"]].set_index("quantity")["value"]
        assert {q["quantity"]: q["value"] for q in rec["quantities"]} == pytest.approx(rows.to_dict(), nan_ok=True)
    assert not list((out / "points").glob("*.mcap"))  # keep: analysis
    # a rerun skips every point: no cluster, < 10 % of the first run
    r, again = _run(f, out, "--workers", "1")
    assert r.exit_code == 0 and "2 already done, 0 run" in r.output, r.output
    assert again < 0.1 * first, (again, first)
    # a new value of the axis: only the new point runs, into the same directory
    f.write_text(f.read_text().replace("[1, 2]", "[1, 2, 3]"))
    r, _ = _run(f, out, "--workers", "1")
    assert r.exit_code == 0 and "3 points: 2 already done, 1 run" in r.output, r.output
    # the report: the summary table first, the points beside it (CSV and Parquet, a row per point)
    check_report(out, tmp_path / "rep.html", 3)


def check_report(out: Path, html_path: Path, n_points: int) -> None:
    """The report of a seed-only campaign of the short ramp: its summary (one group, the seed scatter of every
    threshold next to its stated uncertainty), one figure (seeds are error bars, never an axis; <= 1600 px),
    the table of all points beside it."""
    import pyarrow.parquet as pq
    from test_campaign_report_units import embedded_pngs, png_width, summary_rows

    r = CliRunner().invoke(main, ["campaign", "report", str(out), "-o", str(html_path)])
    assert r.exit_code == 0, r.output
    html = html_path.read_text()
    assert html.index('<table id="summary">') < html.index("<figure")
    rows = summary_rows(html)
    assert rows[0] == ["quantity", "all points"] and rows[1] == ["mean ± stated", "seed scatter"]
    tidy = pd.read_parquet(out / "results.parquet")
    up = tidy[tidy["quantity"] == "theta_up[1<->2]"]
    shown = {row[0]: row[1:] for row in rows[2:]}["θ up threshold, regimes 1↔2"]
    assert shown[0].startswith(f"{up['value'].mean():.3f} ± ")
    assert shown[1].split()[0] == f"{up['value'].std(ddof=1):.3f}"
    flagged = up["value"].std(ddof=1) > ((up["uncertainty"] ** 2).mean()) ** 0.5
    assert ("▲" in shown[1]) == flagged
    pngs = embedded_pngs(html)
    assert list(pngs) == ["fig-thresholds"] and all(png_width(p) <= 1600 for p in pngs.values())
    stem = html_path.with_suffix("")
    for t in (pd.read_csv(f"{stem}.csv"), pq.read_table(f"{stem}.parquet").to_pandas()):
        assert list(t["point"]) == list(range(n_points)) and list(t["seed"]) == sorted(set(tidy["seed"]))
        assert list(t["theta_up[1<->2]"]) == pytest.approx(list(up.sort_values("point")["value"]))


@pytest.mark.slow
def test_report_of_the_short_campaign(tmp_path):
    """tests/campaign/short.yaml as shipped (two seeds of the short ramp), run and reported."""
    for name in ("short.yaml", "short_ramp.yaml"):
        shutil.copy(HERE / name, tmp_path / name)
    out = tmp_path / "out"
    r, _ = _run(tmp_path / "short.yaml", out, "--workers", "1")
    assert r.exit_code == 0, r.output
    check_report(out, tmp_path / "short.html", 2)


@pytest.mark.slow
def test_damaged_points_are_redone(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1, 2, 3]}\n", keep="mcap")
    out = tmp_path / "out"
    r, _ = _run(f, out, "--workers", "1")
    assert r.exit_code == 0, r.output
    mcaps = sorted((out / "points").glob("*.mcap"))
    jsons = sorted((out / "points").glob("*.json"))
    assert len(mcaps) == 3 and len(jsons) == 3
    with open(mcaps[0], "r+b") as fh:  # a truncated MCAP (no footer)
        fh.truncate(fh.seek(0, 2) // 2)
    jsons[1 if jsons[1].stem != mcaps[0].stem else 2].write_text('{"format": 1, "hash": ')  # a half-written result
    before = {p.name: p.stat().st_mtime_ns for p in jsons}
    r, _ = _run(f, out, "--workers", "1")
    assert r.exit_code == 0 and "3 points: 1 already done, 2 run, 0 failed" in r.output, r.output
    said = [ln for ln in r.output.splitlines() if ln.startswith("warning: point ")]  # each damaged point said so
    assert len(said) == 2 and any("integrity check" in ln for ln in said) \
        and any("does not read back" in ln for ln in said) and all("run again" in ln for ln in said), r.output
    after = {p.name: p.stat().st_mtime_ns for p in (out / "points").glob("*.json")}
    assert sum(before[k] != after[k] for k in before) == 2
    df = pd.read_parquet(out / "results.parquet")
    assert set(df["status"]) == {"done"} and df["point"].nunique() == 3
    from artmouth.io.reader import check_mcap

    for m in (out / "points").glob("*.mcap"):
        check_mcap(m)


def test_failures_are_data(tmp_path):
    # point 1 gets a stuck pressure sensor at 1 s: the rig's interlock trips, the run aborts
    f = _campaign(tmp_path, "  - path: faults\n    values: [[], [{type: sensor_stuck, at_s: 1.0}]]\n"
                            "  - {path: seed, values: [1, 2]}\n")
    out = tmp_path / "out"
    r, _ = _run(f, out, "--workers", "2")
    assert r.exit_code == 12, r.output  # 10 + two failed points
    assert "4 points: 0 already done, 2 run, 2 failed" in r.output
    df = pd.read_parquet(out / "results.parquet")
    failed = df[df["status"] == "failed"]
    assert sorted(failed["point"]) == [2, 3]
    assert failed["reason"].str.contains("aborted").all() and failed["reason"].str.contains("stuck").all(), \
        failed["reason"].tolist()
    assert failed["quantity"].isna().all()
    assert set(df[df["status"] == "done"]["point"]) == {0, 1}
    assert "failed: point 2: run aborted" in r.output


def _wait_for(pred, timeout_s, what):
    t0 = time.monotonic()
    while not pred():
        if time.monotonic() - t0 > timeout_s:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.2)


#: Loaded by every Python process of the interrupted campaign below (the CLI, Dask's workers): every point
#: but the first waits for a gate file the test never creates, so exactly one point is done when the
#: SIGINT lands, whatever the machine's speed.
GATE_SITECUSTOMIZE = """\
import os, time
import artmouth.campaign.task as _task
_real_run = _task._run
def _gated_run(spec, *args, **kwargs):
    if spec["index"] > 0:
        while not os.path.exists(os.environ["ARTMOUTH_TEST_GATE"]):
            time.sleep(0.01)
    return _real_run(spec, *args, **kwargs)
_task._run = _gated_run
"""


@pytest.mark.slow
@pytest.mark.subprocess
def test_ctrl_c_keeps_finished_points(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1, 2, 3, 4]}\n")
    out = tmp_path / "out"
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(GATE_SITECUSTOMIZE)
    gate = tmp_path / "gate"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(ROOT)]), "ARTMOUTH_TEST_GATE": str(gate)}
    proc = subprocess.Popen([sys.executable, "-m", "artmouth.cli", "campaign", "run", str(f), "-o", str(out),
                             "--workers", "1"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        _wait_for(lambda: len(list((out / "points").glob("*.json"))) >= 1 if (out / "points").is_dir() else False,
                  240, "the first point")
        os.killpg(proc.pid, signal.SIGINT)  # like Ctrl-C in a terminal: the whole process group
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, (stdout, stderr)
    line = [ln for ln in stderr.splitlines() if ln.startswith("interrupted:")]
    assert line, stderr
    finished = sum(json.loads(p.read_text())["status"] == "done" for p in (out / "points").glob("*.json"))
    assert len(list((out / "points").glob("*.json"))) == finished  # an interrupted point leaves no result
    assert finished == 1  # the gate held the others
    assert "1 of 4 points done" in line[0] and "3 remain" in line[0], line
    r, _ = _run(f, out, "--workers", "1")
    assert r.exit_code == 0 and "4 points: 1 already done, 3 run, 0 failed" in r.output, r.output


@pytest.mark.slow
def test_ramp_rate_extrapolation_report(tmp_path):
    """Three ramp rates: the up threshold is met later and the down threshold earlier the faster the ramp
    (a delayed bifurcation); the report fits both to rate 0 and writes the figure and the fit table."""
    shutil.copy(HERE / "short_ramp.yaml", tmp_path / "short_ramp.yaml")
    f = tmp_path / "rate.yaml"
    f.write_text("version: 1\nprotocol: short_ramp.yaml\naxes:\n  - zip:\n"
                 "      - {path: 'trajectory[1].up_s', values: [1.5, 3.0, 6.0]}\n"
                 "      - {path: 'trajectory[1].down_s', values: [1.5, 3.0, 6.0]}\n"
                 "analyses: [thresholds]\nextrapolate: {segment: 1, reference_duration_s: 3.0}\n")
    out = tmp_path / "out"
    r, _ = _run(f, out, "--workers", "2")
    assert r.exit_code == 0, r.output
    df = pd.read_parquet(out / "results.parquet")
    assert set(df["quantity"].str.split("[").str[0]) == {"theta_up", "theta_down", "pressure_up_pa", "pressure_down_pa"}
    rates = sorted(df["ramp_rate_up_pa_s"].unique())
    assert rates == pytest.approx([250.0 / 6.0, 250.0 / 3.0, 250.0 / 1.5])
    r = CliRunner().invoke(main, ["campaign", "report", str(out), "-o", str(tmp_path / "rate.html")])
    assert r.exit_code == 0, r.output
    fits = pd.read_csv(tmp_path / "rate_extrapolation.csv").set_index("quantity")
    up, down = fits.loc["theta_up[1<->2]"], fits.loc["theta_down[1<->2]"]
    assert up["slope"] > 3 * up["slope_uncertainty"] and down["slope"] < -3 * down["slope_uncertainty"]
    measured_up = df[df["quantity"] == "theta_up[1<->2]"]["value"]
    assert up["theta_0"] < measured_up.min() and up["bias"] > 0
    assert (tmp_path / "rate_extrapolation.png").read_bytes().startswith(b"\x89PNG")
    html = (tmp_path / "rate.html").read_text()
    assert 'id="extrapolation"' in html and 'id="extrapolation-models"' in html


def test_a_retry_after_a_dead_attempt_runs(tmp_path):
    """Dask reruns the point of a killed worker on another one: the files the dead attempt left (its
    partial MCAP under the point's name or its own) neither stop the retry nor survive the campaign."""
    from artmouth.campaign import store
    from artmouth.campaign.driver import spec_of
    from artmouth.campaign.points import load_campaign
    from artmouth.campaign.task import run_point
    from artmouth.io.reader import check_mcap

    loaded = load_campaign(_campaign(tmp_path, "  - {path: seed, values: [1]}\n", keep="mcap"))
    out = tmp_path / "out"
    (out / "points").mkdir(parents=True)
    point = loaded.points[0]
    dead = [out / "points" / f"{point.hash}.mcap.partial",
            out / "points" / f"{point.hash}.otherhost-77-abcdef.mcap.partial",
            out / "points" / f"{point.hash}.otherhost-78-abcdef.mcap"]
    for d in dead:
        d.write_bytes(b"\x89MCAP0\r\n half a run")
    rec = run_point(spec_of(loaded, point, out))
    assert rec["status"] == "done", rec
    assert check_mcap(out / "points" / f"{point.hash}.mcap") == rec["run"]["size_bytes"]
    store.remove_leftovers(out, point)
    assert sorted(p.name for p in (out / "points").iterdir()) == [f"{point.hash}.json", f"{point.hash}.mcap"]
