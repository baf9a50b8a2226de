"""Input hardening of the YAML loader, the protocol schema and planning (issue 11 point 5)."""

import math
import textwrap

import pytest

from artmouth.errors import InputFileError, ParameterError
from artmouth.paths import protocols_dir
from artmouth.protocol.loader import load_protocol, load_protocol_text
from artmouth.protocol.plan import make_plan
from artmouth.protocol.schema import MAX_DURATION_S, MAX_SETTLE_TIMEOUT_S, MAX_STALL_S
from artmouth.regulate.settings import controller_preset
from artmouth.rig import RigParameters
from artmouth.rng import SEED_MAX, check_seed, new_state
from artmouth.yamlio import MAX_BYTES, MAX_DEPTH, load_yaml, parse_yaml

GOOD = textwrap.dedent("""\
    version: 1
    instrument: {model: recorder, acoustic: false}
    trajectory:
      - {type: hold, pressure_pa: 100, duration_s: 0.2}
    """)


def proto(extra="", segment=None):
    text = GOOD if segment is None else GOOD.split("trajectory:")[0] + f"trajectory:\n  - {{{segment}}}\n"
    return text + extra


def refused(text, *needles, exc=InputFileError):
    """The protocol text is refused (at load or at planning) with one line holding every needle."""
    with pytest.raises(exc) as info:
        make_plan(load_protocol_text(text, "p").protocol)
    msg = str(info.value)
    assert "\n" not in msg
    for needle in needles:
        assert needle in msg, msg
    return msg


# ---------------------------------------------------------------- YAML
def test_duplicate_key_is_an_error_naming_key_and_lines():
    with pytest.raises(InputFileError, match=r"f: invalid YAML at line 3, column 3: duplicate key 'max_pressure_pa' "
                                             r"\(first given at line 2\)"):
        parse_yaml("safety:\n  max_pressure_pa: 1000\n  max_pressure_pa: 9000\n", "f")
    with pytest.raises(InputFileError, match="duplicate key 'a'"):
        parse_yaml("{a: 1, b: 2, a: 3}", "f")
    with pytest.raises(InputFileError, match="duplicate key 1.0"):  # the same key to Python
        parse_yaml("1: a\n1.0: b\n", "f")


def test_same_key_in_different_mappings_is_fine():
    assert parse_yaml("a: {x: 1}\nb: {x: 2}\nc: [{x: 3}, {x: 4}]\n") == {"a": {"x": 1}, "b": {"x": 2},
                                                                          "c": [{"x": 3}, {"x": 4}]}


@pytest.mark.parametrize("text,needle", [
    ("a: &x 1\nb: 2\n", "anchor &x is not allowed"),
    ("a: &x [1]\nb: *x\n", "anchor &x is not allowed"),
    ("b: *x\n", "x"),  # an alias without its anchor: refused either way
    ("a: {<<: {b: 1}}\n", "merge key << is not allowed"),
])
def test_anchors_aliases_and_merge_keys_are_refused(text, needle):
    with pytest.raises(InputFileError, match="invalid YAML at line") as info:
        parse_yaml(text, "f")
    assert needle in str(info.value)


def test_alias_bomb_fails_at_the_first_anchor():
    bomb = "l0: &l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
        f"l{k}: &l{k} [{', '.join([f'*l{k - 1}'] * 9)}]\n" for k in range(1, 12))
    with pytest.raises(InputFileError, match="line 1, column 5: anchor &l0"):
        parse_yaml(bomb, "f")


def test_nesting_is_bounded():
    ok = "[" * MAX_DEPTH + "]" * MAX_DEPTH
    assert parse_yaml(ok) is not None
    with pytest.raises(InputFileError, match=f"nesting deeper than {MAX_DEPTH} levels"):
        parse_yaml("[" * (MAX_DEPTH + 1) + "]" * (MAX_DEPTH + 1), "f")
    block = "a:\n" + "".join("  " * k + f"k{k}:\n" for k in range(1, MAX_DEPTH + 2))
    with pytest.raises(InputFileError, match="nesting deeper"):
        parse_yaml(block, "f")
    with pytest.raises(InputFileError, match="nesting deeper"):  # far beyond Python's recursion limit
        parse_yaml("[" * 100_000, "f")


