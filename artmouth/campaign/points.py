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
from dataclasses import dataclass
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


def content_hash(protocol: dict, campaign: Campaign) -> str:
    """sha256 (first 16 hex digits) of the resolved protocol, what is kept and which analyses run."""
    text = json.dumps({"format": POINT_FORMAT, "protocol": protocol, "keep": campaign.keep,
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
        points.append(Point(index, values, dumped, content_hash(dumped, campaign), plan.duration_s, rates, span))
    return points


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
    return LoadedCampaign(path.stem, path, path.read_text(), campaign, base.name,
                          expand(path, campaign, base.protocol, base_data))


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
