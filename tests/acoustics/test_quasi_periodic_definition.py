"""Quasi-periodicity by the analysis issue's definition (issue 31, item 6): lines off every comb that are not a
modulation of it. Known answers on the frame detector of :mod:`artmouth.acoustics.regimes`, as the section V
rows count it (``kind == QUASI_PERIODIC``), with the run's dither given as its metadata ``modulation_hz``.
"""

from __future__ import annotations

import numpy as np
import pytest

from artmouth.acoustics.analysis import analyze
from artmouth.acoustics.recording import Recording
from artmouth.acoustics.regimes import PERIODIC, QUASI_PERIODIC

FS = 44_100.0
F0, FD = 410.0, 240.0  #: G4's regime 1 and the paper's dither frequency (Hz)
FB = F0 * np.sqrt(2.0) * 1.13  #: a second fundamental incommensurate with F0 (655.2 Hz)
T = np.arange(int(3.0 * FS)) / FS


def _comb(f, levels_db, phase_mod=0.0, phase=0.0):
    return sum(10 ** (lv / 20) * np.sin(2 * np.pi * k * f * T + k * phase_mod + phase)
               for k, lv in enumerate(levels_db, 1))


def _kinds(x, dither=True):
    x = x + 1e-4 * np.random.default_rng(0).standard_normal(len(T))
    meta = {"modulation_hz": [FD]} if dither else None
    res = analyze(Recording(x, FS, None, None, F0, None, source="synthetic", meta=meta))
    t = res.frames.t_s
    return res.frames.kind[(t > 0.3) & (t < t[-1] - 0.3)]


#: the dither's phase modulation of the jet: sidebands k f0 +- j f_d, about -25 dB at the 4th harmonic
DITHER = 0.12 * np.sin(2 * np.pi * FD * T)


def test_a_comb_with_the_dithers_sidebands_has_no_quasi_periodic_frame():
    kinds = _kinds(_comb(F0, [0, -8, -16, -24], DITHER))
    assert np.sum(kinds == QUASI_PERIODIC) == 0
    assert np.mean(kinds == PERIODIC) == 1.0


def test_two_incommensurate_combs_are_counted():
    kinds = _kinds(_comb(F0, [0, -8, -16]) + _comb(FB, [-12, -20], phase=0.4), dither=False)
    assert np.mean(kinds == QUASI_PERIODIC) > 0.99


@pytest.mark.xfail(strict=True, reason=(
    "detector flaw, not fixed (issue 31 item 6 report): with a known modulation f_d the sideband rule "
    "(_sidebands: k f0 +- j f_d, j = 1, 2, within 3.5 bins of the 16-period detection window, +-0.22 f0) "
    "covers every offset modulo f0 when f_d ~ f0/2 (offsets 240, 170, 480 mod 410 = 70, 340, each +-90 Hz), "
    "so in a dithered run every off-comb line is called a sideband and no frame can be quasi-periodic. A fix "
    "needs a sideband test sharper than the lattice tolerance (e.g. the mirror partner about the carrier, or the "
    "lines' interpolated frequencies), a change of the definition's tolerance that this item may not make"))
def test_two_incommensurate_combs_are_counted_in_a_dithered_run():
    kinds = _kinds(_comb(F0, [0, -8, -16, -24], DITHER) + _comb(FB, [-12, -20], phase=0.4))
    assert np.mean(kinds == QUASI_PERIODIC) > 0.99
