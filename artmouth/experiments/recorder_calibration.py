"""Calibrate at most three recorder-model parameters on a measured ramp (few: the model predicts).

The model is driven by the run's own measured mouth pressure (so the run's regulation, good or bad,
is part of the comparison), its sound goes through the same analysis as the run's
(:func:`artmouth.acoustics.analyze`), and the free parameters are moved (Nelder-Mead, within their
physical ranges from :mod:`artmouth.instruments.parameter_table` where they have one) until the
model's 1 -> 2 thresholds going up and 2 -> 1 going down match the targets: by default the run's
own, measured the same way. Everything else stays as the geometry file says.

Statistics (each fitted value has a standard error). The objective is deterministic: every point is run with one noise
seed, :data:`OBJECTIVE_SEED` (never the truth run's own: a real recording has none), and each
point once (:class:`ModelPoints` caches them, snapped to :data:`SNAP` of each interval). At the fit
the model is re-run with :data:`SCATTER_SEEDS` more seeds: the thresholds' standard deviation there
is both the objective's roughness and the standard error's input. Sensitivities are least-squares
slopes over the objective's points within a step that starts at :data:`STEP_FRACTION` of each
interval and doubles until a threshold moves :data:`STEP_OVER_ROUGHNESS` times its scatter; the
fitted values' covariance is A S A^T (A = (J^T J)^-1 J^T; S: the scatter squared, twice when the
targets are the run's own). The sensitivity matrix and the fitted values' correlation are returned
(``identifiability``). A free parameter that leaves the sound unchanged, or moves neither threshold
beyond five scatters over its whole range, is refused (:class:`NotIdentifiedError`, exit 2).

What the standard error does not contain: the difference between the one-way model (driven by the
measured mouth pressure) and the instrument that made the run (on the rig, two-way coupled).
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import cast

import numpy as np

from artmouth.acoustics import analyze
from artmouth.acoustics.recording import Recording
from artmouth.errors import ArtmouthError, ParameterError
from artmouth.instruments.parameter_table import FIELDS_OF_MODEL, RANGES, numeric_fields

MAX_FREE = 3  #: at most three fitted parameters in the whole recorder model
TARGETS = ("theta_up", "theta_down")
#: A threshold the model does not show counts as this many times the whole theta span the model is
#: driven over (a residual no shown threshold can reach), so that the search never prefers a model
#: without the regime change to one that shows it in the wrong place.
MISSING_SPANS = 1.0
#: cost of a parameter set the model refuses (e.g. a jet too long for its taps): above any missing pair
REFUSED_SPANS = 2.0
#: the objective's noise seed (its one realisation; :func:`noise_seeds` skips a run's own seed)
OBJECTIVE_SEED = 7919
#: extra noise seeds run at the fit for the thresholds' scatter (the standard error's input)
SCATTER_SEEDS = 4
#: points are run snapped to this fraction of each free parameter's interval (the cache's resolution)
SNAP = 1e-4
#: the sensitivity step starts at this fraction of each interval ...
STEP_FRACTION = 0.1
#: ... and doubles until a threshold moves this many times its noise scatter (the objective's roughness)
STEP_OVER_ROUGHNESS = 5.0
#: a threshold more than this fraction off the fit's is another regime change read in its place
JUMP_FRACTION = 0.1

#: Geometry field -> its place in a geometry YAML file
YAML_PATH: dict[str, tuple[str, ...]] = {name: ("jet", name) for name in numeric_fields()}
YAML_PATH.update({"W_m": ("W_m",), "window_width_m": ("window_width_m",),
                  "h_m": ("flue", "h_m"), "width_m": ("flue", "width_m"),
                  "channel_length_m": ("flue", "channel_length_m"),
                  "chamfer_m": ("flue", "chamfer_m"), "chamfer_angle_deg": ("flue", "chamfer_angle_deg"),
                  "discharge_coefficient": ("flue", "discharge_coefficient"),
                  "vortex_alpha": ("labium", "vortex_alpha"), "dipole_factor": ("labium", "dipole_factor"),
                  "turbulence_coefficient": ("noise", "turbulence_coefficient"),
                  "noise_corner_hz": ("noise", "corner_hz")})


class CalibrationError(ArtmouthError):
    """The run cannot serve as a calibration target (no 1 <-> 2 regime change, ...)."""


@dataclass
class CalibrationResult:
    """Fitted values, the thresholds they give and the targets, with the fit's statistical uncertainty."""

    free: list[str]
    start: dict[str, float]
    fitted: dict[str, float]
    bounds: dict[str, tuple[float, float]]
    targets: dict[str, float]
    achieved: dict[str, float | None]
    tolerance: float
    #: model runs made (each point once: a cache answers the search's repeats, see ``cache_hits``)
    evaluations: int
    wall_s: float
    geometry: str
    fingering: str
    history: list[dict] = field(default_factory=list)
    #: standard error of each fitted value (theta units -> parameter units through the Jacobian) from the
    #: thresholds' seed-to-seed scatter at the fit (inf: not defined, see ``identifiability``)
    standard_error: dict[str, float] = field(default_factory=dict)
    #: d(theta_up, theta_down)/d(value) at the fit (central differences, step in ``identifiability``)
    sensitivity: dict[str, list[float | None]] = field(default_factory=dict)
    #: the noise seed of the objective (one realisation for every point; never the run's own seed)
    objective_seed: int = 0
    #: calls of the objective answered from the cache (points the search asked for twice)
    cache_hits: int = 0
    #: sensitivity matrix, steps, scatter, the parameters' covariance and correlation (:func:`_identifiability`)
    identifiability: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return asdict(self)


