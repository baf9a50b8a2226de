"""From a campaign file to its points: every point a validated, planned protocol with a content hash.

Loading checks everything before any point runs: the campaign schema, the base
protocol, every axis path (:mod:`.fieldpath`), and every point's protocol (schema
and plan: a value the field or the planner rejects is named with its point).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from pydantic import ValidationError

from artmouth.errors import ArtmouthError, InputFileError
from artmouth.protocol.loader import format_validation_error, load_protocol, resolve_protocol_path
from artmouth.protocol.plan import make_plan
from artmouth.protocol.schema import Protocol, Ramp, UpDownRamp
from artmouth.yamlio import load_yaml

from .fieldpath import check_path, set_path
from .schema import Campaign, Zip

POINT_FORMAT = 1  #: version of a point's hashed content and result file
#: Version of the simulation's numbers: bump it when a change of the model (plant, instrument, engine,
#: analyses) changes a point's results for the same protocol and input files; every point then reruns.
MODEL_VERSION = 1


@dataclass(frozen=True)
class Point:
    """One protocol run of a campaign."""

    index: int
    values: dict  #: axis path -> value
    protocol: dict  #: the resolved protocol (JSON-ready, defaults included)
    hash: str  #: content hash of the resolved protocol and what is kept and analysed (16 hex digits)
    duration_s: float  #: longest simulated duration (s)
    rates_pa_s: dict  #: {"up": r, "down": r} of the extrapolation segment (Pa/s), when the campaign has one
    span_pa: float | None = None  #: pressure span of that segment (Pa)
    #: the files the point reads, by the field naming them: {"instrument.geometry": {"path", "sha256"}, ...}
    inputs: dict = field(default_factory=dict)
    interlocks: bool = True  #: the rig's run-time interlocks are on (safety.interlocks)

    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.values.items())


@dataclass(frozen=True)
class LoadedCampaign:
    """A validated campaign with where it came from and its points."""

    name: str  #: file stem
    path: Path
    text: str
    campaign: Campaign
    base_name: str  #: the base protocol's name (its file stem)
    points: list[Point]
    warnings: list[str] = field(default_factory=list)  #: what planning noticed (duplicates, interlocks off)


def resolve_campaign_path(name_or_path: str | Path) -> Path:
    """An existing path wins; otherwise a bare name is looked up among the shipped campaigns."""
    from artmouth.paths import campaigns_dir

    p = Path(name_or_path)
    if p.is_file():
        return p
    shipped = campaigns_dir()
    for candidate in (shipped / p.name, shipped / f"{p.name}.yaml"):
        if p.parent == Path(".") and candidate.is_file():
            return candidate
    known = ", ".join(sorted(f.name for f in shipped.glob("*.yaml"))) or "none"
    raise InputFileError(f"{name_or_path}: campaign file not found (shipped campaigns: {known})")


def versions() -> dict:
    """What computed a point besides its inputs: the artmouth version and :data:`MODEL_VERSION`."""
    import artmouth

    return {"artmouth": artmouth.__version__, "model": MODEL_VERSION}


def file_sha256(path: Path, role: str) -> str:
    """sha256 of a file's bytes (hex); an unreadable file is one error naming the field that names it."""
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError as exc:
        raise InputFileError(f"{path}: cannot read the {role} file ({exc.strerror or exc})") from None


def input_files(protocol: Protocol) -> dict[str, Path]:
    """The files a run of ``protocol`` reads, by the field that names them (the instrument's fingering and
    geometry, the jet table of a stability jet, a rig preset, a controller calibration)."""
    from artmouth.instruments.datafiles import find
    from artmouth.paths import data_dir

    files: dict[str, Path] = {}
    inst = protocol.instrument
    if inst.model == "recorder":
        files["instrument.fingering"] = find("fingerings", inst.fingering, "instrument.fingering")
        files["instrument.geometry"] = find("geometries", inst.geometry, "instrument.geometry")
        if "stability" in _jet_model(files["instrument.geometry"]):
            from artmouth.instruments.jet_stability import TABLE

            files["jet table"] = data_dir() / TABLE
    if protocol.rig.preset != "default":
        files["rig.preset"] = data_dir() / "rigs" / f"{protocol.rig.preset}.yaml"
    if protocol.controller.calibration is not None:
        files["controller.calibration"] = Path(protocol.controller.calibration)
    return files


