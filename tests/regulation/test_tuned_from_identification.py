"""A protocol run with a calibration gets its controller tuned by the paper's rules (issue 29 item 3): the plan
applies them at the trajectory's highest target, keeps what the protocol sets, logs what they chose; and the bad
inputs are one error line."""

import json

import pytest
from click.testing import CliRunner
from test_identified_plant import one_line_error  # the one-error-line check of the calibration tests

from artmouth.cli import main
from artmouth.errors import ParameterError
from artmouth.experiments.calibrate import exact_calibration
from artmouth.experiments.plans import protocol_for
from artmouth.plant.parameters import RigParameters
from artmouth.protocol.loader import load_protocol
from artmouth.protocol.plan import make_plan
from artmouth.regulate import linear as lin
from artmouth.regulate import targets as tg
from artmouth.regulate import tuning
from artmouth.regulate.settings import controller_preset

PROTOCOL = """version: 1
description: a hold for the tuning tests
instrument: {{model: recorder, acoustic: false}}
controller: {{type: {ctrl}, calibration: '{cal}'{settings}}}
trajectory:
  - {{type: ramp, from_pa: 0.0, to_pa: {top}, duration_s: 1.0}}
  - {{type: hold, duration_s: 0.1}}
recording: {{acoustic: false, telemetry: false}}
seed: 3
"""


@pytest.fixture()
def cal_file(tmp_path):
    def write(**fits):
        cal = exact_calibration(RigParameters())
        for key, value in fits.items():
            section, name = key.split(".")
            if value is None:
                del cal.data[section]
            else:
                cal.data[section][name]["value"] = float(value)
        p = tmp_path / "cal.yaml"
        cal.save(p)
        return p
    return write


def plan_of(tmp_path, cal, ctrl="adaptive-dither", top=1000.0, settings=""):
    p = tmp_path / "p.yaml"
    p.write_text(PROTOCOL.format(ctrl=ctrl, cal=cal, top=top, settings=settings))
    return make_plan(load_protocol(str(p)).protocol)


def test_the_plan_tunes_from_the_calibration(tmp_path, cal_file):
    cal = cal_file(**{"valve.hysteresis_ma": 8.0, "armature.frequency_hz": 250.0})
    plan = plan_of(tmp_path, cal, top=1000.0)
    c = plan.controller
    swing = tuning.square_swing(250.0, 0.3, 50, 25_000.0)
    assert (c.dither_shape, c.dither_frequency_hz) == ("square", 250.0)
    assert c.dither_amplitude_v == pytest.approx(0.5 * 8.0 / (20.0 * swing), rel=1e-12)
    # beta: the rule's at the trajectory's highest target (1000 Pa), on the identified linear model
    expect = tuning.choose_beta(lin.IdentifiedPlant.of(plan.model), [1000.0], c)
    assert c.beta == pytest.approx(expect.beta, rel=1e-9) and c.beta != controller_preset("adaptive-dither").beta
    t = plan.model.describe()["tuning"]
    assert t["highest_pa"] == 1000.0 and t["beta"]["beta"] == c.beta
    assert t["dither"]["amplitude_v"] == c.dither_amplitude_v
    assert t["rules"] == tuning.TUNING_RULES
    json.dumps(plan.model.describe())  # the run's metadata


def test_the_protocol_own_values_are_kept(tmp_path, cal_file):
    plan = plan_of(tmp_path, cal_file(), settings=", settings: {beta: 0.31, dither_frequency_hz: 200.0}")
    c = plan.controller
    assert c.beta == 0.31 and c.dither_frequency_hz == 200.0
    assert c.dither_amplitude_v == controller_preset("adaptive-dither").dither_amplitude_v  # the dither rule: kept
    assert plan.model.tuning["kept"] == ["dither_frequency_hz", "beta"]


def test_without_a_calibration_the_presets_stay(tmp_path):
    p = tmp_path / "p.yaml"
    p.write_text(PROTOCOL.format(ctrl="adaptive-dither", cal="x", top=1000.0, settings="").replace(
        ", calibration: 'x'", ""))
    plan = make_plan(load_protocol(str(p)).protocol)
    assert plan.controller.beta == 0.7 and plan.controller.dither_amplitude_v == 0.08


