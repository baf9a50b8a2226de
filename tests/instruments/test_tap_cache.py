"""The stability jet's taps cached on disk (artmouth/instruments/tap_cache.py): the same bits as the fit,
keyed by their inputs, recomputed when a file is unreadable, and computed without a writable cache."""

from __future__ import annotations

import numpy as np
import pytest

from artmouth.instruments import jet_response as JR
from artmouth.instruments import tap_cache as TC

ARGS = (9.0, 6.0, 2.0, 7.0, "fletcher")


@pytest.fixture
def cache_home(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    return tmp_path


def _same(a, b):
    assert np.array_equal(a[0], b[0]) and a[0].dtype == b[0].dtype
    assert a[1].tobytes() == b[1].tobytes()  # bit for bit
    assert a[2] == b[2]


def test_cached_taps_are_the_fitted_bits(cache_home):
    calls = []

    def fit(*args):
        calls.append(args)
        return JR.fit_taps(*args)

    first = TC.cached(fit, *ARGS)
    path = next(TC.taps_dir().glob("*.npz"))
    assert TC.taps_dir().parent == cache_home / "artmouth" and TC.taps_dir().name.startswith("jet-taps-")
    second = TC.cached(fit, *ARGS)  # read back: no second fit
    assert calls == [ARGS]
    _same(first, JR.fit_taps(*ARGS))
    _same(second, first)
    assert second[2]["taps"] == len(second[0]) and second[2]["max_error_db"] < 1.0
    # other inputs are another file, not this one
    other = TC.cached(fit, 9.5, *ARGS[1:])
    assert len(calls) == 2 and len(list(TC.taps_dir().glob("*.npz"))) == 2
    assert not np.array_equal(other[1], first[1])
    # an unreadable file is fitted again and replaced
    path.write_bytes(b"not an npz")
    again = TC.cached(fit, *ARGS)
    assert len(calls) == 3
    _same(again, first)
    assert TC.cached(fit, *ARGS)[2] == first[2] and len(calls) == 3


def test_design_taps_reads_what_the_fit_gives(cache_home):
    JR.design_taps.cache_clear()
    got = JR.design_taps(8.25, receptivity="fletcher")
    _same(got, JR.fit_taps(8.25, receptivity="fletcher"))
    assert len(list(TC.taps_dir().glob("*.npz"))) == 1


def test_digest_follows_the_sources_and_numpy(cache_home, monkeypatch):
    d = TC.inputs_digest()
    monkeypatch.setattr(np, "__version__", np.__version__ + ".other")
    assert TC.inputs_digest() != d


def test_no_writable_cache_computes(tmp_path, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("a file where the cache directory would be")
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    calls = []
    for _ in range(2):
        got = TC.cached(lambda *a: calls.append(a) or JR.fit_taps(*a), *ARGS)
    assert len(calls) == 2
    _same(got, JR.fit_taps(*ARGS))
