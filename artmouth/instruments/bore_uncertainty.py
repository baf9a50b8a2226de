"""The bore's stated uncertainty propagated to the straight head's thresholds, besides the seeds' scatter.

The resonators of ``G4_bore`` come from a bore whose dimensions are estimates, "uncertain by ~0.5 mm in
diameter and ~3 mm in position" (data/bores/alto_recorder.yaml). ``tools/bore_uncertainty_samples.py`` draws
bores within that uncertainty (independent normal errors, the axial scale re-tuned to F4 per sample, as the
shipped one was), computes each one's G4 modal admittance with openwind exactly as the shipped file was, and
stores the modes per sample in ``data/bores/alto_recorder_G4_samples.yaml``: every bore-derived modal quantity
(f1, f2/f1, the Q and A of each mode) moves together, as the bore makes them.

Here each sample's modes replace those of ``G4_bore`` (:func:`sample_fingerings`) and the continuation
(:mod:`artmouth.instruments.branches`, the model the time domain runs, with Hill's stability) gives the head's
branch ends (:func:`branch_ends`): where regime 1's stable stretch ends going up (the nominal bore: its fold)
and where regime 2's ends going down (the nominal bore: a period doubling). For some bores the end is another
bifurcation (regime 1 without a fold, losing its stability higher up): the end is whichever comes first.
The standard deviation over the samples is the bore's standard uncertainty of each end, and of the
width (up - down, per sample: the two ends move together). :func:`combine` adds it in quadrature to the
ramp's own (seed, statistical) uncertainty. The bore term assumes that the ramp's threshold moves with the
static branch end: the dynamic delay between them (0.4-0.5 % in theta, docs/branches.md) is taken as the
same for every sample.

Units: theta = Uj/(f1 W) dimensionless (f1 each sample's own first resonance), frequencies Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from artmouth.errors import ParameterError
from artmouth.paths import data_dir
from artmouth.yamlio import load_yaml

from .recorder_files import Fingering, Mode, load_fingering

SAMPLES_FILE = "alto_recorder_G4_samples"  #: data/bores/<name>.yaml (tools/bore_uncertainty_samples.py)
BASE_FINGERING = "G4_bore"
#: theta ranges of the continuation per regime (the seeds are at 6 and 12; regime 1's fold and the end of
#: regime 2 of the straight head lie at 8.9 and 7.4, docs/branches.md)
THETA_RANGE = {1: (5.0, 12.5), 2: (6.0, 14.0)}
ENDS = ("up", "down", "width")


def load_samples(name: str = SAMPLES_FILE) -> dict:
    """The samples file (its ``perturbation`` block and ``samples``: ``[{sample, axial_scale, modes}]``)."""
    path = data_dir() / "bores" / f"{name}.yaml"
    data = load_yaml(path)
    if not data.get("samples"):
        raise ParameterError("samples", name, f"a file of bore samples with a samples list ({path})")
    return data


def sample_fingerings(n: int | None = None, name: str = SAMPLES_FILE) -> list[Fingering]:
    """``G4_bore`` with its modes replaced by each sample's (the first ``n`` samples; None: all)."""
    data = load_samples(name)
    base = load_fingering(BASE_FINGERING)
    rows = data["samples"][:n] if n is not None else data["samples"]
    return [replace(base, name=f"{BASE_FINGERING}~bore{s['sample']}",
                    modes=[Mode(float(m["f"]), float(m["Q"]), float(m["A"])) for m in s["modes"]],
                    provenance={"kind": "bore sample", "file": name, "sample": s["sample"]})
            for s in rows]


def stable_end(branch, seed_theta: float, direction: int) -> float:
    """Where the stable stretch of ``branch`` that holds ``seed_theta`` ends, going up (``direction`` +1) or
    down (-1) in theta: at a fold (theta turns back; the point before it) or at a loss of stability (the
    bisected change between the two points when refined, else their midpoint), whichever comes first along the
    branch; NaN when the stretch reaches the end of the computed range."""
    th, st = branch.theta, branch.stable
    # the points run along the branch from its low-theta end through the seed: the seed is the first point
    # at or past seed_theta
    i = int(np.argmax(th >= seed_theta)) if np.any(th >= seed_theta) else len(th) - 1
    step = 1 if direction > 0 else -1
    k = i + step
    while 0 <= k < len(th):
        if (th[k] - th[k - step]) * direction < 0:  # the branch turns back: a fold
            return float(th[k - step])
        if st[k] is not None and not st[k]:
            lo, hi = sorted((float(th[k - step]), float(th[k])))
            for c in branch.refined_changes:  # labelled along the branch's own order, so either way
                if lo - 1e-9 <= c["theta"] <= hi + 1e-9:
                    return float(c["theta"])
            return 0.5 * (lo + hi)
        k += step
    return math.nan