class NotIdentifiedError(ParameterError):
    """A free parameter whose whole range moves neither threshold beyond its noise scatter."""


def resolution(result) -> dict[str, float | None]:
    """The 1 <-> 2 thresholds' own (single-run) statistical uncertainty: transition resolution and theta
    scatter (:mod:`artmouth.acoustics.uncertainty`); None where the run shows no such threshold."""
    out: dict[str, float | None] = dict.fromkeys(TARGETS)
    for b in getattr(result, "budgets", []):
        if b.pair == "1<->2" and b.quantity in out:
            out[b.quantity] = b.term("statistical").u
    return out


def thresholds(result) -> dict[str, float | None]:
    """The analysis's 1 <-> 2 hysteresis: theta going up and going down (None: absent)."""
    pair = next((h for h in result.hysteresis if (h.from_regime, h.to_regime) == (1, 2)), None)
    return {"theta_up": None if pair is None else pair.theta_up,
            "theta_down": None if pair is None else pair.theta_down}


def threshold_cost(got: dict, targets: dict, tolerance: float, theta_span: float) -> float:
    """Sum of squared threshold residuals in units of ``tolerance``; a threshold the model does not show
    counts as :data:`MISSING_SPANS` times the theta span it was driven over, more than any it shows."""
    missing = (MISSING_SPANS * theta_span / tolerance) ** 2
    return float(sum(missing if got[k] is None else ((got[k] - targets[k]) / tolerance) ** 2 for k in TARGETS))


def bounds_of(name: str, start: float) -> tuple[float, float]:
    """A free parameter's search interval: its physical range, or +-50 % of its start without one."""
    if name not in RANGES:
        raise ParameterError("--free", name, "a numeric geometry field (" + ", ".join(numeric_fields()) + ")")
    r = RANGES[name]
    if r.lo is not None and r.hi is not None:
        return float(r.lo), float(r.hi)
    return 0.5 * start, 1.5 * start


