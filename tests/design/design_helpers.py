"""Shared, cached data for the design tests (imported by name; no conftest imports)."""

from __future__ import annotations

import functools

from artmouth.experiments import identification as ex
from artmouth.plant.parameters import RigParameters

RIG = RigParameters()
QUIET = RIG.with_overrides({"sensor": {"noise": False}})


@functools.cache
def experiment_run(kind: str, index: int = 0, seed: int = 3) -> ex.ExperimentRun:
    """The (noisy) simulated run of an identification experiment, computed once per session."""
    return ex.EXPERIMENTS[kind](RIG)[index].run(RIG, seed=seed)


def rel_err(est: float, true: float) -> float:
    return abs(est / true - 1.0)
