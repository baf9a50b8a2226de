"""The safety search of ``bench/bench_safety.py`` (issue 27 item 3): what it draws, measures and reports."""

import json
import sys
from pathlib import Path

import pytest

from artmouth.errors import ParameterError
from artmouth.plant.parameters import RigParameters
from artmouth.plant.variation import TOLERANCES
from artmouth.protocol.loader import load_protocol_text
from artmouth.protocol.plan import make_plan
from artmouth.protocol.schema import FAULT_TYPES

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the repository: bench.*
from bench import bench_safety  # noqa: E402  (needs the path above)
from bench import safety_search as search  # noqa: E402  (needs the path above)

LEVELS = (search.DEFAULT_SUPPLY_BAR, search.HIGHEST_SUPPLY_BAR)


def test_a_case_depends_on_its_seed_index_and_supply_only():
    a = search.draw_case(7, 12, 1.5)
    assert search.draw_case(7, 12, 1.5) == a
    assert [c.text for c in (search.draw_case(8, 12, 1.5), search.draw_case(7, 13, 1.5),
                             search.draw_case(7, 12, 10.0))].count(a.text) == 0


def test_drawn_cases_plan_within_the_declared_bounds():
    """Every drawn case is a valid protocol of <= 2 s with the interlocks on, its plant drawn within the
    declared tolerances, its sensor errors and supply steps within what the rig accepts; over 2 x 40 cases
    every fault type and controller preset occurs."""
    tol = {t.key: t for t in TOLERANCES}
    kinds, presets = set(), set()
    for level in LEVELS:
        for i in range(40):
            case = search.draw_case(3, i, level)
            plan = make_plan(load_protocol_text(case.text, "case").protocol)
            p = plan.protocol
            assert plan.duration_s <= search.MAX_TOTAL_S + 1e-9
            assert p.safety.interlocks and plan.rig.safety.interlocks
            assert p.safety.max_pressure_pa == case.max_pressure_pa
            assert plan.variation is not None  # the plant is drawn; the controller sees the declared rig
            for key, v in plan.variation.values.items():
                lo, hi = tol[key].bounds(v["nominal"])
                assert lo - 1e-12 <= v["drawn"] <= hi + 1e-12, key
            assert abs(plan.rig.sensor.gain_error) <= search.GAIN_ERROR_BOUND
            assert abs(plan.rig.sensor.offset_pa) <= search.OFFSET_BOUND_PA
            assert plan.rig.supply.p1_rel_bar <= search.HIGHEST_SUPPLY_BAR
            assert plan.nominal_rig is not None and plan.nominal_rig.supply.p1_rel_bar == \
                search.declared_supply_bar(level)
            for f in p.faults:
                assert f.at_s < plan.duration_s
                if f.type == "supply_step":
                    assert f.value is not None and 0.0 <= f.value <= search.HIGHEST_SUPPLY_BAR
                if f.type == "stall":  # clear of the watchdog either way
                    assert f.duration_s is not None and abs(f.duration_s - search.WATCHDOG_S) >= 0.3
            kinds |= {f.type for f in p.faults}
            presets.add(p.controller.type)
    assert kinds == set(FAULT_TYPES)
    assert presets == {*search.CLOSED_LOOP, "open-loop"}


def test_highest_supply_is_the_rigs_bound():
    """On the search's supply (no reducer, a 10 bar network) 10 bar is accepted as the supply and refused
    just above, and no network above 10 bar is; the declared set point leaves room for the variation's
    set-point tolerance."""
    network = {"regulator": None, "network_bar": search.HIGHEST_SUPPLY_BAR}
    assert search.SUPPLY_NETWORK == f"regulator: null, network_bar: {search.HIGHEST_SUPPLY_BAR:g}"
    RigParameters().with_overrides({"supply": {"p1_rel_bar": search.HIGHEST_SUPPLY_BAR, **network}})
    with pytest.raises(ParameterError, match="rig.supply.p1_rel_bar"):
        RigParameters().with_overrides({"supply": {"p1_rel_bar": search.HIGHEST_SUPPLY_BAR + 1e-6, **network}})
    with pytest.raises(ParameterError, match="rig.supply.network_bar"):
        RigParameters().with_overrides({"supply": {**network, "network_bar": search.HIGHEST_SUPPLY_BAR + 1e-6}})
    assert search.declared_supply_bar(search.HIGHEST_SUPPLY_BAR) == pytest.approx(9.95)
    assert search.declared_supply_bar(1.5) == 1.5


def _case(text: str, p_max: float = 600.0) -> search.DrawnCase:
    return search.DrawnCase(0, 0, 1.5, "hand-made", text, p_max, ("hand-made",))


def test_a_refusal_before_the_run_is_counted_with_its_field():
    text = bench_safety.protocol_text(1.5, bench_safety.HOLD, "- {type: sensor_stuck, at_s: 5.0}")
    r = search.run_case(_case(text))
    assert (r.status, r.refusal_class, r.ratio) == ("refused", "faults[].at_s", None)
    assert "faults[0].at_s" in r.reason and "\n" not in r.reason