def check_targets(theta_up: float, theta_down: float, names: tuple[str, str] = TARGETS) -> None:
    """Refuse targets no hysteresis can have: both positive and finite, the way down at or below the way up."""
    up_name, down_name = names
    if not (math.isfinite(theta_up) and theta_up > 0.0):
        raise ParameterError(up_name, theta_up, "a positive, finite jet velocity ratio Uj/(f1 W)")
    if not (math.isfinite(theta_down) and 0.0 < theta_down <= theta_up):
        raise ParameterError(down_name, theta_down, f"a value in (0, {theta_up:g}]: the way back changes regime "
                             f"at or below the way up ({up_name} = {theta_up:g})")


def check_free(free: list[str]) -> list[str]:
    if not free:
        raise ParameterError("--free", "", "one to three geometry fields, comma-separated")
    if len(free) > MAX_FREE:
        raise ParameterError("--free", ",".join(free), f"at most {MAX_FREE} parameters (issue 14's discipline)")
    if len(set(free)) != len(free):
        raise ParameterError("--free", ",".join(free), "each parameter once")
    for name in free:
        bounds_of(name, 1.0)
    return list(free)


def noise_seeds(run_seed: int | None, n: int) -> list[int]:
    """``n`` model noise seeds from :data:`OBJECTIVE_SEED` on, skipping the run's own: the first is the
    objective's one realisation, the rest serve the scatter at the fit (a real recording has no seed, so
    the model must not share the truth run's noise)."""
    out: list[int] = []
    s = OBJECTIVE_SEED
    while len(out) < n:
        if s != run_seed:
            out.append(s)
        s += 1
    return out


class ModelPoints:
    """The model's thresholds at parameter points, each (point, seed) run once.

    Points are snapped to :data:`SNAP` of each interval before they are run, so the search's repeats (a
    Nelder-Mead shrink, a clip at a bound) and the later sensitivity steps are answered from the cache;
    ``evaluations`` counts the model runs made, ``hits`` the answers the cache gave."""

    def __init__(self, run_model, free: list[str], bounds: dict[str, tuple[float, float]], log=lambda m: None):
        self.run_model, self.free, self.bounds, self.log = run_model, free, bounds, log
        self.cache: dict[tuple, dict] = {}
        self.evaluations = 0
        self.hits = 0
        self.history: list[dict] = []

    def snap(self, values: dict[str, float]) -> tuple[float, ...]:
        out = []
        for k in self.free:
            lo, hi = self.bounds[k]
            q = SNAP * (hi - lo)
            out.append(float(min(max(lo + round((values[k] - lo) / q) * q, lo), hi)))
        return tuple(out)

    def __call__(self, values: dict[str, float], seed: int) -> dict:
        """{"achieved": thresholds or all None, "refused": message or None, "values": the point run}."""
        key = (*self.snap(values), int(seed))
        if key in self.cache:
            self.hits += 1
            return self.cache[key]
        point = dict(zip(self.free, key[:-1], strict=True))
        entry: dict = {"values": point, "seed": int(seed), "refused": None}
        try:
            entry["achieved"], entry["resolution"] = self.run_model(point, int(seed))
        except NotIdentifiedError:
            raise
        except ParameterError as e:  # a point of the range the model cannot represent
            entry["achieved"], entry["refused"] = dict.fromkeys(TARGETS), str(e)
            entry["resolution"] = dict.fromkeys(TARGETS)
        self.evaluations += 1
        self.cache[key] = entry
        self.history.append(entry)
        return entry


