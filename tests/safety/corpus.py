"""Shared machinery of the bad-input corpora (``test_bad_input_*.py``).

A case runs the command line either in this process (click's ``CliRunner`` on the
``artmouth`` group: the default tier) or as the real program in a fresh process
(``python -m artmouth.cli ...``: every case in the slow tier, a sample of
:data:`PROCESS_SAMPLE_EVERY` in the default one; see :func:`both_ways`).
``{dir}`` in arguments is the case's scratch directory; ``files`` are written there
first (``@run`` is a valid 1 s run, ``@truncated`` its first half, ``@wav`` a
two-channel WAV). The contract: one ``error:`` line on stderr, the expected exit
code, no traceback, and every file that existed before unchanged.
"""

import hashlib
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner
from fixtures.synthetic_blocks import synthetic_blocks
from scipy.io import wavfile

from artmouth.io import RunWriter


def make_good_run(path):
    w = RunWriter(path, {"instrument": {"fingering": "G4", "f1_hz": 392.0, "W_m": 0.0045}})
    for b in synthetic_blocks(1.0, block_s=0.02):
        w.write_block(b)
    w.finish("complete")
    return path.read_bytes()


def materialise(directory, files, good_run):
    for name, content in files.items():
        path = directory / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if content == "@run":
            path.write_bytes(good_run)
        elif content == "@truncated":
            path.write_bytes(good_run[: len(good_run) // 2])
        elif content == "@wav":
            t = np.arange(20_000) / 50_000
            wavfile.write(path, 50_000, np.stack([np.sin(2 * np.pi * 392 * t), np.full(t.size, 0.1)], 1)
                          .astype(np.float32))
        elif isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content)


def _snapshot(directory):
    return {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(directory.rglob("*")) if p.is_file()}


#: every this many cases of a corpus, the real program runs in the default tier too (the rest: slow tier)
PROCESS_SAMPLE_EVERY = 10


def both_ways(cases: list, ids: list[str]) -> list:
    """``pytest.param``s of every case twice: ``in-process`` (default tier) and ``process`` (a fresh
    interpreter; marked ``subprocess``, and ``slow`` except one case in :data:`PROCESS_SAMPLE_EVERY`)."""
    params = []
    for k, (case, name) in enumerate(zip(cases, ids, strict=True)):
        params.append(pytest.param(*case, "in-process", id=f"{name}-in-process"))
        marks = [pytest.mark.subprocess] + ([] if k % PROCESS_SAMPLE_EVERY == 0 else [pytest.mark.slow])
        params.append(pytest.param(*case, "process", id=f"{name}-process", marks=marks))
    return params


def _run_in_process(argv: list[str]) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of the ``artmouth`` group called in this process."""
    from artmouth.cli import main

    result = CliRunner().invoke(main, argv)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        import traceback

        assert result.exc_info is not None  # set whenever result.exception is
        tb = "".join(traceback.format_exception(*result.exc_info))
        raise AssertionError(f"the command raised instead of printing one error line:\n{tb}")
    return result.exit_code, result.stdout, result.stderr


def run_bad_input_case(tmp_path, good_run, args, files, code, needles, timeout=120, how="process"):
    """Run one case (``how``: ``process`` or ``in-process``) and check the one-line error contract;
    returns the error line."""
    materialise(tmp_path, files, good_run)
    before = _snapshot(tmp_path)
    argv = [a.replace("{dir}", str(tmp_path)) for a in args]
    if how == "in-process":
        returncode, stdout, stderr = _run_in_process(argv)
    else:
        p = subprocess.run([sys.executable, "-m", "artmouth.cli", *argv], capture_output=True, text=True,
                           timeout=timeout)
        returncode, stdout, stderr = p.returncode, p.stdout, p.stderr
    assert "Traceback" not in stderr and "Traceback" not in stdout, stderr
    assert returncode == code, (returncode, stderr)
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: "), stderr
    for needle in needles:
        assert needle.replace("{dir}", str(tmp_path)) in lines[0], lines[0]
    after = _snapshot(tmp_path)
    for path, digest in before.items():
        assert after.get(path) == digest, f"{path} was changed or removed by a failing command"
    return lines[0]
