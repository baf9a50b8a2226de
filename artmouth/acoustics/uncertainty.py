"""Uncertainty budgets of the regime thresholds: theta up, theta down and the hysteresis width.

theta = Uj / (f1 W) with Uj = sqrt(2 Pm / rho), so to first order
u(theta)/theta = sqrt[(u_W/W)^2 + (u_rho/(2 rho))^2 + (u_Pm/(2 Pm))^2 + ...]. Each threshold
(the mean over its sweeps, as :func:`.transitions.hysteresis`) carries these standard
uncertainties (k = 1), in theta units, combined in quadrature:

``statistical``
    the transitions' own uncertainties (time resolution times the sweep rate, theta
    scatter; root mean square over sweeps / sqrt(n)) combined with the sweep-to-sweep
    scatter (standard error of the mean, n > 1);
``W``
    the flue-exit to labium distance, ``AnalysisSettings.w_uncertainty_m`` (0.1 mm:
    about 2 % of W = 4-5 mm);
``air density``
    rho from the run's environment (temperature, humidity, pressure and their
    uncertainties, :meth:`artmouth.environment.Environment.density_budget`); a run that
    did not log its environment gets the wide uncertainties of an unlogged one;
``pressure sensor calibration``
    gain (``sensor_gain_uncertainty``, relative) and offset
    (``sensor_offset_uncertainty_pa``) of the mouth-pressure sensor, at the threshold's Pm;
``pressure sensor bandwidth``
    only when the lab gives the sensor's bandwidth B (``sensor_bandwidth_hz``): a first-order
    sensor lags by tau = 1 / (2 pi B), so on a ramp at |dtheta/dt| the threshold is read
    tau |dtheta/dt| late (in the ramp's direction; the width: the up and down lags add);
``ramp-rate bias``
    a dynamic bifurcation is crossed late on a ramp, so a threshold measured on a ramp is
    biased in the ramp's direction. With sweeps at two or more rates (fastest / slowest >=
    :data:`MIN_RATE_RATIO`) theta is fitted linearly against |dtheta/dt| and the bias at
    the sweeps' mean rate, theta(mean rate) - theta(0), is the term (not subtracted). With
    one rate it is **not estimated** and the combined uncertainty says it excludes it.

The width's terms: statistical ones add in quadrature; W, rho and the sensor gain scale
the width like theta (fully correlated between its two thresholds); the sensor offset and
the rate biases enter as differences of the up and down terms.

Run-to-run scatter. Each budget's ``scatter`` says where its scatter comes
from: the recording's repeated sweeps (n > 1: the sweep-to-sweep standard deviation, in the
statistical term as sd / sqrt n), or several runs of one protocol (:func:`combine_runs`: the
analyses of N runs, e.g. N seeds of a simulated protocol or a campaign's seeds, give the mean
with a ``run-to-run scatter`` term sd / sqrt N); with neither the JSON says ``"scatter": "not
estimated"`` and the combined uncertainty excludes it (no default factor stands in for it).
A negative width is ``"not resolved"``, with its k = 1 interval. The whistle tones' theta edges
get budgets of their own (:func:`whistle_budgets`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import cast

import numpy as np

from artmouth.environment import NOMINAL, Environment

MIN_RATE_RATIO = 1.5  #: fastest / slowest sweep rate needed to estimate the ramp-rate bias


@dataclass(frozen=True)
class Term:
    """One standard-uncertainty term (theta units); ``u`` is None when not estimated."""

    name: str
    u: float | None
    note: str
    included: bool = True

    def to_dict(self, value: float) -> dict:
        rel = None if self.u is None or not value else abs(self.u / value)
        return {"name": self.name, "u": self.u, "relative": rel, "included": self.included, "note": self.note}


@dataclass(frozen=True)
class Budget:
    """A threshold (or width) with its terms and their combination (k = 1)."""

    quantity: str  #: "theta_up", "theta_down" or "width"
    pair: str  #: "lower<->higher"
    value: float
    terms: list[Term] = field(default_factory=list)
    pressure_pa: float | None = None
    n: int = 0
    rate_bias: float | None = None  #: estimated ramp-rate bias (theta), None when not estimated
    #: where the run-to-run scatter comes from: {"source", "n", "sd", "u"}; None: not estimated
    scatter: dict | None = None

    @property
    def combined(self) -> float:
        """Root sum of squares of the included terms."""
        return float(math.sqrt(sum(t.u ** 2 for t in self.terms if t.included and t.u is not None)))

    def term(self, name: str) -> Term:
        return next(t for t in self.terms if t.name == name)

    @property
    def not_estimated(self) -> list[str]:
        return [t.name for t in self.terms if t.u is None]

    def to_dict(self) -> dict:
        out = {"quantity": self.quantity, "pair": self.pair, "value": self.value,
               "combined_uncertainty": self.combined, "coverage": "k = 1 (standard uncertainty)",
               "pressure_pa": self.pressure_pa, "n": self.n,
               "terms": [t.to_dict(self.value) for t in self.terms],
               "scatter": "not estimated" if self.scatter is None else dict(self.scatter),
               "not_estimated": self.not_estimated,
               "combined_excludes": ", ".join(self.not_estimated) or None}
        if self.quantity == "width":
            out.update(resolution(self.value, self.combined))
        return out

    def line(self) -> str:
        """One line: value +- combined (terms)."""
        parts = [f"{t.name} {t.u:.3f}" if t.u is not None else f"{t.name} not estimated" for t in self.terms]
        return f"{self.value:.3f} ± {self.combined:.3f} ({'; '.join(parts)})"


def resolution(width: float, u: float) -> dict:
    """A hysteresis width's status: ``"not resolved"`` when negative (the way down above the way up: the
    two thresholds are not told apart), else ``"resolved"``; with its k = 1 interval [w - u, w + u]."""
    return {"status": "not resolved" if width < 0 else "resolved", "interval": [width - u, width + u]}


def sweep_scatter(thetas) -> dict | None:
    """The scatter of a threshold over a recording's repeated sweeps (None with one sweep)."""
    n = len(thetas)
    if n < 2:
        return None
    sd = float(np.std(thetas, ddof=1))
    return {"source": f"{n} repeated sweeps of this recording", "n": n, "sd": sd, "u": sd / math.sqrt(n)}


