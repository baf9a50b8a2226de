"""Every experiment is a plan: the shipped identification protocols are written from the experiments."""

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from artmouth.cli import main
from artmouth.experiments import identification as ex
from artmouth.io import open_run
from artmouth.paths import protocols_dir
from artmouth.protocol.loader import load_protocol, load_protocol_text
from artmouth.runner import run_protocol


@pytest.mark.parametrize("name", sorted(ex.shipped_experiments()))
def test_shipped_identification_protocols_are_generated_from_the_experiments(name):
    exp = ex.shipped_experiments()[name]
    assert (protocols_dir() / name).read_text() == ex.protocol_yaml(exp), \
        f"regenerate {name} with artmouth.experiments.identification.protocol_yaml"
    assert load_protocol(name).protocol == exp.to_protocol(seed=1)


@pytest.mark.parametrize("kind", ["kv", "valve", "armature", "process"])
def test_design_experiment_profile_is_a_valid_protocol(kind):
    r = CliRunner().invoke(main, ["design", "experiment", kind, "--profile"])
    assert r.exit_code == 0, r.output
    docs = r.output.split("---\n")
    for text in docs:
        assert yaml.safe_load(text)["version"] == 1
        load_protocol_text(text, kind)  # the schema accepts it


def test_python_experiment_and_shipped_protocol_give_the_same_data(tmp_path):
    """One flow meter, one noise setting: Experiment.run and `protocol run` record the same signals."""
    exp = ex.armature_experiment()
    data = exp.run(seed=1).arrays
    result = run_protocol(load_protocol("identify_armature.yaml"), output=tmp_path / "a.mcap")
    recorded = open_run(result.output).control_arrays()
    n = data["t_s"].size
    for name in ("command_v", "current_ma", "opening", "flow_m3s", "pm_measured_pa"):
        np.testing.assert_allclose(recorded[name][:n], data[name].astype(np.float32), rtol=0, atol=0, err_msg=name)
