"""Plant variation, identification into a calibration file, and the controller fed from it (issue 15, items 1-2)."""

import json
import math

import numpy as np
import pytest
import yaml
from click.testing import CliRunner

from artmouth.cli import main
from artmouth.experiments.calibrate import calibration_values, exact_calibration, true_calibration_values
from artmouth.io import open_run
from artmouth.kernels.plant_period import friction_play
from artmouth.plant import static_model as sm
from artmouth.plant.parameters import RigParameters
from artmouth.plant.variation import TOLERANCES, draw_plant
from artmouth.regulate.calibration import CALIBRATION_VERSION, NominalModel, load_calibration

SHORT = """version: 1
description: a short hold for the calibration tests
instrument: {model: recorder, acoustic: false}
controller: {type: adaptive}
trajectory:
  - {type: hold, pressure_pa: 300.0, duration_s: 0.2}
recording: {acoustic: false, telemetry: false}
seed: 3
"""


def run(args):
    return CliRunner().invoke(main, args)


def one_line_error(result, *needles):
    assert result.exit_code == 2, result.output
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), result.output
    for n in needles:
        assert n in lines[0], lines[0]


def nominal_calibration(rig=None, **changes) -> dict:
    """A calibration file's content holding the nominal model's numbers (with ``changes`` to the controller
    section), and the fits the tuning rules read (the rig's exact values)."""
    m = NominalModel(rig or RigParameters())
    k10, k3000 = m.k_static_kpa_per_v(10.0), m.k_static_kpa_per_v(3000.0)
    n = math.log(k3000 / k10) / math.log(300.0)
    ctrl = {"opening_command_v": m.opening_command_v(), "k_at_1pa_kpa_per_v": k10 / 10.0 ** n, "k_exponent": n,
            "tau_per_k_s_v_per_kpa": m.tau_per_k()}
    ctrl.update(changes)
    fits = {k: v for k, v in exact_calibration(rig or RigParameters()).data.items()
            if k in ("valve", "armature", "process", "amplifier")}
    return {"artmouth_calibration": CALIBRATION_VERSION,
            "controller": {k: {"value": float(v), "stderr": 0.0, "unit": ""} for k, v in ctrl.items()}, **fits}


@pytest.fixture()
def short_protocol(tmp_path):
    p = tmp_path / "short.yaml"
    p.write_text(SHORT)
    return p


# ------------------------------------------------------------------ plant variation
def test_drawn_plant_reproducible_and_within_tolerances():
    nominal = RigParameters()
    seen = set()
    for seed in range(25):
        a, b = draw_plant(nominal, seed), draw_plant(nominal, seed)
        assert a.params == b.params and a.values == b.values
        d = a.params.to_dict()
        for tol in TOLERANCES:
            lo, hi = tol.bounds(nominal.to_dict()[tol.section][tol.name])
            assert lo <= d[tol.section][tol.name] <= hi, (seed, tol.key)
            assert a.values[tol.key]["drawn"] == d[tol.section][tol.name]
        seen.add(d["valve"]["kv"])
    assert len(seen) == 25  # every seed its own plant