def group_transitions(transitions) -> dict[tuple[int, int], dict[str, list]]:
    """{(lower, higher): {"up": [...], "down": [...]}}: the hysteresis branches of
    :func:`.transitions.hysteresis_branches` (one per sweep and direction)."""
    from .transitions import hysteresis_branches

    return hysteresis_branches(transitions)


def statistical(thetas, uncertainties) -> float:
    """Own uncertainties (rms / sqrt n) with the scatter (standard error, n > 1), in quadrature."""
    n = len(thetas)
    own = float(np.sqrt(np.mean(np.square(uncertainties))) / math.sqrt(n))
    scatter = float(np.std(thetas, ddof=1) / math.sqrt(n)) if n > 1 else 0.0
    return float(math.hypot(own, scatter))


def rate_bias(thetas, rates) -> tuple[float | None, str]:
    """theta(mean rate) - theta(0) from a linear fit over the sweeps' rates; None with one rate."""
    r = np.abs(np.asarray(rates, dtype=float))
    th = np.asarray(thetas, dtype=float)
    ok = np.isfinite(r) & (r > 0)
    r, th = r[ok], th[ok]
    if r.size < 2 or r.max() / r.min() < MIN_RATE_RATIO:
        rate = f"|dθ/dt| ≈ {np.median(r):.3g}/s" if r.size else "rate unknown"
        return None, (f"not estimated: one ramp rate ({rate}); a threshold crossed on a ramp is "
                      "biased in the ramp's direction (dynamic bifurcation) by an unknown amount")
    slope, _ = np.polyfit(r, th, 1)
    bias = float(slope * r.mean())
    return bias, (f"linear fit of θ over |dθ/dt| = {r.min():.3g}..{r.max():.3g}/s: θ(mean rate) - θ(0) = "
                  f"{bias:+.3f} (not subtracted)")


