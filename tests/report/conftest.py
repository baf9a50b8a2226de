"""Fixtures of the report tests (helpers live in report_helpers.py; nothing is imported
from this file)."""

from __future__ import annotations

import pytest
import report_helpers as rh


@pytest.fixture(scope="session")
def synthetic_pair(tmp_path_factory):
    """Two synthetic G4 runs: the paper's chamfered (10.6 / 8.6) and straight (8.9 / 8.4)
    thresholds; the straight run's regulation is 0.5 Pa high."""
    d = tmp_path_factory.mktemp("synthetic")
    a = rh.write_synthetic_run(d / "chamfered.mcap", up=10.6, down=8.6, geometry="chamfered", seed=1)
    b = rh.write_synthetic_run(d / "straight.mcap", up=8.9, down=8.4, geometry="straight", offset_pa=0.5,
                               seed=2)
    return a, b


@pytest.fixture(scope="session")
def synthetic_eb(tmp_path_factory):
    d = tmp_path_factory.mktemp("synthetic_eb")
    return rh.write_synthetic_run(d / "eb.mcap", up=11.0, down=10.0, fingering="Eb5", seed=3)


@pytest.fixture(scope="session")
def silent_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("silent")
    return rh.write_synthetic_run(d / "silent.mcap", acoustic=False, duration_s=2.0)


@pytest.fixture(scope="session")
def short_real_pair(tmp_path_factory):
    """Short (2 x 6 s) real protocol runs on the simulated rig, chamfered and straight."""
    d = tmp_path_factory.mktemp("real")
    return rh.run_short(d, "chamfered"), rh.run_short(d, "straight")


@pytest.fixture(scope="session")
def short_real_pair_undithered(tmp_path_factory):
    """The same runs with the shipped recorder protocols' controller (adaptive, no dither)."""
    d = tmp_path_factory.mktemp("real_undithered")
    return (rh.run_short(d, "chamfered", controller="adaptive"),
            rh.run_short(d, "straight", controller="adaptive"))


@pytest.fixture(scope="session")
def report_html(tmp_path_factory, synthetic_pair):
    """A comparison report of the synthetic pair, written through the CLI."""
    from click.testing import CliRunner

    from artmouth.commands.report import report

    out = tmp_path_factory.mktemp("html") / "report.html"
    res = CliRunner().invoke(report, ["compare", *map(str, synthetic_pair), "-o", str(out)])
    assert res.exit_code == 0, res.output
    return out
