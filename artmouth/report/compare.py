"""Comparison data of several runs: thresholds, hysteresis widths, their differences.

Thresholds come from the analysis' transitions (:mod:`artmouth.acoustics.transitions`):
the up (down) threshold of a regime pair is the mean theta of its up-going
(down-going) transitions over all sweeps, as in
:func:`artmouth.acoustics.transitions.hysteresis`. ``theta_uncertainty`` is its
statistical uncertainty (:func:`artmouth.acoustics.uncertainty.statistical`: the
transitions' own uncertainties, root mean square over sweeps / sqrt(n), with the
sweep-to-sweep scatter); ``budget`` is the full uncertainty budget of the analysis
(statistical, W, air density, pressure sensor calibration, ramp-rate bias;
:mod:`artmouth.acoustics.uncertainty`) and ``combined_uncertainty`` its combination.
Differences between runs use the statistical uncertainties: the runs of one rig share
its air, sensor and (for one head) W, whose terms then cancel in a difference; widths and
pressures propagate them in quadrature, u(Pm) = Pm u(theta) / (s theta) with s = d ln theta / d ln Pm
the instrument's control variable's sensitivity (:mod:`artmouth.acoustics.control_variable`; theta: 1/2).

The first run is the reference: differences are ``run - reference``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from artmouth.acoustics.control_variable import ControlVariable, JetVelocityRatio, pressure_uncertainty
from artmouth.acoustics.uncertainty import group_transitions, statistical
from artmouth.errors import ArtmouthError

from .loaded_run import RunAnalysis


@dataclass(frozen=True)
class Threshold:
    """One threshold of a regime pair: theta and Pm (Pa) with uncertainties."""

    direction: str  #: "up" (lower -> higher regime) or "down"
    theta: float
    theta_uncertainty: float
    pressure_pa: float
    pressure_uncertainty_pa: float
    n: int  #: number of sweeps it was seen on
    theta_all: list[float] = field(default_factory=list)
    budget: dict | None = None  #: the analysis' uncertainty budget of this threshold (Budget.to_dict())

    @property
    def combined_uncertainty(self) -> float | None:
        """Combined standard uncertainty of the full budget (k = 1)."""
        return None if self.budget is None else self.budget["combined_uncertainty"]

    def to_dict(self) -> dict:
        return {**self.__dict__, "combined_uncertainty": self.combined_uncertainty}


@dataclass(frozen=True)
class PairSummary:
    """The hysteresis of one regime pair (lower, higher; 0 = silent) in one run."""

    lower: int
    higher: int
    up: Threshold | None
    down: Threshold | None

    @property
    def key(self) -> str:
        return f"{self.lower}<->{self.higher}"

    @property
    def is_regime_change(self) -> bool:
        """Between two sounding regimes (not an oscillation onset/offset)."""
        return self.lower > 0

    @property
    def width(self) -> float | None:
        if self.up is None or self.down is None:
            return None
        return self.up.theta - self.down.theta

    @property
    def width_uncertainty(self) -> float | None:
        if self.up is None or self.down is None:
            return None
        return float(math.hypot(self.up.theta_uncertainty, self.down.theta_uncertainty))

    width_budget: dict | None = None  #: the analysis' budget of the width

    def to_dict(self) -> dict:
        return {"pair": self.key, "lower": self.lower, "higher": self.higher,
                "regime_change": self.is_regime_change,
                "up": None if self.up is None else self.up.to_dict(),
                "down": None if self.down is None else self.down.to_dict(),
                "width": self.width, "width_uncertainty": self.width_uncertainty,
                "width_budget": self.width_budget,
                "width_combined_uncertainty": None if self.width_budget is None
                else self.width_budget["combined_uncertainty"]}


@dataclass(frozen=True)
class Difference:
    """``value(run) - value(reference)`` with its uncertainty and significance (sigma)."""

    run: str
    reference: str
    pair: str
    quantity: str  #: "theta_up", "theta_down", "width", "pressure_up_pa", "pressure_down_pa"
    run_value: float
    reference_value: float
    difference: float
    uncertainty: float

    @property
    def sigma(self) -> float:
        return abs(self.difference) / self.uncertainty if self.uncertainty > 0 else math.inf

    def to_dict(self) -> dict:
        return {**self.__dict__, "sigma": self.sigma}


def _threshold(direction: str, thetas: list[float], uncs: list[float],
               pressures: list[float], cv: ControlVariable, budget: dict | None = None) -> Threshold:
    n = len(thetas)
    th = float(np.mean(thetas))
    u = statistical(thetas, uncs)
    p = float(np.mean(pressures))
    return Threshold(direction, th, u, p, pressure_uncertainty(cv, th, u, p), n,
                     [float(t) for t in thetas], budget)


def used_transitions(result, spans=()) -> list:
    """The transitions of an :class:`AnalysisResult` that a threshold may use: those outside
    ``spans`` (``(name, t_start_s, t_stop_s)``: the start ramp, the fail-safe tail; attacks and
    releases bound no transition already, :mod:`artmouth.acoustics.attacks`)."""
    return [tr for tr in result.transitions if not any(a <= tr.time_s <= b for _, a, b in spans)]


def pair_summaries(result, spans=(), control_variable: ControlVariable | None = None) -> list[PairSummary]:
    """Per regime pair, the up and down thresholds of an :class:`AnalysisResult` (with their
    uncertainty budgets) from :func:`used_transitions`, regime changes (both regimes sounding) first;
    pressures' uncertainties through ``control_variable`` (default: the analysis' theta)."""
    rec = result.recording
    cv: ControlVariable = control_variable or JetVelocityRatio(rec.f1_hz, rec.W_m or math.nan, rec.rho_kg_m3)
    budgets = {(b.pair, b.quantity): b.to_dict() for b in getattr(result, "budgets", [])}
    out = []
    for (lo, hi), g in group_transitions(used_transitions(result, spans)).items():
        key = f"{lo}<->{hi}"
        ths = {}
        for d in ("up", "down"):
            trs = g[d]
            ths[d] = _threshold(d, [t.theta for t in trs], [t.theta_uncertainty for t in trs],
                                [t.pressure_pa for t in trs], cv, budgets.get((key, f"theta_{d}"))) if trs else None
        out.append(PairSummary(lo, hi, ths["up"], ths["down"], budgets.get((key, "width"))))
    out.sort(key=lambda s: (not s.is_regime_change, s.lower, s.higher))
    return out


BUDGET_TERMS = ("statistical", "W", "air density", "pressure sensor calibration", "ramp-rate bias")
BUDGET_HEAD = ["run", "regimes", "quantity", "value", "statistical", "W", "air density", "sensor calibration",
               "ramp-rate bias", "combined (k = 1)"]


def budget_rows(cmp: Comparison) -> list[list[str]]:
    """Rows (text) of each run's regime-change uncertainty budgets: θ up, θ down, width, per term."""
    rows = []
    for s in cmp.runs:
        p = s.regime_change
        if p is None:
            continue
        for name, b in (("θ up", p.up.budget if p.up else None), ("θ down", p.down.budget if p.down else None),
                        ("width", p.width_budget)):
            if b is None:
                continue
            terms = {t["name"]: t for t in b["terms"]}
            cells = []
            for key in BUDGET_TERMS:
                t = terms.get(key)
                cells.append("not estimated" if t is None or t["u"] is None else f"{t['u']:.3f}")
            rows.append([s.label, p.key, name, f"{b['value']:.3f}", *cells, f"{b['combined_uncertainty']:.3f}"
                         + (" (excl. " + b["combined_excludes"] + ")" if b["combined_excludes"] else "")])
    return rows