@dataclass(frozen=True)
class Inputs:
    """What the systematic terms need: W (m) and its uncertainty, rho and its relative uncertainty,
    the sensor's calibration uncertainties."""

    W_m: float
    u_W_m: float
    rho_kg_m3: float
    u_rho_rel: float
    rho_note: str
    sensor_gain: float
    sensor_offset_pa: float
    sensor_bandwidth_hz: float | None = None

    @classmethod
    def of(cls, recording, settings) -> Inputs:
        env_d = (getattr(recording, "meta", None) or {}).get("environment")
        env = Environment.from_dict(env_d) if isinstance(env_d, dict) else NOMINAL
        b = env.density_budget()
        t = b["terms"]
        rel = b["u_rho_kg_m3"] / b["rho_kg_m3"]
        note = (f"rho = {recording.rho_kg_m3:.4f} kg/m³ ± {100 * rel:.2f} % ({env.source}: "
                f"T {env.temperature_c:g} ± {env.u_temperature_c:g} °C -> {t['temperature']:.4f}, "
                f"RH {env.relative_humidity_percent:g} ± {env.u_relative_humidity_percent:g} % -> "
                f"{t['relative_humidity']:.4f}, p {env.pressure_pa:.0f} ± {env.u_pressure_pa:.0f} Pa -> "
                f"{t['pressure']:.4f} kg/m³)")
        return cls(recording.W_m, settings.w_uncertainty_m, recording.rho_kg_m3, rel, note,
                   settings.sensor_gain_uncertainty, settings.sensor_offset_uncertainty_pa,
                   getattr(settings, "sensor_bandwidth_hz", None))


def threshold_budget(quantity: str, pair: str, transitions, inputs: Inputs) -> Budget:
    """Budget of one threshold from its transitions (one per sweep)."""
    thetas = [t.theta for t in transitions]
    theta = float(np.mean(thetas))
    p = float(np.mean([t.pressure_pa for t in transitions]))
    bias, bias_note = rate_bias(thetas, [getattr(t, "theta_rate_per_s", math.nan) for t in transitions])
    sens = 0.5 * theta * math.hypot(inputs.sensor_gain, inputs.sensor_offset_pa / p if p > 0 else math.inf)
    terms = [
        Term("statistical", statistical(thetas, [t.theta_uncertainty for t in transitions]),
             f"{len(thetas)} sweep(s): transition resolution and sweep-to-sweep scatter"),
        Term("W", theta * inputs.u_W_m / inputs.W_m,
             f"W = {inputs.W_m * 1e3:.2f} ± {inputs.u_W_m * 1e3:.2f} mm"),
        Term("air density", 0.5 * theta * inputs.u_rho_rel, inputs.rho_note),
        Term("pressure sensor calibration", sens,
             f"gain ± {100 * inputs.sensor_gain:.2g} %, offset ± {inputs.sensor_offset_pa:g} Pa at Pm = {p:.1f} Pa"),
        Term("ramp-rate bias", None if bias is None else abs(bias), bias_note),
    ]
    if inputs.sensor_bandwidth_hz is not None:
        terms.insert(4, bandwidth_term([getattr(t, "theta_rate_per_s", math.nan) for t in transitions],
                                       inputs.sensor_bandwidth_hz))
    return Budget(quantity, pair, theta, terms, p, len(thetas), bias, sweep_scatter(thetas))


def bandwidth_term(rates, bandwidth_hz: float) -> Term:
    """The lag of a first-order sensor of ``bandwidth_hz`` on ramps at ``rates`` (|dtheta/dt|, 1/s)."""
    r = np.abs(np.asarray(rates, dtype=float))
    r = r[np.isfinite(r)]
    tau = 1.0 / (2 * math.pi * bandwidth_hz)
    rate = float(np.mean(r)) if r.size else 0.0
    return Term("pressure sensor bandwidth", tau * rate,
                f"B = {bandwidth_hz:g} Hz: lag {tau * 1e3:.3g} ms at |dθ/dt| ≈ {rate:.3g}/s (first order)")


