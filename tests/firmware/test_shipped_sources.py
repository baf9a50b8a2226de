"""The firmware's sources ship with the package: ``artmouth firmware build`` works from any directory.

The installed layout is what setup.py puts in a wheel (``build_py``: the packages and their package data,
``firmware/`` as ``artmouth/shipped_firmware``), imported from a temporary directory that is neither the
checkout nor its parent.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from fw_helpers import skip_unless

from artmouth.firmware import build as fwbuild

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """The package as a wheel would install it (setup.py build_py), in a site directory of its own."""
    site, meta = tmp_path_factory.mktemp("site"), tmp_path_factory.mktemp("egg-info")
    r = subprocess.run([sys.executable, "setup.py", "-q", "egg_info", "--egg-base", str(meta), "build_py",
                        "--build-lib", str(site)], cwd=ROOT, capture_output=True, text=True)  # nothing left in ROOT
    assert r.returncode == 0, r.stderr
    return site


def _in(site: Path, cwd: Path, *args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(site), **(env or {})}
    env.pop("ARTMOUTH_FIRMWARE_DIR", None)
    return subprocess.run([sys.executable, *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)


@pytest.mark.subprocess
def test_the_installed_package_holds_every_firmware_source(installed, tmp_path):
    fw = ROOT / "firmware"
    want = {p.relative_to(fw).as_posix() for pattern in fwbuild.SOURCE_PATTERNS for p in fw.glob(pattern)}
    shipped = installed / "artmouth" / "shipped_firmware"
    have = {p.relative_to(shipped).as_posix() for p in shipped.rglob("*") if p.is_file()}
    assert want <= have and "src/law.c" in want and "Makefile" in want, sorted(want - have)
    assert not any(h.startswith("build/") for h in have)  # never a build's artifacts
    # from elsewhere: the sources resolve (importlib.resources) to the installed copy, with the checkout's id
    r = _in(installed, tmp_path, "-c", "import artmouth, artmouth.firmware.build as b; "
                                       "print(artmouth.__file__); print(b.firmware_dir()); print(b.build_id())")
    assert r.returncode == 0, r.stderr
    module, where, build_id = r.stdout.split()
    assert Path(module).is_relative_to(installed) and Path(where) == shipped
    assert build_id == fwbuild.build_id(fw)


def test_a_read_only_install_builds_in_a_cached_copy_of_its_sources(tmp_path, monkeypatch):
    src = tmp_path / "ro"
    for pattern in fwbuild.SOURCE_PATTERNS:
        for p in (ROOT / "firmware").glob(pattern):
            (src / p.relative_to(ROOT / "firmware")).parent.mkdir(parents=True, exist_ok=True)
            (src / p.relative_to(ROOT / "firmware")).write_bytes(p.read_bytes())
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    real_access = os.access
    monkeypatch.setattr(fwbuild.os, "access", lambda p, mode: False if Path(p).is_relative_to(src)
                        else real_access(p, mode))
    tree = fwbuild.build_tree(src)
    assert tree == tmp_path / "cache" / "artmouth" / f"firmware-{fwbuild.build_id(src)}"
    assert fwbuild.build_id(tree) == fwbuild.build_id(src) == fwbuild.build_id(ROOT / "firmware")
    assert fwbuild.build_tree(src) == tree  # the same sources: the same copy
    monkeypatch.setattr(fwbuild.os, "access", real_access)
    assert fwbuild.build_tree(src) == src  # writable: built in place


@pytest.mark.subprocess
@pytest.mark.qemu
def test_firmware_build_from_a_temporary_directory(installed, tmp_path):
    """``artmouth firmware build`` (the lab board's ELF: arm-none-eabi-gcc and newlib) from a directory that
    holds no firmware/, with the installed package only."""
    skip_unless("nucleo-h743")
    cwd = tmp_path / "elsewhere"
    cwd.mkdir()
    r = _in(installed, cwd, "-m", "artmouth.cli", "firmware", "build", "--board", "nucleo-h743",
            env={"XDG_CACHE_HOME": str(tmp_path / "cache")})
    assert r.returncode == 0, r.stdout + r.stderr
    line = r.stdout.splitlines()[0]
    assert line.startswith("nucleo-h743: ") and f"build id {fwbuild.build_id(ROOT / 'firmware')}" in line, line
    elf = Path(line.split(": ", 1)[1].split(" (")[0])
    assert elf.is_file() and elf.read_bytes()[:4] == b"\x7fELF"
    assert not (cwd / "firmware").exists()
