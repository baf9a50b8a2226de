"""Protocol files: shipped ones are valid, bad ones give one line with the field path."""

import json
import os
import subprocess
import sys

import pytest
from click.testing import CliRunner

from artmouth.cli import main
from artmouth.paths import protocols_dir
from artmouth.protocol.loader import load_protocol, resolve_protocol_path
from artmouth.protocol.plan import make_plan

SHIPPED = sorted(p.name for p in protocols_dir().glob("*.yaml"))


def test_the_paper_protocols_are_shipped():
    assert {"ramp_G4.yaml", "ramp_G4_straight.yaml", "ramp_Eb.yaml", "hold_500Pa.yaml"} <= set(SHIPPED)


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_protocols_validate(name):
    plan = make_plan(load_protocol(name).protocol)
    assert plan.duration_s > 0


def test_ramp_G4_is_the_paper_experiment():
    loaded = load_protocol("ramp_G4.yaml")
    p = loaded.protocol
    # the predictive recorder (artmouth.defaults): the bore's resonators, the chamfered head
    assert (p.instrument.fingering, p.instrument.geometry) == ("G4_bore", "jetdrive_chamfered")
    ramp = [s for s in p.trajectory if s.type == "up_down_ramp"][0]
    assert (ramp.up_s, ramp.down_s) == (60.0, 60.0)
    theta = make_plan(p).theta_range()
    assert theta[0] < 3.0 and theta[1] > 11.5  # whistle tones and both regimes


@pytest.mark.subprocess
def test_bare_name_found_from_any_directory(tmp_path, short_protocol):
    """`artmouth protocol validate ramp_G4.yaml` outside the checkout; an existing path wins."""
    env = dict(os.environ)
    p = subprocess.run([sys.executable, "-m", "artmouth.cli", "protocol", "validate", "ramp_G4.yaml"],
                       cwd=tmp_path, capture_output=True, text=True, env=env)
    assert p.returncode == 0, p.stderr
    local = tmp_path / "ramp_G4.yaml"
    local.write_text(short_protocol.read_text())
    assert resolve_protocol_path(str(local)) == local
    os.chdir(tmp_path)
    try:
        assert resolve_protocol_path("ramp_G4.yaml").resolve() == local.resolve()
    finally:
        os.chdir("/")


def test_list_shows_descriptions():
    r = CliRunner().invoke(main, ["protocol", "list"])
    assert r.exit_code == 0
    assert "ramp_G4.yaml" in r.output and "chamfered" in r.output


def test_dry_run_reports_ranges_and_size(tmp_path):
    out = tmp_path / "d.json"
    r = CliRunner().invoke(main, ["protocol", "run", "ramp_G4.yaml", "--dry-run", "--json-summary", str(out)])
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())
    assert d["duration_s"] == pytest.approx(121.0)
    assert d["pressure_range_pa"] == [0.0, 320.0]
    assert d["theta_range"][0] == 0.0 and 12.5 < d["theta_range"][1] < 13.5
    assert 50e6 < d["expected_size_bytes"] < 150e6
    assert "theta range" in r.output and "expected output" in r.output


BAD = [
    ("unknown top key", "version: 1\ntrajectory: [{type: hold, pressure_pa: 1, duration_s: 1}]\ncolour: red\n",
     ["colour", "unknown key"]),
    ("unknown nested key", "version: 1\ntrajectory: [{type: hold, pressure_pa: 1, duration_s: 1, speed: 3}]\n",
     ["trajectory[0].speed", "unknown key"]),
    ("wrong type", "version: 1\ntrajectory: [{type: hold, pressure_pa: loud, duration_s: 1}]\n",
     ["trajectory[0].pressure_pa", "'loud'"]),
    ("negative duration", "version: 1\ntrajectory: [{type: ramp, to_pa: 100, duration_s: -5}]\n",
     ["trajectory[0].duration_s", "-5"]),
    ("negative pressure", "version: 1\ntrajectory: [{type: hold, pressure_pa: -3, duration_s: 1}]\n",
     ["trajectory[0].pressure_pa", "-3"]),
    ("above safety", "version: 1\nsafety: {max_pressure_pa: 500}\n"
     "trajectory: [{type: hold, pressure_pa: 900, duration_s: 1}]\n", ["trajectory[0]", "900", "500"]),
    ("above sensor", "version: 1\nsafety: {max_pressure_pa: 50000}\n"
     "trajectory: [{type: hold, pressure_pa: 900, duration_s: 1}]\n", ["safety.max_pressure_pa", "50000"]),
    ("too fast", "version: 1\nsafety: {max_rate_pa_s: 10}\n"
     "trajectory: [{type: ramp, to_pa: 300, duration_s: 1}]\n", ["trajectory[0].duration_s", "rate"]),
    ("unknown segment", "version: 1\ntrajectory: [{type: wiggle, duration_s: 1}]\n", ["trajectory[0]", "wiggle"]),
    ("no version", "trajectory: [{type: hold, pressure_pa: 1, duration_s: 1}]\n", ["version", "missing"]),
    ("bad version", "version: 7\ntrajectory: [{type: hold, pressure_pa: 1, duration_s: 1}]\n", ["version", "7"]),
    ("empty trajectory", "version: 1\ntrajectory: []\n", ["trajectory"]),
    ("invalid yaml", "version: 1\ntrajectory: [{type: hold\n", ["invalid YAML", "line"]),
    ("not a mapping", "- 1\n- 2\n", ["mapping"]),
    ("unknown controller", "version: 1\ncontroller: {type: magic}\n"
     "trajectory: [{type: hold, pressure_pa: 1, duration_s: 1}]\n", ["controller.type", "magic"]),
    ("bad controller setting", "version: 1\ncontroller: {type: fixed, settings: {kp_v_per_kpa: -2}}\n"
     "trajectory: [{type: hold, pressure_pa: 1, duration_s: 1}]\n", ["kp_v_per_kpa", "-2"]),
    ("unknown rig parameter", "version: 1\nrig: {overrides: {valve: {kvv: 1}}}\n"
     "trajectory: [{type: hold, pressure_pa: 1, duration_s: 1}]\n", ["rig.overrides.valve.kvv"]),
    ("unknown fingering", "version: 1\ninstrument: {fingering: H9}\n"
     "trajectory: [{type: hold, pressure_pa: 1, duration_s: 1}]\n", ["H9"]),
    ("unknown signal", "version: 1\nrecording: {signals: [pm_pa_typo]}\n"
     "trajectory: [{type: hold, pressure_pa: 1, duration_s: 1}]\n", ["recording.signals", "pm_pa_typo"]),
    ("up/down order", "version: 1\ntrajectory: [{type: up_down_ramp, low_pa: 300, high_pa: 100, up_s: 5, down_s: 5}]\n",
     ["trajectory[0]", "high_pa"]),
]


