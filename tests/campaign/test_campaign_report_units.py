"""The campaign report from small synthetic campaign directories (no Dask, no simulation).

A campaign directory is its manifest (``campaign.json``) and one result file per point
(``points/<hash>.json``), as :mod:`artmouth.campaign.store` and :mod:`artmouth.campaign.task`
write them; these tests write both by hand, so every number the report shows is known.
"""

from __future__ import annotations

import base64
import html as _html
import itertools
import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from click.testing import CliRunner

from artmouth.campaign import figures, report, store
from artmouth.campaign.extrapolate import RateFit, extrapolate_table, grid_shape, measured_shift
from artmouth.campaign.points import POINT_FORMAT
from artmouth.campaign.summary import seed_cell, seed_summary
from artmouth.campaign.task import result_path
from artmouth.cli import main

UNITS = {"theta_up": "", "theta_down": "", "width": "", "pressure_up_pa": "Pa", "rms_error_pa": "Pa",
         "max_abs_error_pa": "Pa"}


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


def png_width(data: bytes) -> int:
    """The width (px) in a PNG's IHDR chunk."""
    assert data.startswith(b"\x89PNG\r\n\x1a\n") and data[12:16] == b"IHDR"
    return int.from_bytes(data[16:20], "big")


def embedded_pngs(html: str) -> dict[str, bytes]:
    """Figure id -> the PNG embedded in the page."""
    return {i: base64.b64decode(d) for i, d in
            re.findall(r'<figure id="([^"]+)"><img alt="[^"]*" src="data:image/png;base64,([^"]+)"', html)}


def summary_rows(html: str) -> list[list[str]]:
    """The summary table's cells as text (header rows included)."""
    table = re.search(r'<table id="summary">.*?</table>', html, re.S)
    assert table is not None
    return [[_html.unescape(re.sub("<[^>]+>", "", c)) for c in re.findall(r"<t[dh][^>]*>(.*?)</t[dh]>", tr)]
            for tr in re.findall(r"<tr>(.*?)</tr>", table.group(0))]


def test_report_is_one_page_with_the_points_table_beside_it(tmp_path):
    out = _grid_campaign(tmp_path)
    html_path = tmp_path / "rep.html"
    r = _report(str(out), "-o", str(html_path))
    assert r.exit_code == 0, r.output
    beside = {s: tmp_path / f"rep{s}" for s in (".csv", ".parquet", "_summary.csv", "_thresholds.png", "_axis.png")}
    assert r.stdout.splitlines() == [f"report: {html_path}", f"table: {beside['.csv']}",
                                     f"table: {beside['.parquet']}", f"table: {beside['_summary.csv']}",
                                     f"figure: {beside['_thresholds.png']}", f"figure: {beside['_axis.png']}"]
    # the table of all points: one row per point (done, failed, not run), read back from CSV and Parquet alike
    manifest = store.read_manifest(out)
    csv = pd.read_csv(beside[".csv"])
    parquet = pq.read_table(beside[".parquet"]).to_pandas()
    for t in (csv, parquet):
        assert list(t["point"]) == [p["index"] for p in manifest["points"]] == list(range(8))
        assert list(t.columns[:4]) == ["point", "hash", "seed", "instrument.fingering"]
        assert list(t["seed"]) == [p["values"]["seed"] for p in manifest["points"]]
        assert list(t["status"]) == ["done"] * 6 + ["failed", "missing"]
        assert t.loc[6, "reason"] == "run aborted: pressure sensor stuck" and t.loc[7, "reason"] == "not run yet"
        assert list(t["theta_up[1<->2]"][:6]) == pytest.approx([_theta(*v) for v in DONE])
        assert list(t["theta_up[1<->2] uncertainty"][:6]) == pytest.approx([0.02] * 6)
        assert t["theta_up[1<->2]"][6:].isna().all() and t["rms_error_pa uncertainty"].isna().all()
    pd.testing.assert_frame_equal(csv[["point", "status", "theta_up[1<->2]"]],
                                  parquet[["point", "status", "theta_up[1<->2]"]])

    html = html_path.read_text()
    assert "8 point(s): 6 done, 1 failed, 1 not run" in html and 'class="warning"' in html
    # the page opens with the summary table, before any figure; then at most a few maps
    assert html.index('<table id="summary">') < html.index("<figure")
    pngs = embedded_pngs(html)
    assert list(pngs) == ["fig-thresholds", "fig-axis"]
    for fig_id, data in pngs.items():  # the PNGs beside the page are the embedded ones
        assert data == beside[f"_{fig_id.removeprefix('fig-')}.png"].read_bytes()
        assert png_width(data) <= figures.MAX_WIDTH_PX
    for name in ("rep.csv", "rep.parquet", "rep_summary.csv"):
        assert f'href="{name}"' in html
    # no internal field path as a label; seeds never an axis
    assert "fingering" in html and "noise seed" not in html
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
    beside[".csv"].unlink()
    r = _report(str(out), "-o", str(html_path))  # any existing output: refused, nothing written
    assert r.exit_code == 2 and not beside[".csv"].exists(), r.output
    r = _report(str(out), "-o", str(html_path), "--force")
    assert r.exit_code == 0, r.output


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
    assert r.stdout.splitlines()[-2:] == [f"figure: {png}", f"table: {fit_csv}"]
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
    assert ax.get_title(loc="left") == "regimes 1↔2" and ax.get_xlabel() == "ramp rate (Pa/s)"
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == ["A4: down", "A4: up", "G4: down", "G4: up"]
    assert legend.get_title().get_text() == "fingering"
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


