"""Plan once, resolve once: one ``protocol run`` builds one plan, one recorder model and resolves its controller
settings once; the rig checks what it is handed instead of deciding it again (docs/architecture.md, "Where a
parameter is decided")."""

from __future__ import annotations

import ast
import dataclasses
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import artmouth
from artmouth.cli import main
from artmouth.errors import ParameterError
from artmouth.instruments.recorder import RecorderModel
from artmouth.protocol import plan as plan_module
from artmouth.protocol.loader import load_protocol_text
from artmouth.regulate import controller_preset
from artmouth.regulate import resolve as resolve_module
from artmouth.regulate.resolve import CLOSING_MARGIN_V, UnresolvedSettings, check_resolved, resolve_settings
from artmouth.rig import RigParameters, SimulatedRig
from artmouth.rig.factory import make_rig
from artmouth.rig.instrument import make_instrument, seeded_copy, with_instrument_load

PACKAGE = Path(artmouth.__file__).parent

#: A short sounding run: the recorder in the loop, an environment section (the air is decided once too).
SHORT = """
version: 1
description: two ramps of a G4 recorder (plan-once test)
instrument: {model: recorder, fingering: G4_bore, geometry: jetdrive_chamfered, acoustic: true}
controller: {type: adaptive}
trajectory:
  - {type: ramp, from_pa: 0.0, to_pa: 10.0, duration_s: 0.1}
  - {type: ramp, from_pa: 10.0, to_pa: 30.0, duration_s: 0.2}
environment: {temperature_c: 23.0, relative_humidity_percent: 45.0, pressure_pa: 100800.0}
safety: {max_pressure_pa: 1000.0, max_rate_pa_s: 200.0}
seed: 4
"""


@pytest.fixture
def counted(monkeypatch):
    """Counts of plans built, recorder models built, settings resolved, environments made (a :class:`Counter`)."""
    counts: Counter[str] = Counter()

    def spy(name, fn):
        def wrapped(*args, **kwargs):
            counts[name] += 1
            return fn(*args, **kwargs)
        return wrapped

    plan_init, model_init = plan_module.Plan.__init__, RecorderModel.__init__
    monkeypatch.setattr(plan_module.Plan, "__init__", spy("plan", plan_init))
    monkeypatch.setattr(RecorderModel, "__init__", spy("instrument model", model_init))
    # every module holding the function (imported by name) gets the spy
    for fn, name in ((resolve_module.resolve_settings, "settings resolved"),
                     (plan_module.plan_environment, "environment")):
        wrapped = spy(name, fn)
        for module in list(sys.modules.values()):
            if getattr(module, "__name__", "").startswith("artmouth") and getattr(module, fn.__name__, None) is fn:
                monkeypatch.setattr(module, fn.__name__, wrapped)
    return counts


def test_one_protocol_run_builds_one_plan_and_one_instrument_model(tmp_path, counted, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "short.yaml").write_text(SHORT)
    result = CliRunner().invoke(main, ["protocol", "run", "short.yaml", "-o", "short.mcap", "--quiet"])
    assert result.exit_code == 0, result.output
    assert result.output.startswith("complete: 0.3 s simulated")
    assert (tmp_path / "short.mcap").stat().st_size > 10_000  # a file with the acoustic signal
    assert dict(counted) == {"plan": 1, "instrument model": 1, "settings resolved": 1, "environment": 1}


def test_a_dry_run_and_validate_plan_once_too(tmp_path, counted, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "short.yaml").write_text(SHORT)
    for args in (["protocol", "run", "short.yaml", "--dry-run"], ["protocol", "validate", "short.yaml"]):
        counted.clear()
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 0, result.output
        assert dict(counted) == {"plan": 1, "instrument model": 1, "settings resolved": 1, "environment": 1}, args


