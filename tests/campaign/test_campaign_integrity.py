"""Campaign integrity on hand-built directories (no Dask, no simulation): content hashes of the input files
and versions, the directory lock, verified resume, the report never over the campaign's files, the
manifest rebuilt from the point files, duplicate points, the range cap, the dashboard option, interlocks."""

from __future__ import annotations

import json
import os
import shutil
import socket
from pathlib import Path

import pandas as pd
import pytest
from click.testing import CliRunner

from artmouth.campaign import driver, lock, points, store
from artmouth.campaign.points import load_campaign
from artmouth.campaign.task import failure_record, result_path, write_result
from artmouth.cli import main
from artmouth.paths import data_dir

HERE = Path(__file__).parent


def _campaign(tmp_path: Path, axes: str, extra: str = "", name: str = "c") -> Path:
    shutil.copy(HERE / "short_ramp.yaml", tmp_path / "short_ramp.yaml")
    f = tmp_path / f"{name}.yaml"
    f.write_text(f"version: 1\nprotocol: short_ramp.yaml\naxes:\n{axes}{extra}")
    return f


def _geometry_campaign(tmp_path: Path) -> tuple[Path, Path]:
    """A campaign over seeds whose base protocol blows a copy of the shipped geometry (an absolute path)."""
    geo = tmp_path / "geo.yaml"
    shutil.copy(data_dir() / "geometries" / "chamfered.yaml", geo)
    base = (HERE / "short_ramp.yaml").read_text().replace("geometry: chamfered", f"geometry: {geo}")
    assert str(geo) in base
    (tmp_path / "short_ramp.yaml").write_text(base)
    f = tmp_path / "c.yaml"
    f.write_text("version: 1\nprotocol: short_ramp.yaml\naxes:\n  - {path: seed, values: [1, 2]}\n")
    return f, geo


def _edit(geo: Path) -> None:
    """Change one number of the geometry (a plausible edit: the flue's discharge coefficient)."""
    text = geo.read_text()
    assert "discharge_coefficient:" in text
    lines = [ln if "discharge_coefficient:" not in ln else ln.split(":")[0] + ": 0.61" for ln in text.splitlines()]
    new = "\n".join(lines) + "\n"
    assert new != text
    geo.write_text(new)


QUANTITY = {"quantity": "theta_up[1<->2]", "value": 11.0, "uncertainty": 0.1, "unit": ""}


def _done(out: Path, loaded, point) -> Path:
    """A done result for ``point`` as a worker writes it (with the manifest's header and entry)."""
    rec = {**failure_record(driver.spec_of(loaded, point, out), "x"), "status": "done", "reason": "",
           "quantities": [QUANTITY]}
    write_result(out, rec)
    return result_path(out, point.hash)


def _all_done(out: Path, loaded) -> None:
    out.mkdir(parents=True, exist_ok=True)
    store.write_manifest(out, loaded)
    for p in loaded.points:
        _done(out, loaded, p)


def _snapshot(out: Path) -> dict:
    return {str(p.relative_to(out)): p.read_bytes() for p in sorted(out.rglob("*")) if p.is_file()}


def _run(f: Path, out: Path, *extra: str):
    return CliRunner().invoke(main, ["campaign", "run", str(f), "-o", str(out), "--quiet", *extra])


# --- content hashes -----------------------------------------------------------------------------------------

def test_hash_covers_input_file_content_not_its_name(tmp_path):
    f, geo = _geometry_campaign(tmp_path)
    first = load_campaign(f).points[0]
    assert first.inputs["instrument.geometry"]["path"] == str(geo)
    assert set(first.inputs) == {"instrument.geometry", "instrument.fingering"}
    moved = tmp_path / "elsewhere.yaml"  # the same bytes under another name: the same point
    shutil.copy(geo, moved)
    (tmp_path / "short_ramp.yaml").write_text((tmp_path / "short_ramp.yaml").read_text().replace(str(geo), str(moved)))
    assert load_campaign(f).points[0].hash == first.hash
    _edit(moved)  # an edited geometry: another point
    assert load_campaign(f).points[0].hash != first.hash


def test_hash_covers_artmouth_and_model_versions(tmp_path, monkeypatch):
    import artmouth

    f = _campaign(tmp_path, "  - {path: seed, values: [1]}\n")
    h = load_campaign(f).points[0].hash
    monkeypatch.setattr(artmouth, "__version__", artmouth.__version__ + ".post1")
    h_version = load_campaign(f).points[0].hash
    monkeypatch.setattr(points, "MODEL_VERSION", points.MODEL_VERSION + 1)
    h_model = load_campaign(f).points[0].hash
    assert len({h, h_version, h_model}) == 3


