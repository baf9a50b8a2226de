"""The campaign file: a parameter sweep over a base protocol, as validated data (pydantic).

A campaign is YAML with a ``version``, a base ``protocol`` (a path, relative to the
campaign file, or the name of a shipped protocol), ``axes`` (each a protocol field
by its path, e.g. ``instrument.geometry``, ``trajectory[1].up_s``, ``seed``,
``rig.overrides.valve.hysteresis_ma``, with a list of ``values`` or a ``range``; a
``zip`` entry varies several fields together), what to ``keep`` per point and the
``analyses`` to run. Points are the Cartesian product of the axes (a zip entry is one
axis whose members advance together). Unknown keys are errors except in ``metadata``.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal, cast

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, model_validator

CAMPAIGN_VERSION = 1
MAX_POINTS = 10_000  #: most points a campaign may expand to
Analysis = Literal["thresholds", "widths", "whistle_tones", "regulation"]
#: the analyses a point can run
ANALYSES: tuple[Analysis, ...] = ("thresholds", "widths", "whistle_tones", "regulation")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Range(_Strict):
    """Values from ``start`` to ``stop`` (both included): ``num`` of them (linear or log spaced), or every ``step``."""

    start: float
    stop: float
    num: Annotated[int, Field(ge=1, le=MAX_POINTS)] | None = None
    step: Annotated[float, Field(gt=0.0)] | None = None
    scale: Literal["linear", "log"] = "linear"

    @model_validator(mode="after")
    def _one_way(self):
        if (self.num is None) == (self.step is None):
            raise ValueError("give exactly one of num and step")
        if self.scale == "log":
            if self.num is None:
                raise ValueError("a log range needs num (not step)")
            if self.start <= 0 or self.stop <= 0:
                raise ValueError(f"a log range needs start and stop > 0, got {self.start:g} .. {self.stop:g}")
        if self.step is not None:
            ratio = abs(self.stop - self.start) / self.step  # inf for a tiny step: no integer from it
            n = math.floor(ratio + 1e-9) + 1 if ratio < MAX_POINTS else None
            if n is None or n > MAX_POINTS:
                many = f"{math.floor(ratio) + 1}" if math.isfinite(ratio) else "too many"
                raise ValueError(f"step {self.step:g} from {self.start:g} to {self.stop:g} makes {many} values, "
                                 f"at most {MAX_POINTS}")
        return self

    def values(self) -> list:
        """The values; integers when start, stop and step are all integers."""
        import numpy as np

        if self.step is not None:
            sign = 1.0 if self.stop >= self.start else -1.0
            n = math.floor(abs(self.stop - self.start) / self.step + 1e-9) + 1
            vals = [self.start + sign * k * self.step for k in range(n)]
            if all(float(x).is_integer() for x in (self.start, self.stop, self.step)):
                return [int(round(v)) for v in vals]
            return [float(round(v, 12)) for v in vals]
        if self.num == 1:
            return [float(self.start)]
        f = np.geomspace if self.scale == "log" else np.linspace
        num = cast(int, self.num)  # the validator: num when there is no step
        return [float(round(v, 12)) for v in f(self.start, self.stop, num)]


class Axis(_Strict):
    """One protocol field and the values it takes."""

    path: Annotated[str, Field(min_length=1)]  #: e.g. trajectory[1].up_s
    values: list[Any] | None = None
    range: Range | None = None

    @model_validator(mode="after")
    def _one_source(self):
        if (self.values is None) == (self.range is None):
            raise ValueError("give exactly one of values and range")
        if self.values is not None and not self.values:
            raise ValueError(f"axis {self.path}: empty list of values (an empty axis makes no point)")
        return self

    def resolved(self) -> list:
        # the validator: exactly one of values and range
        return list(self.values) if self.values is not None else cast(Range, self.range).values()


class Zip(_Strict):
    """Several fields varied together: the k-th point takes the k-th value of each."""

    zip: list[Axis] = Field(min_length=1)

    @model_validator(mode="after")
    def _same_length(self):
        lengths = {a.path: len(a.resolved()) for a in self.zip}
        if len(set(lengths.values())) > 1:
            raise ValueError("zipped axes need the same number of values, got " +
                             ", ".join(f"{p}: {n}" for p, n in lengths.items()))
        return self


def _axis_kind(v: Any) -> str:
    return "zip" if isinstance(v, dict) and "zip" in v else "axis"


AxisEntry = Annotated[Annotated[Axis, Tag("axis")] | Annotated[Zip, Tag("zip")], Discriminator(_axis_kind)]


class Extrapolation(_Strict):
    """Fit each threshold against the ramp rate of one trajectory segment and extrapolate it to rate 0.

    The model is ``theta(r) = theta_0 + a r^p``; ``exponent``: p fixed (1: linear in the
    rate), or ``free`` (fitted, needs >= 4 distinct rates). Points are grouped by the
    values of ``group_by`` (axis paths; the other axes, seeds for example, are pooled).
    """

    segment: Annotated[int, Field(ge=0)]  #: index of the ramp or up_down_ramp in the trajectory
    exponent: Annotated[float, Field(gt=0.0, le=3.0)] | Literal["free"] = 1.0
    group_by: list[str] = Field(default_factory=list)
    reference_duration_s: Annotated[float, Field(gt=0.0)] | None = None  #: report the bias of a ramp this long (s)


class Campaign(_Strict):
    """A whole campaign."""

    version: Literal[1]
    description: str = ""
    protocol: Annotated[str, Field(min_length=1)]  #: base protocol: path (relative to this file) or shipped name
    axes: list[AxisEntry] = Field(min_length=1)
    keep: Literal["analysis", "mcap"] = "analysis"  #: mcap: keep every point's MCAP; analysis: only its results
    analyses: list[Literal["thresholds", "widths", "whistle_tones", "regulation"]] = Field(
        default_factory=lambda: list(ANALYSES), min_length=1)
    extrapolate: Extrapolation | None = None
    metadata: dict[str, Any] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _unique(self):
        paths = [a.path for e in self.axes for a in (e.zip if isinstance(e, Zip) else [e])]
        dup = sorted({p for p in paths if paths.count(p) > 1})
        if dup:
            raise ValueError(f"axis path {dup[0]} is given twice")
        if len(set(self.analyses)) != len(self.analyses):
            raise ValueError("an analysis is listed twice")
        if self.extrapolate is not None:
            for g in self.extrapolate.group_by:
                if g not in paths:
                    raise ValueError(f"extrapolate.group_by: {g} is not an axis path (axes: {', '.join(paths)})")
        n = 1
        for e in self.axes:
            n *= len(e.zip[0].resolved() if isinstance(e, Zip) else e.resolved())
        if n > MAX_POINTS:
            raise ValueError(f"the axes make {n} points, at most {MAX_POINTS}")
        return self

    def axis_paths(self) -> list[str]:
        return [a.path for e in self.axes for a in (e.zip if isinstance(e, Zip) else [e])]

    def axis_entries(self) -> list[list[str]]:
        """The paths of each axis entry (one for a plain axis, the members of a zip)."""
        return [[a.path for a in (e.zip if isinstance(e, Zip) else [e])] for e in self.axes]
