"""The bad-input corpus: every user error ends with one line naming it, a known exit code, no traceback.

Each case runs the command line in this process and, as a fresh process, the real
program (``corpus.both_ways``: every case in the slow tier, a sample in the default one).
``{dir}`` in arguments is the case's scratch directory; ``files`` are
written there first (``@run`` is a valid 1 s run, ``@truncated`` its first half).
"""

import textwrap

import numpy as np
import pytest
from corpus import both_ways, run_bad_input_case

GOOD_PROTOCOL = textwrap.dedent("""\
    version: 1
    instrument: {model: recorder, acoustic: false}
    trajectory:
      - {type: hold, pressure_pa: 100, duration_s: 0.2}
    """)


def proto(extra: str = "", trajectory: str | None = None) -> str:
    text = GOOD_PROTOCOL if trajectory is None else GOOD_PROTOCOL.split("trajectory:")[0] + "trajectory:\n" + trajectory
    return text + extra


CSV_OK_HEADER = "t_s,acoustic,mouth\n"


def csv(rows: int, mouth: float = 100.0, nan_at: int | None = None) -> str:
    t = np.arange(rows) / 50_000
    ac = np.sin(2 * np.pi * 392 * t)
    lines = [CSV_OK_HEADER]
    for k in range(rows):
        a = "nan" if k == nan_at else f"{ac[k]:.6f}"
        lines.append(f"{t[k]:.6f},{a},{mouth}\n")
    return "".join(lines)


