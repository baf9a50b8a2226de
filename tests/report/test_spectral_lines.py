"""The physical non-harmonic lines reported as predictions (issue 31, item 6), and what reproduce declares
besides its rows (item 5): the choices made on targets, the bore's uncertainty of the straight head's rows."""

from __future__ import annotations

import math

import pytest

from artmouth.instruments.aliasing import Line, SegmentPurity
from artmouth.instruments.bore_uncertainty import BoreUncertainty
from artmouth.report import reproduce as R
from artmouth.report.spectral_lines import KINDS, markdown_table, run_lines, summarise


def _seg(t, *lines):
    return SegmentPurity(t, 400.0, 0.0, None, None, None, [Line(f, lv, kind, k) for f, lv, kind, k in lines], 2.5)


def test_summarise_counts_each_kind_with_its_levels():
    res = [_seg(0.5, (640.0, -35.0, "sideband", 0), (1040.0, -41.0, "sideband", 0), (850.0, -70.0, "pipe", 0)),
           _seg(1.5, (160.0, -39.0, "sideband", 0), (1250.0, -62.0, "pipe", 2)),
           _seg(2.5)]
    s = summarise(res)
    assert s["segments"] == 3 and set(s["kinds"]) == set(KINDS)
    side = s["kinds"]["sideband"]
    assert side["segments"] == 2 and side["max_db"] == -35.0 and side["median_db"] == pytest.approx(-37.0)
    assert side["at"] == {"t_s": 0.5, "f0_hz": 400.0, "f_hz": 640.0}
    assert s["kinds"]["pipe_resonance"]["max_db"] == -70.0  # order 0: at the resonance itself
    assert s["kinds"]["pipe_combination"]["max_db"] == -62.0
    assert s["kinds"]["alias"] == {"segments": 0, "max_db": None, "median_db": None, "at": None}
    # an alias line counts in a periodic segment only (in a quasi-periodic one the test cannot tell)
    qp = _seg(3.5, (1290.0, -40.0, "alias", 61), (1330.0, -45.0, "pipe", 1))
    qp.worst_pipe = qp.lines[1]
    assert not qp.periodic and summarise([qp])["kinds"]["alias"]["segments"] == 0
    ok = _seg(4.5, (1290.0, -70.0, "alias", 61))
    assert summarise([ok, qp])["kinds"]["alias"]["max_db"] == -70.0
    md = markdown_table({"run": s})
    assert "| run | 3 | -35.0 / -37.0 dB (2) |" in md and md.count("none") == 2
    assert all(line.count(" | ") == len(KINDS) + 1 for line in md.splitlines() if " | " in line)  # pipes escaped
    assert "\\|k f0 - j fs\\|" in md


def test_a_dithered_run_reports_its_sidebands(short_real_pair):
    """A real (short, dithered) run: the dither's sidebands are found and reported, with their levels."""
    res, info = run_lines(short_real_pair[0])
    assert info["modulation_hz"] and info["modulation_hz"][0] > 0 and info["fs_hz"] == pytest.approx(50_000.0)
    s = summarise(res)
    side = s["kinds"]["sideband"]
    assert side["segments"] >= 1 and -70.0 < side["max_db"] < -10.0
    # the dither's sidebands are the largest non-harmonic lines of a dithered run
    others = [k["max_db"] for name, k in s["kinds"].items() if name != "sideband" and k["max_db"] is not None]
    assert side["max_db"] > max(others, default=-math.inf)


def test_chosen_on_targets_are_read_from_the_files():
    chosen = {c["name"]: c for c in R.chosen_on_targets()}
    assert set(chosen) == {"alto_recorder.bore.axial_scale", "jet.model", "jet.receptivity"}
    assert chosen["alto_recorder.bore.axial_scale"]["value"] == pytest.approx(0.9271)
    assert "349.23 Hz" in chosen["alto_recorder.bore.axial_scale"]["chosen_on"]
    assert chosen["jet.model"]["value"] == "stability" and chosen["jet.receptivity"]["value"] == "fletcher"
    assert chosen["jet.model"]["heads"] == ["jetdrive_chamfered", "jetdrive_straight"]
    assert "chamfered G4" in chosen["jet.receptivity"]["chosen_on"]


def test_the_bores_uncertainty_is_added_to_the_straight_rows_only():
    budget = {"combined_uncertainty": 0.03, "combined_excludes": "", "terms": []}
    rows = [R.ClaimRow("g4_straight_up", "V", "c", "θ = 8.9", "θ = 9.213 ± 0.030 (k = 1)", "± 0.45 (5 %)", R.PASS,
                       uncertainty_budget=budget, brief="θ 9.213 ± 0.030"),
            R.ClaimRow("g4_straight_width", "V", "c", "0.5", "not found", "± 0.125", R.FAIL),
            R.ClaimRow("g4_chamfered_up", "V", "c", "θ = 10.6", "θ = 10.8", "± 0.53 (5 %)", R.PASS,
                       uncertainty_budget=budget)]
    bore = BoreUncertainty("jetdrive_straight", {"up": 8.9, "down": 7.4, "width": 1.5},
                           [{"up": 8.86, "down": 7.3, "width": 1.56}, {"up": 8.94, "down": 7.5, "width": 1.44}])
    R.apply_bore_uncertainty(rows, bore)
    up, width, chamfered = rows
    u_bore = bore.u("up")
    assert up.uncertainty["bore"] == pytest.approx(u_bore) and up.uncertainty["ramp"] == 0.03
    assert up.uncertainty["combined"] == pytest.approx(math.hypot(0.03, u_bore))
    assert up.status == R.PASS and up.tolerance == "± 0.45 (5 %)"  # the verdict's rule is not touched
    assert up.artmouth.endswith(f"; with the bore: ± {math.hypot(0.03, u_bore):.3f}")
    assert up.brief == f"θ 9.213 ± {math.hypot(0.03, u_bore):.3f} (bore)"
    assert "bores within the bore file's stated uncertainty" in up.note
    assert width.uncertainty["combined"] is None and width.status == R.FAIL
    assert chamfered.uncertainty is None  # a fitted row: not this propagation's