# --- the summary table: seed scatter against the stated uncertainty ----------------------------------------

def _seeds_campaign(tmp_path: Path) -> Path:
    """Two fingerings x 3 seeds: G4's theta scatters 0.05 over its seeds with 0.01 stated (flagged), A4's
    0.001 with 0.01 stated (covered); A4 seed 3 misses the down threshold; one more fingering, C5, has a
    single seed."""
    th = {"G4": [10.0, 10.05, 10.10], "A4": [11.0, 11.001, 11.002]}
    points: list[dict] = []
    for fing, values in th.items():
        for seed, v in zip((1, 2, 3), values, strict=True):
            qs = [_q("theta_up[1<->2]", v, 0.01), _q("rms_error_pa", 1.0 + 0.1 * seed)]
            if not (fing == "A4" and seed == 3):
                qs.append(_q("theta_down[1<->2]", v - 2.0, 0.02 if seed == 1 else 0.04))
            points.append({"values": {"instrument.fingering": fing, "seed": seed}, "quantities": qs})
    points.append({"values": {"instrument.fingering": "C5", "seed": 1},
                   "quantities": [_q("theta_up[1<->2]", 12.0, 0.01)]})
    return write_campaign(tmp_path / "seeds", ["instrument.fingering", "seed"], points)


def test_summary_flags_seed_scatter_over_the_stated_uncertainty(tmp_path):
    out = _seeds_campaign(tmp_path)
    df = store.table(out)
    cells = {(c.group, c.quantity): c for c in seed_summary(df[df["status"] == "done"], ["instrument.fingering",
                                                                                         "seed"])}
    g4 = cells[(("G4",), "theta_up[1<->2]")]
    assert (g4.n, g4.of) == (3, 3) and g4.mean == pytest.approx(10.05)
    assert g4.scatter == pytest.approx(0.05) and g4.stated == pytest.approx(0.01)  # std ddof 1; rms of the own
    assert g4.flag and g4.ratio == pytest.approx(5.0)
    a4 = cells[(("A4",), "theta_up[1<->2]")]
    assert a4.scatter == pytest.approx(0.001) and not a4.flag
    down = cells[(("A4",), "theta_down[1<->2]")]  # seed 3 has none: 2 of 3, stated = rms(0.02, 0.04)
    assert (down.n, down.of) == (2, 3) and down.stated == pytest.approx(math.sqrt((0.02 ** 2 + 0.04 ** 2) / 2))
    c5 = cells[(("C5",), "theta_up[1<->2]")]
    assert c5.n == 1 and math.isnan(c5.scatter) and not c5.flag
    rms = cells[(("G4",), "rms_error_pa")]
    assert math.isnan(rms.stated) and not rms.flag  # no stated uncertainty: nothing to flag

    r = _report(str(out), "-o", str(tmp_path / "s.html"))
    assert r.exit_code == 0, r.output
    html = (tmp_path / "s.html").read_text()
    rows = summary_rows(html)
    assert rows[0] == ["quantity", "G4", "A4", "C5"]  # the groups in the campaign's order, not sorted as text
    assert rows[1] == ["mean ± stated", "seed scatter"] * 3
    by_label = {row[0]: row[1:] for row in rows[2:]}
    assert by_label["θ up threshold, regimes 1↔2"] == ["10.050 ± 0.010", "0.050 ▲ ×5.0", "11.001 ± 0.010",
                                                        "0.001", "12.000 ± 0.010", "not estimated (1 seed)"]
    assert by_label["θ down threshold, regimes 1↔2"][2] == "9.000 ± 0.032 (2/3 seeds)"
    assert by_label["rms regulation error (Pa)"][:2] == ["1.20", "0.10"]
    flagged = re.findall(r'<td class="scatter flag" data-scatter="([^"]+)" data-stated="([^"]+)"', html)
    g4_down = math.sqrt((0.02 ** 2 + 2 * 0.04 ** 2) / 3)
    assert [float(x) for pair in flagged for x in pair] == pytest.approx([0.05, 0.01, 0.05, g4_down], rel=1e-5)
    assert "<b>2 of 4</b> scatters with a stated uncertainty exceed it" in html
    # the summary CSV: every (group, quantity), the flag as a column
    summary = pd.read_csv(tmp_path / "s_summary.csv")
    assert len(summary) == len(cells)
    row = summary[(summary["instrument.fingering"] == "G4") & (summary["quantity"] == "theta_up[1<->2]")].iloc[0]
    assert (row["seeds"], row["mean"], row["seed_scatter"], row["stated_uncertainty"]) == pytest.approx(
        (3, 10.05, 0.05, 0.01))
    assert bool(row["scatter_exceeds_stated"]) and summary["scatter_exceeds_stated"].sum() == 2