def test_size_is_bounded(tmp_path):
    assert MAX_BYTES == 1 << 20
    text = "a: '" + "x" * (MAX_BYTES - 10) + "'\n"
    assert len(parse_yaml(text)["a"]) == MAX_BYTES - 10
    with pytest.raises(InputFileError, match=f"too large \\(at most {MAX_BYTES} bytes\\)"):
        parse_yaml(text + "b: " + "y" * 20 + "\n", "f")
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * MAX_BYTES + "\n")
    with pytest.raises(InputFileError, match=f"big.yaml: file too large .*{MAX_BYTES} bytes"):
        load_yaml(big)


def test_dates_stay_strings_and_other_types_are_refused():
    assert parse_yaml("d: 2024-01-01\nt: 2001-12-14 21:59:43.10 -5\n") == {"d": "2024-01-01",
                                                                         "t": "2001-12-14 21:59:43.10 -5"}
    for tag in ("binary aGVsbG8=", "set {a, b}", "omap [a: 1]", "pairs [a: 1]", "timestamp 2024-01-01"):
        with pytest.raises(InputFileError, match=f"!!{tag.split()[0]} is not allowed"):
            parse_yaml(f"x: !!{tag}\n", "f")
    with pytest.raises(InputFileError, match="mapping key must be a plain value"):
        parse_yaml("[1, 2]: a\n", "f")


def test_yaml_numbers_unchanged():
    assert parse_yaml("a: 30e-6\nb: 1.5\nc: 7\nd: .nan\ne: -.inf\nf: '2'\n")["a"] == 30e-6
    d = parse_yaml("d: .nan\ne: -.inf\n")
    assert math.isnan(d["d"]) and d["e"] == -math.inf


def test_shipped_protocols_still_validate():
    files = sorted(protocols_dir().glob("*.yaml"))
    assert files
    for f in files:
        make_plan(load_protocol(f).protocol)


# ---------------------------------------------------------------- NaN / inf
@pytest.mark.parametrize("extra,needles", [
    ("rig: {overrides: {dac: {bits: .nan}}}\n", ["rig.overrides.dac.bits = nan", "an integer"]),
    ("rig: {overrides: {dac: {bits: -.inf}}}\n", ["rig.overrides.dac.bits = -inf", "an integer"]),
    ("rig: {overrides: {amplifier: {offset_ma: .nan}}}\n", ["rig.overrides.amplifier.offset_ma = nan", "finite"]),
    ("rig: {overrides: {amplifier: {i_max_ma: .inf}}}\n", ["rig.overrides.amplifier.i_max_ma = inf", "finite"]),
    ("rig: {overrides: {valve: {i_open_slope_ma_per_bar: .nan}}}\n",
     ["rig.overrides.valve.i_open_slope_ma_per_bar = nan"]),
    ("rig: {overrides: {valve: {p1_ref_rel_bar: .nan}}}\n", ["rig.overrides.valve.p1_ref_rel_bar = nan"]),
    ("rig: {overrides: {supply: {p1_rel_bar: " + "9" * 400 + "}}}\n", ["rig.overrides.supply.p1_rel_bar",
                                                                       "finite number"]),
    ("controller: {settings: {beta: .nan}}\n", ["controller.settings.beta = nan"]),
    ("controller: {settings: {kp_v_per_kpa: " + "9" * 400 + "}}\n", ["controller.settings.kp_v_per_kpa"]),
])
def test_rig_and_controller_refuse_nan_inf_and_huge(extra, needles):
    refused(proto(extra), *needles, exc=ParameterError)


@pytest.mark.parametrize("segment,field", [
    ("type: hold, pressure_pa: .nan, duration_s: 1", "trajectory[0].pressure_pa = nan"),
    ("type: ramp, to_pa: .inf, duration_s: 1", "trajectory[0].to_pa = inf"),
    ("type: steps, levels_pa: [10, .nan], step_s: 1", "trajectory[0].levels_pa[1] = nan"),
    ("type: up_down_ramp, low_pa: 0, high_pa: 10, up_s: .nan, down_s: 1", "trajectory[0].up_s = nan"),
    ("type: hold, pressure_pa: 10, duration_s: .inf", "trajectory[0].duration_s = inf"),
])
def test_protocol_fields_refuse_nan_inf(segment, field):
    refused(proto(segment=segment), field, "finite number")


