"""A test's missing tool skips it with the install command, and fails it under CI=true."""

from __future__ import annotations

import pytest
from fixtures import capabilities


@pytest.fixture()
def lacking(monkeypatch):
    monkeypatch.setitem(capabilities._seen, "node", ["node"])  # restored after the test


def test_a_missing_tool_skips_with_its_install_line(lacking, monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="needs node: apt-get install nodejs npm"):
        capabilities.require("node")


@pytest.mark.parametrize("value", ["true", "1", "TRUE"])
def test_under_ci_a_missing_tool_fails(lacking, monkeypatch, value):
    monkeypatch.setenv("CI", value)
    with pytest.raises(pytest.fail.Exception, match="CI=true: a missing tool is an error, not a skip"):
        capabilities.require("node")


def test_a_present_tool_does_nothing(monkeypatch):
    monkeypatch.setitem(capabilities._seen, "browser", [])
    monkeypatch.setenv("CI", "true")
    capabilities.require("browser")


def test_every_capability_is_a_declared_marker(pytestconfig):
    declared = {line.split(":")[0] for line in pytestconfig.getini("markers")}
    assert set(capabilities.CAPABILITIES) <= declared
    assert {"slow", "subprocess", "realtime"} <= declared
