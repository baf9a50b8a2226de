"""The campaign report from small synthetic campaign directories (no Dask, no simulation).

A campaign directory is its manifest (``campaign.json``) and one result file per point
(``points/<hash>.json``), as :mod:`artmouth.campaign.store` and :mod:`artmouth.campaign.task`
write them; these tests write both by hand, so every number the report shows is known.
"""

from __future__ import annotations

import itertools
import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from artmouth.campaign import report, store
from artmouth.campaign.extrapolate import extrapolate_table, measured_shift
from artmouth.campaign.points import POINT_FORMAT
from artmouth.campaign.task import result_path
from artmouth.cli import main

UNITS = {"theta_up": "", "theta_down": "", "pressure_up_pa": "Pa", "rms_error_pa": "Pa"}


def _q(name: str, value: float, u: float = math.nan) -> dict:
    return {"quantity": name, "value": value, "uncertainty": u, "unit": UNITS[name.split("[")[0]]}


def write_campaign(out: Path, axes: list[str], points: list[dict], *, entries=None, extrapolate=None,
                   name: str = "synthetic") -> Path:
    """A campaign directory: each point a dict with ``values`` and ``quantities`` (done), ``reason``
    (failed) or ``missing: True`` (no result file), and optionally ``rates`` and ``span``."""
    (out / "points").mkdir(parents=True)
    listed = []
    for i, p in enumerate(points):
        h = f"{i:016x}"
        listed.append({"index": i, "hash": h, "values": p["values"], "rates_pa_s": p.get("rates", {}),
                       "span_pa": p.get("span")})
        if p.get("missing"):
            continue
        failed = "reason" in p
        rec = {"format": POINT_FORMAT, "hash": h, "index": i, "values": p["values"],
               "status": "failed" if failed else "done", "reason": p.get("reason", ""),
               "quantities": [] if failed else p["quantities"]}
        result_path(out, h).write_text(json.dumps(rec, allow_nan=True))
    manifest = {"format": POINT_FORMAT, "name": name, "file": f"{name}.yaml", "text": "", "base_protocol": "short_ramp",
                "axes": axes, "axis_entries": entries or [[a] for a in axes], "keep": "analysis",
                "analyses": ["thresholds", "regulation"], "extrapolate": extrapolate, "points": listed}
    (out / store.MANIFEST).write_text(json.dumps(manifest))
    return out


SEEDS = [10, 1, 2, 3]  # listed out of order: 10 sorts before 2 as text
FINGERINGS = ["G4", "A4"]
DONE = [(s, f) for s in (10, 1, 2) for f in FINGERINGS]  # points 0-5; seed 3: G4 failed (6), A4 never run (7)


def _theta(seed: int, fingering: str) -> float:
    return 10.0 + 0.01 * seed + (0.5 if fingering == "A4" else 0.0)


def _grid_campaign(tmp_path: Path) -> Path:
    points: list[dict] = []
    for seed, fing in itertools.product(SEEDS, FINGERINGS):
        values = {"seed": seed, "instrument.fingering": fing}
        if (seed, fing) == (3, "G4"):
            points.append({"values": values, "reason": "run aborted: pressure sensor stuck"})
        elif (seed, fing) == (3, "A4"):
            points.append({"values": values, "missing": True})
        else:
            th = _theta(seed, fing)
            points.append({"values": values, "quantities": [
                _q("rms_error_pa", 0.5 + seed), _q("pressure_up_pa[1<->2]", 20.0 * th, 1.0),
                _q("theta_up[1<->2]", th, 0.02)]})
    return write_campaign(tmp_path / "grid", ["seed", "instrument.fingering"], points)


def _report(*args: str):
    return CliRunner().invoke(main, ["campaign", "report", *args])


