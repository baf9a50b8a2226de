"""Docs that cannot rot: every repository path, ``artmouth.*`` module and ``artmouth <command>`` named in the
docs, the READMEs and the package's docstrings and comments exists, and no comment points to "issue N" instead
of stating the decision.

Scanned: ``README.md``, ``docs/*.md``, ``firmware/README.md`` (whole text; commands only in code spans and
fenced blocks, as everywhere) and, in ``artmouth/``, ``bench/`` and ``tools/``, every docstring (module, class,
function) and comment.

- A path (``artmouth/x/y.py``, ``docs/z.md``, ``bench/b.py``, ``protocols/p.yaml``, ``kernels/loop.py``, ...)
  is checked when its first component is a tracked top-level directory or a sub-package of ``artmouth``; it
  exists relative to the repository, to ``artmouth/``, to the document's own directory or to ``firmware/``.
  Output paths (``runs/...``, ``cal/...``) and placeholders (``protocols/NAME.yaml``) are not repository files.
- A dotted name ``artmouth.x.y[.attr[.attr]]`` resolves statically: the longest prefix that is a module file,
  then each remaining part a name defined at the top level of that module (or in the body of that class).
- A command line ``artmouth <command> [<sub>]`` resolves through click's group introspection, in process: the
  command is one of the group's commands and, when it is itself a group, ``<sub>`` is one of its commands.
- A relative cross-reference of a package docstring (``:mod:`.stream```) resolves against its package.
- docs/architecture.md's layer table names exactly the units of tests/architecture/test_layers.py, which exist.
"""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

import click
import pytest

REPO = Path(__file__).resolve().parents[2]
PACKAGE = REPO / "artmouth"
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md")), REPO / "firmware" / "README.md"]

#: top-level directories whose files a doc may name (a path starting elsewhere is an output or a placeholder)
TOP_DIRS = {"artmouth", "docs", "bench", "protocols", "tests", "tools", "firmware", "examples", "campaigns",
            "layouts", "data"}
#: the code whose docstrings and comments are scanned: the package, the benches and the tools
SOURCE_ROOTS = (PACKAGE, REPO / "bench", REPO / "tools")
SUBPACKAGES = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").exists()}
#: firmware sub-directories, named relative to ``firmware/`` in its README and the firmware modules
FIRMWARE_DIRS = {p.name for p in (REPO / "firmware").iterdir() if p.is_dir()}

PATH_RE = re.compile(r"(?<![\w./-])((?:[A-Za-z_][\w-]*/)+[\w.-]+\.(?:py|md|ya?ml|c|h|json|jsonl|png|toml|txt))\b")
#: ``artmouth.x.y``: lower-case parts (``artmouth.Telemetry`` is a message schema), not a file name
#: (``layouts/artmouth.json``) nor a versioned schema tag (``artmouth.analysis/2``)
MODULE_RE = re.compile(r"(?<![\w./-])artmouth(?:\.[a-z_]\w*)+(?:\.[A-Za-z_]\w*)*(?![\w/])")
FILE_SUFFIXES = {"json", "yaml", "yml", "mcap", "md", "py", "png"}
#: ``artmouth <command> [<sub>]`` where a command line starts: at a line's start, after a backtick, ``$ ``,
#: ``&& ``, ``| `` or ``; `` (not ``ruff check artmouth bench``)
COMMAND_RE = re.compile(r"(?:^[ \t]*|(?<=`)|(?<=\$ )|(?<=&& )|(?<=\| )|(?<=; ))artmouth ([a-z][a-z0-9-]*)"
                        r"(?: ([a-z][a-z0-9-]*))?", re.MULTILINE)
#: packages that exist only in a built wheel (setup.py maps them onto top-level directories)
WHEEL_ONLY = set(re.findall(r"\"(artmouth\.shipped_\w+)\"", (REPO / "setup.py").read_text()))
#: a relative cross-reference in a docstring, ``:mod:`.stream``` or ``:func:`~.jet.frame_means```
RELATIVE_RE = re.compile(r":(?:mod|func|class|data|meth|attr|exc):`~?(\.[A-Za-z_][\w.]*)`")
ISSUE_RE = re.compile(r"\bissues? #?\d+", re.IGNORECASE)
CODE_RE = re.compile(r"```.*?```|`[^`\n]+`", re.DOTALL)


def _doc_texts() -> list[tuple[str, Path, str]]:
    """(where, directory paths are relative to, text) for every scanned piece of text."""
    texts = []
    for doc in DOCS:
        texts.append((str(doc.relative_to(REPO)), doc.parent, doc.read_text()))
    texts.extend(_source_texts(SOURCE_ROOTS))
    return texts


