"""Comparison numbers against synthetic runs with known thresholds."""

from __future__ import annotations

import math

import numpy as np
import pytest
import report_helpers as rh

from artmouth.errors import ArtmouthError
from artmouth.report import compare, load_run, load_runs
from artmouth.report.compare import _threshold, pair_summaries


@pytest.fixture(scope="module")
def cmp(synthetic_pair):
    return compare(load_runs(list(synthetic_pair)))


def test_thresholds_and_widths_match_the_truth(cmp):
    a, b = cmp.runs
    ra, rb = a.regime_change, b.regime_change
    assert (ra.lower, ra.higher) == (1, 2) and (rb.lower, rb.higher) == (1, 2)
    assert ra.up.theta == pytest.approx(10.6, abs=0.05)
    assert ra.down.theta == pytest.approx(8.6, abs=0.05)
    # the straight run's pressure reads 0.5 Pa high: its thresholds read slightly high too
    assert rb.up.theta == pytest.approx(8.9, abs=0.06)
    assert rb.down.theta == pytest.approx(8.4, abs=0.06)
    assert ra.width == pytest.approx(2.0, abs=0.07) and rb.width == pytest.approx(0.5, abs=0.07)
    for t in (ra.up, ra.down, rb.up, rb.down):
        assert 0 < t.theta_uncertainty < 0.05 and t.n == 1
        # pressure and its uncertainty follow theta ~ sqrt(Pm)
        assert t.pressure_pa == pytest.approx(float(rh.pressure_for(t.theta)), rel=0.02)
        assert t.pressure_uncertainty_pa == pytest.approx(2 * t.pressure_pa * t.theta_uncertainty / t.theta)
    assert ra.width_uncertainty == pytest.approx(math.hypot(ra.up.theta_uncertainty, ra.down.theta_uncertainty))


def test_differences_with_uncertainties(cmp):
    d = {x.quantity: x for x in cmp.regime_change_differences()}
    assert set(d) == {"theta_up", "theta_down", "width", "pressure_up_pa", "pressure_down_pa"}
    assert d["theta_up"].difference == pytest.approx(8.9 - 10.6, abs=0.08)
    assert d["width"].difference == pytest.approx(0.5 - 2.0, abs=0.1)
    assert d["width"].run == "straight" and d["width"].reference == "chamfered"
    a, b = cmp.runs
    assert d["width"].uncertainty == pytest.approx(math.hypot(a.regime_change.width_uncertainty,
                                                              b.regime_change.width_uncertainty))
    assert d["width"].sigma > 10
    assert not cmp.warnings


def test_onset_pressure_difference_is_the_regulation_offset(cmp):
    """Same onset theta in both synthetic instruments; the straight run's measured Pm is
    0.5 Pa high, so its onset appears 0.5 Pa earlier in target terms: the comparison must
    show it in the regulation table, not hide it."""
    a, b = cmp.runs
    assert a.run.regulation.mean_error_pa == pytest.approx(0.0, abs=0.02)
    assert b.run.regulation.mean_error_pa == pytest.approx(0.5, abs=0.02)
    assert b.run.regulation.true_mean_error_pa == pytest.approx(0.5, abs=1e-6)
    assert b.run.regulation.rms_error_pa == pytest.approx(math.hypot(0.5, 0.3), rel=0.05)
    assert a.run.regulation.rms_error_pa == pytest.approx(0.3, rel=0.05)
    jit = a.run.regulation.transitions
    assert {(t.from_regime, t.to_regime) for t in jit} >= {(1, 2), (2, 1)}
    for t in jit:
        assert t.theta_jitter == pytest.approx(0.5 * t.theta * t.rms_error_pa / t.pressure_pa)


def test_threshold_uncertainty_combines_resolution_and_scatter():
    from artmouth.acoustics.control_variable import JetVelocityRatio, PressureRatio

    t = _threshold("up", [10.0, 10.2], [0.1, 0.1], [200.0, 204.0], JetVelocityRatio(400.0, 4.5e-3, 1.2))
    own = 0.1 / math.sqrt(2)
    scatter = np.std([10.0, 10.2], ddof=1) / math.sqrt(2)
    assert t.theta == pytest.approx(10.1)
    assert t.theta_uncertainty == pytest.approx(math.hypot(own, scatter))
    assert t.pressure_pa == pytest.approx(202.0) and t.n == 2
    # theta ~ sqrt(Pm): u(Pm) = 2 Pm u(theta) / theta; a reed's gamma ~ Pm: u(Pm) = Pm u(gamma) / gamma
    assert t.pressure_uncertainty_pa == 2 * 202.0 * t.theta_uncertainty / 10.1
    g = _threshold("up", [10.0, 10.2], [0.1, 0.1], [200.0, 204.0], PressureRatio(20.0))
    assert g.pressure_uncertainty_pa == pytest.approx(202.0 * t.theta_uncertainty / 10.1, rel=1e-15)


