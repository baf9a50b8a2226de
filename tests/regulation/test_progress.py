"""The progress line of a run: one line per 10 % when stderr is a file or pipe, one redrawn line on a terminal."""

from __future__ import annotations

import io
import re
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from artmouth.cli import main
from artmouth.engine import progress
from artmouth.engine.progress import ProgressBar
from artmouth.engine.stats import ErrorStats

LINE = re.compile(r"^(?P<label>\S+) \[(?P<bar>[#-]{30})\] +(?P<pct>\d+)% +(?P<t>[\d.]+)/(?P<total>[\d.]+) s  "
                  r"rms error +(?P<rms>[\d.]+|nan) Pa$")


def _stats(*errors: float) -> ErrorStats:
    s = ErrorStats()
    s.add(np.asarray(errors, float))
    return s


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_pipe_gets_one_line_per_tenth_up_to_100_percent():
    out = io.StringIO()
    bar = ProgressBar("ramp", stream=out)
    stats = _stats(3.0, -4.0)  # rms sqrt(12.5) = 3.54 Pa
    for k in range(41):  # every 0.25 s of a 10 s run
        bar(0.25 * k, 10.0, stats)
    bar.close()  # not a terminal: nothing to end
    text = out.getvalue()
    assert "\r" not in text and text.endswith("\n")
    lines = [LINE.match(s) for s in text.splitlines()]
    assert all(lines), text
    assert [int(m["pct"]) for m in lines] == list(range(0, 101, 10))
    assert [m["bar"].count("#") for m in lines] == [3 * k for k in range(11)]
    assert {m["label"] for m in lines} == {"ramp"} and {m["rms"] for m in lines} == {"3.54"}
    assert lines[-1]["bar"] == "#" * 30 and (lines[-1]["t"], lines[-1]["total"]) == ("10.0", "10.0")


def test_past_the_end_and_zero_duration_are_100_percent():
    out = io.StringIO()
    ProgressBar("x", stream=out)(12.0, 10.0, ErrorStats())
    ProgressBar("y", stream=out)(0.0, 0.0, ErrorStats())
    a, b = (LINE.match(s) for s in out.getvalue().splitlines())
    assert a and b
    assert (a["pct"], a["bar"], a["t"], a["rms"]) == ("100", "#" * 30, "12.0", "nan")  # no sample yet: nan
    assert (b["label"], b["pct"], b["bar"]) == ("y", "100", "#" * 30)


def test_a_terminal_gets_one_line_redrawn_at_most_ten_times_a_second(monkeypatch):
    clock = iter([100.0, 100.05, 100.2, 100.21, 100.22])
    monkeypatch.setattr(progress.time, "monotonic", lambda: next(clock))
    term = Terminal()
    writes: list[str] = []
    monkeypatch.setattr(term, "write", writes.append)
    bar = ProgressBar("hold", width=10, stream=term)
    stats = _stats(1.0)
    bar(0.0, 4.0, stats)   # drawn
    bar(1.0, 4.0, stats)   # 50 ms later: skipped
    bar(2.0, 4.0, stats)   # drawn
    bar(4.0, 4.0, stats)   # 10 ms later but done: always drawn
    bar(4.0, 4.0, stats)   # again done: drawn (the last state is never lost)
    bar.close()
    assert [w[:1] for w in writes] == ["\r"] * 4 + ["\n"] and writes[-1] == "\n"
    assert all("\n" not in w for w in writes[:-1])
    assert [w.split("]")[0].split("[")[1] for w in writes[:4]] == ["-" * 10, "#" * 5 + "-" * 5, "#" * 10, "#" * 10]
    assert "100%" in writes[3] and writes[3].startswith("\rhold [")


def test_stderr_is_the_default_stream(capsys):
    bar = ProgressBar("run")
    bar(1.0, 1.0, _stats(2.0))
    bar.close()
    captured = capsys.readouterr()
    assert captured.out == "" and LINE.match(captured.err.rstrip("\n"))
    assert bar.stream is sys.stderr


def test_protocol_run_reports_progress_to_100_percent(tmp_path):
    proto = tmp_path / "hold100.yaml"
    proto.write_text("version: 1\ninstrument: {model: recorder, acoustic: false}\n"
                     "trajectory:\n  - {type: hold, pressure_pa: 100, duration_s: 0.2}\n")
    r = CliRunner().invoke(main, ["protocol", "run", str(proto), "-o", str(tmp_path / "run.mcap")])
    assert r.exit_code == 0, r.output
    lines = [LINE.match(s) for s in r.stderr.splitlines() if s.strip()]
    assert lines and all(lines), r.stderr
    pct = [int(m["pct"]) for m in lines]
    assert pct == sorted(set(pct)) and pct[-1] == 100  # each tenth once, in order, up to the end
    assert {m["label"] for m in lines} == {"hold100"} and lines[-1]["total"] == "0.2"
    # the bar's last rms error is the run's: that of its only segment in the summary
    seg = next(s for s in r.stdout.splitlines() if s.strip().startswith("0:hold"))
    assert float(lines[-1]["rms"]) == pytest.approx(float(seg.split()[2]), abs=0.006)