def width_budget(pair: str, up: Budget, down: Budget, inputs: Inputs) -> Budget:
    """Budget of the width theta_up - theta_down (see the module docstring for the correlations)."""
    w = up.value - down.value
    aw = abs(w)
    # the thresholds' budgets (threshold_budget) always carry their pressure
    offset = 0.5 * inputs.sensor_offset_pa * abs(up.value / cast(float, up.pressure_pa)
                                                 - down.value / cast(float, down.pressure_pa))
    if up.rate_bias is None or down.rate_bias is None:
        bias_term = Term("ramp-rate bias", None, "not estimated: needs the bias of both thresholds (two ramp rates)")
    else:
        bias_term = Term("ramp-rate bias", abs(up.rate_bias - down.rate_bias),
                         "difference of the up and down thresholds' rate biases (not subtracted)")
    terms = [
        # the statistical term of a threshold is always estimated (a float)
        Term("statistical", math.hypot(cast(float, up.term("statistical").u), cast(float, down.term("statistical").u)),
             "up and down, independent"),
        Term("W", aw * inputs.u_W_m / inputs.W_m, "scales the width like theta (correlated)"),
        Term("air density", 0.5 * aw * inputs.u_rho_rel, "scales the width like theta (correlated)"),
        Term("pressure sensor calibration", math.hypot(0.5 * aw * inputs.sensor_gain, offset),
             "gain scales the width; the offset enters at the two pressures"),
        bias_term,
    ]
    if inputs.sensor_bandwidth_hz is not None:
        bu, bd = up.term("pressure sensor bandwidth").u, down.term("pressure sensor bandwidth").u
        terms.insert(4, Term("pressure sensor bandwidth", cast(float, bu) + cast(float, bd),
                             "the up and down lags add (each read in its ramp's direction)"))
    scatter = None
    if up.scatter is not None and down.scatter is not None:
        scatter = {"source": f"up: {up.scatter['source']}; down: {down.scatter['source']}",
                   "n": min(up.n, down.n), "sd": math.hypot(up.scatter["sd"], down.scatter["sd"]),
                   "u": math.hypot(up.scatter["u"], down.scatter["u"])}
    return Budget("width", pair, w, terms, None, min(up.n, down.n),
                  None if bias_term.u is None else cast(float, up.rate_bias) - cast(float, down.rate_bias), scatter)


def threshold_budgets(transitions, recording, settings) -> list[Budget]:
    """Budgets of every regime pair's up and down thresholds and width, regime changes first."""
    inputs = Inputs.of(recording, settings)
    out: list[Budget] = []
    groups = group_transitions(transitions)
    for lo, hi in sorted(groups, key=lambda k: (k[0] == 0, k)):
        g = groups[(lo, hi)]
        pair = f"{lo}<->{hi}"
        made = {d: threshold_budget(f"theta_{d}", pair, g[d], inputs) for d in ("up", "down") if g[d]}
        out.extend(made.values())
        if len(made) == 2:
            out.append(width_budget(pair, made["up"], made["down"], inputs))
    return out


def whistle_budgets(tones, hop_s: float, recording, settings) -> list[Budget]:
    """Budgets of each whistle tone's theta edges (quantities ``whistle_theta_min``/``_max``, pair
    ``"whistle mode M (direction)"``): the statistical term is the edge's reading on the frame grid, half a
    hop at the island's mean |dtheta/dt| (a uniform error over one hop, hop / sqrt 12, taken as hop / 2 to
    cover the edge's refinement), plus the same W, density and sensor terms as a threshold. The scatter
    is over the recording's repeated sweeps: the same mode's islands in the same direction (n > 1)."""
    inputs = Inputs.of(recording, settings)
    groups: dict[tuple[int, str], list] = {}
    for w in tones:
        groups.setdefault((w.mode, w.direction), []).append(w)
    out: list[Budget] = []
    for (mode, direction), ws in sorted(groups.items()):
        for edge, pressure in (("theta_min", "pressure_min_pa"), ("theta_max", "pressure_max_pa")):
            vals = [float(getattr(w, edge)) for w in ws]
            if not all(math.isfinite(v) for v in vals):
                continue
            rates = [abs(w.theta_max - w.theta_min) / max(w.time_stop_s - w.time_start_s, hop_s) for w in ws]
            theta = float(np.mean(vals))
            p = float(np.mean([getattr(w, pressure) for w in ws]))
            own = [0.5 * hop_s * r for r in rates]
            sens = 0.5 * theta * math.hypot(inputs.sensor_gain, inputs.sensor_offset_pa / p if p > 0 else math.inf)
            terms = [Term("statistical", statistical(vals, own),
                          f"{len(vals)} island(s): edge read to half a {hop_s * 1e3:.3g} ms hop, and their scatter"),
                     Term("W", theta * inputs.u_W_m / inputs.W_m, f"W = {inputs.W_m * 1e3:.2f} ± "
                          f"{inputs.u_W_m * 1e3:.2f} mm"),
                     Term("air density", 0.5 * theta * inputs.u_rho_rel, inputs.rho_note),
                     Term("pressure sensor calibration", sens, f"gain ± {100 * inputs.sensor_gain:.2g} %, offset ± "
                          f"{inputs.sensor_offset_pa:g} Pa at Pm = {p:.1f} Pa")]
            out.append(Budget(f"whistle_{edge}", f"whistle mode {mode} ({direction})", theta, terms, p, len(vals),
                              None, sweep_scatter(vals)))
    return out


