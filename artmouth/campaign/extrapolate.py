"""Thresholds against the ramp rate, extrapolated to rate 0: the quasi-static threshold (fitted).

On a ramp of rate r a dynamic bifurcation is met late: theta_up(r) > theta_up(0) and
theta_down(r) < theta_down(0). The fit is weighted least squares of
``theta(r) = theta_0 + a r^p`` (weights 1/u^2 from the points' own uncertainties),
p fixed or fitted (then the uncertainties come from the full covariance of
(theta_0, a, p), so the freedom of p widens that of theta_0). When the points scatter more than their uncertainties say
(reduced chi^2 > 1) the parameter uncertainties are scaled by sqrt(chi^2/dof) (the
Birge ratio), so seed-to-seed scatter enters the result. The bias of a ramp of
duration D is the fitted shift a (span/D)^p, with its propagated uncertainty.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

P_MIN, P_MAX = 0.1, 3.0  #: search range of a fitted exponent
#: the models the report compares: linear in the rate, the slow-passage scaling of a fold (2/3), 1/2, p fitted
MODELS = (1.0, 2.0 / 3.0, 0.5, "free")


@dataclass(frozen=True)
class RateFit:
    """One threshold's extrapolation (label: fitted)."""

    group: str  #: the values of the grouping axes
    quantity: str  #: e.g. theta_up[1<->2]
    n: int  #: points fitted
    rates: int  #: distinct rates
    theta_0: float  #: the quasi-static threshold (rate 0)
    theta_0_uncertainty: float
    slope: float  #: a, in theta per (Pa/s)^p
    slope_uncertainty: float
    exponent: float  #: p
    exponent_uncertainty: float  #: 0 when p is fixed
    chi2_dof: float  #: reduced chi^2 before scaling (nan with no degree of freedom)
    at_bound: bool  #: a fitted exponent at the edge of its search range (the data do not fix it)
    reference_duration_s: float | None = None
    bias: float | None = None  #: theta(span/D) - theta_0 at the reference duration
    bias_uncertainty: float | None = None

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def _weights(u: np.ndarray) -> np.ndarray:
    u = np.where(np.isfinite(u) & (u > 0), u, np.nan)
    floor = np.nanmin(u) if np.isfinite(u).any() else 1.0
    return 1.0 / np.square(np.where(np.isnan(u), floor, u))


def _linear(x: np.ndarray, y: np.ndarray, w: np.ndarray):
    """theta_0 + a x by weighted least squares: (params, covariance, chi2, dof)."""
    X = np.column_stack([np.ones_like(x), x])
    A = X.T @ (w[:, None] * X)
    cov = np.linalg.inv(A)
    beta = cov @ (X.T @ (w * y))
    chi2 = float(np.sum(w * (y - X @ beta) ** 2))
    return beta, cov, chi2, len(x) - 2


def fit_rate(group: str, quantity: str, rates, values, uncertainties, exponent: float | str = 1.0,
             span_pa: float | None = None, reference_duration_s: float | None = None) -> RateFit | None:
    """Fit ``values`` (theta) against ``rates`` (Pa/s); None with fewer than 2 distinct rates
    (3 when the exponent is fitted) or no finite value."""
    r = np.asarray(rates, float)
    y = np.asarray(values, float)
    u = np.asarray(uncertainties, float)
    ok = np.isfinite(r) & np.isfinite(y) & (r > 0)
    r, y, u = r[ok], y[ok], u[ok]
    distinct = len(np.unique(np.round(r, 12)))
    free = exponent == "free"
    if distinct < (4 if free else 2):
        return None
    w = _weights(u)
    if free:
        grid = np.linspace(P_MIN, P_MAX, 281)  # chi^2 profile over p, then the full covariance at its minimum
        k = int(np.argmin([_linear(r ** q, y, w)[2] for q in grid]))
        p, at_bound = float(grid[k]), k in (0, len(grid) - 1)
        beta, _, chi2, dof = _linear(r ** p, y, w)
        dof -= 1
        x = r ** p
        J = np.column_stack([np.ones_like(r), x, beta[1] * x * np.log(r)])  # d theta / d(theta_0, a, p)
        cov = np.linalg.pinv(J.T @ (w[:, None] * J))
    else:
        p, at_bound = float(exponent), False
        beta, cov, chi2, dof = _linear(r ** p, y, w)
    chi2_dof = chi2 / dof if dof > 0 else math.nan
    scale = math.sqrt(chi2_dof) if dof > 0 and chi2_dof > 1 else 1.0
    cov = cov * scale ** 2
    u_p = float(math.sqrt(cov[2, 2])) if free else 0.0
    bias = u_bias = None
    if span_pa and reference_duration_s:
        r_ref = span_pa / reference_duration_s
        x_ref = r_ref ** p
        bias = float(beta[1] * x_ref)
        g = np.array([0.0, x_ref] + ([beta[1] * x_ref * math.log(r_ref)] if free else []))
        u_bias = float(math.sqrt(g @ cov @ g))
    return RateFit(group, quantity, int(len(r)), distinct, float(beta[0]), float(math.sqrt(cov[0, 0])),
                   float(beta[1]), float(math.sqrt(cov[1, 1])), float(p), u_p, float(chi2_dof), at_bound,
                   reference_duration_s, bias, u_bias)


