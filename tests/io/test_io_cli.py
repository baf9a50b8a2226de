"""inspect / export / recover through click's CliRunner."""

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner
from io_helpers import stored
from scipy.io import wavfile

from artmouth.commands.files import export_command, inspect_command, recover_command


def run_cli(cmd, *args):
    return CliRunner().invoke(cmd, [str(a) for a in args], catch_exceptions=False)


def assert_user_error(res, *needles):
    assert res.exit_code == 2, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), res.stderr
    assert "Traceback" not in res.output
    for n in needles:
        assert n in lines[0], (n, lines[0])


def test_inspect_text_and_json(run2s):
    path, _ = run2s
    res = run_cli(inspect_command, path)
    assert res.exit_code == 0, res.output
    out = res.stdout
    assert "status    complete" in out and "duration  2.000 s" in out
    assert "/control" in out and "artmouth.ControlBlock" in out and "25000 Hz" in out and "2000" in out
    assert "instrument:" in out and "protocol.yaml" in out
    d = json.loads(run_cli(inspect_command, path, "--json").stdout)
    assert d["status"] == "complete" and d["duration_s"] == 2.0
    assert {c["topic"]: c["messages"] for c in d["channels"]} == {
        "/control": 100, "/acoustic": 100, "/telemetry": 2000, "/events": 4}
    assert d["metadata"]["instrument"]["W_m"] == 0.0043 and d["run_end"]["status"] == "complete"


def test_export_csv_parquet_window(run2s, tmp_path):
    path, blocks = run2s
    out = tmp_path / "w.csv"
    res = run_cli(export_command, path, "--to", "csv", "--signals", "target_pa,pm_measured_pa",
                  "--start", "0.5", "--end", "1", "-o", out)
    assert res.exit_code == 0 and "12500 rows" in res.stdout
    df = pd.read_csv(out)
    assert list(df.columns) == ["t_s", "target_pa", "pm_measured_pa"] and len(df) == 12500
    assert np.array_equal(df["pm_measured_pa"].to_numpy(np.float32), stored(blocks, "pm_measured_pa")[12500:25000])
    pq = tmp_path / "all.parquet"
    assert run_cli(export_command, path, "--to", "parquet", "-o", pq).exit_code == 0
    df = pd.read_parquet(pq)
    assert len(df) == 50_000 and df["opening"].dtype == np.float32
    assert df["opening"].to_numpy().tobytes() == stored(blocks, "opening").tobytes()
    assert np.array_equal(df["t_s"].to_numpy(), np.arange(50_000) / 25_000)


@pytest.mark.parametrize("fmt", ["pcm16", "float32"])
def test_export_wav(run2s, tmp_path, fmt):
    path, blocks = run2s
    out = tmp_path / "a.wav"
    res = run_cli(export_command, path, "--to", "wav", "--wav-format", fmt, "-o", out)
    assert res.exit_code == 0, res.output
    rate, data = wavfile.read(out)
    p = stored(blocks, "p_acoustic_pa", acoustic=True)
    assert rate == 50_000 and len(data) == len(p)
    if fmt == "float32":
        assert data.dtype == np.float32 and data.tobytes() == p.tobytes()
    else:
        assert data.dtype == np.int16 and "full scale" in res.stdout
        assert abs(int(np.abs(data).max()) - round(0.99 * 32767)) <= 1
        np.testing.assert_allclose(data / np.abs(data).max(), p / np.abs(p).max(), atol=2 / 32767)


def test_recover_command(run2s, tmp_path):
    path, _ = run2s
    data = path.read_bytes()
    broken = tmp_path / "b.mcap"
    broken.write_bytes(data[: len(data) * 2 // 3])
    assert_user_error(run_cli(inspect_command, broken), str(broken), "artmouth recover")
    res = run_cli(recover_command, broken, tmp_path / "f.mcap")
    assert res.exit_code == 0 and "recovered" in res.stdout and "status crashed" in res.stdout
    d = json.loads(run_cli(inspect_command, tmp_path / "f.mcap", "--json").stdout)
    assert d["status"] == "crashed" and d["run_end"]["recovered"] is True


def test_user_errors_are_one_line(run2s, tmp_path):
    path, _ = run2s
    assert_user_error(run_cli(inspect_command, tmp_path / "missing.mcap"), "missing.mcap", "no such file")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"junk" * 10)
    assert_user_error(run_cli(inspect_command, junk), "junk.mcap", "not an MCAP file")
    assert_user_error(run_cli(export_command, path, "--to", "csv", "--signals", "nope", "-o", tmp_path / "x.csv"),
                      "'nope'")
    assert_user_error(run_cli(export_command, path, "--to", "csv", "--start", "2", "--end", "1",
                              "-o", tmp_path / "x.csv"), "start = 2.0", "end")
    assert_user_error(run_cli(export_command, path, "--to", "xls", "-o", tmp_path / "x"), "'xls'")
    assert_user_error(run_cli(export_command, path, "--to", "csv", "-o", tmp_path / "no" / "dir" / "x.csv"),
                      "no/dir/x.csv")
    assert_user_error(run_cli(export_command, path, "--to", "csv", "--start", "50", "-o", tmp_path / "x.csv"),
                      "start = 50.0", "duration")
    assert_user_error(run_cli(export_command, path, "--to", "wav", "--signals", "target_pa,opening",
                              "-o", tmp_path / "x.wav"), "one signal")
    assert_user_error(run_cli(export_command, path, "--to", "csv"), "-o")
    assert_user_error(run_cli(recover_command, tmp_path / "gone.mcap", tmp_path / "f.mcap"), "gone.mcap")
    assert not list(tmp_path.glob("*.part"))


def test_wav_of_silent_run_is_a_user_error(tmp_path):
    from io_helpers import write_run

    p = tmp_path / "silent.mcap"
    write_run(p, 0.2, acoustic_rate_hz=0)
    assert_user_error(run_cli(export_command, p, "--to", "wav", "-o", tmp_path / "x.wav"), "no acoustic")