def calibrate(recording: Recording, fingering, geometry, free: list[str], *, targets: dict | None = None,
              tolerance: float = 0.05, run_seed: int | None = None, windway: str = "quasi-static",
              max_evaluations: int = 40, scatter_seeds: int = SCATTER_SEEDS,
              log=lambda message: None, checkpoint=lambda: None) -> CalibrationResult:
    """Fit ``free`` geometry fields so the model driven by the run's mouth pressure gives the targets.

    ``targets``: {"theta_up": .., "theta_down": ..}; None: the run's own thresholds. ``tolerance``: the
    threshold difference (in theta) counted as one unit of residual in the search. The objective is
    deterministic: every point is run with one noise seed (:func:`noise_seeds`, never ``run_seed``, the
    truth run's own). At the fit the thresholds are re-run with ``scatter_seeds`` more seeds; their scatter
    is the standard error's input (:func:`_identifiability`). ``fingering``/``geometry``: what
    :class:`~artmouth.instruments.RecorderModel` takes. ``checkpoint()`` is called before every model
    run (the command line stops there on Ctrl-C).
    """
    from scipy.optimize import minimize, minimize_scalar

    from artmouth.instruments import RecorderModel
    from artmouth.instruments.recorder import load_fingering, load_geometry, parse_geometry

    free = check_free(list(free))
    t0 = time.perf_counter()
    own_targets = targets is None
    if targets is None:
        measured = thresholds(analyze(recording))
        missing = [k for k, v in measured.items() if v is None]
        if missing:
            raise CalibrationError(f"{recording.source}: the run shows no {missing[0].replace('theta_', '')} "
                                   "1 <-> 2 regime change to calibrate on (give --theta-up/--theta-down)")
        targets = cast("dict[str, float]", measured)  # none missing: checked just above
    targets = {k: float(targets[k]) for k in TARGETS}
    check_targets(targets["theta_up"], targets["theta_down"])
    fg = fingering if not isinstance(fingering, str) else load_fingering(fingering)
    geo = geometry if not isinstance(geometry, (str, dict)) else (
        parse_geometry(geometry) if isinstance(geometry, dict) else load_geometry(geometry))
    check_used(free, geo.jet_model)
    start = {name: float(getattr(geo, name)) for name in free}
    bounds = {name: bounds_of(name, start[name]) for name in free}
    seeds = noise_seeds(run_seed, 1 + scatter_seeds)
    # the model's input: the run's mouth pressure on the acoustic grid
    fs = recording.acoustic_rate_hz
    n = len(recording.acoustic_pa)
    t_ac = np.arange(n) / fs
    pm_run, pm_rate = recording.pressure()
    pm = np.interp(t_ac, np.arange(len(pm_run)) / pm_rate, pm_run)
    base = {} if windway == "dynamic" else {"channel_length_m": 0.0}
    sound: dict[tuple, str] = {}  # (values..., seed) -> digest of the model's sound
    span = {"theta": 0.0}  # the theta span the model is driven over (the missing-threshold residual)

    def run_model(values: dict[str, float], seed: int) -> tuple[dict, dict]:
        checkpoint()
        model = RecorderModel(fg, geo, acoustic_rate_hz=fs, seed=seed, pm_max_pa=max(1.2 * float(pm.max()), 10.0),
                              air_density_kg_m3=recording.rho_kg_m3, **base, **values)
        span["theta"] = max(span["theta"], float(model.theta(np.array([float(pm.max())]))[0]))
        p, _ = model.drive(pm)
        rec = Recording(p, fs, recording.mouth_pa, recording.mouth_rate_hz, model.f1_hz, model.W_m,
                        rho_kg_m3=recording.rho_kg_m3, mode_frequencies_hz=tuple(model.mode_frequencies_hz),
                        source="<calibration model>")
        res = analyze(rec)
        sound[(*values.values(), seed)] = hashlib.sha1(np.ascontiguousarray(p).tobytes()).hexdigest()
        return thresholds(res), resolution(res)

    points = ModelPoints(run_model, free, bounds, log)
    lo = np.array([bounds[k][0] for k in free])
    width = np.array([bounds[k][1] - bounds[k][0] for k in free])

    def cost_of(entry: dict) -> float:
        if entry["refused"] is not None:  # worse than any run
            return len(TARGETS) * (REFUSED_SPANS * max(span["theta"], 1.0) / tolerance) ** 2
        return threshold_cost(entry["achieved"], targets, tolerance, span["theta"])

    def cost(u) -> float:  # u: the free values scaled to [0, 1] over their intervals
        x = lo + np.clip(u, 0.0, 1.0) * width
        before = points.evaluations
        entry = points(dict(zip(free, map(float, x), strict=True)), seeds[0])
        c = cost_of(entry)
        entry["cost"] = c
        if points.evaluations > before:
            got = entry["achieved"]
            outcome = (f"refused by the model ({entry['refused']})" if entry["refused"] else
                       ", ".join(f"{k} {'-' if got[k] is None else format(got[k], '.3f')}" for k in TARGETS))
            log(f"  {points.evaluations:3d}: " + ", ".join(f"{k} {v:.5g}" for k, v in entry["values"].items())
                + f" -> {outcome} (cost {c:.3g})")
        return c

    x0 = np.array([min(max(start[k], bounds[k][0]), bounds[k][1]) for k in free])
    for k, x in zip(free, x0, strict=False):
        if x != start[k]:
            log(f"  {k}: the file's {start[k]:g} is outside its physical range {bounds[k][0]:g}-{bounds[k][1]:g}; "
                f"starting from {x:g}")
    u0 = (x0 - lo) / width
    simplex = _simplex(u0)
    for u in simplex:  # the first simplex: a parameter that moves nothing is refused before the search
        cost(u)
    _check_moves(points, free, sound, seeds[0])
    options = {"maxfev": int(max_evaluations), "xatol": 2 * SNAP, "fatol": 1e-2}
    minimize(cost, u0, method="Nelder-Mead", bounds=[(0.0, 1.0)] * len(free),
             options={**options, "initial_simplex": simplex})
    best = min((h for h in points.history if h["seed"] == seeds[0]), key=cost_of)
    u_best = (np.array([best["values"][k] for k in free]) - lo) / width
    for i in np.flatnonzero((u_best <= 0.0) | (u_best >= 1.0)):
        # a simplex whose reflections are clipped onto a bound collapses there: a bounded line search
        # (Brent) of that parameter over the tenth of its interval next to the bound
        log(f"  the search ended on a bound of {free[i]}: a line search over the tenth of its range next to it")
        edge = (0.0, 0.1) if u_best[i] <= 0.0 else (0.9, 1.0)

        at = u_best.copy()

        def along(t, i=i, at=at):
            u = at.copy()
            u[i] = t
            return cost(u)

        minimize_scalar(along, bounds=edge, method="bounded",
                        options={"xatol": 2 * SNAP, "maxiter": int(max_evaluations)})
        best = min((h for h in points.history if h["seed"] == seeds[0]), key=cost_of)
        u_best = (np.array([best["values"][k] for k in free]) - lo) / width
    ident = _identifiability(points, free, best, bounds, seeds, targets_scatter=own_targets, log=log)
    return CalibrationResult(standard_error=ident.pop("standard_error"), sensitivity=ident.pop("sensitivity"),
                             free=free, start=start, fitted=dict(best["values"]), bounds=bounds, targets=targets,
                             achieved=best["achieved"], tolerance=tolerance, evaluations=points.evaluations,
                             wall_s=time.perf_counter() - t0, geometry=getattr(geo, "source", str(geometry)),
                             fingering=getattr(fg, "source", str(fingering)), history=points.history,
                             objective_seed=seeds[0], cache_hits=points.hits, identifiability=ident)