@pytest.mark.parametrize("label,text,needles", BAD, ids=[b[0] for b in BAD])
@pytest.mark.parametrize("command", ["validate", "run"])
def test_bad_protocols_one_line(tmp_path, label, text, needles, command):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    args = ["protocol", command, str(f)] + (["-o", str(tmp_path / "x.mcap")] if command == "run" else [])
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), r.output
    for n in needles:
        assert n in lines[0], lines[0]
    assert not (tmp_path / "x.mcap").exists()  # nothing half-written


def test_missing_protocol_file():
    r = CliRunner().invoke(main, ["protocol", "run", "/no/such/file.yaml"])
    assert r.exit_code == 2
    assert "file.yaml" in r.output and "not found" in r.output


@pytest.mark.parametrize("command", ["validate", "run"])
def test_a_jet_too_wide_for_the_model_is_one_line_naming_the_half_width(tmp_path, command):
    """A geometry file whose jet half-width (0.9 h, above its range) the jet's taps cannot realise."""
    import yaml

    from artmouth.instruments.datafiles import find
    from artmouth.yamlio import load_yaml

    d = load_yaml(find("geometries", "jetdrive_chamfered", "geometry"))
    d.pop("calibration", None)
    d["jet"]["half_width_over_h"] = 0.9
    (tmp_path / "wide.yaml").write_text(yaml.safe_dump(d))
    f = tmp_path / "p.yaml"
    f.write_text(f"version: 1\ninstrument: {{model: recorder, geometry: {tmp_path / 'wide.yaml'}}}\n"
                 "trajectory:\n  - {type: hold, pressure_pa: 100.0, duration_s: 0.2}\n")
    args = ["protocol", command, str(f)] + (["-o", str(tmp_path / "x.mcap")] if command == "run" else [])
    r = CliRunner().invoke(main, args)
    assert r.exit_code == 2, r.output
    errors = [ln for ln in r.output.splitlines() if ln.startswith("error: ")]
    assert len(errors) == 1 and "jet.half_width_over_h = 0.9" in errors[0] and "range 0.2-0.6" in errors[0], r.output
    assert not (tmp_path / "x.mcap").exists()


@pytest.mark.parametrize("geometry,warned", [("chamfered", True), ("straight", True),
                                             ("jetdrive_chamfered", False), ("jetdrive_straight", False)])
def test_a_head_with_values_outside_their_physical_range_is_named_in_a_warning(geometry, warned):
    """The first wave's fitted heads still load, but the plan says which values are out of range."""
    from artmouth.protocol.loader import load_protocol_text
    from artmouth.protocol.plan import plan_warnings

    text = (f"version: 1\ninstrument: {{model: recorder, geometry: {geometry}}}\n"
            "trajectory:\n  - {type: hold, pressure_pa: 100.0, duration_s: 0.2}\n")
    warnings = plan_warnings(make_plan(load_protocol_text(text).protocol))
    mine = [w for w in warnings if w.startswith(f"geometry {geometry}:")]
    assert bool(mine) is warned
    if warned:
        assert "kappa = 0.9267 (range 0.3-0.6)" in mine[0] or "strouhal_growth" in mine[0]
        assert "the shipped head is jetdrive_chamfered" in mine[0] and "\n" not in mine[0]
