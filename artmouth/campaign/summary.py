"""A campaign's numbers at a glance: per group, each quantity's stated uncertainty next to its seed scatter.

A *group* is one combination of the non-replicate axes (every axis but ``seed``); its
points differ only in their noise seed. Per group and quantity:

- ``mean``: the mean over the seeds' values;
- ``stated``: the uncertainty one point states for itself (the rms over the seeds of
  their own standard uncertainties; NaN when the analysis gives none);
- ``scatter``: the standard deviation over the seeds (ddof = 1; NaN with fewer than two
  values: "scatter not estimated");
- ``flag``: the scatter exceeds the stated uncertainty (a point's own uncertainty does
  not cover the run-to-run scatter).

Both are the uncertainty of *one* point, so they compare directly. The table of all
points (:func:`points_table`) is one row per point: its axis values, status, and each
quantity's value and uncertainty as columns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .labels import is_replicate


@dataclass(frozen=True)
class Cell:
    """One group's one quantity over its seeds (units of the quantity)."""

    group: tuple  #: the group's values of :func:`group_axes`, in their order
    quantity: str
    unit: str
    n: int  #: seeds with a finite value
    of: int  #: seeds (done points) in the group
    mean: float
    stated: float  #: rms of the points' own standard uncertainties (NaN: none stated)
    scatter: float  #: standard deviation over the seeds (NaN: fewer than 2 values)

    @property
    def flag(self) -> bool:
        """The seed scatter exceeds the stated uncertainty."""
        return math.isfinite(self.scatter) and math.isfinite(self.stated) and self.scatter > self.stated

    @property
    def ratio(self) -> float:
        """scatter / stated (NaN when either is missing, inf for a stated 0)."""
        if not (math.isfinite(self.scatter) and math.isfinite(self.stated)):
            return math.nan
        return self.scatter / self.stated if self.stated > 0 else math.inf


def group_axes(axes: list[str]) -> list[str]:
    """The axes that define a group: all but the replicate ones (seed)."""
    return [a for a in axes if not is_replicate(a)]


def seed_cell(group: tuple, quantity: str, unit: str, values, uncertainties) -> Cell:
    """The cell of one group's values of a quantity (one per seed) and their own uncertainties."""
    v = np.asarray(values, float)
    u = np.asarray(uncertainties, float)
    ok = np.isfinite(v)
    n = int(ok.sum())
    mean = float(v[ok].mean()) if n else math.nan
    own = u[ok & np.isfinite(u)]
    stated = float(np.sqrt(np.mean(np.square(own)))) if own.size else math.nan
    scatter = float(np.std(v[ok], ddof=1)) if n > 1 else math.nan
    return Cell(group, quantity, unit, n, int(v.size), mean, stated, scatter)


def seed_summary(done, axes: list[str]) -> list[Cell]:
    """Every (group, quantity) of the done rows of a campaign table (:func:`artmouth.campaign.store.table`),
    groups in the table's order."""
    groups = group_axes(axes)
    out = []
    keyed = done.groupby(groups, dropna=False, sort=False) if groups else [((), done)]
    for key, sub in keyed:
        key = key if isinstance(key, tuple) else (key,)
        n_points = sub["point"].nunique()
        for quantity, q in sub.groupby("quantity", sort=False):
            per_point = q.drop_duplicates("point")
            values = list(per_point["value"]) + [math.nan] * (n_points - len(per_point))  # a seed without it
            uncs = list(per_point["uncertainty"]) + [math.nan] * (n_points - len(per_point))
            unit = next((x for x in per_point["unit"] if isinstance(x, str) and x), "")
            out.append(seed_cell(tuple(key), str(quantity), unit, values, uncs))
    return out


def summary_frame(cells: list[Cell], groups: list[str]):
    """The cells as a pandas table (one row per group and quantity), for the CSV next to the report."""
    import pandas as pd

    return pd.DataFrame([{**dict(zip(groups, c.group, strict=True)), "quantity": c.quantity, "unit": c.unit,
                          "seeds": c.n, "points": c.of, "mean": c.mean, "stated_uncertainty": c.stated,
                          "seed_scatter": c.scatter, "scatter_exceeds_stated": c.flag} for c in cells])


def points_table(df, axes: list[str]):
    """One row per point: ``point``, ``hash``, the axis values, ramp rates, ``status``, ``reason``, then per
    quantity its value (column ``q``) and standard uncertainty (column ``q uncertainty``), points in order."""
    import pandas as pd

    fixed = ["point", "hash", *axes, *[c for c in ("ramp_rate_up_pa_s", "ramp_rate_down_pa_s") if c in df],
             "status", "reason"]
    base = df.drop_duplicates("point")[fixed].set_index("point").sort_index()
    rows = df[df["quantity"].notna()]
    if rows.empty:
        return base.reset_index()
    order = list(dict.fromkeys(rows["quantity"]))
    value = rows.pivot_table(index="point", columns="quantity", values="value", aggfunc="first", dropna=False)
    unc = rows.pivot_table(index="point", columns="quantity", values="uncertainty", aggfunc="first", dropna=False)
    cols = {}
    for q in order:
        cols[q] = value[q] if q in value else math.nan
        cols[f"{q} uncertainty"] = unc[q] if q in unc else math.nan
    return base.join(pd.DataFrame(cols)).reset_index()


@dataclass(frozen=True)
class Spread:
    """One quantity over the values of a population axis (drawn plants), for one value of the other axes."""

    by: tuple  #: the values of the other group axes
    quantity: str
    unit: str
    done: int  #: population members with a finite value
    failed: int  #: population members whose points failed
    mean: float
    sd: float  #: standard deviation over the members (ddof = 1; NaN with fewer than 2)
    minimum: float
    median: float
    maximum: float


def population_axis(df, axes: list[str], min_values: int = 5) -> str | None:
    """The integer group axis with the most values when it has at least ``min_values`` (drawn plants: a
    population whose spread is the result, not a parameter), else None."""
    from .labels import is_integer_axis, ordered

    gaxes = group_axes(axes)
    counts = {a: len(ordered(df[a].tolist())) for a in gaxes if is_integer_axis(df[a].dropna().tolist())}
    if not counts:
        return None
    best = max(counts, key=lambda a: counts[a])
    return best if counts[best] >= min_values else None


def population_spread(df, axes: list[str], over: str, quantities: list[str]) -> list[Spread]:
    """Each of ``quantities`` over the values of ``over`` (each value's mean over its seeds first), per value
    of the other group axes; ``df`` holds the done and the failed rows."""
    others = [a for a in group_axes(axes) if a != over]
    out = []
    keyed = df.groupby(others, dropna=False, sort=False) if others else [((), df)]
    for key, sub in keyed:
        key = key if isinstance(key, tuple) else (key,)
        done = sub[sub["status"] == "done"]
        failed_members = set(sub.loc[sub["status"] == "failed", over]) - set(done[over])
        for q in quantities:
            rows = done[done["quantity"] == q]
            per_member = rows.groupby(over)["value"].mean()
            v = per_member.to_numpy(float)
            v = v[np.isfinite(v)]
            unit = next((x for x in rows["unit"] if isinstance(x, str) and x), "")
            stats = (float(v.mean()), float(np.std(v, ddof=1)) if v.size > 1 else math.nan, float(v.min()),
                     float(np.median(v)), float(v.max())) if v.size else (math.nan,) * 5
            out.append(Spread(tuple(key), q, unit, int(v.size), len(failed_members), *stats))
    return out