def _source_texts(roots: tuple[Path, ...] = (PACKAGE,)) -> list[tuple[str, Path, str]]:
    """The docstrings and comments of every module under ``roots`` (the package), each with its file:line."""
    texts = []
    for path in sorted(p for root in roots for p in root.rglob("*.py")):
        source = path.read_text()
        rel = str(path.relative_to(REPO))
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
                doc = ast.get_docstring(node, clean=False)
                if doc:
                    line = node.body[0].lineno
                    texts.append((f"{rel}:{line}", path.parent, doc))
        for tok in tokenize.generate_tokens(io.StringIO(source).readline):
            if tok.type == tokenize.COMMENT:
                texts.append((f"{rel}:{tok.start[0]}", path.parent, tok.string))
    return texts


def relative_exists(name: str, path: Path) -> bool:
    """Whether ``.x.y`` in a docstring of ``path`` resolves against its package (or its own module)."""
    module = ".".join(path.relative_to(REPO).with_suffix("").parts).removesuffix(".__init__")
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    return any(module_exists(base + name) for base in (package, module))


def path_exists(name: str, base: Path) -> bool:
    """Whether a named path is a file of the repository (see the module docstring for the roots tried)."""
    first = name.split("/")[0]
    if first not in TOP_DIRS | SUBPACKAGES | FIRMWARE_DIRS:
        return True  # an output path (runs/, cal/, ...): not a repository file
    if any(part.isupper() for part in re.split(r"[/._-]", name)):
        return True  # a placeholder such as protocols/NAME.yaml
    roots = [REPO, PACKAGE, base, REPO / "firmware"]
    return any((root / name).exists() for root in roots)


def _defined(tree: ast.AST, name: str) -> ast.AST | None:
    """The top-level statement of a module or class body that defines ``name``, or None."""
    for node in getattr(tree, "body", []):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)) and node.name == name:
            return node
        targets: list[ast.expr] = []
        if isinstance(node, ast.Assign):
            targets = node.targets
        elif isinstance(node, (ast.AnnAssign, ast.AugAssign)):
            targets = [node.target]
        for target in targets:
            for sub in ast.walk(target):
                if isinstance(sub, ast.Name) and sub.id == name:
                    return node
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            if any((a.asname or a.name.split(".")[0]) == name for a in node.names):
                return node
        if isinstance(node, (ast.If, ast.Try)):  # a guarded definition (try: import ... except ...)
            for block in (node.body, getattr(node, "orelse", []), *[h.body for h in getattr(node, "handlers", [])]):
                found = _defined(ast.Module(body=block, type_ignores=[]), name)
                if found is not None:
                    return found
    return None


