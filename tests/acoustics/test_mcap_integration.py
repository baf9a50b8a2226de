"""End to end through a real MCAP run file (needs artmouth.io's writer and reader)."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from artmouth.commands.analyze import analyze
from artmouth.signals import CONTROL_SIGNALS, SignalBlock

io = pytest.importorskip("artmouth.io")


def test_analyze_mcap_run(synth, tmp_path):
    truth = synth.Truth(whistles=[(3.0, 3.9, 1, -25, "up")])
    rec = synth.ramp(truth, duration_s=24, fs_pm=25_000)
    path = tmp_path / "run.mcap"
    meta = {"instrument": {"fingering": "G4", "geometry": "chamfered", "f1_hz": synth.F1,
                           "mode_frequencies_hz": [synth.F1 * k for k in range(1, 9)],
                           "W_m": synth.W, "rho_kg_m3": synth.RHO}}
    n_blk, ratio = 2500, 2  # 0.1 s blocks; acoustic at twice the control rate
    with io.RunWriter(path, meta) as w:
        for i in range(0, len(rec.mouth_pa), n_blk):
            sl = slice(i, i + n_blk)
            n = len(rec.mouth_pa[sl])
            ctrl = {k: np.zeros(n) for k in CONTROL_SIGNALS}
            ctrl.update(target_pa=rec.target_pa[sl], pm_measured_pa=rec.mouth_pa[sl],
                        pm_true_pa=np.full(n, np.nan))
            w.write_block(SignalBlock(i, 25_000.0, ctrl, i * ratio, 50_000.0,
                                      {"p_acoustic_pa": rec.acoustic_pa[i * ratio:(i + n) * ratio]}))
    out = tmp_path / "out.json"
    res = CliRunner().invoke(analyze, [str(path), "--json", str(out)])
    assert res.exit_code == 0, res.output
    d = json.loads(out.read_text())
    assert d["recording"]["geometry"] == "chamfered" and d["recording"]["f1_hz"] == synth.F1
    got = {(t["direction"], t["from_regime"], t["to_regime"]): t["theta"] for t in d["transitions"]}
    assert abs(got[("up", 1, 2)] - truth.up_12) < 0.1
    assert abs(got[("down", 2, 1)] - truth.down_21) < 0.1
    assert [w["mode"] for w in d["whistle_tones"]] == [1]