def _check_moves(points: ModelPoints, free, sound: dict[tuple, str], seed: int) -> None:
    """A free parameter whose step of the first simplex leaves the model's sound bit for bit as it was
    does not reach the model's output: refuse it (zero sensitivity) before the search. (The thresholds
    alone can repeat exactly: they are read on the analysis's frame grid.)"""
    first = [h for h in points.history if h["seed"] == seed][: len(free) + 1]
    digests = [sound.get((*h["values"].values(), seed)) for h in first]
    for j, k in enumerate(free):
        if j + 1 < len(first) and digests[0] is not None and digests[0] == digests[j + 1]:
            raise NotIdentifiedError("--free", k, "a parameter the model's sound depends on: moving it from "
                                     f"{first[0]['values'][k]:.4g} to {first[j + 1]['values'][k]:.4g} leaves "
                                     "the sound bit for bit the same (zero sensitivity)")


def _scatter(points: ModelPoints, values: dict, seeds: list[int]) -> tuple[dict[str, float | None], dict]:
    """Standard deviation of each threshold over the noise ``seeds`` at ``values``, at least the
    thresholds' own single-run resolution (a threshold read on the analysis's frame grid can come out
    identical for a few seeds; None: fewer than two seeds show it), and the thresholds per seed. A seed
    whose threshold is on another branch than the fit's (:func:`_same_branch`: e.g. a 2 -> 1 change read at
    a whistle tone) is left out of it, as it is of the slopes."""
    entries = [points(values, s) for s in seeds]
    per_seed = {t: [e["achieved"][t] for e in entries] for t in TARGETS}
    sd: dict[str, float | None] = {}
    for t in TARGETS:
        got = [v for v in per_seed[t] if _same_branch(v, per_seed[t][0])]
        own = [e["resolution"][t] for e in entries if e["resolution"].get(t) is not None]
        sd[t] = max(float(np.std(got, ddof=1)), float(np.sqrt(np.mean(np.square(own)))) if own else 0.0) \
            if len(got) >= 2 else None
    return sd, per_seed


