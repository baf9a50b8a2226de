"""YAML reading with YAML 1.2 numbers, hardened against hostile input, and one-line errors.

PyYAML follows YAML 1.1, where ``30e-6`` (no dot) is a *string*; lab files write
volumes and areas exactly like that. :func:`load_yaml` resolves such scalars as
floats and turns syntax errors into an :class:`~artmouth.errors.InputFileError`
naming the file and line.

Protocol and rig files are plain data, so the loader also refuses what plain data
never needs and what could hide a wrong value or stall the program:

- a key given twice in one mapping (YAML would silently keep the last one, so a
  later ``max_pressure_pa`` could raise a safety limit unnoticed);
- anchors, aliases and merge keys (``&a``, ``*a``, ``<<``): an alias bomb
  ("billion laughs") expands exponentially;
- nesting deeper than :data:`MAX_DEPTH` and files larger than :data:`MAX_BYTES`;
- YAML's non-JSON types: timestamps and dates are read as plain strings (so a
  ``duration_s: 2024-01-01`` is rejected as "not a number" by the schema), and
  ``!!binary``, ``!!set``, ``!!omap``, ``!!pairs``, ``!!timestamp`` are errors.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from artmouth.errors import InputFileError

MAX_BYTES = 1 << 20  #: largest YAML file or text accepted (bytes): 1 MiB
MAX_DEPTH = 32  #: deepest nesting of mappings and sequences accepted


class _Refused(yaml.YAMLError):
    """Raised inside the loader; becomes an :class:`InputFileError` with the line."""

    def __init__(self, problem: str, mark):
        self.problem, self.problem_mark = problem, mark
        super().__init__(problem)


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats (``1e-6`` is a number) and the refusals above."""

    def compose_document(self):
        self._depth = 0
        return super().compose_document()

    def compose_node(self, parent, index):
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            raise _Refused(f"alias *{event.anchor} is not allowed (no anchors or aliases)", event.start_mark)
        if getattr(event, "anchor", None) is not None:
            raise _Refused(f"anchor &{event.anchor} is not allowed (no anchors or aliases)", event.start_mark)
        if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
            self._depth += 1
            if self._depth > MAX_DEPTH:
                raise _Refused(f"nesting deeper than {MAX_DEPTH} levels", event.start_mark)
            try:
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1
        return super().compose_node(parent, index)

    def flatten_mapping(self, node):
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                raise _Refused("merge key << is not allowed", key_node.start_mark)
        super().flatten_mapping(node)

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            self.flatten_mapping(node)
            seen: dict = {}
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:
                    raise _Refused("a mapping key must be a plain value", key_node.start_mark) from None
                if first is not None:
                    raise _Refused(f"duplicate key {key!r} (first given at line {first})", key_node.start_mark)
                seen[key] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep=deep)


def _refuse_tag(loader, node):
    raise _Refused(f"YAML type {node.tag.replace('tag:yaml.org,2002:', '!!')} is not allowed "
                   "(only numbers, strings, booleans, null, lists and mappings)", node.start_mark)


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                  |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                  |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                  |[-+]?\.(?:inf|Inf|INF)
                  |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)
# Dates and timestamps stay strings (add_implicit_resolver above gave _Loader its own copy).
_Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:timestamp"]
    for first, resolvers in _Loader.yaml_implicit_resolvers.items()}
for _tag in ("timestamp", "binary", "set", "omap", "pairs"):
    _Loader.add_constructor(f"tag:yaml.org,2002:{_tag}", _refuse_tag)


def parse_yaml(text: str, source: str = "<string>") -> Any:
    """Parse YAML text; raise :class:`InputFileError` with the line of a syntax error or a refusal."""
    size = len(text.encode("utf-8", "surrogatepass"))
    if size > MAX_BYTES:
        raise InputFileError(f"{source}: YAML of {size} bytes is too large (at most {MAX_BYTES} bytes)")
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or "syntax error"
        raise InputFileError(f"{source}: invalid YAML{where}: {problem}") from None
    except RecursionError:  # pragma: no cover - MAX_DEPTH stops nesting long before
        raise InputFileError(f"{source}: invalid YAML: nesting too deep") from None


def load_yaml(path: str | Path) -> Any:
    """Read and parse a YAML file (at most :data:`MAX_BYTES`); one-line errors for bad files."""
    path = Path(path)
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_BYTES + 1)
        if len(raw) > MAX_BYTES:
            raise InputFileError(f"{path}: file too large for a YAML file (more than {MAX_BYTES} bytes)")
        text = raw.decode("utf-8")
    except FileNotFoundError:
        raise InputFileError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputFileError(f"{path}: cannot read ({getattr(exc, 'strerror', None) or exc})") from None
    return parse_yaml(text, str(path))
