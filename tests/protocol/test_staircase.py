"""The staircase trajectory segment: levels, the planner's target and holds, and its bad input."""

import textwrap

import numpy as np
import pytest
from click.testing import CliRunner

from artmouth.cli import main
from artmouth.errors import InputFileError, ParameterError
from artmouth.protocol.loader import load_protocol, load_protocol_text
from artmouth.protocol.plan import make_plan, staircase_holds, staircase_target

HEAD = textwrap.dedent("""\
    version: 1
    instrument: {model: recorder, acoustic: false}
    safety: {max_pressure_pa: 1000, max_rate_pa_s: 100}
    trajectory:
      - {type: ramp, from_pa: 0, to_pa: 100, duration_s: 2}
    """)


def staircase(fields: str) -> str:
    return HEAD + f"  - {{type: staircase, {fields}}}\n"


def seg_of(text):
    return load_protocol_text(text, "p").protocol.trajectory[1]


@pytest.mark.parametrize("sweep,levels", [
    ("up", [100, 105, 110, 115, 120]),
    ("down", [120, 115, 110, 105, 100]),
    ("up_down", [100, 105, 110, 115, 120, 115, 110, 105, 100]),
])
def test_levels_in_playing_order(sweep, levels):
    seg = seg_of(staircase(f"low_pa: 100, high_pa: 120, step_pa: 5, settle_s: 1, hold_s: 0.5, sweep: {sweep}"))
    assert seg.levels() == pytest.approx(levels)


def test_target_holds_each_level_and_moves_between():
    seg = seg_of(staircase("low_pa: 100, high_pa: 110, step_pa: 5, settle_s: 1, hold_s: 0.5, move_s: 0.1"))
    holds = staircase_holds(seg)
    # level k starts at k (1.5 + 0.1) s; its measurement starts settle_s later and lasts hold_s
    starts = np.array([1.0 + k * 1.6 for k in range(5)])
    assert np.array([h[0] for h in holds]) == pytest.approx(starts)
    assert np.array([h[1] - h[0] for h in holds]) == pytest.approx(0.5)
    assert [h[2] for h in holds] == pytest.approx([100, 105, 110, 105, 100])
    tgt = staircase_target(seg)
    assert tgt.duration_s == pytest.approx(5 * 1.5 + 4 * 0.1)
    t = np.array([0.5, 1.45, 1.55, 1.6 + 0.75, 3.2 + 1.0, 7.8])
    assert tgt.at(t) == pytest.approx([100, 100, 102.5, 105, 110, 100])
    # every measurement window sees only its level
    for a, b, level in holds:
        assert tgt.at(np.linspace(a, b, 7)) == pytest.approx(level)


def test_planned_with_the_rest_of_the_trajectory():
    plan = make_plan(load_protocol_text(staircase("low_pa: 100, high_pa: 120, step_pa: 5, settle_s: 1, "
                                                  "hold_s: 1"), "p").protocol)
    assert [s.kind for s in plan.segments] == ["ramp", "staircase"]
    assert plan.duration_s == pytest.approx(2 + 9 * 2.0 + 8 * 0.05)
    assert plan.pressure_range_pa == (0.0, 120.0)