def test_report_table_is_one_row_per_point_and_quantity_with_units(tmp_path):
    out = _grid_campaign(tmp_path)
    html_path = tmp_path / "rep.html"
    r = _report(str(out), "-o", str(html_path))
    assert r.exit_code == 0, r.output
    assert r.stdout.splitlines() == [f"report: {html_path}", f"table: {tmp_path / 'rep.csv'}"]  # no extrapolation
    csv = pd.read_csv(tmp_path / "rep.csv")
    done = csv[csv["status"] == "done"]
    assert len(csv) == 6 * 3 + 2 and len(done) == 6 * 3
    assert not done.duplicated(["point", "quantity"]).any()
    assert set(done["point"]) == set(range(6))
    units = done.groupby(done["quantity"].str.split("[").str[0])["unit"].apply(lambda u: set(u.fillna("")))
    assert units.to_dict() == {"pressure_up_pa": {"Pa"}, "rms_error_pa": {"Pa"}, "theta_up": {""}}
    theta = done[done["quantity"] == "theta_up[1<->2]"].set_index("point")["value"]
    assert theta.to_dict() == pytest.approx({k: _theta(*v) for k, v in enumerate(DONE)})
    other = csv[csv["status"] != "done"].set_index("point")
    assert other.loc[6, "status"] == "failed" and other.loc[6, "reason"] == "run aborted: pressure sensor stuck"
    assert other.loc[7, "status"] == "missing" and other.loc[7, "reason"] == "not run yet"
    assert other["quantity"].isna().all()

    html = html_path.read_text()
    assert "8 point(s): 6 done, 1 failed, 1 not run" in html and 'class="warning"' in html
    assert "axes seed, instrument.fingering" in html
    # one figure per quantity, in the report's order (thresholds first, then pressures, the rest after)
    captions = re.findall(r'<figure id="fig-q\d+"><img alt="([^ "]+) against each axis', html)
    assert captions == ["theta_up[1&lt;-&gt;2]", "pressure_up_pa[1&lt;-&gt;2]", "rms_error_pa"]
    # two axes: a 2-D map of the threshold only
    assert re.findall(r'<figure id="(fig-map\d+)">', html) == ["fig-map0"]
    failed = re.search(r'<table id="failed">.*?</table>', html, re.S)
    assert failed is not None
    rows = re.findall(r"<tr>(.*?)</tr>", failed.group(0))
    assert len(rows) == 2  # the header and the failed point; the point not run is not a failure
    assert re.findall(r"<td[^>]*>(.*?)</td>", rows[1]) == ["6", "seed=3, instrument.fingering=G4",
                                                          "run aborted: pressure sensor stuck"]

    # an existing report is not replaced without --force (refused before any figure is drawn), and is with it
    r = _report(str(out), "-o", str(html_path))
    assert r.exit_code == 2 and len(r.stderr.splitlines()) == 1 and r.stderr.startswith("error: "), r.output
    assert html_path.read_text() == html
    r = _report(str(out), "-o", str(html_path), "--force")
    assert r.exit_code == 0, r.output


def test_integer_axis_is_sorted_numerically(tmp_path):
    df = store.table(_grid_campaign(tmp_path))
    done = df[df["status"] == "done"]
    fig = report.quantity_figure(done, "theta_up[1<->2]", ["seed", "instrument.fingering"])
    seed_ax, fing_ax = fig.axes[:2]
    assert [t.get_text() for t in seed_ax.get_xticklabels()] == ["1", "2", "10"]
    assert seed_ax.get_xscale() == "log"  # 10/1 >= 10
    assert seed_ax.get_xlabel() == "seed" and seed_ax.get_ylabel() == "theta_up[1<->2]"  # theta has no unit
    # one line per fingering, through its points at the seed values
    lines = {c.get_label(): c.lines[0] for c in seed_ax.containers}
    assert set(lines) == {"instrument.fingering=G4", "instrument.fingering=A4"}
    for fing in FINGERINGS:
        line = lines[f"instrument.fingering={fing}"]
        assert list(line.get_xdata()) == [1.0, 2.0, 10.0]
        assert list(line.get_ydata()) == pytest.approx([_theta(s, fing) for s in (1, 2, 10)])
    # a text axis: its values sorted as text, at 0, 1, ...
    assert [t.get_text() for t in fing_ax.get_xticklabels()] == ["A4", "G4"]
    assert list(fing_ax.containers[0].lines[0].get_xdata()) == [0, 1]
    pressure = report.quantity_figure(done, "pressure_up_pa[1<->2]", ["seed"])
    assert pressure.axes[0].get_ylabel() == "pressure_up_pa[1<->2] (Pa)"

    grid = report.map_figure(done, "theta_up[1<->2]", "seed", "instrument.fingering")
    ax = grid.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["1", "2", "10"]
    assert [t.get_text() for t in ax.get_yticklabels()] == ["A4", "G4"]
    cells = {(round(t.get_position()[0]), round(t.get_position()[1])): t.get_text() for t in ax.texts}
    assert cells == {(i, j): f"{_theta(s, f):.3g}" for i, s in enumerate((1, 2, 10))
                     for j, f in enumerate(("A4", "G4"))}


