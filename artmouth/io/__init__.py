"""Run files: MCAP writer, reader, recovery and export.

``RunWriter`` writes one self-describing MCAP file per run from its own thread;
``open_run`` reads it back as numpy arrays / pandas DataFrames; ``recover``
rewrites the readable part of a file whose writer was killed; ``export`` turns a
run into parquet, CSV or WAV.  Formats and schemas: :mod:`artmouth.io.schemas`
and :mod:`artmouth.io.writer`.
"""

from artmouth.errors import OutputFileError

from .export import export
from .reader import Run, open_run
from .recover import recover
from .writer import RunWriter

__all__ = ["RunWriter", "open_run", "Run", "recover", "export", "OutputFileError"]
