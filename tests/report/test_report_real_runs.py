"""The report on short real protocol runs of the simulated rig and recorder model."""

from __future__ import annotations

import pytest
import report_helpers as rh
from click.testing import CliRunner

from artmouth.commands.report import report
from artmouth.errors import ArtmouthError
from artmouth.report import compare, load_runs


@pytest.fixture(scope="module")
def real_cmp(short_real_pair):
    return compare(load_runs(list(short_real_pair)))


def test_regime_change_found_in_both_geometries(real_cmp):
    for s in real_cmp.runs:
        rc = s.regime_change
        assert rc is not None and (rc.lower, rc.higher) == (1, 2), s.label
        assert rc.up.theta > rc.down.theta > 0 and rc.width_uncertainty > 0
        assert s.run.metadata["instrument"]["geometry"] in s.label


def test_regulation_quality_of_a_real_run(real_cmp):
    for s in real_cmp.runs:
        q = s.run.regulation
        assert abs(q.mean_error_pa) < 1.0 and 0 < q.rms_error_pa < 10.0
        assert q.true_rms_error_pa is not None and q.true_rms_error_pa < q.rms_error_pa  # sensor noise
        assert q.transitions and q.max_theta_jitter > 0
        d = s.run.describe()
        assert d["controller"] == "adaptive-dither" and d["seed"] == 1 and d["status"] == "complete"
        assert d["date"] and d["artmouth"]


def test_chamfers_raise_the_threshold(short_real_pair_undithered):
    """The paper's direction (10.6 vs 8.9), on the current recorder model, with the controller of the
    shipped recorder protocols (adaptive, no dither): straight - chamfered = -0.99 +/- 0.12 (8.2 sigma).

    With the paper's dither the chamfered up-threshold scatters (11.8 +/- 1.2 on these 6 s legs, 12 s
    and 20 s alike, against 10.5 +/- 0.1 without dither): the dither's ripple reaches the jet unfiltered
    because the windway coupling is one-way (issue 14, item 2; protocols/ramp_G4.yaml drops the dither
    for that reason), and the effect is only 2.0-2.3 sigma there."""
    cmp = compare(load_runs(list(short_real_pair_undithered)))
    d = {x.quantity: x for x in cmp.regime_change_differences()}
    assert d["theta_up"].difference < 0 and d["theta_up"].sigma > 2  # straight - chamfered


def test_real_run_recorded_without_sound(tmp_path):
    p = rh.run_short(tmp_path, "chamfered", ramp_s=3.5, acoustic=False, name="mute")
    with pytest.raises(ArtmouthError, match=r"mute\.mcap: the run has no acoustic data"):
        load_runs([p])
    res = CliRunner().invoke(report, ["spectrogram", str(p), "-o", str(tmp_path / "s.png")])
    assert res.exit_code == 2 and "mute.mcap" in res.output and "no acoustic data" in res.output
