"""Fixtures of the acoustics tests; the signal generators live in ``synthetic.py``."""

import importlib.util
import sys
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location("acoustics_synthetic", Path(__file__).with_name("synthetic.py"))
assert _spec is not None and _spec.loader is not None
synthetic = importlib.util.module_from_spec(_spec)
sys.modules["acoustics_synthetic"] = synthetic  # dataclasses look their module up there
_spec.loader.exec_module(synthetic)


@pytest.fixture
def synth():
    """Namespace of the synthetic-recording generators."""
    return synthetic.namespace()
