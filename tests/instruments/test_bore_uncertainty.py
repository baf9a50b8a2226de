"""The bore's stated uncertainty propagated to the straight head's branch ends (issue 31, item 5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from artmouth.instruments import bore_uncertainty as B
from artmouth.instruments.branches import Branch
from artmouth.instruments.recorder_files import load_fingering
from artmouth.paths import data_dir
from artmouth.yamlio import load_yaml


def test_the_samples_file_follows_the_bores_stated_uncertainty():
    data = B.load_samples()
    bore = (data_dir() / "bores" / "alto_recorder.yaml").read_text()
    assert "uncertain by ~0.5 mm in diameter and ~3 mm" in bore  # what the samples draw from
    assert data["perturbation"]["sigma_diameter_m"] == 0.5e-3 and data["perturbation"]["sigma_position_m"] == 3e-3
    nominal = load_fingering(B.BASE_FINGERING)
    samples = data["samples"]
    assert len(samples) >= 20 and len({s["sample"] for s in samples}) == len(samples)
    for s in samples:
        assert abs(s["f_F4_hz"] - 349.23) < 0.1  # every sample re-tuned to F4, as the shipped bore
        assert len(s["modes"]) == len(nominal.modes)
        assert s["modes"][0]["f"] == pytest.approx(nominal.modes[0].f, rel=0.06)  # G4 itself moves (to 417 Hz)
    ratios = [s["modes"][1]["f"] / s["modes"][0]["f"] for s in samples]
    assert 0.005 < max(ratios) - min(ratios) < 0.3  # f2/f1 moves, by percents
    shipped = load_yaml(data_dir() / "bores" / "alto_recorder.yaml")["bore"]["axial_scale"]
    assert any(abs(s["axial_scale"] - shipped) > 1e-3 for s in samples)


def test_sample_fingerings_replace_the_modes_only():
    base = load_fingering(B.BASE_FINGERING)
    fings = B.sample_fingerings(2)
    samples = B.load_samples()["samples"][:2]
    assert [f.name for f in fings] == [f"G4_bore~bore{s['sample']}" for s in samples]
    for f, s in zip(fings, samples, strict=True):
        assert [m.f for m in f.modes] == [m["f"] for m in s["modes"]]
        assert f.mic_position == base.mic_position and f.bore_diameter_m == base.bore_diameter_m


def test_uncertainty_is_the_scatter_of_the_samples():
    r = B.BoreUncertainty("jetdrive_straight", {"up": 8.9, "down": 7.4, "width": 1.5},
                          [{"up": 8.8, "down": 7.3, "width": 1.5}, {"up": 9.0, "down": 7.5, "width": 1.5},
                           {"up": math.nan, "down": 7.4, "width": math.nan}])
    assert r.u("up") == pytest.approx(math.sqrt(0.02), rel=1e-9)  # std with ddof 1 of the finite values
    assert r.u("down") == pytest.approx(0.1) and r.u("width") == pytest.approx(0.0, abs=1e-12)
    assert r.extent("up") == (8.8, 9.0)
    d = r.to_dict()
    assert d["n_samples"] == 3 and d["u"]["up"] == pytest.approx(r.u("up"))
    assert "std of the continuation's up end over 2 bores" in r.note("up")
    assert r.unknown("up") == 1 and "1 more with no end in the computed range" in r.note("up")
    assert r.to_dict()["unknown"] == {"up": 1, "down": 0, "width": 1}
    assert math.isnan(B.BoreUncertainty("x", {"up": 1.0}, [{"up": 1.0}]).u("up"))
    assert B.combine(0.3, 0.4) == pytest.approx(0.5) and B.combine(0.3, math.nan) == 0.3


def _branch(theta, stable, changes=(), regime=1):
    n = len(theta)
    return Branch(regime, np.array(theta, float), np.zeros(n), np.zeros((n, 2)), np.zeros((n, 8)), list(stable),
                  np.zeros(n), np.zeros(n), [400.0, 850.0], list(changes))


def test_stable_end_finds_a_fold_a_loss_of_stability_or_none():
    # along the branch: up from 5 to a fold at 8.9, back down unstable
    b = _branch([5, 6, 7, 8, 8.9, 8.5, 8.0], [True] * 5 + [False] * 2)
    assert B.stable_end(b, 6.0, +1) == 8.9
    # no fold: stable up to a loss of stability between 10 and 11, bisected to 10.7
    b = _branch([5, 6, 8, 10, 11, 12], [True] * 4 + [False] * 2,
                [{"theta": 10.7, "between": [10.69, 10.71], "to": "unstable"}])
    assert B.stable_end(b, 6.0, +1) == 10.7
    # going down from the seed: the change is labelled along the branch's order ("to stable"): found as well
    b = _branch([6.6, 7.0, 7.3, 7.7, 10, 12, 14], [False] * 3 + [True] * 4,
                [{"theta": 7.387, "between": [7.386, 7.388], "to": "stable"}])
    assert B.stable_end(b, 12.0, -1) == 7.387
    assert B.stable_end(_branch([7.0, 7.3, 7.7], [False, False, True]), 7.7, -1) == pytest.approx(7.5)
    assert math.isnan(B.stable_end(_branch([5, 6, 8, 14], [True] * 4), 6.0, +1))  # stable to the range's end


def test_propagate_runs_the_continuation_on_every_sample(monkeypatch):
    """The plumbing, with the continuation replaced by branches whose ends follow f2/f1 (the real one: slow tier)."""
    import artmouth.instruments.branches as br

    calls = []

    def fake(fingering, geometry, theta_range, regimes, **kw):
        fing = load_fingering(fingering) if isinstance(fingering, str) else fingering
        r = fing.modes[1].f / fing.modes[0].f
        calls.append((fing.name, geometry, tuple(theta_range), regimes))
        if regimes == (1,):
            top = 8.9 + 10 * (r - 2.106)
            b = _branch([5, 6, 7, top, top - 0.3], [True] * 4 + [False])
        else:
            low = 7.4 + 5 * (r - 2.106)
            b = _branch([6.6, low - 0.1, low + 0.1, 12, 14], [False, False, True, True, True],
                        [{"theta": low, "between": [low - 0.001, low + 0.001], "to": "stable"}], regime=2)
        return br.Branches([b], {})

    monkeypatch.setattr(br, "compute_branches", fake)
    r = B.propagate("jetdrive_straight", n=3)
    assert len(calls) == 8 and calls[0] == ("G4_bore", "jetdrive_straight", B.THETA_RANGE[1], (1,))
    assert r.nominal["up"] == pytest.approx(8.9 + 10 * (load_fingering("G4_bore").modes[1].f / 403.71 - 2.106))
    ratios = np.array([s["f2_over_f1"] for s in r.samples])
    assert r.u("up") == pytest.approx(10 * np.std(ratios, ddof=1), rel=1e-6)
    assert r.u("width") == pytest.approx(5 * np.std(ratios, ddof=1), rel=1e-6)
    assert [s["sample"] for s in r.samples] == [0, 1, 2]

    def stops(fingering, geometry, theta_range, regimes, **kw):  # a continuation that does not converge
        if regimes == (1,) and not isinstance(fingering, str):
            raise br.ContinuationError("the continuation did not converge beyond theta = 13.2")
        return fake(fingering, geometry, theta_range, regimes)

    monkeypatch.setattr(br, "compute_branches", stops)
    r = B.propagate("jetdrive_straight", n=2)
    assert r.unknown("up") == 2 and "beyond theta = 13.2" in r.samples[0]["up_error"]
    assert math.isnan(r.u("up")) and math.isfinite(r.u("down"))


@pytest.mark.slow
def test_propagate_the_nominal_bore_to_the_fold_of_regime_1():
    """The nominal bore gives docs/branches.md's fold of regime 1 (8.90); no sample asked for."""
    r = B.propagate("jetdrive_straight", n=0, which=("up",))
    assert r.nominal["up"] == pytest.approx(8.90, abs=0.01) and r.samples == [] and math.isnan(r.u("up"))
    assert r.perturbation["sigma_position_m"] == 3e-3


@pytest.mark.slow
def test_propagate_both_ends():
    r = B.propagate("jetdrive_straight", n=2)
    assert r.nominal["down"] == pytest.approx(7.387, abs=0.01)  # the period doubling of docs/branches.md
    assert r.nominal["width"] == pytest.approx(r.nominal["up"] - r.nominal["down"])
    assert len(r.samples) == 2 and all(math.isfinite(s["down"]) for s in r.samples)