@pytest.mark.parametrize("fields,needles", [
    ("low_pa: 100, high_pa: 120, step_pa: 7, settle_s: 1, hold_s: 1", ["trajectory[1]", "step_pa (7)", "divide"]),
    ("low_pa: 100, high_pa: 120, step_pa: 0, settle_s: 1, hold_s: 1", ["trajectory[1].step_pa", "0"]),
    ("low_pa: 100, high_pa: 120, step_pa: -5, settle_s: 1, hold_s: 1", ["trajectory[1].step_pa", "-5"]),
    ("low_pa: 100, high_pa: 120, step_pa: 40, settle_s: 1, hold_s: 1", ["step_pa (40)", "divide"]),
    ("low_pa: 100, high_pa: 120, step_pa: 5, settle_s: 0, hold_s: 1", ["trajectory[1].settle_s", "0"]),
    ("low_pa: 100, high_pa: 120, step_pa: 5, settle_s: -1, hold_s: 1", ["trajectory[1].settle_s", "-1"]),
    ("low_pa: 100, high_pa: 120, step_pa: 5, settle_s: .nan, hold_s: 1", ["trajectory[1].settle_s"]),
    ("low_pa: 100, high_pa: 120, step_pa: 5, settle_s: 1, hold_s: 0", ["trajectory[1].hold_s", "0"]),
    ("low_pa: 120, high_pa: 100, step_pa: 5, settle_s: 1, hold_s: 1", ["high_pa (100)", "low_pa (120)"]),
    ("low_pa: 100, high_pa: 120, step_pa: 0.001, settle_s: 1, hold_s: 1", ["20001 levels", "2000"]),
    ("low_pa: 100, high_pa: 120, step_pa: 5, settle_s: 1, hold_s: 1, sweep: sideways", ["trajectory[1].sweep"]),
    ("low_pa: 100, high_pa: 120, step_pa: 5, settle_s: 1, hold_s: 1, every_s: 2", ["trajectory[1].every_s"]),
])
def test_bad_step_and_settle_values_are_one_line(fields, needles):
    with pytest.raises(InputFileError) as info:
        load_protocol_text(staircase(fields), "p")
    msg = str(info.value)
    assert "\n" not in msg
    for n in needles:
        assert n in msg, msg


def test_a_move_faster_than_the_safety_rate_is_refused_when_planning():
    text = staircase("low_pa: 100, high_pa: 120, step_pa: 10, settle_s: 1, hold_s: 1, move_s: 0.05")
    with pytest.raises(ParameterError) as info:
        make_plan(load_protocol_text(text, "p").protocol)
    assert "trajectory[1].move_s" in str(info.value) and "0.1 s" in str(info.value)


def test_a_window_shorter_than_a_control_period_is_refused():
    text = staircase("low_pa: 100, high_pa: 120, step_pa: 1, settle_s: 1e-6, hold_s: 1")
    with pytest.raises(ParameterError, match=r"trajectory\[1\]\.settle_s"):
        make_plan(load_protocol_text(text, "p").protocol)


def test_cli_bad_staircase_is_one_error_line_exit_2(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text(staircase("low_pa: 100, high_pa: 120, step_pa: 7, settle_s: 1, hold_s: 1"))
    r = CliRunner().invoke(main, ["protocol", "validate", str(f)])
    assert r.exit_code == 2
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "step_pa (7)" in lines[0]


@pytest.mark.parametrize("name,geometry", [("staircase_G4.yaml", "jetdrive_chamfered"),
                                           ("staircase_G4_straight.yaml", "jetdrive_straight")])
def test_shipped_staircases_bracket_their_heads_thresholds(name, geometry):
    """The shipped staircases span both 1 <-> 2 thresholds of their head (the ramp's, docs/campaigns.md)."""
    p = load_protocol(name).protocol
    assert p.instrument.geometry == geometry
    plan = make_plan(p)
    lo, hi = plan.theta_range()
    seg = p.trajectory[-1]
    assert seg.type == "staircase" and seg.sweep == "up_down"
    from artmouth.instruments.recorder import RecorderModel

    m = RecorderModel(p.instrument.fingering, geometry)
    th = [float(m.theta(v)) for v in (seg.low_pa, seg.high_pa)]
    ends = {"jetdrive_chamfered": (8.75, 10.52), "jetdrive_straight": (7.38, 8.91)}[geometry]
    assert th[0] < ends[0] - 0.2 and th[1] > ends[1] + 0.2
    steps = np.diff([float(m.theta(v)) for v in seg.levels()[:len(seg.levels()) // 2 + 1]])
    assert steps.max() < 0.07  # the resolution the docs state
