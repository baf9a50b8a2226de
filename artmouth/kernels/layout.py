"""Named slots of the float64 arrays the compiled loops share with Python.

A layout is declared once, as an ordered list of ``(NAME, description)``;
:func:`declare` numbers the slots and binds ``PREFIX_NAME = index`` in the
declaring module, where numba reads them as compile-time constants. No index is
written by hand, and the descriptions are the layout's documentation.
"""

from __future__ import annotations

from collections.abc import Sequence


def declare(namespace: dict, prefix: str, slots: Sequence[tuple[str, str]], start: int = 0) -> int:
    """Bind ``prefix + name`` to consecutive indices from ``start`` in ``namespace``; return the next free index."""
    seen = set()
    for k, (name, _doc) in enumerate(slots):
        if name in seen:
            raise ValueError(f"slot {prefix}{name} declared twice")
        seen.add(name)
        namespace[prefix + name] = start + k
    namespace.setdefault("__layouts__", {})[prefix] = tuple(slots)
    return start + len(slots)