def test_seed_cell_of_no_value_and_of_a_stated_zero():
    empty = seed_cell((), "q", "", [math.nan], [math.nan])
    assert empty.n == 0 and math.isnan(empty.mean) and not empty.flag and math.isnan(empty.ratio)
    zero = seed_cell((), "q", "", [1.0, 2.0], [0.0, 0.0])
    assert zero.flag and zero.ratio == math.inf
    assert report._scatter_cell(zero).count("&infin;") == 1
    assert report._value_cell(empty) == '<td class="na">&ndash;</td>'


# --- the maps: categories, numbers, seeds as error bars, labels, legend, width -----------------------------

PLANTS = [1, 2, 10, 11, 20, 3]  # listed out of order: as text they would sort 1 10 11 2 20 3
CONTROLLERS = ["adaptive-dither", "pole-compensating-dither"]


def _plants_campaign(tmp_path: Path, seeds=(1, 2)) -> Path:
    """rms error = plant + 0.5 for the second controller + 0.1 seed; plant 11 with the first controller failed."""
    points: list[dict] = []
    for plant, ctrl, seed in itertools.product(PLANTS, CONTROLLERS, seeds):
        values = {"rig.plant_variation": plant, "controller.type": ctrl, "seed": seed}
        if (plant, ctrl) == (11, CONTROLLERS[0]):
            points.append({"values": values, "reason": "run aborted: regulation lost"})
            continue
        rms = plant + 0.5 * CONTROLLERS.index(ctrl) + 0.1 * seed
        points.append({"values": values, "quantities": [_q("rms_error_pa", rms), _q("max_abs_error_pa", 3 * rms)]})
    return write_campaign(tmp_path / "plants", ["rig.plant_variation", "controller.type", "seed"], points)