def combine_runs(runs: list[list[dict]], labels: list[str] | None = None) -> list[dict]:
    """Budgets over N analyses of one protocol (their ``uncertainty_budgets`` JSON lists, e.g. N seeds):
    for each (pair, quantity) every run shows, the mean value with a ``run-to-run scatter`` term
    (standard deviation over the runs / sqrt N), the runs' statistical terms (root mean square / sqrt N)
    and each systematic term as the runs state it (mean; W, density and the sensor are the same for
    every run, so they do not average down). ``scatter_exceeds_stated``: the runs' standard deviation is
    larger than the median of their own combined uncertainties (their stated uncertainty misses scatter).
    A quantity shown by fewer than two runs keeps ``"scatter": "not estimated"``."""
    labels = labels or [f"run {i}" for i in range(len(runs))]
    keys: list[tuple[str, str]] = []
    for budgets in runs:
        for b in budgets:
            if (b["pair"], b["quantity"]) not in keys:
                keys.append((b["pair"], b["quantity"]))
    out = []
    for pair, quantity in keys:
        got = [(lab, next(b for b in budgets if (b["pair"], b["quantity"]) == (pair, quantity)))
               for lab, budgets in zip(labels, runs, strict=True)
               if any((b["pair"], b["quantity"]) == (pair, quantity) for b in budgets)]
        values = np.array([b["value"] for _, b in got], dtype=float)
        n = len(got)
        names = [t["name"] for t in got[0][1]["terms"]]
        terms = []
        for name in names:
            found = [next((t["u"] for t in b["terms"] if t["name"] == name), None) for _, b in got]
            us = [float(u) for u in found if u is not None]
            if len(us) < n:
                terms.append(Term(name, None, "not estimated in every run"))
            elif name == "statistical":
                terms.append(Term(name, float(np.sqrt(np.mean(np.square(us))) / math.sqrt(n)),
                                  f"the {n} runs' own, rms / sqrt {n}"))
            else:
                terms.append(Term(name, float(np.mean(us)), "as the runs state it (the same for every run)"))
        stated = float(np.median([b["combined_uncertainty"] for _, b in got]))
        scatter = None
        if n >= 2:
            sd = float(np.std(values, ddof=1))
            scatter = {"source": f"{n} runs ({', '.join(lab for lab, _ in got)})", "n": n, "sd": sd,
                       "u": sd / math.sqrt(n), "values": values.tolist(), "stated_per_run": stated,
                       "scatter_exceeds_stated": bool(sd > stated)}
            terms.insert(1, Term("run-to-run scatter", sd / math.sqrt(n), f"standard deviation {sd:.3g} over "
                                 f"{n} runs / sqrt {n}"))
        d = Budget(quantity, pair, float(values.mean()), terms, got[0][1].get("pressure_pa"), n, None,
                   scatter).to_dict()
        d["runs"] = [lab for lab, _ in got]
        out.append(d)
    return out


__all__ = ["Budget", "Term", "Inputs", "MIN_RATE_RATIO", "group_transitions", "statistical", "rate_bias",
           "bandwidth_term", "threshold_budget", "width_budget", "threshold_budgets", "resolution", "sweep_scatter",
           "whistle_budgets", "combine_runs"]