def _identifiability(points: ModelPoints, free, best: dict, bounds, seeds: list[int], *, targets_scatter: bool,
                     log) -> dict:
    """Sensitivities at the fit, the thresholds' scatter there and the fitted values' covariance.

    The scatter s_i of threshold i is its standard deviation over the noise seeds (the fit's own and
    ``seeds[1:]``) at the fit. It is also the objective's roughness: a step of the one-seed objective moves
    a threshold by about s_i besides its trend. The sensitivity step of each parameter starts at
    :data:`STEP_FRACTION` of its interval and doubles (up to the whole interval) until the central
    difference moves some threshold by :data:`STEP_OVER_ROUGHNESS` x s_i; a parameter that never does is
    refused (:class:`NotIdentifiedError`). The search minimised the unweighted residuals r = targets -
    model, so the fitted values move by A dr, A = (J^T J)^-1 J^T, and their covariance is A S A^T with S
    the residuals' covariance: diag(s_i^2) from the model's one noise realisation, twice that when the
    targets are the run's own (its realisation scatters as much).
    """
    values = dict(best["values"])
    sd, per_seed = _scatter(points, values, seeds)
    jac = np.full((len(TARGETS), len(free)), np.nan)
    steps: dict[str, float] = {}
    ratio: dict[str, float | None] = {}
    for j, k in enumerate(free):
        lo, hi = bounds[k]
        h = STEP_FRACTION * (hi - lo)
        while True:
            a, b = max(values[k] - h, lo), min(values[k] + h, hi)
            ea, eb = points({**values, k: a}, seeds[0]), points({**values, k: b}, seeds[0])
            row = [_difference(ea, best, eb, t, a, values[k], b, best["achieved"][t]) for t in TARGETS]
            moved = [abs(d) * (b - a) / u for d, u in zip(row, (sd[t] for t in TARGETS), strict=True)
                     if d is not None and u is not None and u > 0]
            whole = a <= lo and b >= hi
            if (moved and max(moved) >= STEP_OVER_ROUGHNESS) or whole or not moved:
                break
            h *= 2.0
        steps[k], ratio[k] = float(b - a), (max(moved) if moved else None)
        jac[:, j] = [np.nan if d is None else d for d in row]
        if whole and moved and max(moved) < STEP_OVER_ROUGHNESS:
            moves = ", ".join(f"{t} {abs(d) * (b - a):.3g}" for d, t in zip(row, TARGETS, strict=True)
                              if d is not None)
            raise NotIdentifiedError("--free", k, f"a parameter the thresholds depend on: over its whole range "
                                     f"{lo:g}-{hi:g} the model moves {moves}, within "
                                     f"{STEP_OVER_ROUGHNESS:g} x their noise scatter "
                                     + ", ".join(f"{t} {sd[t]:.3g}" for t in TARGETS if sd[t] is not None))
    jac, used = _regression(points, free, values, steps, seeds[0], best["achieved"], jac)
    sens = {k: [None if not np.isfinite(v) else float(v) for v in jac[:, j]] for j, k in enumerate(free)}
    rows = [i for i, t in enumerate(TARGETS) if np.all(np.isfinite(jac[i])) and sd[t] is not None]
    factor = 2.0 if targets_scatter else 1.0
    se = dict.fromkeys(free, math.inf)
    cov = corr = None
    if rows:
        jr = jac[rows]
        s = np.diag([factor * cast(float, sd[TARGETS[i]]) ** 2 for i in rows])
        try:
            a_mat = np.linalg.inv(jr.T @ jr) @ jr.T
            c = a_mat @ s @ a_mat.T
            if np.all(np.isfinite(c)) and np.all(np.diag(c) > 0):
                cov = c
                se = {k: float(math.sqrt(c[j, j])) for j, k in enumerate(free)}
                d = np.sqrt(np.diag(c))
                corr = (c / np.outer(d, d)).tolist()
        except np.linalg.LinAlgError:
            pass
    for k in free:
        log(f"  {k}: d(theta_up, theta_down)/d{k} = {sens[k]} (step {steps[k]:.3g}), standard error {se[k]:.3g}")
    return {
        "standard_error": se, "sensitivity": sens,
        "matrix": {t: {k: sens[k][i] for k in free} for i, t in enumerate(TARGETS)},
        "step": steps, "step_moves_over_scatter": ratio, "points_in_slope": used,
        "scatter": sd, "scatter_seeds": list(seeds), "thresholds_per_seed": per_seed,
        "targets_scatter_included": targets_scatter,
        "covariance": None if cov is None else cov.tolist(), "correlation": corr,
        "method": ("SE from the thresholds' standard deviation over the noise seeds at the fit, propagated "
                   "through the sensitivity matrix (A S A^T, A = (J^T J)^-1 J^T, S = "
                   + ("2 x" if targets_scatter else "1 x") + " diag(scatter^2): the model's realisation"
                   + (" and the run's own" if targets_scatter else "; the given targets taken as exact") + "); "
                   f"sensitivities: least-squares slopes over the objective's points within +-step/2 of the fit, "
                   f"the step at least {STEP_FRACTION:g} of each range, doubled until a threshold moves "
                   f"{STEP_OVER_ROUGHNESS:g} x its scatter (the objective's roughness); a threshold more than "
                   f"{100 * JUMP_FRACTION:g} % off the fit's is another branch (e.g. read at a whistle tone) "
                   "and left out"),
    }


