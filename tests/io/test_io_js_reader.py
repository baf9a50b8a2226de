"""The TypeScript @mcap/core reader (the one Foxglove uses) reads our files.

Skipped only when CI is unset and tests/io/js/node_modules is absent
(``npm install --prefix tests/io/js``); under CI=true it must run.
"""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from io_helpers import METADATA, _need_node, check_same_as_python, sha, write_run

from artmouth.io import recover

#: every test here reads files with the TypeScript @mcap/core reader
pytestmark = pytest.mark.node


def test_js_reads_a_complete_run(run2s):
    path, blocks = run2s
    js, run = check_same_as_python(path)
    assert js["counts"] == {"/control": 100, "/acoustic": 100, "/telemetry": 2000, "/events": 4}
    # and the JS digests equal the digests of what was written
    written = np.concatenate([b.control["command_v"] for b in blocks])
    assert js["digests"]["/control"]["command_v"]["sha256"] == sha(written)
    assert js["schemas"]["/control"] == "artmouth.ControlBlock"
    assert js["attachments"][0]["name"] == "protocol.yaml"
    assert json.loads(js["metadata"]["run"]["instrument"]) == METADATA["instrument"]


def test_js_reads_recovered_and_interrupted_runs(tmp_path):
    path = tmp_path / "r.mcap"
    write_run(path, 4.0, acoustic_rate_hz=0.0)
    data = path.read_bytes()
    (tmp_path / "b.mcap").write_bytes(data[: len(data) // 2])
    recover(tmp_path / "b.mcap", tmp_path / "f.mcap")
    js, run = check_same_as_python(tmp_path / "f.mcap")
    assert run.status == "crashed" and js["counts"]["/control"] > 0


SIGINT_CHILD = """
import signal, sys
from artmouth.io import RunWriter
from fixtures.synthetic_blocks import synthetic_blocks
stop = []
signal.signal(signal.SIGINT, lambda *a: stop.append(1))  # only a flag, as the engine does
w = RunWriter(sys.argv[1], {"seed": 9})
n = 0
for i, b in enumerate(synthetic_blocks(600.0, acoustic_rate_hz=50000.0)):
    if stop:
        break
    w.write_block(b)
    n += b.n
    if i == 30:
        print("running", flush=True)
w.finish("interrupted" if stop else "complete", "SIGINT")
print(n, flush=True)
"""


@pytest.mark.subprocess
@pytest.mark.parametrize("delay_blocks", [0, 1])
def test_sigint_gives_a_valid_interrupted_file(tmp_path, delay_blocks):
    _need_node()
    path = tmp_path / f"sigint{delay_blocks}.mcap"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}  # the tests' fixtures
    p = subprocess.Popen([sys.executable, "-c", SIGINT_CHILD, str(path)], stdout=subprocess.PIPE, text=True, env=env)
    assert p.stdout.readline().strip() == "running"
    if delay_blocks:
        import time

        time.sleep(0.3)
    p.send_signal(signal.SIGINT)
    written = int(p.stdout.readline())
    assert p.wait(60) == 0
    js, run = check_same_as_python(path)
    assert run.status == "interrupted"
    assert len(run.control_arrays(signals=["target_pa"])["t_s"]) == written  # all blocks up to the interruption
