"""Bad-input corpus, input hardening (issue 11 point 5): hostile YAML, NaN/inf, unbounded durations, seeds,
output templates.

Each case runs the command line in this process and as a fresh process (see ``corpus.py``) and must end with one
``error:`` line naming the field and the offending value, exit code 2, no traceback, no file changed
and no file written.
"""

import textwrap

import pytest
from corpus import both_ways, run_bad_input_case

GOOD = textwrap.dedent("""\
    version: 1
    instrument: {model: recorder, acoustic: false}
    trajectory:
      - {type: hold, pressure_pa: 100, duration_s: 0.2}
    """)


def proto(extra: str = "", trajectory: str | None = None) -> str:
    text = GOOD if trajectory is None else GOOD.split("trajectory:")[0] + "trajectory:\n" + trajectory
    return text + extra


def seg(body: str) -> str:
    return proto(trajectory=f"  - {{{body}}}\n")


VALIDATE = ["protocol", "validate", "{dir}/p.yaml"]
RUN = ["protocol", "run", "{dir}/p.yaml", "-o", "{dir}/o.mcap", "--quiet"]

#: the later key would raise the limit to 9000 Pa: the file must be refused, not run at either limit
DUPLICATE = proto("safety:\n  max_pressure_pa: 1000\n  max_rate_pa_s: 1000\n  max_pressure_pa: 9000\n")

#: "billion laughs": 9 levels of 9 aliases, 9^9 strings once expanded
BOMB = proto("metadata:\n  l0: &l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]\n" + "".join(
    f"  l{k}: &l{k} [{', '.join([f'*l{k - 1}'] * 9)}]\n" for k in range(1, 9)))

DEEP = proto("metadata:\n  deep: " + "[" * 40 + "]" * 40 + "\n")

BIG = proto("description: |\n" + ("  " + "x" * 99 + "\n") * 11_000)  # 1.1 MB

HUGE_INT = "1" + "0" * 400  # beyond a float

