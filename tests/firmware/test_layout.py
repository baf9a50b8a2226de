"""The C structs mirror law.py's P_*/S_* indices, and the protocol engine survives fuzzing under sanitizers.

The structs are generated (firmware/src/slots_gen.h, python -m artmouth.firmware.wire_gen); these tests read
the header the compiler sees, independently of the generator, against the imported kernel's indices.
"""

from __future__ import annotations

import re
import subprocess

import pytest
from fw_helpers import skip_unless

from artmouth.firmware import build as fwbuild
from artmouth.firmware import wire as W
from artmouth.regulate import law as L


def _header(name: str) -> str:
    return (fwbuild.firmware_dir() / "src" / name).read_text()


def test_law_params_struct_follows_the_p_indices():
    """Each field comment names its P_* index; they must be law.py's, in order, and all of them."""
    text = _header("slots_gen.h")
    assert '#include "slots_gen.h"' in _header("law.h")
    body = text[text.index("typedef struct {"):text.index("} am_law_params;")]
    found = [(f, m, int(k)) for f, m, k in re.findall(r"double (\w+); /\* (P_[A-Z0-9_]+) (\d+)", body)]
    assert [k for _f, _m, k in found] == list(range(L.N_PARAMS)) and L.N_PARAMS == 33
    for field, name, index in found:
        assert getattr(L, name) == index and field == name[2:].lower(), name
    assert f"#define AM_LAW_N_PARAMS {L.N_PARAMS}" in text and f"#define AM_LAW_N_STATE {L.N_STATE}" in text


def test_law_state_struct_follows_the_s_indices():
    text = _header("slots_gen.h")
    body = text[text.index("} am_law_params;"):text.index("} am_law_state;")]
    found = {m.group(1): int(m.group(2)) for m in re.finditer(r"(S_[A-Z0-9_]+) (\d+)", body)}
    assert len(found) == L.N_STATE
    for name, index in found.items():
        assert getattr(L, name) == index, name


def test_safety_struct_follows_the_wire_names():
    text = _header("slots_gen.h")
    body = text[text.index("} am_law_state;"):text.index("} am_safety_params;")]
    fields = re.findall(r"double (\w+);", body)
    assert tuple(fields) == W.SAFETY_FIELDS


@pytest.mark.host_cc
def test_protocol_engine_under_sanitizers():
    """Random and mutated frames (wrong lengths, bad CRCs, garbage, any float in any setting) into the
    engine built with ASan + UBSan: no out-of-bounds access, no undefined behaviour, well-formed replies."""
    skip_unless("fuzz")
    try:
        fwbuild.build("fuzz")
    except fwbuild.BuildError as e:
        if "sanitize" in str(e) or "asan" in str(e).lower():
            pytest.skip(f"the host compiler has no sanitizers: {str(e)[:200]}")
        raise
    exe = fwbuild.firmware_dir() / "build" / "host" / "fuzz_app"
    r = subprocess.run([str(exe), "50000", "99"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "ok" in r.stdout