def test_an_experiment_given_as_a_preset_is_tuned_too(tmp_path, cal_file):
    """``regulate --calibration`` builds its protocol from a preset and its overrides (protocol_for's preset)."""
    cal = cal_file(**{"valve.hysteresis_ma": 5.0})
    rig = RigParameters()
    s = controller_preset("adaptive-dither")
    tuned = make_plan(protocol_for(rig, s, tg.constant(500.0, 0.1), calibration=str(cal),
                                   preset=("adaptive-dither", {})))
    assert tuned.controller.dither_amplitude_v == pytest.approx(
        tuning.tune_dither(5.0, 20.0, 240.0, 0.3).amplitude_v, rel=1e-12)
    full = make_plan(protocol_for(rig, s, tg.constant(500.0, 0.1), calibration=str(cal)))  # every field set
    assert full.controller.dither_amplitude_v == 0.08 and full.controller.beta == 0.7


def test_bad_inputs_are_one_line(tmp_path, cal_file):
    run = CliRunner().invoke
    # no beta keeps 2 dB at 3 kPa with the paper's kp on a lightly damped armature
    one_line_error(run(main, ["regulate", "--target", "3000", "--duration", "0.01", "--controller", "adaptive",
                              "--calibration", str(cal_file(**{"armature.damping": 0.15}))]),
                   "kp_v_per_kpa", "3000 Pa")
    # a calibration without the fits the rules read
    one_line_error(run(main, ["regulate", "--target", "300", "--duration", "0.01",
                              "--calibration", str(cal_file(**{"armature.frequency_hz": None}))]),
                   "calibration.armature.frequency_hz")
    with pytest.raises(ParameterError, match="calibration.valve.hysteresis_ma"):
        plan_of(tmp_path, cal_file(**{"valve.hysteresis_ma": None}))


def test_a_run_uses_and_logs_the_tuned_controller(tmp_path, cal_file):
    from artmouth.io import open_run

    cal = cal_file(**{"valve.hysteresis_ma": 7.0})
    p = tmp_path / "p.yaml"
    p.write_text(PROTOCOL.format(ctrl="adaptive-dither", cal=cal, top=500.0, settings=""))
    out = tmp_path / "t.mcap"
    r = CliRunner().invoke(main, ["protocol", "run", str(p), "-o", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    meta = open_run(out).metadata["controller"]
    assert meta["dither_amplitude_v"] == pytest.approx(tuning.tune_dither(7.0, 20.0, 240.0, 0.3).amplitude_v, rel=1e-12)
    assert meta["model"]["tuning"]["beta"]["beta"] == meta["beta"] and meta["model"]["tuning"]["highest_pa"] == 500.0
    r = CliRunner().invoke(main, ["regulate", "--target", "500", "--duration", "0.2", "--calibration", str(cal),
                                  "--json"])
    assert r.exit_code == 0, r.output
    assert json.loads(r.output)["controller_model"] == "calibration"


def test_margins_missed_below_the_rule_point_are_a_warning(tmp_path, cal_file):
    """The paper's rule checks only the highest target; on the declared plant at 3 kPa its beta (no dither, no
    notch) leaves the loop short of the spec at the low end, which the plan must say, with the numbers."""
    from artmouth.protocol.plan import plan_warnings

    plan = plan_of(tmp_path, cal_file(), ctrl="adaptive", top=3000.0)
    t = plan.model.tuning
    assert t["short_of_spec"], "the declared plant's 3 kPa beta should miss the spec at low pressure"
    spec = tuning.MarginSpec()
    for m in t["short_of_spec"]:  # each listed point really misses the spec, recomputed independently
        again = lin.loop_margins(lin.IdentifiedPlant.of(plan.model), m["pm0_pa"], plan.controller)
        assert not spec.met(again)
        assert m["pm0_pa"] < 3000.0
    line = [w for w in plan_warnings(plan, safety=False) if "tuned from the identification" in w]
    assert len(line) == 1 and f"{plan.controller.beta:.4g}" in line[0] and "Pa GM" in line[0]
    # with the dither's notch the 3 kPa beta keeps the spec down to 10 Pa: nothing to say
    low = plan_of(tmp_path, cal_file(), ctrl="adaptive-dither", top=3000.0)
    assert not low.model.tuning["short_of_spec"]
    assert not [w for w in plan_warnings(low, safety=False) if "tuned from the identification" in w]
