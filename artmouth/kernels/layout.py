"""Named slots of the float64 arrays the compiled loops share with Python.

A layout is declared once, in its kernel module, as an ordered list of
``(NAME, description)``: ``N_PARAMS = slot_count("P_", [...])``. The slot indices
``P_NAME = k`` that numba reads as compile-time constants are plain module-level
names written right below the declaration by this module's generator, between the
markers ``# <slots P_>`` and ``# </slots P_>``, so that linters and type checkers
can follow them. No index is written by hand: after editing a declaration, run

    python -m artmouth.kernels.layout          # rewrite the generated blocks
    python -m artmouth.kernels.layout --check  # exit 1 if any block is stale

(``tests/architecture/test_kernel_slots.py`` runs the check). The descriptions are
the layout's documentation.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Sequence
from pathlib import Path

#: the kernel modules that declare layouts
KERNEL_MODULES = ("law.py", "loop.py", "recorder_layout.py")
_HERE = Path(__file__).resolve().parent


def slot_count(prefix: str, slots: Sequence[tuple[str, str]]) -> int:
    """Check a declaration (no name twice) and return its number of slots."""
    names = [name for name, _doc in slots]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"slot {prefix}{twice[0]} declared twice")
    return len(slots)


def _begin(prefix: str) -> str:
    return f"# <slots {prefix}> generated from the declaration above by python -m artmouth.kernels.layout"


def _end(prefix: str) -> str:
    return f"# </slots {prefix}>"


def _declarations(tree: ast.Module) -> list[tuple[ast.Assign, str, list[str]]]:
    """Each ``N = slot_count("P_", [...])`` statement with its prefix and slot names."""
    found = []
    for node in tree.body:
        if (isinstance(node, ast.Assign) and isinstance(node.value, ast.Call)
                and isinstance(node.value.func, ast.Name) and node.value.func.id == "slot_count"):
            prefix = ast.literal_eval(node.value.args[0])
            names = [name for name, _doc in ast.literal_eval(node.value.args[1])]
            found.append((node, prefix, names))
    return found


def declared_slots(module: str) -> dict[str, list[tuple[str, str]]]:
    """The layouts a kernel module (e.g. ``"law.py"``) declares: prefix -> its (name, description) slots, in order.

    Read from the source, not imported, so that the firmware's generator (``artmouth.firmware.wire_gen``)
    needs no compiled kernel.
    """
    tree = ast.parse((_HERE / module).read_text())
    return {prefix: [(name, doc) for name, doc in ast.literal_eval(node.value.args[1])]
            for node, prefix, _names in _declarations(tree) if isinstance(node.value, ast.Call)}


def regenerate(source: str) -> str:
    """The module's source with every generated slot block rewritten from its declaration."""
    lines = source.splitlines()
    decls = _declarations(ast.parse(source))
    for node, prefix, names in reversed(decls):  # from the bottom, so earlier line numbers stay valid
        end = node.end_lineno or node.lineno  # 1-based last line of the declaration
        block = [_begin(prefix)] + [f"{prefix}{name} = {k}" for k, name in enumerate(names)] + [_end(prefix)]
        stop: int | None = end
        if end < len(lines) and lines[end].startswith(f"# <slots {prefix}>"):
            closing = _end(prefix)
            stop = next((i + 1 for i in range(end, len(lines)) if lines[i] == closing), None)
            if stop is None:
                raise ValueError(f"generated block {prefix} has no closing line {closing!r}")
        lines[end:stop] = block
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    """Rewrite (or with ``--check`` only compare) the generated blocks of the kernel modules."""
    args = list(sys.argv[1:] if argv is None else argv)
    check = "--check" in args
    stale = []
    for name in KERNEL_MODULES:
        path = _HERE / name
        old = path.read_text()
        new = regenerate(old)
        if new != old:
            stale.append(name)
            if not check:
                path.write_text(new)
    if stale:
        verb = "stale" if check else "rewritten"
        print(f"{verb}: {', '.join(stale)}")
    return 1 if (check and stale) else 0


if __name__ == "__main__":
    sys.exit(main())
