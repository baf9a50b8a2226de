"""Data files tell the truth about themselves (issue 27, item 6).

A recovered file whose data have a hole says so (status ``recovered``, the hole's span in
``run_end["gaps"]`` and in a ``data_gap`` event), never ``complete``; ``export`` works on
it and states the gap; ``recover`` with nothing to recover fails with one line; ``inspect``
flags a corrupt chunk.
"""

import hashlib
import json

import numpy as np
import pytest
from click.testing import CliRunner
from io_helpers import check_same_as_python, write_run
from mcap.reader import make_reader

from artmouth.cli import main
from artmouth.errors import InputFileError
from artmouth.io import export, open_run, recover

RATE = 25_000.0


def _chunks(path):
    with open(path, "rb") as f:
        return sorted(make_reader(f).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)


def _damaged(tmp_path, src, name, corrupt=(), cut_at_chunk=None):
    """``src``'s bytes with one byte flipped inside the compressed data of each chunk in ``corrupt``
    (indexes), and cut in the middle of chunk ``cut_at_chunk``."""
    chunks = _chunks(src)
    data = bytearray(src.read_bytes())
    for k in corrupt:
        c = chunks[k]
        data[c.chunk_start_offset + c.chunk_length - 50] ^= 0xFF
    if cut_at_chunk is not None:
        c = chunks[cut_at_chunk]
        data = data[: c.chunk_start_offset + c.chunk_length // 2]
    path = tmp_path / name
    path.write_bytes(bytes(data))
    return path


def _missing_span(original, fixed):
    """``(start_s, end_s, samples)`` of the control samples of ``original`` that ``fixed`` lacks."""
    t_all = open_run(original).control_arrays(signals=["target_pa"])["t_s"]
    t_rec = open_run(fixed).control_arrays(signals=["target_pa"])["t_s"]
    missing = np.setdiff1d(t_all, t_rec)
    return float(missing.min()), float(missing.max() + 1 / RATE), len(missing)


def _cli(*args):
    res = CliRunner().invoke(main, [str(a) for a in args])
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    return res.exit_code, res.stdout, [ln for ln in res.stderr.splitlines() if ln.strip()]


def _sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def run4s(tmp_path_factory):
    """A finished 4 s run with sound (control 25 kHz, acoustic 50 kHz), 8 chunks of about 0.2-0.8 s."""
    path = tmp_path_factory.mktemp("gaps") / "run4s.mcap"
    write_run(path, 4.0)
    assert len(_chunks(path)) >= 6
    return path


@pytest.fixture(scope="module")
def holed(run4s, tmp_path_factory):
    """``run4s`` with its third chunk corrupt, and what ``recover`` made of it: (broken, fixed, result)."""
    d = tmp_path_factory.mktemp("holed")
    broken = _damaged(d, run4s, "holed.mcap", corrupt=[2])
    fixed = d / "fixed.mcap"
    return broken, fixed, recover(broken, fixed)


# ------------------------------------------------------------------ recover marks the hole
def test_a_hole_in_a_finished_run_makes_it_recovered_never_complete(run4s, holed):
    _, fixed, res = holed
    start, end, samples = _missing_span(run4s, fixed)
    assert 0 < start < end < 4.0 and samples == round((end - start) * RATE)
    run = open_run(fixed)
    assert run.status == "recovered" and res["status"] == "recovered"
    assert run.run_end["original_status"] == "complete" and run.run_end["recovered"] is True
    gaps = run.run_end["gaps"]
    assert len(gaps) == 1 and res["gaps"] == gaps
    assert gaps[0]["start_s"] == pytest.approx(start, abs=1e-9) and gaps[0]["end_s"] == pytest.approx(end, abs=1e-9)
    assert gaps[0]["control_samples"] == samples and "corrupt chunk" in gaps[0]["cause"]
    # the counts are those of what came back, so the file is consistent with itself
    assert run.run_end["control_samples"] == len(run.control_arrays(signals=["target_pa"])["t_s"])
    assert run.run_end["control_samples"] + samples == open_run(run4s).run_end["control_samples"]


def test_the_gap_is_an_event_in_the_file(holed):
    _, fixed, res = holed
    ev = open_run(fixed).events()
    gap = ev[ev["kind"] == "data_gap"]
    assert len(gap) == 1
    g = res["gaps"][0]
    assert gap["t_s"].iloc[0] == pytest.approx(g["start_s"]) and gap["end_s"].iloc[0] == pytest.approx(g["end_s"])
    t = open_run(fixed).control_arrays(signals=["target_pa"])["t_s"]
    jump = int(np.argmax(np.diff(t)))
    assert t[jump] + 1 / RATE == pytest.approx(g["start_s"]) and t[jump + 1] == pytest.approx(g["end_s"])


def test_a_lost_last_chunk_is_a_gap_up_to_the_recorded_end(run4s, tmp_path):
    broken = _damaged(tmp_path, run4s, "tail.mcap", corrupt=[len(_chunks(run4s)) - 1])
    res = recover(broken, tmp_path / "f.mcap")
    run = open_run(tmp_path / "f.mcap")
    start, end, _ = _missing_span(run4s, tmp_path / "f.mcap")
    assert run.status == "recovered" and end == pytest.approx(4.0)
    assert [(g["start_s"], g["end_s"]) for g in res["gaps"]] == [pytest.approx((start, 4.0))]


def test_a_killed_run_with_a_hole_is_recovered_and_without_one_crashed(run4s, tmp_path):
    holed = _damaged(tmp_path, run4s, "k1.mcap", corrupt=[1], cut_at_chunk=5)
    res = recover(holed, tmp_path / "f1.mcap")
    run = open_run(tmp_path / "f1.mcap")
    assert run.status == "recovered" and run.run_end["original_status"] == "crashed" and len(res["gaps"]) == 1
    clean = _damaged(tmp_path, run4s, "k2.mcap", cut_at_chunk=5)
    res = recover(clean, tmp_path / "f2.mcap")
    run = open_run(tmp_path / "f2.mcap")
    assert run.status == "crashed" and res["gaps"] == [] and run.run_end["gaps"] == []


def test_recover_cli_names_the_gap(run4s, tmp_path):
    broken = _damaged(tmp_path, run4s, "b.mcap", corrupt=[2])
    code, out, err = _cli("recover", broken, tmp_path / "f.mcap")
    assert code == 0 and "status recovered" in out and "1 gap" in out
    assert len(err) == 1 and err[0].startswith("warning: ") and "b.mcap" in err[0] and " s" in err[0]


# ------------------------------------------------------------------ export works and states the gap
def test_export_of_a_recovered_run_works_and_states_the_gap(holed, tmp_path):
    _, fixed, res = holed
    g = res["gaps"][0]
    out = tmp_path / "x.csv"
    code, stdout, err = _cli("export", fixed, "--to", "csv", "-o", out)
    assert code == 0, err
    assert len(err) == 1 and err[0].startswith("warning: ") and str(fixed) in err[0]
    assert f"{g['start_s']:.3f}" in err[0] and f"{g['end_s']:.3f}" in err[0] and "gap" in err[0]
    import pandas as pd

    t = pd.read_csv(out)["t_s"].to_numpy()
    assert len(t) == open_run(fixed).run_end["control_samples"]
    jumps = np.flatnonzero(np.diff(t) > 1.5 / RATE)
    assert len(jumps) == 1 and t[jumps[0] + 1] == pytest.approx(g["end_s"])


def test_export_wav_keeps_the_timeline_with_silence_in_the_gap(holed, tmp_path):
    _, fixed, res = holed
    g = res["gaps"][0]
    out = tmp_path / "x.wav"
    r = export(fixed, "wav", out=out, wav_format="float32")
    # the acoustic hole is the control one, give or take the block a chunk boundary split
    assert len(r["gaps"]) == 1 and abs(r["gaps"][0]["start_s"] - g["start_s"]) <= 0.020001
    assert abs(r["gaps"][0]["end_s"] - g["end_s"]) <= 0.020001
    raw = out.read_bytes()  # float WAV: the data chunk read directly
    data = np.frombuffer(raw[raw.index(b"data") + 8:], "<f4")
    assert len(data) == 4 * 50_000  # the run's length: the gap is not squeezed out
    a, b = round(r["gaps"][0]["start_s"] * 50_000), round(r["gaps"][0]["end_s"] * 50_000)
    assert r["silence_samples"] == b - a == r["gaps"][0]["samples"] and r["rows"] == len(data) - (b - a)
    assert not data[a:b].any() and data[b:b + 1000].any() and data[a - 1000:a].any()
    ac = open_run(fixed).acoustic_arrays()
    assert np.array_equal(data[:a], ac["p_acoustic_pa"][:a]) and np.array_equal(data[b:], ac["p_acoustic_pa"][a:])
    assert ac["t_s"][a] == pytest.approx(b / 50_000)


def test_export_of_a_window_without_the_gap_says_nothing(holed, tmp_path):
    _, fixed, res = holed
    code, _, err = _cli("export", fixed, "--to", "csv", "--end", "0.5", "-o", tmp_path / "x.csv")
    assert code == 0 and err == []


# ------------------------------------------------------------------ nothing to recover
def test_recover_of_a_sound_file_has_nothing_to_recover(run4s, tmp_path):
    before = _sha(run4s)
    fixed = tmp_path / "f.mcap"
    code, out, err = _cli("recover", run4s, fixed)
    assert code == 2 and out == "" and len(err) == 1
    assert err[0].startswith("error: ") and str(run4s) in err[0] and "nothing to recover" in err[0]
    assert not fixed.exists() and not list(tmp_path.glob("*.partial")) and _sha(run4s) == before


@pytest.mark.parametrize("what", ["header only", "every chunk corrupt"])
def test_recover_of_a_file_without_data_has_nothing_to_recover(run4s, tmp_path, what):
    chunks = _chunks(run4s)
    if what == "header only":
        broken = tmp_path / "b.mcap"
        broken.write_bytes(run4s.read_bytes()[: chunks[0].chunk_start_offset + 20])
    else:
        broken = _damaged(tmp_path, run4s, "b.mcap", corrupt=range(len(chunks)))
    before = _sha(broken)
    with pytest.raises(InputFileError, match=r"b.mcap: nothing to recover"):
        recover(broken, tmp_path / "f.mcap")
    code, out, err = _cli("recover", broken, tmp_path / "f.mcap")
    assert code == 2 and len(err) == 1 and err[0].startswith("error: ") and "b.mcap" in err[0]
    assert not (tmp_path / "f.mcap").exists() and not list(tmp_path.glob("f.mcap*")) and _sha(broken) == before


# ------------------------------------------------------------------ inspect flags a corrupt chunk
def test_inspect_flags_a_corrupt_chunk(run4s, holed):
    broken, _, _ = holed
    chunk = _chunks(run4s)[2]
    code, out, err = _cli("inspect", broken)
    assert code == 0
    assert len(err) == 1 and err[0].startswith("warning: ") and str(broken) in err[0]
    assert f"corrupt chunk at offset {chunk.chunk_start_offset}" in err[0] and "artmouth recover" in err[0]
    status = next(ln for ln in out.splitlines() if ln.startswith("status"))
    assert "[1 corrupt chunk]" in status
    code, out, _ = _cli("inspect", broken, "--json")
    d = json.loads(out)
    assert [c["offset"] for c in d["corrupt_chunks"]] == [chunk.chunk_start_offset]
    assert d["corrupt_chunks"][0]["start_s"] == pytest.approx(1.0)


def test_inspect_of_a_sound_and_of_a_recovered_file(run4s, holed):
    code, out, err = _cli("inspect", run4s, "--json")
    assert code == 0 and err == [] and json.loads(out)["corrupt_chunks"] == [] and json.loads(out)["gaps"] == []
    _, fixed, res = holed
    code, out, err = _cli("inspect", fixed)
    assert code == 0 and err == []
    lines = out.splitlines()
    assert next(ln for ln in lines if ln.startswith("status")).split()[1] == "recovered"
    g = res["gaps"][0]
    gap_line = next(ln for ln in lines if ln.startswith("gaps"))
    assert gap_line.split()[1:3] == [f"{g['start_s']:.3f}-{g['end_s']:.3f}", "s"] and g["cause"] in gap_line
    code, out, _ = _cli("inspect", fixed, "--json")
    d = json.loads(out)
    assert d["status"] == "recovered" and d["gaps"] == res["gaps"]


@pytest.mark.node
def test_js_reads_a_recovered_file_with_a_hole(holed):
    _, fixed, _ = holed
    js, run = check_same_as_python(fixed)
    assert run.status == "recovered" and "data_gap" in [e["kind"] for e in js["events"]]


def test_a_campaign_point_run_with_a_corrupt_chunk_end_to_end(tmp_path):
    """A point's MCAP as a campaign writes it (the protocol run a point is): inspect flags the chunk,
    recover marks the hole, export works and says so."""
    from pathlib import Path

    protocol = Path(__file__).parents[1] / "campaign" / "short_ramp.yaml"
    point = tmp_path / "point.mcap"
    res = CliRunner().invoke(main, ["protocol", "run", str(protocol), "-o", str(point), "--quiet"])
    assert res.exit_code == 0, res.output
    chunks = _chunks(point)
    assert len(chunks) >= 3
    broken = _damaged(tmp_path, point, "point_damaged.mcap", corrupt=[1])
    code, out, err = _cli("inspect", broken)
    assert code == 0 and len(err) == 1 and f"corrupt chunk at offset {chunks[1].chunk_start_offset}" in err[0]
    code, _, err = _cli("recover", broken, tmp_path / "fixed.mcap")
    assert code == 0 and len(err) == 1 and "1 gap" in err[0]
    run = open_run(tmp_path / "fixed.mcap")
    assert run.status == "recovered" and run.run_end["original_status"] == "complete"
    code, _, err = _cli("export", tmp_path / "fixed.mcap", "--to", "wav", "-o", tmp_path / "p.wav")
    assert code == 0 and len(err) == 1 and "filled with silence" in err[0]