def extrapolate_table(df, manifest: dict, exponent=None) -> list[RateFit]:
    """Every threshold (theta_up[...], theta_down[...]) of a campaign table fitted per group (with the
    campaign's exponent, or ``exponent``)."""
    spec = manifest.get("extrapolate")
    if not spec:
        return []
    if exponent is not None:
        spec = {**spec, "exponent": exponent}
    done = df[(df["status"] == "done") & df["quantity"].fillna("").str.match(r"theta_(up|down)\[")]
    groups = spec.get("group_by") or []
    spans = {p["index"]: p.get("span_pa") for p in manifest["points"]}
    out = []
    keyed = done.groupby(groups, dropna=False) if groups else [((), done)]
    for key, sub in keyed:
        key = key if isinstance(key, tuple) else (key,)
        label = ", ".join(f"{g}={v}" for g, v in zip(groups, key, strict=False)) or "all points"
        for quantity, q in sub.groupby("quantity"):
            direction = "up" if quantity.startswith("theta_up") else "down"
            col = f"ramp_rate_{direction}_pa_s"
            if col not in q:
                continue
            span = next((spans.get(int(i)) for i in q["point"] if spans.get(int(i))), None)
            fit = fit_rate(label, quantity, q[col], q["value"], q["uncertainty"], spec.get("exponent", 1.0),
                           span, spec.get("reference_duration_s"))
            if fit is not None:
                out.append(fit)
    return out


def measured_shift(df, fit: RateFit, group_by: list[str], span_pa: float | None) -> tuple[float, float] | None:
    """Model-free: mean theta at the reference duration minus mean theta at the slowest rate, with the
    uncertainty of the two means (the points' own combined with the seeds' scatter)."""
    if not fit.reference_duration_s or not span_pa:
        return None
    direction = "up" if fit.quantity.startswith("theta_up") else "down"
    sub = df[(df["quantity"] == fit.quantity) & (df["status"] == "done")]
    for g, v in zip(group_by, [s.split("=", 1)[1] for s in fit.group.split(", ")] if group_by else [], strict=False):
        sub = sub[sub[g].astype(str) == v]
    rate = sub[f"ramp_rate_{direction}_pa_s"].to_numpy(float)
    ref = sub[np.isclose(rate, span_pa / fit.reference_duration_s, rtol=1e-9)]
    slow = sub[np.isclose(rate, rate.min(), rtol=1e-9)]
    if ref.empty or slow.empty or np.isclose(rate.min(), span_pa / fit.reference_duration_s, rtol=1e-9):
        return None

    def mean_u(part):
        v, u = part["value"].to_numpy(float), part["uncertainty"].to_numpy(float)
        own = float(np.sqrt(np.nanmean(u ** 2)) / math.sqrt(len(v)))
        sem = float(np.std(v, ddof=1) / math.sqrt(len(v))) if len(v) > 1 else 0.0
        return float(v.mean()), math.hypot(own, sem)

    (a, ua), (b, ub) = mean_u(ref), mean_u(slow)
    return a - b, math.hypot(ua, ub)


def span_of(manifest: dict) -> float | None:
    """The pressure span of the extrapolation segment (Pa), when all points share one."""
    spans = {p.get("span_pa") for p in manifest["points"]}
    return spans.pop() if len(spans) == 1 else None


def grid_shape(n_panels: int, max_cols: int) -> tuple[int, int]:
    """(rows, columns) of a grid of ``n_panels`` with at most ``max_cols`` per row (the extrapolation figure's
    regime pairs, two per row, instead of all in one row)."""
    cols = max(1, min(n_panels, max_cols))
    return max(1, math.ceil(n_panels / cols)), cols
