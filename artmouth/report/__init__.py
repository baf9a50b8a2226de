"""Reports: comparison reports, single-run figures and the paper reproduction.

:mod:`.loaded_run` loads a run with its analysis and regulation quality; :mod:`.compare`
builds the comparison numbers; :mod:`.figures`, :mod:`.html` and :mod:`.pdf` draw and
write them; :mod:`.reproduce` runs the paper's experiments and checks its claims;
:mod:`artmouth.commands.report` holds the click objects ``report`` and ``reproduce``.
"""

from .compare import Comparison, compare
from .loaded_run import RunAnalysis, load_run, load_runs

__all__ = ["Comparison", "RunAnalysis", "compare", "load_run", "load_runs"]
