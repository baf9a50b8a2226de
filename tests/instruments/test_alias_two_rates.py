"""Aliasing is a defect of the synthesis (issue 31, item 6): tested on noise-free steady holds at two output rates.

A line at an alias position ``|k f0 - j fs|`` moves when fs changes; a line of the physics (a pipe-mode
combination, a sideband) does not. So: holds of the predictive heads at 50 and 60 kHz, turbulence off, one pipe
mode kicked (:func:`artmouth.instruments.branches.holds.hold`), show no alias line at or above -60 dB re the
fundamental and no line at or above -60 dB that is in one spectrum and not in the other. The physical lines are
not judged against -60 dB here (bench/bench_aliasing.py reports them with their levels, docs/recorder-sound.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from artmouth.instruments import aliasing as A

RATES = A.TWO_RATES


@pytest.mark.parametrize("fing,head,theta,mode", A.TWO_RATE_HOLDS)
def test_noise_free_holds_have_no_alias_at_two_rates(fing, head, theta, mode):
    a, b = (A.hold_purity(fing, head, theta, mode, fs) for fs in RATES)
    assert a.f0_hz == pytest.approx(b.f0_hz, rel=1e-3)  # the same regime at both rates
    for r in (a, b):
        assert r.worst_alias_db < A.ALIAS_MAX_DB, r.worst_alias
    assert A.moving_lines(a, b, A.ALIAS_MAX_DB) == []


def _comb(fs, f0=622.0, dur=0.4, extra=()):
    t = np.arange(int(dur * fs)) / fs
    x = sum(np.sin(2 * np.pi * k * f0 * t + 0.3 * k) / k for k in range(1, int(fs / 2 / f0) + 1))
    for f, db in extra:
        x = x + 10 ** (db / 20) * np.sin(2 * np.pi * f * t)
    return x + 1e-5 * np.random.default_rng(2).standard_normal(len(t))


def test_an_alias_moves_with_the_rate_a_physical_line_does_not():
    """Known answers: the 50th harmonic folded at |50 f0 - fs| (-50 dB) is found as an alias and as a moving
    line; a line at f_p + f0 (a pipe-mode combination, -50 dB) is at the same place at both rates."""
    f0, k = 622.0, 50  # above fs/2 at both rates: folded to 18.9 and 28.9 kHz
    res = [A.segment_purity(_comb(fs, f0, extra=[(abs(k * f0 - fs), -50.0)]), fs) for fs in RATES]
    assert all(r.worst_alias is not None and r.worst_alias.k == k for r in res)
    assert all(r.worst_alias_db == pytest.approx(-50.0, abs=1.0) for r in res)
    moved = A.moving_lines(*res)
    assert sorted(round(ln.f_hz) for ln in moved) == sorted(round(abs(k * f0 - fs)) for fs in RATES)
    fixed = [A.segment_purity(_comb(fs, f0, extra=[(1330.0 + f0, -50.0)]), fs, pipe_modes=[(1330.0, 30.0)])
             for fs in RATES]
    assert all(r.worst_pipe_db == pytest.approx(-50.0, abs=1.0) for r in fixed)
    assert A.moving_lines(*fixed) == []


def test_dither_sidebands_are_physical_lines_not_counted():
    """A comb whose lines carry sidebands k f0 +- 240 Hz at -40 dB (the dither's): with the modulation known
    they are "sideband" lines, outside the alias test and the worst line; unknown, they are "other"."""
    fs, f0, fd = RATES[0], 392.0, 240.0
    x = _comb(fs, f0, extra=[(k * f0 + s * fd, -40.0) for k in (1, 2, 3) for s in (-1, 1)])
    r = A.segment_purity(x, fs, modulation_hz=(fd,))
    side = r.worst_of("sideband")
    assert side is not None and side.level_db == pytest.approx(-40.0, abs=1.0)
    assert sum(ln.kind == "sideband" for ln in r.lines) == 6
    assert r.worst_db < -90.0 and r.worst_alias_db < -90.0 and r.periodic  # only the window's floor left
    plain = A.segment_purity(x, fs)
    assert plain.worst is not None and plain.worst.kind == "other" and plain.worst_db == pytest.approx(-40, abs=1)
