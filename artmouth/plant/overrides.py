"""Overrides of the rig's parameters: a section (a parameter dataclass) with a mapping of new values applied.

Each value is checked against its field's type (bool, int, float, str) before it replaces the old one; the
ranges are then checked by :meth:`artmouth.plant.parameters.RigParameters.validate`. Errors are
:class:`~artmouth.errors.ParameterError` naming the field (``rig.<section>.<name>``) and the value.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from artmouth.errors import ParameterError
from artmouth.plant.sections import RegulatorParameters

#: Sub-sections inside a section, by field name: a mapping overrides their fields, null removes them.
_SUBSECTIONS: dict[str, type[Any]] = {"regulator": RegulatorParameters}


def replace_section(current: Any, values: Any, where: str) -> Any:
    """``current`` (a parameter dataclass) with the overrides ``values`` (a mapping) applied, checked by type."""
    if not isinstance(values, dict):
        raise ParameterError(where, values, "a mapping of parameter names to values")
    names = {f.name: f for f in dataclasses.fields(current)}
    updates = {}
    for key, value in values.items():
        if key not in names:
            raise ParameterError(f"{where}.{key}", value, "one of " + ", ".join(names))
        if key in _SUBSECTIONS:
            sub = getattr(current, key)
            updates[key] = None if value is None else replace_section(_SUBSECTIONS[key]() if sub is None else sub,
                                                                value, f"{where}.{key}")
        else:
            updates[key] = _coerce(f"{where}.{key}", value, names[key].type)
    return dataclasses.replace(current, **updates)


def _coerce(name: str, value: Any, type_name: Any) -> Any:
    t = type_name if isinstance(type_name, str) else getattr(type_name, "__name__", str(type_name))
    if t == "bool":
        if isinstance(value, bool):
            return value
        raise ParameterError(name, value, "true or false")
    if t == "int":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                (isinstance(value, float) and not value.is_integer()):  # also NaN and inf
            raise ParameterError(name, value, "an integer")
        return int(value)
    if t == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(name, value, "a number")
        try:
            return float(value)
        except OverflowError:  # an integer beyond 1.8e308
            raise ParameterError(name, value, "a finite number") from None
    if t == "str":
        if not isinstance(value, str):
            raise ParameterError(name, value, "a string")
        return value
    return value


__all__ = ["replace_section"]