def test_every_float_of_the_schema_refuses_nan():
    refused(proto("recording: {block_ms: .nan}\n"), "recording.block_ms = nan", "finite")
    refused(proto("safety: {stuck_sensor_s: .nan}\n"), "safety.stuck_sensor_s = nan", "finite")
    refused(proto("command: [{type: chirp, bias_v: 1, amplitude_v: .nan, f0_hz: 1, f1_hz: 2, duration_s: 0.1}]\n"),
            "command[0].chirp.amplitude_v = nan", "finite")


def test_rig_parameters_direct():
    with pytest.raises(ParameterError, match="rig.dac.bits = nan"):
        RigParameters().with_overrides({"dac": {"bits": float("nan")}})
    with pytest.raises(ParameterError, match="rig.amplifier.offset_ma = inf"):
        RigParameters().with_overrides({"amplifier": {"offset_ma": math.inf}})
    assert RigParameters().with_overrides({"dac": {"bits": 12.0}}).dac.bits == 12
    with pytest.raises(ParameterError, match="rig.dac.bits = 12.5"):
        RigParameters().with_overrides({"dac": {"bits": 12.5}})


def test_controller_settings_direct():
    with pytest.raises(ParameterError, match="controller.ki_v_per_kpa_s"):
        controller_preset("fixed", ki_v_per_kpa_s=10**400)
    with pytest.raises(ParameterError, match="controller.kp_v_per_kpa = -inf"):
        controller_preset("fixed", kp_v_per_kpa=-math.inf)
    assert controller_preset("fixed", kp_v_per_kpa=2).kp_v_per_kpa == 2


# ---------------------------------------------------------------- durations
def test_duration_bounds():
    assert MAX_DURATION_S == 86_400 and MAX_SETTLE_TIMEOUT_S == 3600 and MAX_STALL_S == 60
    refused(proto(segment="type: hold, pressure_pa: 10, duration_s: 1e308"), "trajectory[0].duration_s = 1e+308",
            "less than or equal to 86400")
    refused(proto(segment="type: up_down_ramp, low_pa: 0, high_pa: 10, up_s: 1, down_s: 86401"),
            "trajectory[0].down_s = 86401")
    refused(proto("faults: [{type: leak, at_s: 0.1, duration_s: 1e308, value: 1e-6}]\n"),
            "faults[0].duration_s = 1e+308")
    refused(proto("faults: [{type: sensor_stuck, at_s: 1e308}]\n"), "faults[0].at_s = 1e+308")
    refused(proto("faults: [{type: stall, at_s: 0.1, duration_s: 61}]\n"), "faults[0]:",
            "stall's duration_s must be <= 60 wall s, got 61")
    text = GOOD.split("trajectory:")[0] + "trajectory:\n" + "".join(
        "  - {type: hold, pressure_pa: 10, duration_s: 43200}\n" for _ in range(2))
    make_plan(load_protocol_text(text).protocol)  # exactly 24 h: allowed
    refused(text + "  - {type: wait_until_settled, timeout_s: 1}\n", "trajectory = 86401", "<= 86400 s",
            exc=ParameterError)


def test_settle_bounds():
    base = GOOD + "  - {type: wait_until_settled, %s}\n"
    refused(base % "timeout_s: 1e308", "trajectory[1].timeout_s = 1e+308", "3600")
    refused(base % "timeout_s: 3601", "trajectory[1].timeout_s = 3601")
    refused(base % "window_s: 2, timeout_s: 1", "trajectory[1]:", "window_s (2 s) must be <= timeout_s (1 s)")
    make_plan(load_protocol_text(base % "window_s: 1, timeout_s: 3600").protocol)


