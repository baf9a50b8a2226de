"""Layers that point one way: the import graph of the package, built from the sources with ``ast``.

Every module belongs to a unit (a sub-package, or a top-level module); units sit in
layers, and a unit may import only from its own layer or below. Computation
(controllers, targets, linear models, tuning, identification fits, acoustics)
imports no simulator, engine, CLI or I/O; the simulator imports the control law,
not the reverse; the engine imports no concrete rig; commands live in the CLI layer.
There is no import cycle between units, and no module over 600 lines (except the listed ones not yet split).
"""

import ast
from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2] / "artmouth"

#: layer of each unit, lowest first
LAYERS = {
    0: {"__init__", "errors", "constants", "defaults", "signals", "rng", "yamlio", "paths", "environment"},
    1: {"kernels", "plant"},
    2: {"regulate", "instruments", "acoustics"},
    3: {"rig", "firmware"},
    4: {"protocol"},
    5: {"io", "sources", "outputs"},
    6: {"engine"},
    7: {"runner", "experiments"},
    8: {"report", "campaign"},
    9: {"cli", "commands"},
}
LAYER = {unit: level for level, units in LAYERS.items() for unit in units}


def _unit(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def import_graph() -> dict[str, set[tuple[str, str]]]:
    """unit -> {(imported unit, importing file)} over every import statement (lazy ones included)."""
    edges: dict[str, set[tuple[str, str]]] = defaultdict(set)
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        module = ".".join(rel.parts).removesuffix(".__init__")
        src = _unit(module)
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module and \
                    node.module.split(".")[0] == "artmouth":
                if node.module == "artmouth":  # a sub-module, or a name of the package itself
                    names = [f"artmouth.{a.name}" if (ROOT / a.name).is_dir() or (ROOT / f"{a.name}.py").exists()
                             else "artmouth" for a in node.names]
                else:
                    names = [node.module]
            elif isinstance(node, ast.ImportFrom) and node.level > 0:
                keep = len(module.split(".")) - node.level + (1 if path.name == "__init__.py" else 0)
                base = module.split(".")[:keep]
                names = [".".join(base + ([node.module] if node.module else []))]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names if a.name.split(".")[0] == "artmouth"]
            for name in names:
                target = _unit(name)
                if target != src:
                    edges[src].add((target, str(path.relative_to(ROOT.parent))))
    return edges


def test_every_unit_has_a_layer():
    units = {p.name if p.is_dir() else p.stem for p in ROOT.iterdir()
             if (p.is_dir() and (p / "__init__.py").exists()) or (p.suffix == ".py")}
    assert units - set(LAYER) == set(), "give the new unit a layer in LAYERS"


def test_no_import_points_up():
    bad = sorted(f"{where}: {src} (layer {LAYER[src]}) imports {dst} (layer {LAYER[dst]})"
                 for src, targets in import_graph().items() for dst, where in targets if LAYER[dst] > LAYER[src])
    assert not bad, "\n".join(bad)


def test_no_cycle_between_units():
    graph = {src: {dst for dst, _ in targets} for src, targets in import_graph().items()}
    state: dict[str, int] = {}

    def visit(node, stack):
        state[node] = 1
        for nxt in graph.get(node, ()):
            if state.get(nxt) == 1:
                pytest.fail("import cycle: " + " -> ".join(stack[stack.index(nxt):] + [nxt]))
            if nxt not in state:
                visit(nxt, stack + [nxt])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [node])


def _imported_modules(path: Path) -> set[str]:
    """The ``artmouth`` modules a file imports (absolute imports; lazy ones included)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    return {n for n in names if n.split(".")[0] == "artmouth"}


#: what the engine may import of the rig units: the declared interface and its capability protocols
ENGINE_RIG_INTERFACE = {"artmouth.rig.interface"}


def test_the_engine_imports_no_concrete_rig():
    """The engine knows a rig through :mod:`artmouth.rig.interface` only: no concrete rig, no firmware."""
    bad = sorted(f"{p.relative_to(ROOT.parent)}: {m}" for p in (ROOT / "engine").rglob("*.py")
                 for m in _imported_modules(p) if _unit(m) in ("rig", "firmware") and m not in ENGINE_RIG_INTERFACE)
    assert not bad, "\n".join(bad)
    engine = {dst for dst, _ in import_graph()["engine"]}
    assert "firmware" not in engine


def _probes(source: str, where: str, rig_only: bool) -> list[str]:
    """``hasattr(x, ...)`` and ``getattr(x, name, default)`` calls in ``source`` (with ``rig_only``: where ``x``
    names a rig): duck-typed probes, where a capability protocol and ``isinstance`` say it."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.args and (
                node.func.id == "hasattr" or (node.func.id == "getattr" and len(node.args) + len(node.keywords) >= 3)):
            subject = ast.unparse(node.args[0])
            if not rig_only or "rig" in subject.lower():
                found.append(f"{where}:{node.lineno}: {ast.unparse(node)}")
    return found


