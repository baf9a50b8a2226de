import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from corpus import make_good_run  # noqa: E402


@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    """Bytes of a valid 1 s run file."""
    return make_good_run(tmp_path_factory.mktemp("corpus") / "good.mcap")