def test_variation_is_logged_and_the_controller_keeps_the_nominal_model(short_protocol, tmp_path):
    out = tmp_path / "v.mcap"
    r = run(["protocol", "run", str(short_protocol), "--plant-variation", "5", "-o", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    assert "nominal model" in r.output and "variation seed 5" in r.output
    meta = open_run(out).metadata
    drawn = draw_plant(RigParameters().with_overrides({"load": {"kind": "recorder"}}), 5)
    assert meta["rig"]["plant_variation"]["seed"] == 5
    assert meta["rig"]["parameters"]["valve"]["kv"] == pytest.approx(drawn.params.valve.kv, rel=1e-12)
    assert meta["rig"]["declared_parameters"]["valve"]["kv"] == RigParameters().valve.kv
    assert meta["controller"]["model"]["source"] == "nominal"
    # the controller's V0 is the declared rig's, not the drawn plant's
    assert meta["controller"]["estimator_offset_v"] == pytest.approx(sm.opening_command_v(RigParameters()))
    assert abs(meta["controller"]["estimator_offset_v"] - sm.opening_command_v(drawn.params)) > 1e-3


def test_supply_pressure_is_a_logged_signal(short_protocol, tmp_path):
    text = short_protocol.read_text().replace(
        "seed: 3", "seed: 3\nfaults:\n  - {type: supply_step, at_s: 0.1, value: 1.2}")
    short_protocol.write_text(text)
    out = tmp_path / "s.mcap"
    assert run(["protocol", "run", str(short_protocol), "-o", str(out), "--quiet"]).exit_code == 0
    a = open_run(out).control_arrays()
    t, p1 = a["t_s"], a["p1_rel_bar"]
    assert p1[t < 0.099] == pytest.approx(1.5)
    # the line follows the dropped set value with its 50 ms time constant
    assert 1.2 < p1[np.argmin(abs(t - 0.199))] < 1.5 - 0.5 * 0.3


def test_stiction_and_polytropic_index():
    # no stiction: the plain play; stiction: caught at the spot, then released by a jump of about the excess
    z, caught = 300.0, 0.0
    path = []
    for y in np.linspace(300.0, 360.0, 6001):
        z, caught = friction_play(z, y, 3.0, caught, 2.0, 336.0)
        path.append(z)
    jumps = np.diff(path)
    assert jumps.max() == pytest.approx(2.0, abs=0.02) and path[np.argmax(jumps)] == pytest.approx(336.0)
    assert friction_play(300.0, 310.0, 3.0, 0.0, 0.0, 336.0) == (307.0, 0.0)
    adiabatic = RigParameters().with_overrides({"cavity": {"polytropic_index": 1.4}})
    assert RigParameters().nu_m3_per_pa / adiabatic.nu_m3_per_pa == pytest.approx(1.4)


# ------------------------------------------------------------------ identification -> calibration
@pytest.fixture(scope="module")
def identified(tmp_path_factory):
    """The four shipped identification protocols run on plant 7, and `artmouth identify all` on them."""
    d = tmp_path_factory.mktemp("ident")
    files = []
    for kind in ("kv", "valve", "armature", "process"):
        out = d / f"{kind}.mcap"
        r = run(["protocol", "run", f"identify_{kind}.yaml", "--plant-variation", "7", "-o", str(out), "--quiet"])
        assert r.exit_code == 0, r.output
        files.append(str(out))
    cal = d / "calibration.yaml"
    r = run(["identify", "all", *files, "-o", str(cal)])
    assert r.exit_code == 0, r.output
    return cal, files


def test_identification_recovers_the_drawn_plant(identified):
    """Known answer on plant 7, against the drawn values.

    Within 3 stated standard errors: the quantities whose stated errors cover the error on
    19-20 of 20 drawn plants (docs/robustness.md): armature frequency and damping, the process
    exponent, K at 3 kPa. The others are biased beyond their statistical errors by what the fits
    leave out (the drawn stiction for the valve's onset, play and slope; the sensor's gain error
    for nu, tau/K and K at 10 Pa; the amplifier line is exact in simulation, its stated error is
    rounding): for them, identification must beat the prior by 4x, an error below a quarter of the
    declared tolerance of what sets them.
    """
    cal = load_calibration(identified[0])
    truth = true_calibration_values(draw_plant(RigParameters(), 7).params)
    fit = calibration_values(cal)
    for key in ("frequency_hz", "damping", "exponent", "k_3000pa_kpa_per_v"):
        value, se = fit[key]
        assert abs(value - truth[key]) <= 3 * se, (key, value, truth[key], se)
    quarter = {"kv": 0.025, "ksv_m3s_per_v": 0.025,  # kv's ±10 %
               "hysteresis_ma": 0.125,  # the play's ±50 %
               # volume ±10 %, sensor ±1 %
               "nu_m3_per_pa": 0.0275, "tau_per_k_s_v_per_kpa": 0.0275, "k_10pa_kpa_per_v": 0.0275,
               "gain_ma_per_v": 1e-6}
    for key, rel in quarter.items():
        assert abs(fit[key][0] / truth[key] - 1) <= rel, (key, fit[key], truth[key])
    assert abs(fit["onset_ma"][0] - truth["onset_ma"]) <= 2.5  # the onset's ±10 mA
    assert abs(fit["offset_ma"][0] - truth["offset_ma"]) <= 1.0  # the amplifier offset's ±4 mA
    assert abs(fit["opening_command_v"][0] - truth["opening_command_v"]) <= 0.125  # (±10 mA) / 20 mA/V / 4


def test_calibration_numbers_drive_the_controller(identified, tmp_path, short_protocol):
    cal_path = identified[0]
    data = yaml.safe_load(cal_path.read_text())
    outs = {}
    for name, shift in (("as_fitted", 0.0), ("v0_moved", 0.2)):
        d = json.loads(json.dumps(data))
        d["controller"]["opening_command_v"]["value"] += shift
        p = tmp_path / f"{name}.yaml"
        p.write_text(yaml.safe_dump(d))
        out = tmp_path / f"{name}.mcap"
        r = run(["protocol", "run", str(short_protocol), "--plant-variation", "7", "--calibration", str(p),
                 "-o", str(out), "--quiet"])
        assert r.exit_code == 0, r.output
        assert f"calibration {p}" in r.output
        run_ = open_run(out)
        outs[name] = (run_.metadata, run_.control_arrays()["command_v"])
        meta = run_.metadata
        c = d["controller"]
        assert meta["controller"]["model"]["source"] == "calibration"
        assert meta["controller"]["estimator_offset_v"] == c["opening_command_v"]["value"]
        assert meta["controller"]["k_ref_kpa_per_v"] == pytest.approx(
            c["k_at_1pa_kpa_per_v"]["value"] * 3000.0 ** c["k_exponent"]["value"], rel=1e-12)
        assert meta["controller"]["tau_per_k_s"] == c["tau_per_k_s_v_per_kpa"]["value"]
    true_v0 = sm.opening_command_v(draw_plant(RigParameters(), 7).params)
    assert outs["v0_moved"][0]["controller"]["estimator_offset_v"] == pytest.approx(
        outs["as_fitted"][0]["controller"]["estimator_offset_v"] + 0.2)
    assert abs(outs["v0_moved"][0]["controller"]["estimator_offset_v"] - true_v0) > 0.15  # the file's, not the plant's
    assert outs["v0_moved"][1][0] == pytest.approx(outs["as_fitted"][1][0] + 0.2, abs=1e-3)  # the start command moved


def test_regulate_with_calibration_and_variation(identified):
    r = run(["regulate", "--target", "300", "--duration", "0.5", "--controller", "adaptive", "--plant-variation", "7",
             "--calibration", str(identified[0]), "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.output)
    assert d["controller_model"] == "calibration" and d["plant_variation"] == 7
    r = run(["regulate", "--target", "300", "--duration", "0.5", "--json"])
    assert json.loads(r.output)["controller_model"] == "nominal"


def test_identify_all_needs_one_run_of_each(identified, tmp_path):
    files = identified[1]
    one_line_error(run(["identify", "all", *files[:3], "-o", str(tmp_path / "c.yaml")]), "process")
    one_line_error(run(["identify", "all", *files, files[0], "-o", str(tmp_path / "c.yaml")]), "one kv")


# ------------------------------------------------------------------ bad calibration files
@pytest.mark.parametrize("content, needle", [
    (None, "no such calibration file"),
    ("controller: [1, 2", "calibration.yaml"),
    ({"artmouth_calibration": 1, "controler": {}}, "controler"),
    ({"artmouth_calibration": 2}, "artmouth_calibration"),
    ("missing_key", "k_exponent"),
    ("out_of_range", "k_exponent.value"),
    ("nan", "opening_command_v.value"),
])
def test_bad_calibration_files(tmp_path, short_protocol, content, needle):
    p = tmp_path / "calibration.yaml"
    if content == "missing_key":
        d = nominal_calibration()
        del d["controller"]["k_exponent"]
        p.write_text(yaml.safe_dump(d))
    elif content == "out_of_range":
        p.write_text(yaml.safe_dump(nominal_calibration(k_exponent=2.0)))
    elif content == "nan":
        p.write_text(yaml.safe_dump(nominal_calibration()).replace("value: 2.5", "value: .nan", 1))
    elif isinstance(content, dict):
        p.write_text(yaml.safe_dump(content))
    elif content is not None:
        p.write_text(content)
    for args in (["regulate", "--target", "300", "--duration", "0.1", "--calibration", str(p)],
                 ["protocol", "run", str(short_protocol), "--calibration", str(p), "-o", str(tmp_path / "x.mcap")]):
        one_line_error(run(args), needle)
    assert not (tmp_path / "x.mcap").exists()


def test_bad_plant_variation(short_protocol, tmp_path):
    one_line_error(run(["regulate", "--target", "300", "--duration", "0.1", "--plant-variation", "-1"]),
                   "--plant-variation")
    one_line_error(run(["protocol", "run", str(short_protocol), "--plant-variation", "-3",
                        "-o", str(tmp_path / "x.mcap")]), "--plant-variation")


def test_protocol_fields(tmp_path):
    cal = tmp_path / "cal.yaml"
    cal.write_text(yaml.safe_dump(nominal_calibration(opening_command_v=2.4)))
    p = tmp_path / "fields.yaml"
    p.write_text(SHORT.replace("controller: {type: adaptive}",
                               f"rig: {{plant_variation: 11}}\ncontroller: {{type: adaptive, calibration: '{cal}'}}"))
    out = tmp_path / "f.mcap"
    r = run(["protocol", "run", str(p), "-o", str(out), "--quiet"])
    assert r.exit_code == 0, r.output
    meta = open_run(out).metadata
    assert meta["rig"]["plant_variation"]["seed"] == 11
    assert meta["controller"]["model"]["source"] == "calibration"
    assert meta["controller"]["estimator_offset_v"] == 2.4
    p.write_text(SHORT.replace("controller: {type: adaptive}",
                               "rig: {plant_variation: -2}\ncontroller: {type: adaptive}"))
    one_line_error(run(["protocol", "run", str(p), "-o", str(tmp_path / "g.mcap")]), "plant_variation")


def test_an_equilibrium_start_puts_the_controller_where_its_model_says():
    """start.equilibrium_pa: the simulated plant starts at its own equilibrium, the controller at its model's
    (integral at V0 + Pm/K of the nominal model), never at the drawn plant's truth."""
    from artmouth.regulate import law as L
    from artmouth.regulate.resolve import resolve_settings
    from artmouth.regulate.settings import ControllerSettings
    from artmouth.rig.simulated import SimulatedRig

    drawn = draw_plant(RigParameters(), 7).params
    nominal = NominalModel(RigParameters())
    rig = SimulatedRig(drawn, seed=1, model=nominal)
    rig.configure(resolve_settings(ControllerSettings(), nominal))
    rig.set_pressure(300.0)
    k = nominal.k_static_kpa_per_v(300.0)
    assert rig._cs[L.S_INTEGRAL] == pytest.approx(nominal.opening_command_v() + 0.3 / k, rel=1e-12)
    assert rig._cs[L.S_K_HAT] == pytest.approx(k, rel=1e-12)
    truth = sm.command_for_pressure(drawn, 300.0)
    assert abs(rig._cs[L.S_INTEGRAL] - truth) > 1e-3  # the drawn plant's own equilibrium is elsewhere
    own = SimulatedRig(drawn, seed=1, model=NominalModel(drawn))  # a model equal to the plant: its truth
    own.configure(resolve_settings(ControllerSettings(), own.model))
    own.set_pressure(300.0)
    assert own._cs[L.S_INTEGRAL] == pytest.approx(truth, rel=1e-12)
