"""A protocol's safety fields cannot switch a trip off silently (issue 27, item 2).

- values that defeat a trip (``safety.stuck_sensor_s`` or ``safety.track_time_s`` not shorter than the run,
  ``safety.track_error_pa`` >= ``safety.max_pressure_pa``) give one ``warning:`` line and a ``warning`` event in
  the run's file, as ``safety.interlocks: false`` does;
- ``safety.track_error_pa: off`` (the string or YAML 1.1's boolean) switches the regulation-lost monitor off,
  recorded in the file (a warning with a feedback controller); an open-loop controller with a number there
  warns that it is never applied;
- ``rig.overrides.safety`` keys that the protocol's own safety section overwrites are refused;
- the trip parameters set only through ``rig.overrides.safety`` are checked against their physical range.
"""

from __future__ import annotations

from typing import Any

import pytest
import yaml
from click.testing import CliRunner

from artmouth.cli import main
from artmouth.io import open_run
from artmouth.paths import protocols_dir
from artmouth.protocol.loader import load_protocol, load_protocol_text
from artmouth.protocol.plan import make_plan

#: 0.6 s closed-loop run, quiet recorder
BASE: dict[str, Any] = {"version": 1, "instrument": {"model": "recorder", "acoustic": False},
        "controller": {"type": "adaptive-dither"},
        "trajectory": [{"type": "ramp", "from_pa": 0.0, "to_pa": 300.0, "duration_s": 0.3},
                       {"type": "hold", "duration_s": 0.3}],
        "recording": {"acoustic": False, "telemetry": False},
        "safety": {"max_pressure_pa": 1000.0, "max_rate_pa_s": 2000.0}, "seed": 2}