def module_exists(dotted: str) -> bool:
    """Whether ``artmouth.x.y[.attr...]`` names a module, or a name defined in one (statically)."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        stem = REPO.joinpath(*parts[:cut])
        for candidate in (stem.with_suffix(".py"), stem / "__init__.py"):
            if candidate.is_file():
                tree: ast.AST | None = ast.parse(candidate.read_text())
                for attr in parts[cut:]:
                    node = _defined(tree, attr) if tree is not None else None
                    if node is None:
                        return False
                    if isinstance(node, (ast.Import, ast.ImportFrom)):
                        return True  # re-exported: its own definition is checked where it is named
                    tree = node if isinstance(node, ast.ClassDef) else None
                return True
    return False


def _cli_commands() -> dict[str, set[str] | None]:
    """Each command of the ``artmouth`` group -> the names of its sub-commands (None when not a group)."""
    from artmouth.cli import main

    ctx = click.Context(main)
    out: dict[str, set[str] | None] = {}
    for name in main.list_commands(ctx):
        cmd = main.get_command(ctx, name)
        out[name] = set(cmd.list_commands(ctx)) if isinstance(cmd, click.Group) else None
    return out


def command_exists(command: str, sub: str | None, commands: dict[str, set[str] | None]) -> bool:
    if command not in commands:
        return False
    subs = commands[command]
    return subs is None or sub is None or sub in subs


def _at(where: str, text: str, pos: int) -> str:
    """``file:line`` of the character ``pos`` of a text that starts at ``where`` (a doc starts at line 1)."""
    file, _, line = where.partition(":")
    return f"{file}:{int(line or 1) + text.count(chr(10), 0, pos)}"


def dangling_references() -> list[str]:
    """Every named path, module and command that does not exist, as ``where: kind name``."""
    commands = _cli_commands()
    bad = []
    for where, base, text in _doc_texts():
        for m in PATH_RE.finditer(text):
            if not path_exists(m.group(1), base):
                bad.append(f"{_at(where, text, m.start())}: path {m.group(1)}")
        for m in MODULE_RE.finditer(text):
            name = m.group(0).rstrip(".")
            if name.split(".")[-1] in FILE_SUFFIXES or name in WHEEL_ONLY:
                continue
            if not module_exists(name):
                bad.append(f"{_at(where, text, m.start())}: module {name}")
        if where.startswith("artmouth/"):
            source = REPO / where.split(":")[0]
            for m in RELATIVE_RE.finditer(text):
                if not relative_exists(m.group(1), source):
                    bad.append(f"{_at(where, text, m.start())}: module {m.group(1)}")
        for span in CODE_RE.finditer(text):
            for m in COMMAND_RE.finditer(span.group(0)):
                if not command_exists(m.group(1), m.group(2), commands):
                    bad.append(f"{_at(where, text, span.start() + m.start())}: command {m.group(0).strip()}")
    return bad


def test_no_dangling_doc_references():
    bad = dangling_references()
    assert not bad, "named in the docs but missing:\n" + "\n".join(bad)


def _layers_of_the_layer_test() -> dict[int, set[str]]:
    """``LAYERS`` of tests/architecture/test_layers.py, read from its source."""
    tree = ast.parse((REPO / "tests" / "architecture" / "test_layers.py").read_text())
    node = next(n for n in tree.body if isinstance(n, ast.Assign) and ast.unparse(n.targets[0]) == "LAYERS")
    return ast.literal_eval(node.value)


def test_the_layer_table_is_the_layer_test():
    """docs/architecture.md's layer table names the units of the layer test, each in its layer, and every
    unit the layer test names exists."""
    table = {}
    for line in (REPO / "docs" / "architecture.md").read_text().splitlines():
        m = re.match(r"\| (\d+) \| ((?:`\w+`(?:, )?)+) \|", line)
        if m:
            table[int(m.group(1))] = set(re.findall(r"`(\w+)`", m.group(2)))
    layers = {level: units - {"__init__"} for level, units in _layers_of_the_layer_test().items()}
    assert table == layers
    units = {p.name if p.is_dir() else p.stem for p in PACKAGE.iterdir()}
    assert set().union(*layers.values()) - units == set(), "a unit of LAYERS that does not exist"


def test_no_comment_points_to_an_issue():
    """A comment or docstring (of the package, the benches and the tools) or a page of docs/ states the
    decision, not "issue N" (the issue tracker is not shipped). The README is left out: its numbers test
    (tests/readme) anchors rows on phrases that still name issues."""
    texts = _source_texts(SOURCE_ROOTS)
    texts += [(str(d.relative_to(REPO)), d.parent, d.read_text()) for d in DOCS if d.name != "README.md"]
    bad = [f"{_at(where, text, m.start())}: {m.group(0)}" for where, _, text in texts
           for m in ISSUE_RE.finditer(text)]
    assert not bad, "state the decision instead of pointing to an issue:\n" + "\n".join(bad)


@pytest.mark.parametrize("name, exists", [
    ("artmouth/cli.py", True), ("kernels/loop.py", True), ("docs/architecture.md", True),
    ("kernels/rig.py", False), ("bench/no_such_bench.py", False), ("runs/ramp_G4.mcap", True),
    ("protocols/NAME.yaml", True)])
def test_the_path_check_sees_a_missing_path(name, exists):
    assert path_exists(name, REPO) is exists


@pytest.mark.parametrize("name, exists", [
    ("artmouth.cli", True), ("artmouth.cli.main", True), ("artmouth.cli.ArtmouthGroup.get_command", True),
    ("artmouth.errors.ArtmouthError", True), ("artmouth.design.cli", False), ("artmouth.cli.no_such_name", False),
    ("artmouth.clitools", False)])
def test_the_module_check_sees_a_missing_module(name, exists):
    assert module_exists(name) is exists


def test_the_relative_check_resolves_against_the_package():
    assert relative_exists(".stream", PACKAGE / "acoustics" / "analysis.py")
    assert relative_exists(".loaded_run", PACKAGE / "report" / "__init__.py")
    assert relative_exists(".ArtmouthGroup", PACKAGE / "cli.py")
    assert not relative_exists(".cli", PACKAGE / "report" / "__init__.py")


def test_the_command_check_uses_the_click_group():
    commands = _cli_commands()
    assert command_exists("protocol", "run", commands)
    assert command_exists("analyze", "run", commands)  # not a group: the next word is an argument
    assert not command_exists("protocol", "no-such-sub", commands)
    assert not command_exists("no-such-command", None, commands)


def test_the_scanner_reads_comments_and_docstrings():
    where = {w.split(":")[0] for w, _, _ in _source_texts()}
    assert "artmouth/cli.py" in where
    assert any(ISSUE_RE.search(t) for t in ["see issue 14 item 6", "(issues 3)"])
    assert not ISSUE_RE.search("a tissue 14")