CASES = [
    # id, args, files, exit code, substrings of the one error line
    ("regulate negative target", ["regulate", "--target", "-5"], {}, 2, ["target", "-5"]),
    ("regulate NaN target", ["regulate", "--target", "nan"], {}, 2, ["nan"]),
    ("regulate above safety limit", ["regulate", "--target", "7000"], {}, 2, ["7000", "6000"]),
    ("regulate unknown controller", ["regulate", "--target", "10", "--controller", "pid9"], {}, 2, ["pid9"]),
    ("regulate opening above full opening", ["regulate", "--target", "10", "--rig", "{dir}/rig.yaml"],
     {"rig.yaml": "valve: {i_open_ma: 420}\n"}, 2, ["i_open_ma", "420"]),
    ("regulate non-positive volume", ["regulate", "--target", "10", "--rig", "{dir}/rig.yaml"],
     {"rig.yaml": "cavity: {volume_m3: 0}\n"}, 2, ["volume_m3", "0"]),
    ("regulate unknown rig key", ["regulate", "--target", "10", "--rig", "{dir}/rig.yaml"],
     {"rig.yaml": "cavity: {volume: 3e-5}\n"}, 2, ["rig.cavity.volume"]),
    ("regulate missing rig file", ["regulate", "--target", "10", "--rig", "{dir}/none.yaml"], {}, 2, ["none.yaml"]),
    ("protocol missing file", ["protocol", "run", "{dir}/nothing.yaml"], {}, 2, ["nothing.yaml", "not found"]),
    ("protocol invalid YAML", ["protocol", "validate", "{dir}/p.yaml"], {"p.yaml": "version: [1\n"}, 2,
     ["invalid YAML", "line"]),
    ("protocol unknown key", ["protocol", "validate", "{dir}/p.yaml"], {"p.yaml": proto("colour: red\n")}, 2,
     ["colour", "unknown key"]),
    ("protocol wrong type", ["protocol", "validate", "{dir}/p.yaml"],
     {"p.yaml": proto(trajectory="  - {type: hold, pressure_pa: lots, duration_s: 1}\n")}, 2,
     ["trajectory[0].pressure_pa", "lots"]),
    ("protocol negative duration", ["protocol", "validate", "{dir}/p.yaml"],
     {"p.yaml": proto(trajectory="  - {type: ramp, to_pa: 50, duration_s: -1}\n")}, 2,
     ["trajectory[0].duration_s", "-1"]),
    ("protocol above safety", ["protocol", "validate", "{dir}/p.yaml"],
     {"p.yaml": proto("safety: {max_pressure_pa: 50}\n")}, 2, ["100", "50"]),
    ("protocol unknown fault", ["protocol", "validate", "{dir}/p.yaml"],
     {"p.yaml": proto("faults: [{type: meteor, at_s: 0.1}]\n")}, 2, ["faults[0]", "meteor"]),
    ("protocol fault after the end", ["protocol", "validate", "{dir}/p.yaml"],
     {"p.yaml": proto("faults: [{type: valve_stuck, at_s: 9}]\n")}, 2, ["faults[0].at_s", "9"]),
    ("protocol fault without value", ["protocol", "validate", "{dir}/p.yaml"],
     {"p.yaml": proto("faults: [{type: leak, at_s: 0.1}]\n")}, 2, ["faults[0]", "leak needs a value"]),
    ("protocol negative seed", ["protocol", "run", "{dir}/p.yaml", "--seed", "-3", "-o", "{dir}/o.mcap"],
     {"p.yaml": proto()}, 2, ["seed", "-3"]),
    ("protocol unwritable output", ["protocol", "run", "{dir}/p.yaml", "-o", "/proc/artmouth/o.mcap"],
     {"p.yaml": proto()}, 2, ["/proc/artmouth"]),
    ("protocol summary into a missing directory",
     ["protocol", "run", "{dir}/p.yaml", "-o", "{dir}/o.mcap", "--json-summary", "{dir}/no/s.json"],
     {"p.yaml": proto()}, 2, ["json-summary", "does not exist"]),
    ("inspect missing file", ["inspect", "{dir}/none.mcap"], {}, 2, ["none.mcap"]),
    ("inspect junk file", ["inspect", "{dir}/junk.mcap"], {"junk.mcap": b"\x00not an mcap file" * 50}, 2,
     ["junk.mcap"]),
    ("inspect truncated run", ["inspect", "{dir}/t.mcap"], {"t.mcap": "@truncated"}, 2, ["t.mcap", "recover"]),
    ("export unknown signal", ["export", "{dir}/r.mcap", "--to", "csv", "--signals", "pressure", "-o",
                               "{dir}/o.csv"], {"r.mcap": "@run"}, 2, ["pressure"]),
    ("export start after end", ["export", "{dir}/r.mcap", "--to", "csv", "--start", "0.8", "--end", "0.2", "-o",
                                "{dir}/o.csv"], {"r.mcap": "@run"}, 2, ["0.8", "0.2"]),
    ("export unknown format", ["export", "{dir}/r.mcap", "--to", "xls", "-o", "{dir}/o.xls"], {"r.mcap": "@run"},
     2, ["xls"]),
    ("recover missing input", ["recover", "{dir}/none.mcap", "{dir}/fixed.mcap"], {}, 2, ["none.mcap"]),
    ("analyze missing file", ["analyze", "{dir}/none.wav", "--f1", "392", "--W", "0.0045"], {}, 2, ["none.wav"]),
    ("analyze missing f1", ["analyze", "{dir}/r.csv", "--W", "0.0045", "--acoustic-channel", "0",
                            "--mouth-channel", "1"], {"r.csv": csv(5000)}, 2, ["f1"]),
    ("analyze wrong channel", ["analyze", "{dir}/r.wav", "--f1", "392", "--W", "0.0045", "--acoustic-channel",
                               "5", "--mouth-channel", "1"], {"r.wav": "@wav"}, 2, ["channel", "5"]),
    ("analyze too short", ["analyze", "{dir}/r.csv", "--f1", "392", "--W", "0.0045", "--acoustic-channel", "0",
                           "--mouth-channel", "1"], {"r.csv": csv(40)}, 2, ["short"]),
    ("analyze NaN sample", ["analyze", "{dir}/r.csv", "--f1", "392", "--W", "0.0045", "--acoustic-channel", "0",
                            "--mouth-channel", "1"], {"r.csv": csv(5000, nan_at=1234)}, 2, ["NaN"]),
    ("analyze all-zero mouth pressure", ["analyze", "{dir}/r.csv", "--f1", "392", "--W", "0.0045",
                                         "--acoustic-channel", "0", "--mouth-channel", "1"],
     {"r.csv": csv(5000, mouth=0.0)}, 2, ["zero"]),
    ("unknown command", ["blow"], {}, 2, ["blow"]),
    ("unknown option", ["regulate", "--target", "10", "--volume", "3"], {}, 2, ["--volume"]),
]


def test_corpus_is_large_enough():
    assert len(CASES) >= 30


@pytest.mark.parametrize("name,args,files,code,needles,how", both_ways(CASES, [c[0] for c in CASES]))
def test_bad_input(tmp_path, good_run, name, args, files, code, needles, how):
    run_bad_input_case(tmp_path, good_run, args, files, code, needles, how=how)