def _report_and_figures(out: Path, html_path: Path) -> dict:
    """Report the campaign in ``out`` (exit 0) and return its figures by id, as the report draws them."""
    r = _report(str(out), "-o", str(html_path))
    assert r.exit_code == 0, r.output
    df = store.table(out)
    manifest = store.read_manifest(out)
    cells = seed_summary(df[df["status"] == "done"], report._first_paths(manifest))
    return {i: f for i, f, _ in report.figures(df, manifest, extrapolate_table(df, manifest), cells)}


def _bars_of(ax) -> list:
    """The capped error bars (the seed scatter) of a panel, in drawing order."""
    return [c for c in ax.containers if c.lines[0] is not None]


def test_integer_axis_as_numbers_categories_as_series_seeds_as_error_bars(tmp_path):
    out = _plants_campaign(tmp_path)
    drawn = _report_and_figures(out, tmp_path / "p.html")
    assert list(drawn) == ["fig-axis"]  # no thresholds: no threshold figure
    fig = drawn["fig-axis"]
    rms_ax = fig.axes[0]
    assert [t.get_text() for t in rms_ax.get_xticklabels()] == ["1", "2", "3", "10", "11", "20"]
    assert rms_ax.get_xscale() == "linear" and rms_ax.get_xlabel() == "drawn plant (index)"
    assert rms_ax.get_ylabel() == "rms regulation error (Pa)"
    # one series per controller; a marker per plant at its value (markers only: plants are no continuum);
    # its bar the seed scatter (std of plant + 0.1, plant + 0.2 = 0.0707)
    bars = _bars_of(rms_ax)
    assert [b.get_label() for b in bars] == CONTROLLERS
    for k, b in enumerate(bars):
        x = list(b.lines[0].get_xdata())  # the two series dodged by +-0.075 (the plants' spacing is 1)
        plants = [1, 2, 3, 10, 20] if k == 0 else [1, 2, 3, 10, 11, 20]
        assert x == pytest.approx([p + 0.15 * (k - 0.5) for p in plants])
        assert list(b.lines[0].get_ydata()) == pytest.approx([p + 0.5 * k + 0.15 for p in plants])
        assert b.lines[0].get_linestyle() == "None"
        half = [(seg[1][1] - seg[0][1]) / 2 for seg in b.lines[2][0].get_segments()]
        assert half == pytest.approx([math.sqrt(0.005)] * len(x))
    # the failed plant: a cross at the bottom, in its series' colour
    crosses = [ln for ln in rms_ax.lines if ln.get_marker() == "x"]
    assert len(crosses) == 1 and list(crosses[0].get_xdata()) == [11.0 - 0.075]
    # no axis is the seed; the legend (2 entries) outside every panel
    for ax in fig.axes:
        assert "seed" not in ax.get_xlabel() and "seed" not in ax.get_ylabel()
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    (legend,) = fig.legends
    assert [t.get_text() for t in legend.get_texts()] == [*CONTROLLERS, "failed point"]
    assert legend.get_title().get_text() == "controller"
    box = legend.get_window_extent(renderer)
    for ax in fig.axes:
        assert not box.overlaps(ax.get_window_extent(renderer))
    png = (tmp_path / "p_axis.png").read_bytes()
    assert png_width(png) <= figures.MAX_WIDTH_PX

    # the summary: per controller the spread over the 6 plants, the failed one counted; then one row per group
    html = (tmp_path / "p.html").read_text()
    assert html.index('<table id="population">') < html.index('<table id="summary">') < html.index("<figure")
    pop = re.search(r'<table id="population">.*?</table>', html, re.S).group(0)
    rows = [re.findall(r"<td[^>]*>(.*?)</td>", tr) for tr in re.findall(r"<tr>(.*?)</tr>", pop)][1:]
    first = [r for r in rows if r[0] == CONTROLLERS[0] and r[1] == "rms regulation error (Pa)"][0]
    means = [p + 0.15 for p in PLANTS if p != 11]
    assert first[2:] == ["5 (+1 failed)", f"{np.mean(means):.2f}", f"{np.std(means, ddof=1):.2f}",
                         f"{min(means):.2f}", f"{np.median(means):.2f}", f"{max(means):.2f}"]
    # the summary: a row per plant (numeric order), a column pair per quantity and controller
    rows = summary_rows(html)
    assert rows[0] == ["drawn plant (index)", "rms regulation error (Pa)", "max |regulation error| (Pa)"]
    assert rows[1] == CONTROLLERS * 2 and rows[2] == ["mean ± stated", "seed scatter"] * 4
    assert [row[0] for row in rows[3:]] == ["1", "2", "3", "10", "11", "20"]
    by_plant = {row[0]: row[1:] for row in rows[3:]}
    assert by_plant["11"][:2] == ["failed", "failed"] and by_plant["11"][2:4] == ["11.65", "0.07"]
    assert by_plant["3"][4:6] == [f"{3 * 3.15:.2f}", f"{3 * math.sqrt(0.005):.2f}"]


