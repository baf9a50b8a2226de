"""Test tiers and capabilities for the whole suite.

Tiers (markers declared in ``pyproject.toml``, ``--strict-markers``):

- the default tier, ``python -m pytest``: everything not marked ``slow`` (fast and in-process, with a
  sample of each randomized or process-spawning family);
- the slow tier, ``python -m pytest -m slow``: the rest (every randomized case, every bad input as a
  real process, real-time firmware links waiting out their timeouts, whole campaigns).

Capability markers (``qemu``, ``node``, ``browser``) skip a test, naming the install command, when the
machine lacks the tool, and fail it under ``CI=true`` (``fixtures/capabilities.py``). ``subprocess``
(spawns the command line) and ``realtime`` (waits on wall-clock time) describe a test; they need
nothing beyond Python.
"""

import sys
from pathlib import Path

import pytest

# the shared test fixtures (tests/fixtures) import as `fixtures`
sys.path.insert(0, str(Path(__file__).parent))

from fixtures.capabilities import CAPABILITIES, require  # noqa: E402  (needs the path above)


def pytest_runtest_setup(item: pytest.Item) -> None:
    for marker in item.iter_markers():
        if marker.name in CAPABILITIES:
            require(marker.name)