def _file_probes(path: Path, rig_only: bool) -> list[str]:
    return _probes(path.read_text(), str(path.relative_to(ROOT.parent)), rig_only)


def test_the_engine_checks_capabilities_not_attributes():
    """No ``hasattr``/``getattr(..., default)`` in the engine, nor on a rig anywhere: what a rig can do is
    declared (:data:`artmouth.rig.interface.CAPABILITIES`) and checked with ``isinstance``."""
    bad = [hit for p in sorted((ROOT / "engine").rglob("*.py")) for hit in _file_probes(p, rig_only=False)]
    bad += [hit for p in sorted(ROOT.rglob("*.py")) if "engine" not in p.parts
            for hit in _file_probes(p, rig_only=True)]
    assert not bad, "\n".join(bad)


def test_the_probe_finder_sees_a_probe():
    src = "def f(rig, x):\n    return hasattr(rig, 'stop') or getattr(x, 'keep_alive', None) or getattr(x, 'a')\n"
    assert _probes(src, "m.py", rig_only=False) == ["m.py:2: hasattr(rig, 'stop')",
                                                     "m.py:2: getattr(x, 'keep_alive', None)"]
    assert _probes(src, "m.py", rig_only=True) == ["m.py:2: hasattr(rig, 'stop')"]
def test_compiled_code_lives_in_one_package():
    users = sorted({str(p.relative_to(ROOT.parent)).split("/")[1] for p in ROOT.rglob("*.py")
                    if "@nb.njit" in p.read_text() or "@numba." in p.read_text() or "@njit" in p.read_text()})
    assert users == ["kernels"], users


def test_every_module_says_its_role():
    missing = [str(p.relative_to(ROOT.parent)) for p in sorted(ROOT.rglob("*.py"))
               if not ast.get_docstring(ast.parse(p.read_text()))]
    assert not missing, missing


#: No module over this many lines (issue 30 item 5: modules with one role).
MAX_MODULE_LINES = 600
#: Modules still over :data:`MAX_MODULE_LINES`, not yet split, with their line count when listed: a listed
#: module may shrink but not grow, and leaves the list once it is at or under the limit.
NOT_YET_SPLIT: dict[str, int] = {}


def _module_lines(root: Path = ROOT) -> dict[str, int]:
    """Lines of every module under ``root``, by path relative to it (``wc -l`` for a file ending in a newline)."""
    return {str(p.relative_to(root)): len(p.read_text(encoding="utf-8").splitlines()) for p in root.rglob("*.py")}


def test_no_module_over_600_lines():
    lines = _module_lines()
    over = sorted(f"{m}: {n} lines" for m, n in lines.items() if n > MAX_MODULE_LINES and m not in NOT_YET_SPLIT)
    assert not over, f"modules over {MAX_MODULE_LINES} lines (split them by role): {over}"
    grown = sorted(f"{m}: {lines[m]} lines, listed at {n}" for m, n in NOT_YET_SPLIT.items()
                   if m in lines and lines[m] > n)
    assert not grown, f"a module not yet split grew (split it instead): {grown}"
    done = sorted(m for m, n in NOT_YET_SPLIT.items() if lines.get(m, 0) <= MAX_MODULE_LINES)
    assert not done, f"at or under {MAX_MODULE_LINES} lines, or gone: remove from NOT_YET_SPLIT: {done}"


def test_the_line_count_sees_a_long_module(tmp_path):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "long.py").write_text('"""m."""\n' + "x = 1\n" * 700)
    (tmp_path / "short.py").write_text('"""m."""\n')
    assert _module_lines(tmp_path) == {"pkg/long.py": 701, "short.py": 1}
