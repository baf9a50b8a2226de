"""tools/regime_ends.py: the tables of docs/regime-ends.md are the render of the shipped JSON, read back."""

import importlib.util
import json
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def tool():
    spec = importlib.util.spec_from_file_location("regime_ends", REPO / "tools" / "regime_ends.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def data():
    return json.loads((REPO / "docs" / "regime-ends.json").read_text())


def test_the_docs_tables_are_the_render_of_the_shipped_json(tool, data, tmp_path):
    text = tool.render(data, tmp_path)
    doc = (REPO / "docs" / "regime-ends.md").read_text()
    tables = text.split("\n\nStaircase")[0]
    for table in tables.split("\n\n"):
        assert table.strip() in doc, "regenerate the tables: python tools/regime_ends.py render docs/regime-ends.json"
    assert (tmp_path / "regime_ends_sensitivity.png").stat().st_size > 5000
    assert (tmp_path / "staircase_G4.png").stat().st_size > 5000


def test_every_case_and_quantity_is_in_the_json(tool, data):
    cases = {(c["fingering"], c["geometry"], c["end"]["regime"]) for c in data["cases"]}
    assert cases == {(f, g, r) for f, g in (c.split(":") for c in tool.CASES) for r in (1, 2)}
    for c in data["cases"]:
        assert [r["quantity"] for r in c["sensitivities"]] == list(data["quantities"])
        assert c["end"]["kind"] in ("fold", "period doubling", "Neimark-Sacker", "real multiplier +1 (no fold)")


def test_the_ramp_change_nearest_the_end(tool):
    ramp = {"transitions": [{"direction": "down", "from_regime": 2, "to_regime": 1, "theta": 4.1},
                            {"direction": "down", "from_regime": 2, "to_regime": 1, "theta": 8.70},
                            {"direction": "up", "from_regime": 1, "to_regime": 2, "theta": 10.55}]}
    assert tool.ramp_end(ramp, 2, "down", 8.87)["theta"] == 8.70
    assert tool.ramp_end(ramp, 1, "up", 10.52)["theta"] == 10.55
    assert tool.ramp_end(ramp, 1, "down", 8.87) is None
    assert tool.ramp_end(ramp, 2, "down", 12.0) is None  # none within 1.5
    assert tool.ramp_end(None, 2, "down", 8.0) is None
