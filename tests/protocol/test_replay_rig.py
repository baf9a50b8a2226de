"""The engine drives any Rig: a shipped protocol replayed from its recording gives the same log."""

import numpy as np
import pytest

from artmouth.engine import Collector, McapLog, run
from artmouth.io import open_run
from artmouth.protocol.loader import load_protocol
from artmouth.protocol.plan import make_plan
from artmouth.rig.interface import Rig
from artmouth.rig.replay import ReplayRig
from artmouth.runner import run_protocol


def test_replay_rig_runs_a_shipped_protocol_through_the_unchanged_engine(tmp_path):
    loaded = load_protocol("hold_500Pa.yaml")
    original = run_protocol(loaded, output=tmp_path / "original.mcap")
    assert original.status == "complete"
    rig = ReplayRig(open_run(original.output))
    assert isinstance(rig, Rig)  # the runtime-checkable interface, nothing more
    keep = Collector()
    result = run(make_plan(loaded.protocol), rig, [keep, McapLog(tmp_path / "replayed.mcap")],
                 metadata={"rig": rig.describe()})
    assert result.status == "complete"
    # the recording holds float32: the statistics agree to its precision, segment by segment
    for replayed, recorded in zip(result.segments, original.segments, strict=True):
        assert replayed.n_samples == recorded.n_samples
        assert replayed.stats.to_dict() == pytest.approx(recorded.stats.to_dict(), rel=1e-5, abs=1e-5)
    a = open_run(original.output).control_arrays()
    b = open_run(tmp_path / "replayed.mcap").control_arrays()
    n = b["t_s"].size
    assert n == a["t_s"].size  # the trajectory, then the closing log replayed from the recording's own
    for name in ("target_pa", "pm_measured_pa", "command_v", "opening"):
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    acoustic_a = open_run(original.output).acoustic_arrays()
    acoustic_b = open_run(tmp_path / "replayed.mcap").acoustic_arrays()
    np.testing.assert_array_equal(acoustic_a["p_acoustic_pa"], acoustic_b["p_acoustic_pa"])