def _write(tmp_path, text: str, name: str = "p.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _protocol(tmp_path, safety=None, rig=None, controller=None, extra: str = "") -> str:
    data = {**BASE, "safety": {**BASE["safety"], **(safety or {})}}
    if rig is not None:
        data["rig"] = rig
    if controller is not None:
        data["controller"] = controller
    return str(_write(tmp_path, yaml.safe_dump(data, sort_keys=False) + extra))


def _run(path: str, out, *args: str):
    return CliRunner().invoke(main, ["protocol", "run", path, "-o", str(out), "--quiet", *args])


def _warnings(r) -> list[str]:
    return [line for line in r.stderr.splitlines() if line.startswith("warning:")]


def _one_error(r) -> str:
    assert r.exit_code == 2, (r.exit_code, r.output, r.exception)
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    assert "Traceback" not in r.output
    return lines[0]


# ------------------------------------------------------------------ values that defeat a trip
DEFEATING = [
    # field, value, what the line must say about why
    ("stuck_sensor_s", 2.0, "0.6 s"),
    ("track_time_s", 0.6, "0.6 s"),
    ("track_error_pa", 1e9, "safety.max_pressure_pa = 1000"),
    ("track_error_pa", 1000.0, "safety.max_pressure_pa = 1000"),
    ("trip_rate_pa_s", 3e6, "fastest rise the rig can produce (2.43e+06 Pa/s"),
]


@pytest.mark.parametrize("name,value,why", DEFEATING)
def test_a_value_that_defeats_a_trip_warns_once_and_is_recorded(tmp_path, name, value, why):
    out = tmp_path / "run.mcap"
    r = _run(_protocol(tmp_path, {name: value}), out)
    assert r.exit_code == 0, r.output
    lines = _warnings(r)
    assert len(lines) == 1, r.stderr
    assert f"safety.{name} = {value:g}" in lines[0] and why in lines[0] and "never" in lines[0], lines[0]
    ev = open_run(out).events()
    rec = ev[(ev["kind"] == "warning") & (ev.get("field") == f"safety.{name}")]
    assert len(rec) == 1 and rec.iloc[0]["t_s"] == 0.0 and rec.iloc[0]["value"] == value
    assert rec.iloc[0]["message"] == lines[0].removeprefix("warning: ")
    assert open_run(out).metadata["protocol"]["safety"][name] == value


@pytest.mark.parametrize("name,value,why", DEFEATING[:3])
def test_validate_and_dry_run_give_the_same_one_warning(tmp_path, name, value, why):
    path = _protocol(tmp_path, {name: value})
    for args in (["protocol", "validate", path], ["protocol", "run", path, "--dry-run"]):
        r = CliRunner().invoke(main, args)
        assert r.exit_code == 0, r.output
        lines = _warnings(r)
        assert len(lines) == 1 and f"safety.{name}" in lines[0] and why in lines[0], (args, r.stderr)
    assert not list(tmp_path.glob("*.mcap"))


def test_values_that_can_trip_give_no_warning(tmp_path):
    out = tmp_path / "run.mcap"
    r = _run(_protocol(tmp_path, {"stuck_sensor_s": 0.5, "track_time_s": 0.5, "track_error_pa": 999.0}), out)
    assert r.exit_code == 0 and not _warnings(r), r.stderr
    assert "field" not in open_run(out).events().columns


def test_the_defaults_on_a_short_run_give_no_warning(tmp_path):
    """A 0.2 s run is shorter than the default track_time_s (0.5 s): the protocol switched nothing off."""
    out = tmp_path / "run.mcap"
    text = ("version: 1\ninstrument: {model: recorder, acoustic: false}\n"
            "trajectory:\n  - {type: hold, pressure_pa: 100, duration_s: 0.2}\n")
    r = _run(str(_write(tmp_path, text)), out)
    assert r.exit_code == 0 and not _warnings(r), r.stderr
    assert open_run(out).events().query("kind == 'warning'").empty


def test_a_limit_below_the_default_tolerance_warns(tmp_path):
    r = CliRunner().invoke(main, ["protocol", "validate", _protocol(tmp_path, {"max_pressure_pa": 1000.0})])
    assert r.exit_code == 0 and not _warnings(r), r.stderr
    text = yaml.safe_dump({**BASE, "trajectory": [{"type": "hold", "pressure_pa": 10.0, "duration_s": 0.6}],
                           "safety": {"max_pressure_pa": 15.0}}, sort_keys=False)
    r = CliRunner().invoke(main, ["protocol", "validate", str(_write(tmp_path, text))])
    lines = _warnings(r)
    # (and, at so low a limit, the flow-limit interlock lets the declared rig reach 0 Pa: the second warning)
    assert r.exit_code == 0 and len(lines) == 2, r.stderr
    assert "safety.track_error_pa = 20 Pa is not below safety.max_pressure_pa = 15 Pa" in lines[1]
    assert "the highest target, 10 Pa, is above the 0 Pa the declared rig reaches" in lines[0]


def test_interlocks_off_keeps_its_one_warning_and_record(tmp_path):
    out = tmp_path / "run.mcap"
    r = _run(_protocol(tmp_path, {"interlocks": False}), out)
    assert r.exit_code == 0, r.output
    lines = _warnings(r)
    assert len(lines) == 1 and "interlocks are off (safety.interlocks: false)" in lines[0], r.stderr
    rec = open_run(out).events().query("kind == 'warning'")
    assert len(rec) == 1 and not rec.iloc[0]["interlocks"] and rec.iloc[0]["field"] == "safety.interlocks"


# ------------------------------------------------------------------ track_error_pa: off
SUPPLY_LOST = "faults:\n- {type: supply_step, at_s: 0.1, value: 0.002}\n"  # the pressure cannot follow the target


def test_a_lost_supply_loses_the_regulation_with_the_monitor_on(tmp_path):
    out = tmp_path / "on.mcap"
    r = _run(_protocol(tmp_path, {"track_time_s": 0.1}, extra=SUPPLY_LOST), out)
    assert r.exit_code == 3 and "regulation lost" in r.stdout, r.output


@pytest.mark.parametrize("written", ["off", "'off'", "false", "OFF"])
def test_track_error_off_switches_the_monitor_off_warns_and_is_recorded(tmp_path, written):
    """YAML 1.1 reads a bare ``off`` (and ``false``) as a boolean false: both spellings mean off. With a
    feedback controller the switch-off is a warning (a lost regulation will not end the run)."""
    text = yaml.safe_dump({**BASE, "safety": {**BASE["safety"], "track_time_s": 0.1}}, sort_keys=False)
    text = text.replace("track_time_s: 0.1", f"track_time_s: 0.1\n  track_error_pa: {written}") + SUPPLY_LOST
    assert load_protocol_text(text, "p").protocol.safety.track_error_pa == "off"
    out = tmp_path / "off.mcap"
    r = _run(str(_write(tmp_path, text)), out)
    assert r.exit_code == 0 and r.stdout.startswith("complete"), r.output  # the engine did not judge tracking
    lines = _warnings(r)
    assert len(lines) == 1 and "regulation-lost monitor is off (safety.track_error_pa: off)" in lines[0], r.stderr
    run = open_run(out)
    rec = run.events().query("kind == 'warning'")
    assert len(rec) == 1 and rec.iloc[0]["field"] == "safety.track_error_pa" and rec.iloc[0]["value"] == "off"
    assert rec.iloc[0]["message"] == lines[0].removeprefix("warning: ")
    assert run.metadata["protocol"]["safety"]["track_error_pa"] == "off"


@pytest.mark.parametrize("written", ["on", "true", "'of'", "0", "-5", ".inf"])
def test_track_error_pa_must_be_a_positive_number_or_off(tmp_path, written):
    text = yaml.safe_dump(BASE, sort_keys=False).replace("max_rate_pa_s: 2000.0",
                                                          f"max_rate_pa_s: 2000.0\n  track_error_pa: {written}")
    line = _one_error(_run(str(_write(tmp_path, text)), tmp_path / "x.mcap"))
    assert "safety.track_error_pa" in line and "> 0 Pa, or off" in line, line
    assert not (tmp_path / "x.mcap").exists()


# ------------------------------------------------------------------ open-loop runs
OPEN_LOOP = {"type": "open-loop"}
COMMAND = "command:\n- {type: hold, command_v: 3.0, duration_s: 0.6}\n"


def test_an_open_loop_run_with_the_monitor_off_records_it_without_a_warning(tmp_path):
    out = tmp_path / "ol.mcap"
    r = _run(_protocol(tmp_path, {"track_error_pa": "off"}, controller=OPEN_LOOP, extra=COMMAND), out)
    assert r.exit_code == 0 and r.stdout.startswith("complete"), r.output
    assert not _warnings(r), r.stderr
    ev = open_run(out).events()
    rec = ev.query("kind == 'safety_setting'")
    assert len(rec) == 1 and rec.iloc[0]["value"] == "off" and "open loop" in rec.iloc[0]["message"]
    assert ev.query("kind == 'warning'").empty


@pytest.mark.parametrize("safety", [{}, {"track_error_pa": 20.0}])
def test_an_open_loop_run_with_a_tolerance_warns_that_it_is_never_applied(tmp_path, safety):
    out = tmp_path / "ol.mcap"
    r = _run(_protocol(tmp_path, safety, controller=OPEN_LOOP, extra=COMMAND), out)
    assert r.exit_code == 0 and r.stdout.startswith("complete"), r.output  # as before: tracking not judged
    lines = _warnings(r)
    assert len(lines) == 1 and "safety.track_error_pa = 20 Pa is never applied" in lines[0], r.stderr
    assert "write safety.track_error_pa: off" in lines[0]
    rec = open_run(out).events().query("kind == 'warning'")
    assert len(rec) == 1 and rec.iloc[0]["field"] == "safety.track_error_pa" and rec.iloc[0]["value"] == 20.0


@pytest.mark.parametrize("name", sorted(p.name for p in protocols_dir().glob("identify_*.yaml")))
def test_shipped_open_loop_protocols_declare_the_monitor_off(name):
    loaded = load_protocol(name)
    assert make_plan(loaded.protocol).controller.open_loop
    assert "track_error_pa" in loaded.text and loaded.protocol.safety.track_error_pa == "off"


def test_analysis_runs_switch_the_monitor_off_explicitly():
    """The limit-cycle runs measure a large oscillation on purpose: off, not a huge tolerance."""
    import inspect

    from artmouth.experiments import regulation

    source = inspect.getsource(regulation.limit_cycle_run)
    assert 'track_error_pa="off"' in source and "1e9" not in source


def test_experiment_protocols_switch_the_monitor_off_for_an_open_loop():
    from artmouth.experiments.plans import protocol_for
    from artmouth.plant.parameters import RigParameters
    from artmouth.protocol.safety_notes import tracking_tolerance_pa
    from artmouth.regulate import controller_preset
    from artmouth.regulate import targets as tg

    rig, target = RigParameters(), tg.constant(100.0, 0.2)
    for preset, kw, expected in (("open-loop", {}, None), ("adaptive-dither", {}, 20.0),
                                 ("adaptive-dither", {"track_error_pa": "off"}, None)):
        proto = protocol_for(rig, controller_preset(preset), target, **kw)
        assert tracking_tolerance_pa(make_plan(proto)) == expected, (preset, kw)
        assert (proto.safety.track_error_pa == "off") == (expected is None)


# ------------------------------------------------------------------ rig.overrides.safety
@pytest.mark.parametrize("key,value", [("interlocks", False), ("max_pressure_pa", 800.0),
                                       ("trip_rate_pa_s", 1000.0), ("stuck_sensor_s", 5.0)])
def test_rig_overrides_safety_keys_the_protocol_overwrites_are_refused(tmp_path, key, value):
    out = tmp_path / "x.mcap"
    line = _one_error(_run(_protocol(tmp_path, rig={"overrides": {"safety": {key: value}}}), out))
    assert f"rig.overrides.safety.{key} = {value!r}" in line, line
    assert f"use the protocol-level safety.{key} instead" in line, line
    assert not out.exists()
    path = _protocol(tmp_path, rig={"overrides": {"safety": {key: value}}})
    assert _one_error(CliRunner().invoke(main, ["protocol", "validate", path])) == line


# ------------------------------------------------------------------ trip parameters' physical range
@pytest.mark.parametrize("key,value,allowed", [
    ("stuck_command_v", 0.0, "rig.dac.range_v = 10"), ("stuck_command_v", -1.0, "rig.dac.range_v = 10"),
    ("stuck_command_v", 15.0, "rig.dac.range_v = 10"), ("stuck_command_v", 1e-5, "one DAC step"),
    ("trip_lead_s", 0.0, "armature"), ("trip_lead_s", 0.05, "armature"), ("trip_lead_s", -1e-3, "armature"),
])
def test_trip_parameters_outside_their_physical_range_are_refused(tmp_path, key, value, allowed):
    line = _one_error(_run(_protocol(tmp_path, rig={"overrides": {"safety": {key: value}}}), tmp_path / "x.mcap"))
    assert f"rig.overrides.safety.{key} = {value!r}" in line and allowed in line, line
    assert not (tmp_path / "x.mcap").exists()


@pytest.mark.parametrize("key,value", [("stuck_command_v", 0.5), ("stuck_command_v", 10.0), ("stuck_command_v", 1e-3),
                                       ("trip_lead_s", 0.6e-3), ("trip_lead_s", 4e-3)])
def test_trip_parameters_inside_their_range_are_used(key, value):
    text = yaml.safe_dump({**BASE, "rig": {"overrides": {"safety": {key: value}}}}, sort_keys=False)
    assert getattr(make_plan(load_protocol_text(text, "p").protocol).rig.safety, key) == value