def test_an_edited_geometry_reruns_its_point_and_says_why(tmp_path):
    f, geo = _geometry_campaign(tmp_path)
    out = tmp_path / "out"
    loaded = load_campaign(f)
    _all_done(out, loaded)
    assert driver.pending_points(loaded, out) == []
    _edit(geo)
    edited = load_campaign(f)
    todo = driver.pending_points(edited, out)
    assert sorted(p.index for p in todo) == [0, 1]  # both points blow the edited geometry
    stale = driver.stale_points(edited, out, todo)
    assert [i for i, _ in stale] == [0, 1]
    assert all(f"instrument.geometry file {geo} changed" in why for _, why in stale), stale
    # the old results stay on disk: nothing recorded is lost
    assert all(result_path(out, p.hash).is_file() for p in loaded.points)


def test_a_point_of_another_version_is_reported_stale(tmp_path, monkeypatch):
    import artmouth

    f = _campaign(tmp_path, "  - {path: seed, values: [1]}\n")
    out = tmp_path / "out"
    _all_done(out, load_campaign(f))
    monkeypatch.setattr(artmouth, "__version__", "9.9.9")
    loaded = load_campaign(f)
    todo = driver.pending_points(loaded, out)
    assert len(todo) == 1
    [(index, why)] = driver.stale_points(loaded, out, todo)
    assert index == 0 and "artmouth version" in why and "-> 9.9.9" in why, why


# --- one run at a time ------------------------------------------------------------------------------------

def test_second_run_is_refused_while_the_first_holds_the_lock(tmp_path):
    """The first run holds the directory (its lock taken here, as a run takes it): the second is refused
    in one line naming the holder, and touches nothing; once the first has ended, it runs (here: every
    point is done, so it only checks them)."""
    f = _campaign(tmp_path, "  - {path: seed, values: [1, 2]}\n")
    out = tmp_path / "out"
    loaded = load_campaign(f)
    _all_done(out, loaded)
    before = _snapshot(out)
    with lock.acquire(out, campaign="c") as first:
        held = _snapshot(out)
        r = _run(f, out)
        assert r.exit_code == 2, r.output
        lines = [ln for ln in r.output.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), r.output
        assert f"pid {os.getpid()}" in lines[0] and socket.gethostname() in lines[0] and "running" in lines[0]
        assert _snapshot(out) == held  # nothing written, nothing lost
        assert first.path.is_file()
    assert not (out / lock.LOCK).exists()
    assert _snapshot(out) == before
    r = _run(f, out)
    assert r.exit_code == 0 and "2 points: 2 already done, 0 run, 0 failed" in r.output, r.output
    assert not (out / lock.LOCK).exists()


def _foreign_lock(out: Path, host: str, pid: int) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / lock.LOCK).write_text(json.dumps({"host": host, "pid": pid, "campaign": "c"}))


def test_a_stale_lock_on_this_host_is_taken_over(tmp_path):
    """A lock whose process died (no flock held on it) is taken over, and said so."""
    f = _campaign(tmp_path, "  - {path: seed, values: [1]}\n")
    out = tmp_path / "out"
    _all_done(out, load_campaign(f))
    _foreign_lock(out, socket.gethostname(), 999_999_999)
    r = _run(f, out)
    assert r.exit_code == 0, r.output
    assert f"warning: {out}: took over the lock of a run that is gone (host {socket.gethostname()}, " \
           "pid 999999999)" in r.output, r.output
    assert not (out / lock.LOCK).exists()


def test_a_lock_of_another_host_is_never_taken_automatically(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1]}\n")
    out = tmp_path / "out"
    _all_done(out, load_campaign(f))
    _foreign_lock(out, "labpc-7", 4242)
    before = _snapshot(out)
    r = _run(f, out)
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "host labpc-7, pid 4242" in lines[0] \
        and "--break-lock" in lines[0], r.output
    assert _snapshot(out) == before
    r = _run(f, out, "--break-lock")
    assert r.exit_code == 0, r.output
    assert "broke the lock of another run (host labpc-7, pid 4242; --break-lock)" in r.output
    assert not (out / lock.LOCK).exists()


def test_lock_is_exclusive_between_holders(tmp_path):
    """Two acquisitions in one process are two open files: the second is refused, then free."""
    tmp_path.joinpath("d").mkdir()
    d = tmp_path / "d"
    a = lock.acquire(d)
    with pytest.raises(lock.CampaignLocked, match="running"):
        lock.acquire(d)
    assert json.loads((d / lock.LOCK).read_text())["pid"] == os.getpid()
    a.release()
    with lock.acquire(d) as b:
        assert b.took_over is None
    assert sorted(d.iterdir()) == []  # no temporary file left