def budget_notes(cmp: Comparison) -> list[str]:
    """The notes of the reference run's regime-change budget terms (where each number comes from)."""
    p = cmp.reference.regime_change
    b = None if p is None or p.up is None else p.up.budget
    if b is None:
        return []
    return [f"{t['name']}: {t['note']}" for t in b["terms"]]


def regime_change(pairs: list[PairSummary]) -> PairSummary | None:
    """The first-to-second regime pair if present, else the first regime change with
    both thresholds, else None."""
    for p in pairs:
        if (p.lower, p.higher) == (1, 2):
            return p
    full = [p for p in pairs if p.is_regime_change and p.width is not None]
    return full[0] if full else None


def _differences(run: str, ref: str, a: PairSummary, b: PairSummary) -> list[Difference]:
    """a: run, b: reference (same pair)."""
    out = []
    for d in ("up", "down"):
        ta, tb = getattr(a, d), getattr(b, d)
        if ta is None or tb is None:
            continue
        out.append(Difference(run, ref, a.key, f"theta_{d}", ta.theta, tb.theta, ta.theta - tb.theta,
                              float(math.hypot(ta.theta_uncertainty, tb.theta_uncertainty))))
        out.append(Difference(run, ref, a.key, f"pressure_{d}_pa", ta.pressure_pa, tb.pressure_pa,
                              ta.pressure_pa - tb.pressure_pa,
                              float(math.hypot(ta.pressure_uncertainty_pa, tb.pressure_uncertainty_pa))))
    if a.width is not None and b.width is not None:
        out.append(Difference(run, ref, a.key, "width", a.width, b.width, a.width - b.width,
                              # both uncertainties are floats when both widths are
                              float(math.hypot(cast(float, a.width_uncertainty), cast(float, b.width_uncertainty)))))
    return out


def statistics_windows(run: RunAnalysis) -> str:
    """The windows one run's report statistics use, in words (s, recording time)."""
    a, b = run.regulation.window_s
    spans = ", ".join(f"{name} {lo:.2f}-{hi:.2f} s" for name, lo, hi in run.spans)
    return (f"{run.label}: tracking error over {a:.2f}-{b:.2f} s; thresholds from the regime changes outside "
            + (spans if spans else "no left-out stretch (the run logs no segment events)")
            + " and outside attacks and releases")


