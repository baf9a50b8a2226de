"""One exception root for every user-facing error.

The CLI turns any :class:`ArtmouthError` into one line on stderr and exit code 2;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations


class ArtmouthError(Exception):
    """Root of all errors caused by user input (files, values, arguments)."""

    exit_code = 2


class ParameterError(ArtmouthError, ValueError):
    """A parameter is outside its allowed range or inconsistent with another one."""

    def __init__(self, name: str, value: object, allowed: str):
        self.name, self.value, self.allowed = name, value, allowed
        super().__init__(f"{name} = {value!r} is invalid: allowed {allowed}")


class InputFileError(ArtmouthError):
    """A file is missing, unreadable or malformed."""


class OutputFileError(ArtmouthError):
    """An output file cannot be created or written."""