def test_the_rig_advances_its_own_copy_of_the_plans_model():
    """The plan's model stays at rest with its seed; the rig's copy shares its parameters, seeded for the run."""
    plan = plan_module.make_plan(load_protocol_text(SHORT, "short").protocol)
    model = plan.instrument_model
    assert plan.sounding_model is model and plan.instrument["f1_hz"] == model.f1_hz
    assert plan.rig.load.recorder_area_m2 == model.flue_area_m2  # the flue's load, decided by the plan
    assert model.rho == pytest.approx(plan.environment.air_density_kg_m3, rel=1e-12)  # the protocol's air
    assert plan.rig.supply.temperature_k == plan.environment.temperature_k
    rig = make_rig(plan, 9)
    assert isinstance(rig, SimulatedRig) and rig.instrument is not model
    assert rig.instrument.params is model.params and rig.instrument.seed == 9 and model.seed == 0
    rig.configure(plan.controller)
    rig.run_block(np.full(2500, 300.0))
    assert np.any(rig.instrument.state != 0.0) and not np.any(model.state)  # the run moved the copy only
    again = seeded_copy(model, 9)
    assert np.array_equal(again.rng, seeded_copy(model, 9).rng) and not np.array_equal(again.rng, model.rng)
    assert seeded_copy(None, 1) is None


def test_the_rig_refuses_settings_it_would_have_to_resolve():
    rig = SimulatedRig(seed=1)
    with pytest.raises(RuntimeError, match="run_block before configure"):
        rig.run_block(np.zeros(10))
    with pytest.raises(UnresolvedSettings, match="estimator_offset_v, integrator_start_v, .* unresolved"):
        rig.configure(controller_preset("adaptive"))
    resolved = resolve_settings(controller_preset("adaptive"), rig.model)
    rig.configure(resolved)
    assert rig.controller is resolved  # taken as given, not resolved again
    v0 = rig.model.opening_command_v()
    other = dataclasses.replace(resolved, command_min_v=v0 - CLOSING_MARGIN_V / 2)  # resolved for a higher V0
    with pytest.raises(UnresolvedSettings, match="command_min_v .* above V0"):
        rig.configure(other)
    assert check_resolved(resolved, rig.model) is resolved


def test_the_rig_refuses_a_load_that_is_not_its_recorders_flue():
    recorder = make_instrument(seed=2)
    params = RigParameters().with_overrides({"load": {"recorder_area_m2": 2.0 * recorder.flue_area_m2}})
    with pytest.raises(ParameterError, match=r"rig.load.recorder_area_m2 = .* flue area 6.1e-06 m\^2"):
        SimulatedRig(params, instrument=recorder)
    leak = RigParameters().with_overrides({"load": {"kind": "leak", "leak_area_m2": 1e-6}})
    with pytest.raises(ParameterError, match="rig.load.kind = 'leak'"):
        SimulatedRig(leak, instrument=recorder)
    rig = SimulatedRig(with_instrument_load(params, recorder), instrument=recorder)
    assert rig.params.load.recorder_area_m2 == recorder.flue_area_m2
    assert with_instrument_load(params, None) is params


def _calls(path: Path) -> set[str]:
    """Names of the functions a module calls (``f(...)`` and ``x.f(...)``)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Call):
            f = node.func
            out.add(f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else "")
    return out


def test_only_the_plan_decides_for_a_run():
    """From the sources: the rigs, the engine and the composition root never resolve settings, build an
    instrument model or read the protocol's environment; the command plans through the plan module only."""
    deciders = {"resolve_settings", "make_instrument", "instrument_for", "RecorderModel", "plan_environment",
                "describe_instrument", "instrument_model"}
    units = [*sorted((PACKAGE / "rig").glob("*.py")), *sorted((PACKAGE / "engine").glob("*.py")),
             PACKAGE / "runner.py", PACKAGE / "commands" / "protocol.py"]
    offenders = {str(p.relative_to(PACKAGE)): sorted(_calls(p) & deciders) for p in units
                 if p.name != "instrument.py" and _calls(p) & deciders}  # rig/instrument.py: what the plan calls
    assert offenders == {}
    assert "resolve_settings" in _calls(PACKAGE / "protocol" / "plan.py")