def test_two_cycles_give_two_sweeps_per_threshold(tmp_path):
    p = rh.write_synthetic_run(tmp_path / "two.mcap", duration_s=24.0, n_cycles=2)
    rc = next(s for s in pair_summaries(load_run(p).result) if (s.lower, s.higher) == (1, 2))
    assert rc.up.n == 2 and rc.down.n == 2
    assert rc.up.theta == pytest.approx(10.6, abs=0.05)
    assert len(rc.up.theta_all) == 2


def test_metadata_row(cmp):
    d = cmp.runs[1].run.describe()
    assert d["geometry"] == "straight" and d["fingering"] == "G4" and d["controller"] == "adaptive-dither"
    assert d["seed"] == 2 and d["date"] == "2026-01-02T03:04:05+00:00" and d["f1_hz"] == rh.F1


def test_mixed_fingerings_refused_unless_allowed(synthetic_pair, synthetic_eb):
    runs = load_runs([synthetic_pair[0], synthetic_eb])
    with pytest.raises(ArtmouthError, match=r"eb\.mcap: fingering Eb5 differs .*G4.*--allow-mixed"):
        compare(runs)
    cmp = compare(runs, allow_mixed=True)
    assert cmp.mixed["fingering"] == ["G4", "Eb5"]


def test_run_without_acoustic_data(silent_run):
    with pytest.raises(ArtmouthError, match=r"silent\.mcap: the run has no acoustic data"):
        load_run(silent_run)


def test_missing_and_corrupt_run_files(tmp_path):
    with pytest.raises(ArtmouthError, match=r"nope\.mcap: run file not found"):
        load_run(tmp_path / "nope.mcap")
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"not an mcap file at all")
    with pytest.raises(ArtmouthError, match=r"bad\.mcap"):
        load_run(bad)


def test_same_stem_labels_made_unique(synthetic_pair, tmp_path):
    import shutil

    (tmp_path / "x").mkdir()
    other = tmp_path / "x" / "chamfered.mcap"
    shutil.copy(synthetic_pair[0], other)
    runs = load_runs([synthetic_pair[0], other])
    assert [r.label for r in runs] == ["chamfered", "chamfered-2"]


def test_precheck_before_any_analysis(synthetic_pair, synthetic_eb, silent_run, monkeypatch):
    import artmouth.io.acoustic_input as front
    from artmouth.report import loaded_run as runs_mod

    def no_analysis(*a, **k):
        raise AssertionError("precheck must not analyse")

    monkeypatch.setattr(front, "stream_run", no_analysis)
    runs_mod.precheck(list(synthetic_pair))
    with pytest.raises(ArtmouthError, match=r"eb\.mcap: fingering Eb5 differs"):
        runs_mod.precheck([synthetic_pair[0], synthetic_eb])
    runs_mod.precheck([synthetic_pair[0], synthetic_eb], allow_mixed=True)
    with pytest.raises(ArtmouthError, match=r"silent\.mcap: the run has no acoustic data"):
        runs_mod.precheck([synthetic_pair[0], silent_run])


def test_thresholds_carry_their_uncertainty_budget(cmp):
    """Each threshold has the analysis' budget: five terms, the combined one above the statistical one; W
    (0.1 mm of 4.5 mm) dominates; the ramp-rate bias is not estimated (one ramp rate)."""
    from artmouth.report.compare import budget_rows

    rc = cmp.runs[0].regime_change
    b = rc.up.budget
    names = [t["name"] for t in b["terms"]]
    assert names == ["statistical", "W", "air density", "pressure sensor calibration", "ramp-rate bias"]
    w = next(t for t in b["terms"] if t["name"] == "W")
    assert w["u"] == pytest.approx(rc.up.theta * 1e-4 / rh.W, rel=1e-6)
    assert rc.up.combined_uncertainty > 5 * rc.up.theta_uncertainty
    assert b["combined_excludes"] == "ramp-rate bias"
    rows = budget_rows(cmp)
    assert {r[2] for r in rows} == {"θ up", "θ down", "width"} and len(rows) == 6


def test_the_compare_report_shows_a_threshold_budget(cmp):
    from artmouth.report.html import build_html

    html = build_html(cmp)
    assert "Uncertainty budgets of the regime change" in html and 'id="budgets"' in html
    assert "not estimated" in html and "W = 4.50 ± 0.10 mm" in html
