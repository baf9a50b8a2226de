"""Periodic regimes of the recorder model by harmonic balance and continuation.

:func:`compute_branches` returns a :class:`Branches` (``.plot()``, ``.to_pandas()``, JSON); see
:mod:`.harmonic_balance` for what is shared with the time-domain kernel, :mod:`.continuation` for the
pseudo-arclength continuation and :mod:`.stability` for Hill's method (docs/branches.md).
"""

from .continuation import ContinuationError
from .diagram import compute_branches, validate_theta_range
from .harmonic_balance import PeriodicModel
from .result import Branch, Branches

__all__ = ["compute_branches", "validate_theta_range", "PeriodicModel", "Branch", "Branches", "ContinuationError"]
