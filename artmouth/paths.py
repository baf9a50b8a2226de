"""Where the shipped protocols and data files are, in a checkout or an installed package.

In a checkout they are the top-level ``protocols/``, ``data/``, ``campaigns/`` and
``firmware/``; an installed package carries copies as ``artmouth/shipped_protocols``,
``artmouth/shipped_data``, ``artmouth/shipped_campaigns`` and ``artmouth/shipped_firmware``
(``setup.py`` maps them).
"""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_CHECKOUT = _PACKAGE.parent


def _shipped(top_level: str, installed: str) -> Path:
    local = _CHECKOUT / top_level
    if local.is_dir() and (_CHECKOUT / "pyproject.toml").is_file():
        return local
    return _PACKAGE / installed


def protocols_dir() -> Path:
    """Directory of the shipped protocol files (``protocols/``)."""
    return _shipped("protocols", "shipped_protocols")


def data_dir() -> Path:
    """Directory of the shipped data files (``data/``: fingerings, geometries, presets)."""
    return _shipped("data", "shipped_data")


def campaigns_dir() -> Path:
    """Directory of the shipped campaign files (``campaigns/``)."""
    return _shipped("campaigns", "shipped_campaigns")


def firmware_sources_dir() -> Path:
    """Directory of the firmware's sources (``firmware/``: Makefile, src/, hal/), found in an installed
    package through ``importlib.resources`` (a wheel ships them as ``artmouth.shipped_firmware``)."""
    local = _CHECKOUT / "firmware"
    if local.is_dir() and (_CHECKOUT / "pyproject.toml").is_file():
        return local
    from importlib.resources import files

    return Path(str(files("artmouth") / "shipped_firmware"))
