"""Fixtures of the firmware tests: the host library and the PIL firmware, skipped when a tool is missing."""

from __future__ import annotations

import pytest
from fw_helpers import skip_unless

from artmouth.firmware import build as fwbuild


@pytest.fixture(scope="session")
def hostlib():
    skip_unless("host-lib")
    from artmouth.firmware import hostlib as H

    H.load()
    return H


@pytest.fixture(scope="session")
def pil_elf():
    skip_unless("pil")
    return fwbuild.build("pil")