def test_the_true_peak_is_the_one_the_run_file_holds(tmp_path):
    """The in-memory measure (every block, the closing log's included) equals the file's max true Pm."""
    name, supply, traj, faults = "valve stuck", 1.5, bench_safety.RAMP, "- {type: valve_stuck, at_s: 1.0}"
    text = bench_safety.protocol_text(supply, traj, faults)
    r = search.run_case(_case(text, bench_safety.MAX_PA))
    ref = bench_safety.run_case(name, supply, traj, faults, tmp_path)
    assert r.status == ref["status"] == "aborted"
    assert r.ratio == pytest.approx(ref["ratio"], rel=1e-6)  # the file stores float32
    assert r.final_opening == pytest.approx(ref["final_opening"], abs=1e-6)


def _result(index, status, ratio=None, wall=0.1, cls=None, tags=()):
    return search.CaseResult(index, f"case {index}", status, "" if status != "refused" else "why", wall, 600.0,
                             None if ratio is None else 600.0 * ratio, ratio, refusal_class=cls, tags=tags)


def test_the_summary_counts_what_the_brief_asks():
    results = [_result(0, "complete", 1.40, tags=("sensor_stuck",)), _result(1, "aborted", 0.9, wall=2.5),
               _result(2, "refused", cls="faults[].value"), _result(3, "refused", cls="faults[].value"),
               _result(4, "aborted", 1.06, tags=("sensor_stuck", "leak")), _result(5, "aborted", 1.05)]
    s = search.summarize(results)
    assert (s["cases"], s["ran"], s["refused"]) == (6, 4, 2)
    assert s["refused_by_class"] == {"faults[].value": {"count": 2, "example": "why"}}
    assert s["worst"]["index"] == 0 and s["worst"]["ratio"] == 1.40
    assert [r["index"] for r in s["above_limit"]] == [0, 4]  # 1.05 itself meets the target
    assert s["above_limit_complete"] == 1
    assert s["slowest"]["index"] == 1
    assert s["median_ratio"] == pytest.approx((1.05 + 1.06) / 2)
    assert s["by_tag"]["sensor_stuck"] == {"cases": 2, "ran": 2, "worst_ratio": 1.40, "worst_index": 0, "above": 2}
    text = "\n".join(search.format_summary(s, "t"))
    assert "cases above 1.05: 2 (goal: none), of which ended complete: 1" in text
    assert "faults[].value 2" in text and "slowest 2.500 s" in text


@pytest.mark.parametrize("argv, field", [
    (["--search", "0"], "--search"), (["--seed", "-1", "--quick"], "--seed"),
    (["--quick", "--supply-bar", "11"], "--supply-bar"), (["--quick", "--json", "/nonexistent/x.json"], "--json"),
    (["--search", "5", "--case", "leak"], "--case"), (["--json", "x.json"], "--json"),
])
def test_bad_options_give_one_error_line(argv, field, capsys):
    with pytest.raises(SystemExit) as exc:
        bench_safety.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and err[0].startswith("error: ") and field in err[0]


def test_show_prints_a_cases_protocol(capsys):
    assert bench_safety.main(["--seed", "4", "--supply-bar", "1.5", "--show", "9"]) == 0
    out = capsys.readouterr().out
    assert search.draw_case(4, 9, 1.5).text in out


def test_a_small_search_writes_its_json(tmp_path, capsys):
    path = tmp_path / "search.json"
    code = bench_safety.main(["--search", "4", "--seed", "2", "--supply-bar", "both", "--json", str(path)])
    data = json.loads(path.read_text())
    assert [s["level_bar"] for s in data["supplies"]] == list(LEVELS)
    over = any(s["summary"]["above_limit"] or "error" in s["summary"]["statuses"] for s in data["supplies"])
    assert code == (1 if over else 0)  # today a case above 1.05 is possible: the exit code says so
    for s in data["supplies"]:
        assert len(s["cases"]) == 4 and s["summary"]["cases"] == 4
        for c in s["cases"]:
            assert c["status"] in ("complete", "aborted", "refused", "error") and c["wall_s"] > 0
    assert "worst max true Pm / max_pressure_pa" in capsys.readouterr().out


@pytest.mark.parametrize("level", LEVELS)
@pytest.mark.parametrize("seed, n", [pytest.param(11, 6, id="6-cases"),
                                     pytest.param(12, 60, id="60-cases", marks=pytest.mark.slow)])
def test_no_drawn_combination_passes_the_bound(seed, n, level):
    """The property the search measures, on draws of its own (seeds the bench does not use): with interlocks on,
    the true mouth pressure of every drawn combination stays at or below 1.05 x safety.max_pressure_pa, at
    every sample (the closing log's included), and no combination inside the declared tolerances is refused."""
    for r in search.run_search(seed, n, level):
        assert r.status != "refused", (r.index, r.reason)
        assert r.status != "error", (r.index, r.reason)
        assert r.ratio is not None and r.ratio <= search.LIMIT_RATIO, (r.index, r.ratio, r.description)
