"""Docs that cannot rot: every repository path, ``artmouth.*`` module and ``artmouth <command>`` named in the
docs, the READMEs and the package's docstrings and comments exists, and no comment points to "issue N" instead
of stating the decision.

Scanned: ``README.md``, ``docs/*.md``, ``firmware/README.md`` (whole text; commands only in code spans and
fenced blocks, as everywhere) and, in ``artmouth/``, every docstring (module, class, function) and comment.

- A path (``artmouth/x/y.py``, ``docs/z.md``, ``bench/b.py``, ``protocols/p.yaml``, ``kernels/loop.py``, ...)
  is checked when its first component is a tracked top-level directory or a sub-package of ``artmouth``; it
  exists relative to the repository, to ``artmouth/``, to the document's own directory or to ``firmware/``.
  Output paths (``runs/...``, ``cal/...``) and placeholders (``protocols/NAME.yaml``) are not repository files.
- A dotted name ``artmouth.x.y[.attr[.attr]]`` resolves statically: the longest prefix that is a module file,
  then each remaining part a name defined at the top level of that module (or in the body of that class).
- A command line ``artmouth <command> [<sub>]`` resolves through click's group introspection, in process: the
  command is one of the group's commands and, when it is itself a group, ``<sub>`` is one of its commands.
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
ISSUE_RE = re.compile(r"\bissues? #?\d+", re.IGNORECASE)
CODE_RE = re.compile(r"```.*?```|`[^`\n]+`", re.DOTALL)


def _doc_texts() -> list[tuple[str, Path, str]]:
    """(where, directory paths are relative to, text) for every scanned piece of text."""
    texts = []
    for doc in DOCS:
        texts.append((str(doc.relative_to(REPO)), doc.parent, doc.read_text()))
    texts.extend(_source_texts())
    return texts


def _source_texts() -> list[tuple[str, Path, str]]:
    """The docstrings and comments of every module of the package, each with its file:line."""
    texts = []
    for path in sorted(PACKAGE.rglob("*.py")):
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


def _code_spans(text: str) -> str:
    return "\n".join(m.group(0) for m in CODE_RE.finditer(text))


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


def dangling_references() -> list[str]:
    """Every named path, module and command that does not exist, as ``where: kind name``."""
    commands = _cli_commands()
    bad = []
    for where, base, text in _doc_texts():
        for m in PATH_RE.finditer(text):
            if not path_exists(m.group(1), base):
                bad.append(f"{where}: path {m.group(1)}")
        for m in MODULE_RE.finditer(text):
            name = m.group(0).rstrip(".")
            if name.split(".")[-1] in FILE_SUFFIXES or name in WHEEL_ONLY:
                continue
            if not module_exists(name):
                bad.append(f"{where}: module {m.group(0)}")
        for m in COMMAND_RE.finditer(_code_spans(text)):
            if not command_exists(m.group(1), m.group(2), commands):
                bad.append(f"{where}: command {m.group(0)}")
    return bad


def test_no_dangling_doc_references():
    bad = dangling_references()
    assert not bad, "named in the docs but missing:\n" + "\n".join(bad)


def test_no_comment_points_to_an_issue():
    """A comment or docstring states the decision, not "issue N" (the issue tracker is not shipped)."""
    bad = [f"{where}: {m.group(0)}" for where, _, text in _source_texts() for m in ISSUE_RE.finditer(text)]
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
