"""Every compiled kernel against its own Python source, interpreted (``NUMBA_DISABLE_JIT=1``).

The regulation kernels (the loop, the law, the valve, the armature, the targets, the monitor, the
PIL plant) must give the same bits: they use only +, -, *, / and sqrt, which are correctly rounded
in both. The recorder calls exp, log1p and pow, which numba takes from the C library and numpy
(interpreted) computes with its own routines: they differ in the last bit, and the self-sustained
oscillator carries that difference on, so the recorder's outputs must agree within 1e-6 of their
peak (measured: at most 5e-8 of it over 600 samples). The child's lines are what coverage measures
of the kernels (compiled code is invisible to it).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import kernel_scenarios  # noqa: E402  (needs the path above)

#: the recorder's agreement, relative to each signal's peak (ulp-level differences of exp/log1p/pow)
RECORDER_RTOL = 1e-6


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    out = tmp_path_factory.mktemp("interpreted") / "scenarios.npz"
    import artmouth

    # the child interprets the very sources this process compiled (the tree under test, not an installed copy)
    root = str(Path(artmouth.__file__).resolve().parents[1])
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1",
           "PYTHONPATH": os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])])}
    p = subprocess.run([sys.executable, str(HERE / "kernel_scenarios.py"), str(out)], capture_output=True, text=True,
                       env=env, timeout=600)
    assert p.returncode == 0, p.stderr
    interpreted = dict(np.load(out))
    return kernel_scenarios.run_all(), interpreted


@pytest.mark.subprocess
def test_every_scenario_ran_in_both(both):
    compiled, interpreted = both
    assert set(compiled) == set(interpreted) and len(compiled) >= 30
    assert all(np.all(np.isfinite(v)) for v in compiled.values() if not v.size == 0)


@pytest.mark.subprocess
def test_regulation_kernels_are_their_python_bit_for_bit(both):
    compiled, interpreted = both
    names = [n for n in compiled if not n.startswith("recorder[") and n != "loop[recorder].p_acoustic_pa"]
    assert len(names) >= 25
    for name in names:
        a, b = compiled[name], interpreted[name]
        assert a.shape == b.shape, name
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), \
            f"{name}: first difference at {int(np.argmax(a.view(np.uint64) != b.view(np.uint64)))}"


@pytest.mark.subprocess
def test_recorder_kernel_is_its_python_to_the_last_bits_of_exp(both):
    compiled, interpreted = both
    names = [n for n in compiled if n.startswith("recorder[") or n == "loop[recorder].p_acoustic_pa"]
    assert len(names) >= 11
    for name in names:
        a, b = compiled[name], interpreted[name]
        peak = float(np.max(np.abs(a)))
        assert peak > 0.0, name
        assert float(np.max(np.abs(a - b))) <= RECORDER_RTOL * peak, name