@dataclass(frozen=True)
class RunSummary:
    """What the report shows of one run."""

    run: RunAnalysis
    pairs: list[PairSummary]

    @property
    def label(self) -> str:
        return self.run.label

    @property
    def regime_change(self) -> PairSummary | None:
        return regime_change(self.pairs)

    def to_dict(self) -> dict:
        r = self.run.result
        d = r.to_dict()
        return {
            "metadata": self.run.describe(),
            "pairs": [p.to_dict() for p in self.pairs],
            "regime_change": None if self.regime_change is None else self.regime_change.key,
            "whistle_tones": d["whistle_tones"],
            "nonperiodic_fraction": r.nonperiodic_fraction,
            "nonperiodic": d["nonperiodic"],
            "theta_range": d["theta_range"],
            "regulation": self.run.regulation.to_dict(),
            "left_out": [{"name": n, "t_start_s": a, "t_stop_s": b} for n, a, b in self.run.spans],
            "windows": statistics_windows(self.run),
        }


@dataclass(frozen=True)
class Comparison:
    """Several runs side by side; the first is the reference."""

    runs: list[RunSummary]
    differences: list[Difference]
    mixed: dict[str, list[str | None]]  #: instrument keys that differ between runs
    warnings: list[str]

    @property
    def reference(self) -> RunSummary:
        return self.runs[0]

    def regime_change_differences(self) -> list[Difference]:
        """Differences on each run's regime-change pair."""
        keys = {s.label: (s.regime_change.key if s.regime_change else None) for s in self.runs}
        return [d for d in self.differences if keys.get(d.run) == d.pair]

    def to_dict(self) -> dict:
        return {"reference": self.reference.label, "runs": [r.to_dict() for r in self.runs],
                "differences": [d.to_dict() for d in self.differences], "mixed": self.mixed,
                "warnings": self.warnings}


def check_compatible(runs: list[RunAnalysis], allow_mixed: bool = False) -> dict[str, list]:
    """Refuse runs of different fingerings unless ``allow_mixed``; returns what differs."""
    mixed = {}
    for key in ("fingering", "model"):
        values = [r.instrument.get(key) for r in runs]
        if len(set(map(str, values))) > 1:
            mixed[key] = values
    if "fingering" in mixed and not allow_mixed:
        ref = runs[0]
        other = next(r for r in runs if str(r.fingering) != str(ref.fingering))
        raise ArtmouthError(f"{other.path}: fingering {other.fingering} differs from {ref.path} "
                            f"({ref.fingering}); thresholds of different fingerings are not comparable "
                            "(use --allow-mixed to compare them anyway)")
    return mixed


def compare(runs: list[RunAnalysis], allow_mixed: bool = False) -> Comparison:
    """Comparison of ``runs`` (the first is the reference)."""
    if len(runs) < 1:
        raise ArtmouthError("nothing to compare: give at least one run")
    mixed = check_compatible(runs, allow_mixed)
    summaries = [RunSummary(r, pair_summaries(r.result, r.spans, r.control_variable)) for r in runs]
    ref = summaries[0]
    ref_pairs = {p.key: p for p in ref.pairs}
    diffs: list[Difference] = []
    warnings: list[str] = []
    for s in summaries:
        if not s.pairs or s.regime_change is None:
            warnings.append(f"{s.label}: no regime change with both an up and a down threshold found")
        left = [f"{name} {a:.2f}-{b:.2f} s" for name, a, b in s.run.spans]
        out = [tr for tr in s.run.result.transitions if tr not in used_transitions(s.run.result, s.run.spans)]
        if out:
            warnings.append(f"{s.label}: {len(out)} of {len(s.run.result.transitions)} regime changes lie in "
                            f"{', '.join(left)} and are left out of the thresholds")
        if s.run.status != "complete":
            warnings.append(f"{s.label}: run status is {s.run.status}")
    for s in summaries[1:]:
        for p in s.pairs:
            if p.key in ref_pairs:
                diffs.extend(_differences(s.label, ref.label, p, ref_pairs[p.key]))
        # judge the width difference against the theta scatter the regulation causes
        a, b = s.regime_change, ref.regime_change
        if a is not None and b is not None and a.key == b.key and a.width is not None and b.width is not None:
            js, jr = s.run.regulation.max_theta_jitter, ref.run.regulation.max_theta_jitter
            jitter = math.hypot(js, jr)
            # rounded as the tables show them (widths 3 digits, theta scatter 4)
            dw = abs(round(a.width, 3) - round(b.width, 3))
            if jitter >= dw / 3:
                warnings.append(f"{s.label} vs {ref.label}: the theta scatter from the regulation (max at "
                                f"transitions {js:.4f} and {jr:.4f}, combined {jitter:.4f}) is not small against "
                                f"the {a.key} width difference ({a.width:.3f} - {b.width:.3f} = {dw:.3f}; at "
                                "least 3 times the scatter needed): the difference may be a regulation effect")
    return Comparison(summaries, diffs, mixed, warnings)
