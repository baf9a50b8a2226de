"""A run kept in memory is what its MCAP file holds: the campaign's ``keep: analysis`` points give the
numbers of the ``keep: mcap`` points, bit for bit."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from artmouth.campaign.task import quantities
from artmouth.engine.memory_log import MemoryLog
from artmouth.errors import ParameterError
from artmouth.io import open_run
from artmouth.protocol.loader import load_protocol
from artmouth.report.loaded_run import analyse_run, load_run
from artmouth.runner import run_protocol

HERE = Path(__file__).parent
ANALYSES = ["thresholds", "widths", "whistle_tones", "regulation"]


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    loaded = load_protocol(HERE / "short_ramp.yaml")
    path = tmp_path_factory.mktemp("mem") / "run.mcap"
    on_disk = run_protocol(loaded, output=path)
    in_memory = run_protocol(loaded, record="memory")
    return on_disk, in_memory


def test_the_memory_run_holds_what_the_file_holds(both):
    on_disk, in_memory = both
    assert in_memory.output is None and in_memory.size_bytes == 0 and in_memory.status == "complete"
    mem = in_memory.memory
    run = open_run(on_disk.output)
    assert mem.metadata["instrument"] == run.metadata["instrument"]
    assert mem.status == run.status and mem.duration_s == run.duration_s
    assert mem.signals() == run.signals()
    for name in ("target_pa", "pm_measured_pa", "pm_true_pa"):
        a, b = mem.control_arrays(signals=[name]), run.control_arrays(signals=[name])
        assert np.array_equal(a["t_s"], b["t_s"]) and np.array_equal(a[name], b[name])
        assert a[name].dtype == b[name].dtype == np.float32
    a, b = mem.acoustic_arrays(), run.acoustic_arrays()
    assert len(a["t_s"]) > 100_000  # 3.5 s at 50 kHz, the closing log's included
    assert np.array_equal(a["t_s"], b["t_s"]) and np.array_equal(a["p_acoustic_pa"], b["p_acoustic_pa"])
    w = mem.control_arrays(1.0, 2.0, signals=["pm_measured_pa"])
    v = run.control_arrays(1.0, 2.0, signals=["pm_measured_pa"])
    assert np.array_equal(w["t_s"], v["t_s"]) and np.array_equal(w["pm_measured_pa"], v["pm_measured_pa"])


def test_the_analysis_of_memory_equals_the_analysis_of_the_file(both):
    on_disk, in_memory = both
    from_file = quantities(load_run(on_disk.output), ANALYSES)
    from_memory = quantities(analyse_run(in_memory.memory, Path("point0")), ANALYSES)
    names = {q["quantity"] for q in from_file}
    assert {"theta_up[1<->2]", "theta_down[1<->2]", "rms_error_pa"} <= names, names  # the ramp crosses a regime change
    assert len(from_memory) == len(from_file)
    for a, b in zip(from_memory, from_file, strict=False):
        assert a["quantity"] == b["quantity"]
        assert a["value"] == b["value"] or (np.isnan(a["value"]) and np.isnan(b["value"])), (a, b)
        assert a["uncertainty"] == b["uncertainty"] or (np.isnan(a["uncertainty"]) and np.isnan(b["uncertainty"]))


def test_a_memory_log_holds_only_the_analysis_signals():
    """The recording's signal choice decides what is stored; only what the analysis reads is held."""
    log = MemoryLog(signals=["command_v"])
    assert log.stored == ("target_pa", "pm_measured_pa", "command_v")
    assert log.held == ("target_pa", "pm_measured_pa")
    assert "pm_true_pa" in MemoryLog().held and "command_v" not in MemoryLog().held


def test_an_unknown_record_mode_is_refused():
    with pytest.raises(ParameterError, match="record"):
        run_protocol(load_protocol(HERE / "short_ramp.yaml"), record="tape")