def test_another_campaign_needs_force(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1]}\n")
    out = tmp_path / "out"
    other = _campaign(tmp_path, "  - {path: seed, values: [1]}\n", name="other")
    _all_done(out, load_campaign(other))
    before = _snapshot(out)
    r = _run(f, out)
    assert r.exit_code == 2 and "holds another campaign ('other'" in r.output and "--force" in r.output, r.output
    assert r.output.count("\n") == 1 and _snapshot(out) == before
    loaded = load_campaign(f)
    assert store.check_directory(out, loaded, force=True) == []


# --- verified resume --------------------------------------------------------------------------------------

def test_a_corrupt_point_is_pending_and_said_so(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1, 2, 3]}\n", extra="keep: mcap\n")
    out = tmp_path / "out"
    loaded = load_campaign(f)
    _all_done(out, loaded)
    p0, p1, p2 = loaded.points
    result_path(out, p0.hash).write_text('{"format": 1, "hash": ')  # half-written
    # p1 and p2: keep: mcap, and no complete MCAP (p1 none, p2 truncated)
    (out / "points" / f"{p2.hash}.mcap").write_bytes(b"\x89MCAP0\r\n half a run")
    damaged: list = []
    todo = driver.pending_points(loaded, out, damaged)
    assert sorted(p.index for p in todo) == [0, 1, 2]
    why = dict(damaged)
    assert "does not read back" in why[0] and "integrity check" in why[1] and "integrity check" in why[2], why
    assert store.verify_point(out, p0, "analysis")[0] == "damaged"
    assert store.verify_point(out, p1, "analysis") == ("done", "")  # without MCAP files, its result is enough


# --- the report never over the campaign's own files --------------------------------------------------------

@pytest.mark.parametrize("target", ["campaign.json", "results.parquet", "points/HASH.json", "points/report.html",
                                    "campaign.csv"])
def test_report_cannot_overwrite_the_campaign(tmp_path, target):
    f = _campaign(tmp_path, "  - {path: seed, values: [1]}\n")
    out = tmp_path / "out"
    loaded = load_campaign(f)
    _all_done(out, loaded)
    store.write_table(out)
    if target == "campaign.csv":  # -o campaign.html writes its CSV as campaign.csv: allowed, the HTML too
        target = "campaign.html"
    target = target.replace("HASH", loaded.points[0].hash)
    before = _snapshot(out)
    r = CliRunner().invoke(main, ["campaign", "report", str(out), "-o", str(out / target), "--force"])
    if target == "campaign.html":
        assert r.exit_code == 0, r.output
        return
    assert r.exit_code == 2, r.output
    assert r.output.count("\n") == 1 and r.output.startswith("error: cannot write -o"), r.output
    assert _snapshot(out) == before


# --- the manifest rebuilt from the point files ------------------------------------------------------------

def test_repair_rebuilds_a_damaged_manifest(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1, 2, 3]}\n")
    out = tmp_path / "out"
    loaded = load_campaign(f)
    _all_done(out, loaded)
    result_path(out, loaded.points[2].hash).unlink()  # never run
    original = json.loads((out / store.MANIFEST).read_text())
    (out / store.MANIFEST).write_text('{"format": 1, "name": "c", "poi')
    r = CliRunner().invoke(main, ["campaign", "report", str(out), "-o", str(tmp_path / "r.html")])
    assert r.exit_code == 2 and "unreadable campaign manifest" in r.output, r.output
    r = CliRunner().invoke(main, ["campaign", "repair", str(out)])
    assert r.exit_code == 0 and "rebuilt from 2 point file(s) of campaign 'c'" in r.output, r.output
    rebuilt = json.loads((out / store.MANIFEST).read_text())
    assert rebuilt["points"] == original["points"][:2]
    assert {k: v for k, v in rebuilt.items() if k != "points"} == {k: v for k, v in original.items() if k != "points"}
    assert set(pd.read_parquet(out / store.TABLE)["point"]) == {0, 1}
    r = CliRunner().invoke(main, ["campaign", "repair", str(out)])
    assert r.exit_code == 0 and "intact" in r.output
    r = CliRunner().invoke(main, ["campaign", "report", str(out), "-o", str(tmp_path / "r.html")])
    assert r.exit_code == 0, r.output


def test_repair_without_point_files_is_one_error(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / store.MANIFEST).write_text("{")
    r = CliRunner().invoke(main, ["campaign", "repair", str(tmp_path / "out")])
    assert r.exit_code == 2 and r.output.count("\n") == 1 and "no point file" in r.output, r.output


def test_resume_rebuilds_a_damaged_manifest(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1, 2]}\n")
    out = tmp_path / "out"
    loaded = load_campaign(f)
    _all_done(out, loaded)
    (out / store.MANIFEST).write_text("{not json")
    r = _run(f, out)
    assert r.exit_code == 0 and "2 already done, 0 run" in r.output, r.output
    assert "warning:" in r.output and "damaged campaign manifest" in r.output and "rebuilt" in r.output
    assert [p["hash"] for p in store.read_manifest(out)["points"]] == [p.hash for p in loaded.points]