@pytest.mark.parametrize("segment,field", [
    ("type: hold, pressure_pa: 10, duration_s: 1e-9", "trajectory[0].duration_s = 1e-09"),
    ("type: ramp, to_pa: 0, duration_s: 3.9e-5", "trajectory[0].duration_s = 3.9e-05"),
    ("type: steps, levels_pa: [10, 20], step_s: 1e-7", "trajectory[0].step_s = 1e-07"),
    ("type: up_down_ramp, low_pa: 0, high_pa: 0.001, up_s: 1, down_s: 1e-6", "trajectory[0].down_s = 1e-06"),
])
def test_segment_shorter_than_a_control_period(segment, field):
    refused(proto(segment=segment), field, ">= one control period (4e-05 s at 25000 Hz)", exc=ParameterError)


def test_control_period_follows_the_rig_and_one_period_is_enough():
    make_plan(load_protocol_text(proto(segment="type: hold, pressure_pa: 10, duration_s: 4e-5")).protocol)
    slow = proto("rig: {overrides: {loop: {control_rate_hz: 10000}}}\n",
                 segment="type: hold, pressure_pa: 10, duration_s: 5e-5")
    refused(slow, "trajectory[0].duration_s = 5e-05", "0.0001 s at 10000 Hz", exc=ParameterError)
    refused(GOOD + "  - {type: wait_until_settled, window_s: 1e-9}\n", "trajectory[1].window_s = 1e-09",
            exc=ParameterError)


# ---------------------------------------------------------------- seeds
def test_seed_range_in_one_place():
    assert SEED_MAX == 2**63 - 1
    assert check_seed("s", 0) == 0 and check_seed("s", SEED_MAX) == SEED_MAX
    for bad in (-1, SEED_MAX + 1, 2**64 + 1, 1.5, 1.0, True, "3", None):
        with pytest.raises(ParameterError, match="s = .* is invalid: allowed an integer in 0 .. 9223372036854775807"):
            check_seed("s", bad)
    with pytest.raises(ParameterError, match="seed"):
        new_state(2**64 + 1)  # would be seed 1's stream
    assert list(new_state(SEED_MAX)) != list(new_state(0))


@pytest.mark.parametrize("value,needle", [
    ("18446744073709551617", "less than or equal to 9223372036854775807"),
    ("-1", "greater than or equal to 0"),
    ("1.5", "valid integer"),
    ("1.0", "valid integer"),
    ("true", "valid integer"),
    ("'7'", "valid integer"),
])
def test_protocol_seed(value, needle):
    refused(proto(f"seed: {value}\n"), "seed = ", needle)


def test_largest_seed_is_accepted():
    assert load_protocol_text(proto(f"seed: {SEED_MAX}\n")).protocol.seed == SEED_MAX


# ---------------------------------------------------------------- output template
@pytest.mark.parametrize("template", ["runs/{name}_{timestamp}.mcap", "{seed}.mcap", "out/{name}-{seed}-{{x}}.mcap",
                                      "plain.mcap"])
def test_output_template_allowed(template):
    assert load_protocol_text(proto(f"recording: {{output: '{template}'}}\n")).protocol.recording.output == template


@pytest.mark.parametrize("template,needle", [
    ("{name.__class__}.mcap", "field {name.__class__} is not allowed"),
    ("{seed:>99999999}.mcap", "field {seed:>99999999} is not allowed"),
    ("{0}.mcap", "field {0} is not allowed"),
    ("{}.mcap", "field {} is not allowed"),
    ("{name[0]}.mcap", "field {name[0]} is not allowed"),
    ("{name!r}.mcap", "field {name!r} is not allowed"),
    ("{seed:{name}}.mcap", "is not allowed"),
    ("{user}.mcap", "field {user} is not allowed"),
    ("{name.mcap", "expected '}' before end of string"),
    ("name}.mcap", "Single '}'"),
    ("  ", "empty"),
])
def test_output_template_refused(template, needle):
    msg = refused(proto(f"recording: {{output: '{template}'}}\n"), "p: recording.output = ", needle)
    assert "allowed a file name template using only {name}, {timestamp}, {seed}" in msg


def test_long_values_are_cut_in_error_lines():
    msg = refused(proto(f"recording: {{output: '{{x}}{'y' * 500}'}}\n"), "recording.output = '{x}yyy")
    assert len(msg) < 400 and "..." in msg