def test_points_sharing_a_value_are_their_mean_with_own_and_scatter_uncertainty(tmp_path):
    # seed 1: two points (1 +- 0.3, 3 +- 0.4); seed 2: 5 without uncertainty and a point without a value;
    # seed 3: only a point without a value
    spec = [(1, 1.0, 0.3), (1, 3.0, 0.4), (2, 5.0, math.nan), (2, math.nan, 0.1), (3, math.nan, math.nan)]
    points = [{"values": {"seed": s}, "quantities": [_q("theta_up[1<->2]", v, u)]} for s, v, u in spec]
    df = store.table(write_campaign(tmp_path / "c", ["seed"], points))
    ax = report.quantity_figure(df, "theta_up[1<->2]", ["seed"]).axes[0]
    (container,) = ax.containers
    assert list(container.lines[0].get_xdata()) == [1.0, 2.0, 3.0]
    y = container.lines[0].get_ydata()
    assert y[0] == pytest.approx(2.0) and y[1] == pytest.approx(5.0) and math.isnan(y[2])
    half = {round(seg[0][0]): (seg[1][1] - seg[0][1]) / 2 for seg in container.lines[2][0].get_segments()
            if len(seg)}  # (no bar at the point without a value)
    own = math.sqrt((0.3 ** 2 + 0.4 ** 2) / 2) / math.sqrt(2)  # rms of the own uncertainties / sqrt(n)
    scatter = np.std([1.0, 3.0], ddof=1) / math.sqrt(2)  # standard error of the mean
    assert half[1] == pytest.approx(math.hypot(own, scatter))
    assert half[2] == 0.0  # one value, no uncertainty of its own: a bar of zero
    assert set(half) == {1, 2}
    assert ax.get_legend() is None  # a single axis: no series to tell apart


SPAN = 250.0
DURATIONS = [12.0, 1.5, 6.0, 3.0]  # up = down duration of segment 1; 3 s is the reference ramp
#: fingering -> direction -> (theta_0, slope per Pa/s)
TRUTH = {"G4": {"up": (10.5, 0.004), "down": (8.8, -0.003)}, "A4": {"up": (11.0, 0.006), "down": (9.2, -0.002)}}
OFFSET = {1: 0.001, 2: -0.001}  # seed to seed scatter, symmetric: the mean of the seeds is on the line
AXES = ["trajectory[1].up_s", "trajectory[1].down_s", "instrument.fingering", "seed"]


def _rate_campaign(tmp_path: Path) -> Path:
    points: list[dict] = []
    for d, fing, seed in itertools.product(DURATIONS, TRUTH, OFFSET):
        rate = SPAN / d
        qs = [_q(f"theta_{k}[1<->2]", t0 + a * rate + OFFSET[seed], 0.01) for k, (t0, a) in TRUTH[fing].items()]
        qs.append(_q("pressure_up_pa[1<->2]", 100.0 + rate, 1.0))  # not a threshold: not fitted
        points.append({"values": {AXES[0]: d, AXES[1]: d, AXES[2]: fing, AXES[3]: seed}, "quantities": qs,
                       "rates": {"up": rate, "down": rate}, "span": SPAN})
    return write_campaign(tmp_path / "rate", AXES, points, entries=[AXES[:2], AXES[2:3], AXES[3:]],
                          extrapolate={"segment": 1, "exponent": 1.0, "group_by": ["instrument.fingering"],
                                       "reference_duration_s": 3.0})


