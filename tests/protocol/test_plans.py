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


def test_results_are_values(tmp_path):
    """A run result, a step response and a collected run give a DataFrame and draw themselves."""
    from matplotlib.figure import Figure

    from artmouth.experiments import regulation as rex
    from artmouth.plant.parameters import RigParameters
    from artmouth.regulate import controller_preset

    result = run_protocol(load_protocol_text("version: 1\ninstrument: {model: recorder, acoustic: false}\n"
                                             "trajectory:\n  - {type: hold, pressure_pa: 100, duration_s: 0.2}\n"
                                             "  - {type: hold, pressure_pa: 150, duration_s: 0.2}\n", "v"),
                          output=tmp_path / "v.mcap")
    df = result.to_pandas()
    assert list(df["type"]) == ["hold", "hold"] and df["n_samples"].sum() == 10_000
    ax = Figure().subplots()
    assert result.plot(ax) is ax and len(ax.patches) == 4
    step = rex.step_response(RigParameters().with_overrides({"sensor": {"noise": False}}), controller_preset("fixed"),
                             3000.0, settle_s=0.2, after_s=0.05)
    frame = step.to_pandas()
    assert frame["response"].iloc[-1] == pytest.approx(1.0, abs=0.05)
    assert len(step.plot().lines) == 1