# --- planning: duplicates, the range cap, interlocks, the dashboard ----------------------------------------

def test_duplicate_points_are_merged(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1, 2, 1]}\n"
                            "  - {path: 'trajectory[1].up_s', values: [1.5, 1.50]}\n")
    loaded = load_campaign(f)
    assert [p.index for p in loaded.points] == [0, 1]
    assert len({p.hash for p in loaded.points}) == 2
    r = CliRunner().invoke(main, ["campaign", "validate", str(f)])
    assert r.exit_code == 0 and "valid (2 points" in r.output, r.output
    warnings = [ln for ln in r.output.splitlines() if ln.startswith("warning:")]
    assert len(warnings) == 1 and "4 duplicate point(s) merged" in warnings[0], r.output


@pytest.mark.parametrize("step", ["1e-320", "1e-9"])
def test_a_range_of_too_many_values_is_one_error(tmp_path, step):
    f = _campaign(tmp_path, f"  - {{path: 'trajectory[1].up_s', range: {{start: 1.5, stop: 3.0, step: {step}}}}}\n")
    r = CliRunner().invoke(main, ["campaign", "validate", str(f)])
    assert r.exit_code == 2, r.output
    assert r.output.count("\n") == 1 and r.output.startswith("error: ") and "at most 10000" in r.output, r.output
    assert "axes[0]" in r.output and "values" in r.output


def test_interlocks_off_warn_once_and_are_in_the_table(tmp_path):
    f = _campaign(tmp_path, "  - {path: safety.interlocks, values: [true, false]}\n"
                            "  - {path: seed, values: [1, 2]}\n")
    r = CliRunner().invoke(main, ["campaign", "validate", str(f)])
    assert r.exit_code == 0, r.output
    warnings = [ln for ln in r.output.splitlines() if ln.startswith("warning:")]
    assert len(warnings) == 1 and "safety.interlocks is false in 2 of 4 point(s) (point 2, 3)" in warnings[0], \
        r.output
    loaded = load_campaign(f)
    out = tmp_path / "out"
    out.mkdir()
    store.write_manifest(out, loaded)
    df = store.table(out)
    assert df.set_index("point")["interlocks"].to_dict() == {0: True, 1: True, 2: False, 3: False}
    assert load_campaign(_campaign(tmp_path, "  - {path: seed, values: [1]}\n", name="on")).warnings == []


@pytest.mark.parametrize("address", ["8787", "localhost:http", ":8787", "127.0.0.1:70000"])
def test_malformed_dashboard_address(tmp_path, address):
    f = _campaign(tmp_path, "  - {path: seed, values: [1]}\n")
    r = _run(f, tmp_path / "out", "--dashboard", address)
    assert r.exit_code == 2 and r.output.count("\n") == 1 and r.output.startswith("error: --dashboard"), r.output
    assert not (tmp_path / "out").exists()


def test_dashboard_not_with_a_scheduler(tmp_path):
    f = _campaign(tmp_path, "  - {path: seed, values: [1]}\n")
    r = _run(f, tmp_path / "out", "--dashboard", "127.0.0.1:8787", "--scheduler", "tcp://127.0.0.1:8786")
    assert r.exit_code == 2 and r.output.count("\n") == 1 and "--dashboard: not with --scheduler" in r.output, \
        r.output


def test_report_says_which_points_are_stale(tmp_path):
    f, geo = _geometry_campaign(tmp_path)
    out = tmp_path / "out"
    _all_done(out, load_campaign(f))
    r = CliRunner().invoke(main, ["campaign", "report", str(out), "-o", str(tmp_path / "a.html")])
    assert r.exit_code == 0 and "warning:" not in r.output, r.output
    _edit(geo)
    r = CliRunner().invoke(main, ["campaign", "report", str(out), "-o", str(tmp_path / "b.html")])
    assert r.exit_code == 0, r.output
    warnings = [ln for ln in r.output.splitlines() if ln.startswith("warning:")]
    assert len(warnings) == 1 and "2 point(s) are stale" in warnings[0] \
        and f"instrument.geometry file {geo} changed" in warnings[0], r.output


def test_a_lock_that_cannot_be_taken_is_one_error(tmp_path, monkeypatch):
    """A file system without hard links (or flock) is one error line, not a traceback."""
    def no_links(*_a, **_k):
        raise PermissionError(1, "Operation not permitted")

    d = tmp_path / "d"
    d.mkdir()
    monkeypatch.setattr(lock.os, "link", no_links)
    with pytest.raises(lock.OutputFileError, match="cannot take the campaign lock .Operation not permitted"):
        lock.acquire(d)
    assert sorted(d.iterdir()) == []
