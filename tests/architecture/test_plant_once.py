"""The plant's control period is written once: the loop and the PIL plant compose the stages of one module.

``artmouth/kernels/plant_period.py`` holds every piece of plant physics of a period (sensor, amplifier,
supply, valve, armature, friction, cavity, instrument coupling). ``kernels/loop.py`` (the simulated
engine's loop) and ``kernels/pil_plant.py`` (the plant the firmware-in-QEMU rig steps) must import
those stages from it and hold no plant equation of their own. Read from the sources with ``ast``: a
second copy shows as a stage defined again, a plant primitive called (the valve law, the recorder's
law, the friction play, a random draw, a square root or sine) or a plant-physics parameter slot read.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

KERNELS = Path(__file__).resolve().parents[2] / "artmouth" / "kernels"
STAGES_MODULE = "artmouth.kernels.plant_period"
COMPOSITIONS = ("loop.py", "pil_plant.py")
#: the stages each composition must take from the stages module
_PERIOD = {"sensor_constants", "sensor_noise", "sensor_reading", "drive_constants", "amplifier_current",
           "supply_pressure", "supply_drift", "supply_settings", "flow_cap_command_v", "substep_constants",
           "instrument_flow", "plant_substep"}
STAGES_USED = {"loop.py": _PERIOD | {"quantise"}, "pil_plant.py": _PERIOD}
#: calls that are plant physics: only the stages module makes them (the instrument's own step,
#: ``recorder_step`` of kernels/recorder.py, is called by the compositions; its coupling is a stage)
PLANT_PRIMITIVES = {"valve_flow_m3s", "friction_play", "normal", "normal_pair", "uniform", "sqrt", "sin", "floor",
                    "_cap_at"}
#: parameter slots the stages read that a composition may read too, each for its own (non-plant) part
SHARED_SLOTS = {
    "Q_NOISE": "the safety layer's stuck-reading check knows whether the reading is noisy",
    "Q_SENS_LSB": "the safety layer's saturation check (one ADC step below full scale)",
    "Q_SENS_FS": "the safety layer's saturation check",
    "Q_DAC_RANGE": "the loop's DAC and the flow limit's 'no cap' test",
}


def _tree(name: str) -> ast.Module:
    return ast.parse((KERNELS / name).read_text())


def _slots_read(tree: ast.AST, prefix: str = "Q_") -> set[str]:
    """Every ``Q_*`` slot a module names, bare (``Q_KV``) or through a module (``K.Q_KV``)."""
    names = {n.id for n in ast.walk(tree) if isinstance(n, ast.Name) and n.id.startswith(prefix)}
    attrs = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute) and n.attr.startswith(prefix)}
    return names | attrs


def _called(tree: ast.AST) -> set[str]:
    out = set()
    for n in ast.walk(tree):
        if isinstance(n, ast.Call):
            f = n.func
            out.add(f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else "")
    return out


def _stage_names() -> set[str]:
    return {n.name for n in _tree("plant_period.py").body if isinstance(n, ast.FunctionDef)}


def _plant_slots() -> set[str]:
    """The parameter slots the plant's stages read, less those a composition may read for its own part."""
    return _slots_read(_tree("plant_period.py")) - set(SHARED_SLOTS)


def second_copy(tree: ast.Module) -> list[str]:
    """What in a composition's source is plant physics of its own (empty: it only composes the stages)."""
    found = []
    code = ast.Module(body=[n for n in tree.body if not isinstance(n, ast.Assign | ast.AnnAssign)], type_ignores=[])
    # the slot declarations and generated indices (assignments at module level) name slots; code reads them
    defined = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)} & _stage_names()
    found += [f"defines stage {name}() again" for name in sorted(defined)]
    found += [f"calls {name}()" for name in sorted(_called(code) & PLANT_PRIMITIVES)]
    found += [f"reads plant slot {s}" for s in sorted(_slots_read(code) & _plant_slots())]
    return found


def _imported_from_stages(tree: ast.Module) -> set[str]:
    return {a.name for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module == STAGES_MODULE
            for a in n.names}


@pytest.mark.parametrize("module", COMPOSITIONS)
def test_each_composition_takes_its_stages_from_the_one_module(module):
    imported = _imported_from_stages(_tree(module))
    assert STAGES_USED[module] <= imported, f"{module} must import {sorted(STAGES_USED[module] - imported)}"
    assert imported <= _stage_names()


@pytest.mark.parametrize("module", COMPOSITIONS)
def test_no_composition_holds_plant_physics_of_its_own(module):
    assert second_copy(_tree(module)) == [], f"{module}: move it into kernels/plant_period.py"


def test_the_stages_read_the_plant_slots():
    slots = _plant_slots()  # a check on nothing passes: the stages must read the plant's parameters
    assert {"Q_KV", "Q_PHI00", "Q_INV_NU", "Q_AMP_GAIN", "Q_SENS_GAIN", "Q_SUPPLY_A", "Q_I_OPEN_REF"} <= slots
    assert not {"Q_SAFE_PMAX", "Q_SAFE_ON", "Q_CTRL_UMAX"} & slots  # the safety layer's are not the plant's


def test_a_copied_equation_is_caught():
    copied = ast.parse(
        "from artmouth.kernels import loop as K\n"
        "Q_KV = 21\n"  # a slot index at module level is a declaration, not an equation
        "def actuate(q, x, command):\n"
        "    current = q[K.Q_AMP_OFFSET] + q[K.Q_AMP_GAIN] * command\n"
        "    return valve_flow_m3s(q[K.Q_KV], 1.0, 2e5, 1e5, 293.0, 1.2), math.sqrt(current)\n"
        "def friction_play(z, y, h, c, s, p):\n"
        "    return z, c\n")
    assert second_copy(copied) == [
        "defines stage friction_play() again", "calls sqrt()", "calls valve_flow_m3s()",
        "reads plant slot Q_AMP_GAIN", "reads plant slot Q_AMP_OFFSET", "reads plant slot Q_KV"]
    composed = ast.parse("def actuate(q, x, command):\n    return amplifier_current(drive_constants(q), command)\n")
    assert second_copy(composed) == []