def test_extrapolation_recovers_known_thresholds_and_biases(tmp_path):
    out = _rate_campaign(tmp_path)
    html_path = tmp_path / "rate.html"
    r = _report(str(out), "-o", str(html_path))
    assert r.exit_code == 0, r.output
    png, fit_csv = tmp_path / "rate_extrapolation.png", tmp_path / "rate_extrapolation.csv"
    assert r.stdout.splitlines()[2:] == [f"figure: {png}", f"figure: {fit_csv}"]
    assert png.read_bytes().startswith(b"\x89PNG")
    fits = pd.read_csv(fit_csv)
    assert len(fits) == 4  # 2 fingerings x (up, down); the pressures are not thresholds
    for _, f in fits.iterrows():
        fing = f["group"].removeprefix("instrument.fingering=")
        direction = "up" if f["quantity"].startswith("theta_up") else "down"
        t0, a = TRUTH[fing][direction]
        assert f["theta_0"] == pytest.approx(t0, abs=1e-9) and f["slope"] == pytest.approx(a, abs=1e-12)
        assert 0 < f["theta_0_uncertainty"] < 0.01
        assert f["bias"] == pytest.approx(a * SPAN / 3.0, abs=1e-9)  # theta(3 s ramp) - theta_0
        assert (f["n"], f["rates"], f["exponent"], f["reference_duration_s"]) == (8, 4, 1.0, 3.0)
        assert f["chi2_dof"] == pytest.approx(8 * (0.001 / 0.01) ** 2 / 6)

    html = html_path.read_text()
    assert "axes trajectory[1].up_s = trajectory[1].down_s, instrument.fingering, seed" in html
    table = re.search(r'<table id="extrapolation">.*?</table>', html, re.S)
    assert table is not None and "bias of a 3 s ramp" in table.group(0)
    assert table.group(0).count('<tr class="regime-change">') == 4
    assert 'id="extrapolation-models"' in html and 'id="fig-extrapolation"' in html

    manifest = store.read_manifest(out)
    df = store.table(out, manifest)
    fitted = extrapolate_table(df, manifest)
    rows = report.model_rows(df, manifest, fitted)
    assert len(rows) == 4
    for f, (cells, cls) in zip(fitted, rows, strict=True):
        assert cls == "regime-change" and cells[:2] == [f.group, f.quantity.replace("<", "&lt;").replace(">", "&gt;")]
        assert cells[2].startswith(f"{f.theta_0:.3f} &plusmn;")  # p = 1: the campaign's own fit
        p_free = float(re.search(r", p = ([0-9.]+)", cells[5]).group(1))
        assert p_free == pytest.approx(1.0, abs=0.02)  # the data are linear in the rate
        # model-free: mean theta of the 3 s ramps minus that of the 12 s ones, each mean's uncertainty the
        # points' own (0.01 / sqrt 2) combined with the seeds' scatter (0.001)
        shift, u_shift = measured_shift(df, f, ["instrument.fingering"], SPAN)
        assert shift == pytest.approx(f.slope * (SPAN / 3.0 - SPAN / 12.0), abs=1e-12)
        assert u_shift == pytest.approx(math.sqrt(2) * math.hypot(0.01 / math.sqrt(2), 0.001))
        assert cells[6] == f"{shift:.3f} &plusmn; {u_shift:.3f}"

    fig = report.extrapolation_figure(df, fitted, ["instrument.fingering"])
    (ax,) = fig.axes
    assert ax.get_title(loc="left") == "regimes 1<->2" and ax.get_xlabel() == "ramp rate (Pa/s)"
    starts = sorted(float(ln.get_ydata()[0]) for ln in ax.lines if len(ln.get_xdata()) == 200)
    assert starts == pytest.approx(sorted(f.theta_0 for f in fitted))  # each fit drawn from rate 0


def test_report_of_a_campaign_with_nothing_done_is_one_error_line(tmp_path):
    out = write_campaign(tmp_path / "empty", ["seed"], [{"values": {"seed": 1}, "missing": True},
                                                       {"values": {"seed": 2}, "reason": "run aborted"}])
    r = _report(str(out), "-o", str(tmp_path / "r.html"))
    assert r.exit_code == 2
    assert r.stderr.splitlines() == [f"error: {out}: no point of campaign 'synthetic' is done yet: nothing to report"]
    assert not (tmp_path / "r.html").exists() and not (tmp_path / "r.csv").exists()
    r = _report(str(tmp_path), "-o", str(tmp_path / "r.html"))  # a directory without campaign.json
    assert r.exit_code == 2 and r.stderr.splitlines() == [
        f"error: {tmp_path}: not a campaign directory (campaign.json missing)"]