def _same_branch(value: float | None, ref: float | None) -> bool:
    """``value`` is the fit's threshold moved, not another regime change read in its place (a 2 -> 1 change
    at a whistle tone when the main one is lost): within :data:`JUMP_FRACTION` of ``ref``."""
    return value is not None and ref is not None and abs(value - ref) <= JUMP_FRACTION * abs(ref)


def _difference(ea: dict, mid: dict, eb: dict, t: str, a: float, x: float, b: float,
                ref: float | None) -> float | None:
    """d(threshold t)/d(value) from the points at a < x < b: central, else one-sided; None when lost
    (absent, or on another branch than ``ref``, :func:`_same_branch`)."""
    va, vx, vb = (e["achieved"][t] if _same_branch(e["achieved"][t], ref) else None for e in (ea, mid, eb))
    for (p, q), (xp, xq) in (((va, vb), (a, b)), ((vx, vb), (x, b)), ((va, vx), (a, x))):
        if p is not None and q is not None and xq > xp:
            return float((q - p) / (xq - xp))
    return None


def _regression(points: ModelPoints, free, values: dict, steps: dict, seed: int, ref: dict,
                fallback: np.ndarray) -> tuple[np.ndarray, dict[str, int]]:
    """Sensitivities as least-squares slopes (with an intercept) of each threshold over every point of the
    objective's seed within +-step/2 of the fit in each parameter (the search's points and the steps' ends):
    more points than a central difference, so less of the objective's roughness. A threshold with fewer
    than len(free) + 2 such points (or a rank-deficient set) keeps ``fallback``'s row."""
    jac = fallback.copy()
    used: dict[str, int] = {}
    box = [h for h in points.history if h["seed"] == seed and h["refused"] is None
           and all(abs(h["values"][k] - values[k]) <= 0.5 * steps[k] * (1 + 1e-9) for k in free)]
    for i, t in enumerate(TARGETS):
        pts = [h for h in box if _same_branch(h["achieved"][t], ref[t])]
        used[t] = len(pts)
        if len(pts) < len(free) + 2:
            continue
        x = np.array([[h["values"][k] - values[k] for k in free] for h in pts])
        m = np.column_stack([x, np.ones(len(pts))])
        coef, _, rank, _ = np.linalg.lstsq(m, np.array([h["achieved"][t] for h in pts]), rcond=None)
        if rank == len(free) + 1:
            jac[i] = coef[:-1]
    return jac, used