CASES = [
    # id, args, files, exit code, substrings of the one error line
    # --- YAML
    ("duplicate key raising the safety limit", RUN, {"p.yaml": DUPLICATE}, 2,
     ["duplicate key 'max_pressure_pa'", "line 8", "first given at line 6"]),
    ("duplicate key in a rig file", ["regulate", "--target", "10", "--rig", "{dir}/rig.yaml"],
     {"rig.yaml": "safety: {max_pressure_pa: 1000}\nsafety: {max_pressure_pa: 9000}\n"}, 2,
     ["rig.yaml", "duplicate key 'safety'", "line 2"]),
    ("alias bomb", RUN, {"p.yaml": BOMB}, 2, ["p.yaml", "line 6", "anchor &l0 is not allowed"]),
    ("alias in a rig file", ["regulate", "--target", "10", "--rig", "{dir}/rig.yaml"],
     {"rig.yaml": "valve: &v {friction: true}\nsensor: *v\n"}, 2, ["rig.yaml", "anchor &v", "not allowed"]),
    ("deep nesting", VALIDATE, {"p.yaml": DEEP}, 2, ["p.yaml", "line 6", "nesting deeper than 32 levels"]),
    ("oversize file", VALIDATE, {"p.yaml": BIG}, 2, ["p.yaml", "too large", "1048576 bytes"]),
    ("date in a numeric field", VALIDATE, {"p.yaml": seg("type: hold, pressure_pa: 100, duration_s: 2024-01-01")},
     2, ["trajectory[0].duration_s = '2024-01-01'", "valid number"]),
    ("date in a rig override", VALIDATE, {"p.yaml": proto("rig: {overrides: {supply: {p1_rel_bar: 2024-01-01}}}\n")},
     2, ["rig.overrides.supply.p1_rel_bar = '2024-01-01'", "a number"]),
    ("binary in a numeric field", VALIDATE,
     {"p.yaml": seg("type: hold, pressure_pa: !!binary aGVsbG8=, duration_s: 1")}, 2,
     ["line 4", "!!binary is not allowed"]),
    # --- NaN / inf
    ("NaN DAC bits", VALIDATE, {"p.yaml": proto("rig: {overrides: {dac: {bits: .nan}}}\n")}, 2,
     ["rig.overrides.dac.bits = nan", "an integer"]),
    ("inf DAC bits", VALIDATE, {"p.yaml": proto("rig: {overrides: {dac: {bits: .inf}}}\n")}, 2,
     ["rig.overrides.dac.bits = inf", "an integer"]),
    ("NaN amplifier offset", VALIDATE, {"p.yaml": proto("rig: {overrides: {amplifier: {offset_ma: .nan}}}\n")}, 2,
     ["rig.overrides.amplifier.offset_ma = nan", "finite"]),
    ("huge integer rig value", VALIDATE,
     {"p.yaml": proto(f"rig: {{overrides: {{supply: {{p1_rel_bar: {HUGE_INT}}}}}}}\n")}, 2,
     ["rig.overrides.supply.p1_rel_bar", "finite number"]),
    ("NaN controller setting", VALIDATE, {"p.yaml": proto("controller: {settings: {kp_v_per_kpa: .nan}}\n")}, 2,
     ["controller.settings.kp_v_per_kpa = nan", "<= 10000"]),
    ("huge integer controller setting", VALIDATE,
     {"p.yaml": proto(f"controller: {{settings: {{ki_v_per_kpa_s: {HUGE_INT}}}}}\n")}, 2,
     ["controller.settings.ki_v_per_kpa_s", "<= 1e+07"]),
    ("NaN trajectory pressure", VALIDATE, {"p.yaml": seg("type: hold, pressure_pa: .nan, duration_s: 1")}, 2,
     ["trajectory[0].pressure_pa = nan", "finite number"]),
    ("NaN leak area", VALIDATE, {"p.yaml": proto("").replace("{model: recorder, acoustic: false}",
                                                                "{model: leak, leak_area_m2: .nan}")}, 2,
     ["instrument.leak_area_m2 = nan", "finite number"]),
    ("regulate NaN duration", ["regulate", "--target", "10", "--duration", "nan"], {}, 2, ["--duration", "nan"]),
    ("regulate inf ramp start", ["regulate", "--target", "10", "--ramp-from", "inf"], {}, 2, ["--ramp-from", "inf"]),
    ("regulate NaN dither amplitude", ["regulate", "--target", "10", "--dither-amplitude", "nan"], {}, 2,
     ["dither_amplitude_v", "nan"]),
    # --- durations bounded by what the machine can run
    ("1e308 duration", VALIDATE, {"p.yaml": seg("type: hold, pressure_pa: 100, duration_s: 1e308")}, 2,
     ["trajectory[0].duration_s = 1e+308", "86400"]),
    ("1e308 settle timeout", VALIDATE,
     {"p.yaml": proto(trajectory="  - {type: hold, pressure_pa: 100, duration_s: 1}\n"
                                 "  - {type: wait_until_settled, timeout_s: 1e308}\n")}, 2,
     ["trajectory[1].timeout_s = 1e+308", "3600"]),
    ("1e308 fault duration", VALIDATE,
     {"p.yaml": proto("faults: [{type: supply_step, at_s: 0.1, duration_s: 1e308, value: 0.5}]\n")}, 2,
     ["faults[0].duration_s = 1e+308", "86400"]),
    ("1e308 fault time", VALIDATE, {"p.yaml": proto("faults: [{type: valve_stuck, at_s: 1e308}]\n")}, 2,
     ["faults[0].at_s = 1e+308", "86400"]),
    ("long stall", VALIDATE, {"p.yaml": proto("faults: [{type: stall, at_s: 0.1, duration_s: 3600}]\n")}, 2,
     ["faults[0]", "stall's duration_s must be <= 60"]),
    ("trajectory over 24 h", VALIDATE,
     {"p.yaml": proto(trajectory="  - {type: hold, pressure_pa: 100, duration_s: 50000}\n"
                                 "  - {type: hold, duration_s: 50000}\n")}, 2,
     ["trajectory = 100000", "86400"]),
    ("regulate 1e9 s", ["regulate", "--target", "10", "--duration", "1e9"], {}, 2,
     ["--duration = 1000000000.0", "86400"]),
    ("segment shorter than a control period", VALIDATE,
     {"p.yaml": seg("type: hold, pressure_pa: 100, duration_s: 1e-9")}, 2,
     ["trajectory[0].duration_s = 1e-09", "control period", "4e-05"]),
    ("steps shorter than a control period", VALIDATE,
     {"p.yaml": seg("type: steps, levels_pa: [10, 20], step_s: 1e-7")}, 2,
     ["trajectory[0].step_s = 1e-07", "control period"]),
    ("settling window shorter than a control period", VALIDATE,
     {"p.yaml": proto(trajectory="  - {type: hold, pressure_pa: 100, duration_s: 1}\n"
                                 "  - {type: wait_until_settled, window_s: 1e-9}\n")}, 2,
     ["trajectory[1].window_s = 1e-09", "control period"]),
    ("regulate shorter than the control period", ["regulate", "--target", "10", "--duration", "1e-9"], {}, 2,
     ["--duration = 1e-09", "control periods"]),
    # --- seeds
    ("seed 2^64 + 1", VALIDATE, {"p.yaml": proto("seed: 18446744073709551617\n")}, 2,
     ["seed = 18446744073709551617", "9223372036854775807"]),
    ("float seed", VALIDATE, {"p.yaml": proto("seed: 1.5\n")}, 2, ["seed = 1.5", "integer"]),
    ("integral float seed", VALIDATE, {"p.yaml": proto("seed: 1.0\n")}, 2, ["seed = 1.0", "integer"]),
    ("boolean seed", VALIDATE, {"p.yaml": proto("seed: true\n")}, 2, ["seed = True", "integer"]),
    ("regulate seed -1", ["regulate", "--target", "10", "--seed", "-1"], {}, 2,
     ["--seed = -1", "9223372036854775807"]),
    ("regulate seed 2^64 + 1", ["regulate", "--target", "10", "--seed", "18446744073709551617"], {}, 2,
     ["--seed = 18446744073709551617", "9223372036854775807"]),
    ("protocol run seed -1", RUN + ["--seed", "-1"], {"p.yaml": GOOD}, 2, ["seed", "-1"]),
    ("protocol run seed 2^64 + 1", RUN + ["--seed", "18446744073709551617"], {"p.yaml": GOOD}, 2,
     ["seed = 18446744073709551617", "9223372036854775807"]),
    # --- output template
    ("output template attribute", VALIDATE, {"p.yaml": proto("recording: {output: 'runs/{name.__class__}.mcap'}\n")},
     2, ["recording.output = 'runs/{name.__class__}.mcap'", "{name.__class__} is not allowed", "{timestamp}"]),
    ("output template format spec", VALIDATE, {"p.yaml": proto("recording: {output: 'runs/{seed:>99999999}.mcap'}\n")},
     2, ["recording.output", "{seed:>99999999} is not allowed"]),
    ("output template positional", VALIDATE, {"p.yaml": proto("recording: {output: 'runs/{0}.mcap'}\n")}, 2,
     ["recording.output", "{0} is not allowed"]),
    ("output template conversion", VALIDATE, {"p.yaml": proto("recording: {output: 'runs/{name!r}.mcap'}\n")}, 2,
     ["recording.output", "{name!r} is not allowed"]),
    ("output template unknown field", VALIDATE, {"p.yaml": proto("recording: {output: 'runs/{date}.mcap'}\n")}, 2,
     ["recording.output", "{date} is not allowed"]),
]


@pytest.mark.parametrize("name,args,files,code,needles,how", both_ways(CASES, [c[0] for c in CASES]))
def test_bad_input(tmp_path, good_run, name, args, files, code, needles, how):
    run_bad_input_case(tmp_path, good_run, args, files, code, needles, timeout=20 if name == "alias bomb" else 120,
                       how=how)
    written = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*") if p.is_file())
    assert written == sorted(files), f"a failing command wrote {written}"
