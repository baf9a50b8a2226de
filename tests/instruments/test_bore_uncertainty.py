"""The bore's stated uncertainty propagated to the straight head's branch ends (issue 31, item 5)."""

from __future__ import annotations

import math

import pytest

from artmouth.instruments import bore_uncertainty as B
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
    assert "std of the continuation's up end over 3 bores" in r.note("up")
    assert math.isnan(B.BoreUncertainty("x", {"up": 1.0}, [{"up": 1.0}]).u("up"))
    assert B.combine(0.3, 0.4) == pytest.approx(0.5) and B.combine(0.3, math.nan) == 0.3


def test_propagate_one_sample_to_the_fold_of_regime_1():
    """The nominal bore gives docs/branches.md's fold (8.90); a sample moves it by at most a few tenths."""
    r = B.propagate("jetdrive_straight", n=1, which=("up",))
    assert r.nominal["up"] == pytest.approx(8.90, abs=0.01)
    (s,) = r.samples
    assert math.isfinite(s["up"]) and abs(s["up"] - r.nominal["up"]) < 1.0 and s["f2_over_f1"] > 1.9


@pytest.mark.slow
def test_propagate_both_ends():
    r = B.propagate("jetdrive_straight", n=2)
    assert r.nominal["down"] == pytest.approx(7.387, abs=0.01)  # the period doubling of docs/branches.md
    assert r.nominal["width"] == pytest.approx(r.nominal["up"] - r.nominal["down"])
    assert all(math.isfinite(s["down"]) for s in r.samples)
