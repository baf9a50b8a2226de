"""The one compiled island: every numba kernel of artmouth, and nothing else.

- :mod:`.loop`: the closed loop (controller + simulated plant), one call per block;
- :mod:`.plant_period`: the plant's control period in compiled stages, written once and composed by
  :mod:`.loop` and by :mod:`.pil_plant` (the plant around the firmware in processor-in-the-loop runs);
- :mod:`.law`: the controller's step; :mod:`.recorder`: the recorder's jet-drive model;
- :mod:`.valve`, :mod:`.armature`, :mod:`.targets`, :mod:`.random`: what they call.
Arrays shared with Python have named slots declared once (:mod:`.layout`).

numba's cache (``cache=True``) checks only the source file of each cached function,
so a kernel compiled against an older version of one it calls could load. The
cache therefore lives in a directory keyed by a hash of this package's sources
(under the user's cache directory, never inside the installed package): changed
sources mean a fresh directory, and nothing is deleted.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

_HERE = Path(__file__).resolve().parent


def sources_digest() -> str:
    """SHA-256 (first 16 hex digits) over the kernels' sources."""
    h = hashlib.sha256()
    for path in sorted(_HERE.glob("*.py")):
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_dir() -> Path:
    """Where the compiled kernels of these sources are cached."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "artmouth" / f"numba-{sources_digest()}"


def _use_keyed_cache() -> None:
    import numba

    if os.environ.get("NUMBA_CACHE_DIR"):  # the user chose: numba uses that
        return
    path = cache_dir()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:  # no writable home: numba falls back to its own locations
        return
    numba.config.CACHE_DIR = str(path)  # type: ignore[attr-defined]  # numba's config sets its names at run time


_use_keyed_cache()