def test_summary_too_wide_as_blocks_is_a_row_per_group():
    """2 heads x 6 durations, 4 headline quantities with seeds: blocks per head would be 16 columns (> 12),
    so each group is a row and each quantity a column pair."""
    quantities = ["theta_up[1<->2]", "theta_down[1<->2]", "width[1<->2]", "rms_error_pa"]
    cells = [seed_cell((head, d), q, "", [1.0, 1.1], [0.01, 0.01]) for head in ("chamfered", "straight")
             for d in (15.0, 30.0, 60.0, 120.0, 240.0, 480.0) for q in quantities]
    entries = [["instrument.geometry"], ["trajectory[1].up_s", "trajectory[1].down_s"], ["seed"]]
    table, shown = report.summary_html(cells, [e[0] for e in entries], entries)
    rows = summary_rows(table)
    assert rows[0][0] == "flue geometry, segment 1 legs, up = down (s)" and len(rows[0]) == 1 + 4
    assert [r[0] for r in rows[2:4]] == ["chamfered, 15", "chamfered, 30"] and len(rows) == 2 + 12
    assert len(shown) == len(cells)


def test_a_campaign_without_seeds_says_the_scatter_is_not_estimated(tmp_path):
    out = _plants_campaign(tmp_path, seeds=(1,))
    r = _report(str(out), "-o", str(tmp_path / "p.html"))
    assert r.exit_code == 0, r.output
    html = (tmp_path / "p.html").read_text()
    rows = summary_rows(html)
    assert rows[2] == ["value ± stated"] * 4  # no scatter column
    assert "No group has two seeds: the seed scatter is <b>not estimated</b>" in html


def test_categorical_axis_is_categories_never_joined(tmp_path):
    df = store.table(_grid_campaign(tmp_path))
    done = df[df["status"] == "done"]
    fig = figures.axis_figure(done, ["theta_up[1<->2]"], ["instrument.fingering"], None)
    ax = fig.axes[0]
    assert [t.get_text() for t in ax.get_xticklabels()] == FINGERINGS  # the campaign's order
    assert ax.get_xlabel() == "fingering" and ax.get_ylabel() == "θ up threshold, regimes 1↔2"
    (bar,) = _bars_of(ax)
    assert list(bar.lines[0].get_xdata()) == [0.0, 1.0] and bar.lines[0].get_linestyle() == "None"
    # the mean over the seeds 10, 1, 2 of each fingering (seed 3 failed or was not run)
    assert list(bar.lines[0].get_ydata()) == pytest.approx([np.mean([_theta(s, f) for s in (10, 1, 2)])
                                                            for f in FINGERINGS])
    assert not fig.legends  # one series: nothing to tell apart
    # more series than a legend holds: no figure
    many = pd.concat([done, done.assign(point=done["point"] + 100)])
    many = many.assign(**{"instrument.fingering": many["point"].astype(str)})  # 12 series
    assert figures.axis_figure(many, ["theta_up[1<->2]"], ["seed"], ["instrument.fingering"]) is None


