"""Fixtures of the io tests."""

import pytest
from io_helpers import write_run


@pytest.fixture(scope="session")
def run2s(tmp_path_factory):
    """A synthetic 2 s run written once per session: (path, blocks written)."""
    path = tmp_path_factory.mktemp("run") / "run2s.mcap"
    blocks = write_run(path, 2.0)
    return path, blocks