def _simplex(u0, step: float = 0.1) -> np.ndarray:
    """A first simplex of ``step`` of each interval around the start (scaled values, inside [0, 1])."""
    pts = [np.array(u0, dtype=float)]
    for i in range(len(u0)):
        u = pts[0].copy()
        u[i] = u0[i] + step if u0[i] + step <= 1.0 else u0[i] - step
        pts.append(u)
    return np.array(pts)


def check_used(free: list[str], jet_model: str) -> None:
    """Refuse a field the geometry's jet model does not read (fitting it would move nothing)."""
    used = FIELDS_OF_MODEL.get(jet_model) or numeric_fields()
    for name in free:
        if name not in used:
            raise ParameterError("--free", name, f"a field jet.model {jet_model} reads ({', '.join(used)})")


def fitted_geometry_yaml(source_data: dict, result: CalibrationResult, run: str) -> dict:
    """The geometry file's mapping with the fitted values written in and a ``calibration`` record."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in source_data.items()}
    out["name"] = f"{source_data.get('name', 'geometry')}_calibrated"
    for name, value in result.fitted.items():
        path = YAML_PATH[name]
        d = out
        for key in path[:-1]:
            d = d.setdefault(key, {})
        d[path[-1]] = float(f"{value:.6g}")
    out["calibration"] = {"run": run, "fingering": Path(result.fingering).stem, "free": result.free,
                          "targets": result.targets,
                          "achieved": result.achieved, "start": result.start,
                          "standard_error": {k: (None if not math.isfinite(v) else v)
                                             for k, v in result.standard_error.items()},
                          "standard_error_method": result.identifiability.get("method"),
                          "correlation": result.identifiability.get("correlation"),
                          "objective_seed": result.objective_seed,
                          "bounds": {k: list(v) for k, v in result.bounds.items()},
                          "tolerance_theta": result.tolerance, "evaluations": result.evaluations,
                          "note": "fitted by artmouth calibrate (at most 3 free parameters)"}
    return out


__all__ = ["MAX_FREE", "CalibrationError", "NotIdentifiedError", "ModelPoints", "noise_seeds",
            "CalibrationResult", "calibrate", "thresholds", "bounds_of",
           "check_free", "check_used", "fitted_geometry_yaml"]
