"""Helpers of the io tests: synthetic runs and the TypeScript reader (fixtures in ``conftest.py``)."""

from __future__ import annotations

import hashlib
import json
import subprocess
from pathlib import Path

import numpy as np
from fixtures.capabilities import require
from fixtures.synthetic_blocks import synthetic_blocks

from artmouth.io import RunWriter, open_run

METADATA = {
    "protocol": {"name": "ramp_test", "version": 1,
                 "segments": [{"kind": "ramp", "from_pa": 200, "to_pa": 2000, "duration_s": 1.0}]},
    "rig": {"preset": "sim"},
    "instrument": {
        "fingering": "G4",
        "geometry": {"channel": "chamfered", "W_m": 0.0043},
        "f1_hz": 392.0,
        "mode_frequencies_hz": [392.0, 790.5, 1190.0],
        "W_m": 0.0043,
        "rho_kg_m3": 1.2,
    },
    "controller": {"type": "pi", "ki": 0.8},
    "software_version": "0.1.0",
    "seed": 1234,
    "start_time": "2026-01-01T00:00:00+00:00",
}
START_NS = 1_767_225_600_000_000_000


def write_run(path, duration_s=2.0, acoustic_rate_hz=50_000.0, block_s=0.02, seed=0, events=True, finish="complete",
              **kw):
    """Write a synthetic run; return the list of blocks written."""
    blocks = list(synthetic_blocks(duration_s, block_s=block_s, acoustic_rate_hz=acoustic_rate_hz, seed=seed))
    w = RunWriter(path, METADATA, {"protocol.yaml": b"name: ramp_test\nversion: 1\n"}, start_ns=START_NS, **kw)
    for i, b in enumerate(blocks):
        w.write_block(b)
        if events and i % 25 == 0:
            w.write_event("segment_start", b.start_index / b.control_rate_hz, segment=i // 25,
                          target_pa=float(b.control["target_pa"][0]))
    if finish:
        w.finish(finish, "" if finish == "complete" else "test")
    return blocks


def stored(blocks, name, acoustic=False):
    """What the file must hold for ``name``: the written values as float32."""
    src = [b.acoustic[name] if acoustic else b.control[name] for b in blocks]
    return np.concatenate(src).astype(np.float32)


# ---- the TypeScript @mcap/core reader (the one Foxglove uses) ----
JS = Path(__file__).parent / "js"
SCRIPT = JS / "read_mcap.js"


def _need_node():
    require("node")


def read_js(path) -> dict:
    _need_node()
    res = subprocess.run(["node", str(SCRIPT), str(path)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    return json.loads(res.stdout)


def sha(a, dtype=np.float32):
    return hashlib.sha256(np.ascontiguousarray(a, dtype).tobytes()).hexdigest()


def check_same_as_python(path):
    js = read_js(path)
    run = open_run(path)
    counts = {c.topic: c.messages for c in run.channels() if c.messages}
    assert js["counts"] == counts
    assert js["stream_counts"] == counts and js["stream_done"] is True
    assert js["statistics_counts"] == counts
    assert all(js["protobufjs_agrees"].values()) and js["monotonic"]
    ctrl = run.control_arrays()
    d = js["digests"]["/control"]
    for name in run.signals("/control"):
        assert d[name] == {"n": len(ctrl[name]), "sha256": sha(ctrl[name])}, name
    tel = run.telemetry()
    for name in tel.columns:
        dt = np.float64 if name == "t_s" else np.float32
        assert js["digests"]["/telemetry"][name]["sha256"] == sha(tel[name].to_numpy(), dt), name
    if "/acoustic" in counts:
        ac = run.acoustic_arrays()
        assert js["digests"]["/acoustic"]["p_acoustic_pa"] == {
            "n": len(ac["p_acoustic_pa"]), "sha256": sha(ac["p_acoustic_pa"])}
    ev = run.events()
    assert [e["kind"] for e in js["events"]] == ev["kind"].tolist()
    assert {k: json.loads(v) for k, v in js["metadata"]["run"].items()} == run.metadata
    assert js["metadata"]["run_end"] and json.loads(js["metadata"]["run_end"]["status"]) == run.status
    return js, run


