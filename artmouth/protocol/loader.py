"""Finding, reading and validating protocol files; one-line errors with field paths."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from pydantic import ValidationError

from artmouth.errors import InputFileError
from artmouth.paths import protocols_dir
from artmouth.protocol.schema import Protocol
from artmouth.yamlio import load_yaml, parse_yaml


@dataclass(frozen=True)
class LoadedProtocol:
    """A validated protocol with where it came from."""

    name: str  #: file stem, used in output names
    path: Path
    text: str  #: the file as written (attached to the run's log)
    protocol: Protocol


def resolve_protocol_path(name_or_path: str | Path) -> Path:
    """An existing path wins; otherwise a bare name is looked up among the shipped protocols."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    shipped = protocols_dir()
    for candidate in (shipped / p.name, shipped / f"{p.name}.yaml"):
        if p.parent == Path(".") and candidate.is_file():
            return candidate
    known = ", ".join(sorted(f.name for f in shipped.glob("*.yaml"))) or "none"
    raise InputFileError(f"{name_or_path}: protocol file not found (shipped protocols: {known})")


def _location(loc: tuple[int | str, ...]) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part in ("hold", "ramp", "up_down_ramp", "steps", "staircase", "wait_until_settled") and out.endswith("]"):
            continue  # pydantic's discriminator tag in the location
        else:
            out += f".{part}" if out else str(part)
    return out or "<top level>"


MAX_SHOWN = 80  #: longest value repr in an error line (characters)


def _shown(value: object) -> str:
    """A value for an error line: its repr, cut to :data:`MAX_SHOWN` characters."""
    text = repr(value)
    return text if len(text) <= MAX_SHOWN else text[: MAX_SHOWN - 3] + "..."


def format_validation_error(source: str, exc: ValidationError) -> str:
    """First error of a pydantic validation as one line: file: field.path = value: reason.

    A whole section or segment that fails a check across its fields is shown without
    its value (``file: trajectory[0]: reason``); the reason of a custom check is shown
    without pydantic's "Value error, " prefix.
    """
    err = exc.errors(include_url=False)[0]
    where = _location(err["loc"])
    reason = err["msg"].removeprefix("Value error, ").replace("\n", " ")
    if err["type"] == "extra_forbidden":
        return f"{source}: {where}: unknown key"
    if err["type"] == "missing":
        return f"{source}: {where}: required field missing"
    value = err.get("input")
    if isinstance(value, (dict, list)):
        return f"{source}: {where}: {reason}"
    return f"{source}: {where} = {_shown(value)}: {reason}"


def parse_protocol(data: object, source: str) -> Protocol:
    if not isinstance(data, dict):
        raise InputFileError(f"{source}: a protocol must be a YAML mapping, got {type(data).__name__}")
    try:
        return Protocol.model_validate(data)
    except ValidationError as exc:
        raise InputFileError(format_validation_error(source, exc)) from None


def load_protocol(name_or_path: str | Path) -> LoadedProtocol:
    """Find, read and validate a protocol file."""
    path = resolve_protocol_path(name_or_path)
    data = load_yaml(path)
    text = path.read_text()
    return LoadedProtocol(path.stem, path, text, parse_protocol(data, str(path)))


def load_protocol_text(text: str, name: str = "protocol") -> LoadedProtocol:
    """Validate a protocol given as YAML text (tests, notebooks)."""
    return LoadedProtocol(name, Path(f"<{name}>"), text, parse_protocol(parse_yaml(text, name), name))


def shipped_protocols() -> list[tuple[str, str]]:
    """(file name, description) of every shipped protocol."""
    out = []
    for f in sorted(protocols_dir().glob("*.yaml")):
        try:
            desc = load_protocol(f).protocol.description
        except InputFileError as exc:
            desc = f"(invalid: {exc})"
        out.append((f.name, desc.strip().splitlines()[0] if desc.strip() else ""))
    return out