def branch_ends(fingering, geometry: str, which: tuple[str, ...] = ("up", "down")) -> dict[str, Any]:
    """Branch ends of a head: ``up`` where regime 1's stable stretch from its seed ends going up, ``down`` where
    regime 2's ends going down (:func:`stable_end`: a fold or a loss of stability, Hill's method), ``width``
    up - down when both are asked. NaN: the stretch reaches the end of :data:`THETA_RANGE`."""
    from .branches import ContinuationError, compute_branches
    from .branches.diagram import SEED_THETA

    out: dict[str, Any] = {}  #: the ends (float), and "<end>_error" (str) where the continuation stopped
    for end, regime, direction in (("up", 1, +1), ("down", 2, -1)):
        if end in which:
            try:
                b = compute_branches(fingering, geometry, THETA_RANGE[regime], regimes=(regime,)).branch(regime)
            except (ContinuationError, np.linalg.LinAlgError) as e:  # said, never dropped: the end is not known
                out[end] = math.nan
                out[f"{end}_error"] = str(e)
                continue
            out[end] = stable_end(b, SEED_THETA[regime], direction)
    if "up" in out and "down" in out:
        out["width"] = out["up"] - out["down"]
    return out


@dataclass
class BoreUncertainty:
    """The branch ends of the nominal bore and of each sample, and their scatter (standard uncertainty)."""

    geometry: str
    nominal: dict[str, float]
    samples: list[dict[str, Any]] = field(default_factory=list)
    perturbation: dict = field(default_factory=dict)

    def u(self, end: str) -> float:
        """Standard deviation over the samples of ``end`` (up, down or width); NaN with < 2 finite values."""
        v = np.array([s[end] for s in self.samples if end in s and math.isfinite(s[end])])
        return float(np.std(v, ddof=1)) if len(v) >= 2 else math.nan

    def extent(self, end: str) -> tuple[float, float]:
        v = [s[end] for s in self.samples if end in s and math.isfinite(s[end])]
        return (min(v), max(v)) if v else (math.nan, math.nan)

    def unknown(self, end: str) -> int:
        """Samples whose ``end`` is not known (NaN: the stable stretch runs past :data:`THETA_RANGE`, or the
        continuation stopped), left out of :meth:`u` and counted here."""
        return sum(1 for s in self.samples if end in s and not math.isfinite(s[end]))

    def to_dict(self) -> dict:
        return {"geometry": self.geometry, "nominal": self.nominal, "n_samples": len(self.samples),
                "u": {e: self.u(e) for e in ENDS if e in self.nominal},
                "unknown": {e: self.unknown(e) for e in ENDS if e in self.nominal},
                "extent": {e: list(self.extent(e)) for e in ENDS if e in self.nominal},
                "samples": self.samples, "perturbation": self.perturbation,
                "method": "std over bore samples of the continuation's branch ends "
                          "(artmouth.instruments.bore_uncertainty)"}

    def note(self, end: str) -> str:
        lo, hi = self.extent(end)
        n_out = self.unknown(end)
        out = (f"; {n_out} more with no end in the computed range ({_range_text()}) or a continuation that "
               "stopped: left out, so u is a lower bound") if n_out else ""
        return (f"bore: u {self.u(end):.3f} (std of the continuation's {end} end over "
                f"{len(self.samples) - n_out} bores within the bore file's stated uncertainty, range "
                f"{lo:.3f}-{hi:.3f}; nominal {self.nominal[end]:.3f}{out})")


def _range_text() -> str:
    return ", ".join(f"regime {r}: θ {lo:g}-{hi:g}" for r, (lo, hi) in THETA_RANGE.items())


def propagate(geometry: str = "jetdrive_straight", n: int | None = None,
              which: tuple[str, ...] = ("up", "down")) -> BoreUncertainty:
    """Branch ends of ``geometry`` for the nominal ``G4_bore`` and the first ``n`` bore samples."""
    data = load_samples()
    res = BoreUncertainty(geometry, branch_ends(BASE_FINGERING, geometry, which),
                          perturbation=dict(data.get("perturbation") or {}))
    for fing in sample_fingerings(n):
        res.samples.append({"sample": fing.provenance["sample"], "f2_over_f1": fing.modes[1].f / fing.modes[0].f,
                            **branch_ends(fing, geometry, which)})
    return res


def combine(u_ramp: float, u_bore: float) -> float:
    """The two independent standard uncertainties in quadrature (a NaN bore term leaves the ramp's)."""
    return math.hypot(u_ramp, u_bore) if math.isfinite(u_bore) else u_ramp