def test_ramp_rate_map_marks_the_papers_leg(tmp_path):
    out = _rate_campaign(tmp_path)
    drawn = _report_and_figures(out, tmp_path / "rate.html")
    assert list(drawn) == ["fig-thresholds", "fig-axis", "fig-extrapolation"]
    ax = drawn["fig-axis"].axes[0]
    assert ax.get_xlabel() == "segment 1 legs, up = down (s)" and ax.get_xscale() == "linear"  # 12/1.5 < 10
    assert [t.get_text() for t in ax.get_xticklabels()] == ["1.5", "3", "6", "12"]
    marks = [ln for ln in ax.lines if list(ln.get_xdata()) == [3.0, 3.0]]
    assert len(marks) == 1 and [t.get_text() for t in ax.texts] == ["paper: 3 s leg"]
    # joined along the duration (a continuous parameter), one series per fingering
    assert all(b.lines[0].get_linestyle() == "-" for b in _bars_of(ax))
    ext = drawn["fig-extrapolation"].axes[0]
    assert [list(ln.get_xdata()) for ln in ext.lines if len(ln.get_xdata()) == 2] == [[SPAN / 3.0] * 2]
    html = (tmp_path / "rate.html").read_text()
    for data in embedded_pngs(html).values():
        assert png_width(data) <= figures.MAX_WIDTH_PX


def _fit(pair: str, group: str = "all points") -> RateFit:
    return RateFit(group, f"theta_up[{pair}]", 4, 4, 10.0, 0.01, 0.001, 0.0001, 1.0, 0.0, 1.0, False)


def test_extrapolation_figure_is_two_panels_a_row_within_1600_px():
    assert grid_shape(5, 2) == (3, 2) and grid_shape(1, 2) == (1, 1) and grid_shape(0, 3) == (1, 1)
    pairs = ["2<->3", "0<->1", "1<->2", "1<->3", "0<->2"]
    rows = [{"point": k, "quantity": f"theta_up[{p}]", "status": "done", "value": 10.0 + k, "uncertainty": 0.01,
             "ramp_rate_up_pa_s": 1.0 + k} for k, p in enumerate(pairs)]
    fig = figures.extrapolation_figure(pd.DataFrame(rows), [_fit(p) for p in pairs], [], (2.0, "paper: 60 s leg"))
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title(loc="left") for ax in visible] == [f"regimes {p}" for p in
                                                            ("0↔1", "0↔2", "1↔2", "1↔3", "2↔3")]
    assert fig.get_figwidth() * figures.DPI <= figures.MAX_WIDTH_PX
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=figures.DPI)
    assert png_width(buf.getvalue()) <= figures.MAX_WIDTH_PX
    columns = {round(ax.get_position().x0, 3) for ax in visible}
    assert len(columns) == 2


def test_labels_are_readable_with_units():
    from artmouth.campaign import labels

    assert labels.axis_label("trajectory[1].up_s") == "segment 1 up leg (s)"
    assert labels.axis_label("rig.plant_variation") == "drawn plant (index)"
    assert labels.axis_label("controller.settings.kp_v_per_kpa") == "controller kp v per kpa"
    assert labels.axis_label("faults") == "faults"  # no rule: the path itself
    assert labels.entry_label(["trajectory[2].up_s", "trajectory[2].down_s"]) == "segment 2 legs, up = down (s)"
    assert labels.entry_label(["seed", "instrument.geometry"]) == "noise seed = flue geometry"
    assert labels.quantity_label("pressure_down_pa[0<->2]") == "down threshold pressure, regimes 0↔2 (Pa)"
    assert labels.quantity_label("whistle_level_db[up]") == "loudest whistle level (up) (dB re main)"
    assert labels.quantity_label("something_new") == "something_new"
    assert labels.ordered([10, 1, 2, 1]) == [1, 2, 10] and labels.ordered(["b", "a", "b"]) == ["b", "a"]
    assert labels.value_text(3.0) == "3" and labels.value_text(0.25) == "0.25" and labels.value_text(True) == "True"
    assert not labels.is_numeric([True, 1]) and not labels.is_numeric([])
    assert labels.is_integer_axis([1, np.int64(2)]) and not labels.is_integer_axis([120.0, 240.0])
    assert not labels.is_integer_axis([True]) and not labels.is_integer_axis([None])