def _jet_model(geometry: Path) -> str:
    data = load_yaml(geometry)
    jet = data.get("jet") if isinstance(data, dict) else None
    return str(jet.get("model", "filters")) if isinstance(jet, dict) else "filters"


def content_hash(protocol: dict, campaign: Campaign, inputs: dict | None = None) -> str:
    """sha256 (first 16 hex digits) of the resolved protocol, the content of every file it reads (``inputs``:
    field -> {"sha256"}; the fields naming them hashed by content, not by name), the artmouth and model
    versions, what is kept and which analyses run."""
    inputs = inputs or {}
    hashed = protocol
    for role, info in inputs.items():  # a field naming a file stands for the file's content
        parts = role.split(".")
        if len(parts) == 2 and isinstance(hashed.get(parts[0]), dict):
            hashed = {**hashed, parts[0]: {**hashed[parts[0]], parts[1]: f"sha256:{info['sha256']}"}}
    text = json.dumps({"format": POINT_FORMAT, "versions": versions(), "protocol": hashed,
                       "inputs": {r: i["sha256"] for r, i in sorted(inputs.items())}, "keep": campaign.keep,
                       "analyses": sorted(campaign.analyses)}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _columns(campaign: Campaign) -> list[list[tuple[str, list]]]:
    """Per axis entry, its (path, values) members (one for a plain axis, several for a zip)."""
    return [[(a.path, a.resolved()) for a in (e.zip if isinstance(e, Zip) else [e])] for e in campaign.axes]


def segment_rates(protocol: Protocol, segment: int, where: str) -> tuple[dict, float]:
    """Up and down ramp rates (Pa/s) of trajectory segment ``segment`` (a ramp or an up_down_ramp), and its
    pressure span (Pa)."""
    if segment >= len(protocol.trajectory):
        raise InputFileError(f"{where}: extrapolate.segment = {segment}: the trajectory has "
                             f"{len(protocol.trajectory)} segment(s)")
    seg = protocol.trajectory[segment]
    if isinstance(seg, UpDownRamp):
        span = seg.high_pa - seg.low_pa
        return {"up": span / seg.up_s, "down": span / seg.down_s}, span
    if isinstance(seg, Ramp) and seg.from_pa is not None:
        span = abs(seg.to_pa - seg.from_pa)
        return {"up" if seg.to_pa > seg.from_pa else "down": span / seg.duration_s}, span
    raise InputFileError(f"{where}: extrapolate.segment = {segment} is a {seg.type} segment; it must be an "
                         "up_down_ramp or a ramp with from_pa")


def expand(loaded_path: Path, campaign: Campaign, base: Protocol, base_data: dict) -> list[Point]:
    """Every point of the campaign, validated and planned (errors name the point and the value)."""
    source = str(loaded_path)
    columns = _columns(campaign)
    parsed = {}
    for entry in columns:
        for path, _values in entry:
            try:
                parsed[path] = check_path(base, path)
            except ArtmouthError as exc:
                raise InputFileError(f"{source}: {exc}") from None
    points = []
    digests: dict[tuple, dict] = {}  #: the fields naming files -> their inputs
    for index, combo in enumerate(
        itertools.product(*[list(zip(*[v for _, v in entry], strict=False)) for entry in columns])
    ):
        values = {}
        data = base_data
        for entry, picked in zip(columns, combo, strict=False):
            for (path, _), value in zip(entry, picked, strict=False):
                values[path] = value
                data = set_path(data, parsed[path], value)
        where = f"{source}: point {index} ({', '.join(f'{k}={v!r}' for k, v in values.items())})"
        try:
            protocol = Protocol.model_validate(data)
        except ValidationError as exc:
            raise InputFileError(format_validation_error(where, exc)) from None
        try:
            plan = make_plan(protocol)
        except ArtmouthError as exc:
            raise InputFileError(f"{where}: {exc}") from None
        rates, span = (segment_rates(protocol, campaign.extrapolate.segment, source)
                       if campaign.extrapolate is not None else ({}, None))
        dumped = protocol.model_dump(mode="json")
        names = (protocol.instrument.model, protocol.instrument.fingering, protocol.instrument.geometry,
                 protocol.rig.preset, protocol.controller.calibration)
        if names not in digests:  # each set of files found and read once
            digests[names] = {role: {"path": str(file), "sha256": file_sha256(file, role)}
                              for role, file in input_files(protocol).items()}
        inputs = digests[names]
        points.append(Point(index, values, dumped, content_hash(dumped, campaign, inputs), plan.duration_s, rates,
                            span, inputs, bool(plan.rig.safety.interlocks)))
    return points


def merge_duplicates(points: list[Point]) -> tuple[list[Point], list[str]]:
    """The points with distinct hashes (the first of each, renumbered in order), and one warning line
    naming the duplicates when there are any."""
    import dataclasses

    first: dict[str, Point] = {}
    repeats: list[tuple[Point, Point]] = []
    for p in points:
        if p.hash in first:
            repeats.append((p, first[p.hash]))
        else:
            first[p.hash] = p
    if not repeats:
        return points, []
    unique = [dataclasses.replace(p, index=k) for k, p in enumerate(first.values())]
    shown = "; ".join(f"({a.label()}) = ({b.label()})" for a, b in repeats[:3]) + ("; ..." if len(repeats) > 3 else "")
    return unique, [f"{len(repeats)} duplicate point(s) merged, each run once: {shown}"]


def interlock_warning(points: list[Point]) -> list[str]:
    """One warning line when the interlocks are off in any point (the table's ``interlocks`` column)."""
    off = [p.index for p in points if not p.interlocks]
    if not off:
        return []
    shown = ", ".join(map(str, off[:10])) + (", ..." if len(off) > 10 else "")
    return [f"safety.interlocks is false in {len(off)} of {len(points)} point(s) (point {shown}): the rig's "
            "run-time interlocks are off there (the table's interlocks column records it)"]


def load_campaign(name_or_path: str | Path) -> LoadedCampaign:
    """Find, read and validate a campaign file and every one of its points."""
    path = resolve_campaign_path(name_or_path)
    data = load_yaml(path)
    if not isinstance(data, dict):
        raise InputFileError(f"{path}: a campaign must be a YAML mapping, got {type(data).__name__}")
    try:
        campaign = Campaign.model_validate(data)
    except ValidationError as exc:  # pydantic puts the axis kind's tag in the location: axes[0].axis.path
        raise InputFileError(re.sub(r"\]\.(axis|zip)(?=[.\[:= ])", "]", format_validation_error(str(path), exc))) \
            from None
    relative = path.parent / campaign.protocol
    base_path = relative if relative.is_file() else resolve_protocol_path(campaign.protocol)
    base = load_protocol(base_path)
    base_data = load_yaml(base_path)
    points, warnings = merge_duplicates(expand(path, campaign, base.protocol, base_data))
    return LoadedCampaign(path.stem, path, path.read_text(), campaign, base.name, points,
                          warnings + interlock_warning(points))


def protocol_text(point: Point) -> str:
    """The resolved protocol of a point as YAML (attached to its MCAP)."""
    return yaml.safe_dump(point.protocol, sort_keys=False)


def shipped_campaigns() -> list[tuple[str, str]]:
    """(file name, first line of the description) of every shipped campaign."""
    from artmouth.paths import campaigns_dir

    out = []
    for f in sorted(campaigns_dir().glob("*.yaml")):
        try:
            data = load_yaml(f)
            desc = str(data.get("description", "")) if isinstance(data, dict) else ""
        except InputFileError as exc:
            desc = f"(invalid: {exc})"
        out.append((f.name, desc.strip().splitlines()[0] if desc.strip() else ""))
    return out
