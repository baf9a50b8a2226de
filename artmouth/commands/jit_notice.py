"""One line before a run whose compiled kernels are not cached yet: the first run compiles (numba JIT).

numba compiles the simulation's loop on first use and caches it (``cache=True``, under
:func:`artmouth.kernels.cache_dir`, keyed by the kernels' sources); a cold cache means about
10 s of silence before the first block. :func:`kernels_cached` reads numba's cache index of
the entry kernel of a target (the simulated loop; the PIL plant) without compiling anything.
"""

from __future__ import annotations

from typing import TextIO

#: the entry kernel each rig target compiles first: module, function
ENTRY_KERNELS = {"sim": ("artmouth.kernels.loop", "run_block"), "pil": ("artmouth.kernels.pil_plant", "actuate")}


def kernels_cached(target: str = "sim") -> bool | None:
    """Whether numba's cache holds a compiled version of ``target``'s entry kernel for these sources;
    None when it cannot tell (a target that compiles nothing, numba without a cache, its internals
    changed)."""
    import importlib

    kind = target.split(":", 1)[0]
    if kind not in ENTRY_KERNELS:
        return None
    module, name = ENTRY_KERNELS[kind]
    try:
        dispatcher = getattr(importlib.import_module(module), name)
        cache = dispatcher._cache._cache_file  # numba's FunctionCache -> IndexDataCacheFile
        return bool(cache._load_index())  # {} when missing or stale (another source stamp)
    except Exception:  # noqa: BLE001 - numba's internals: unknown, say so
        return None


def compile_notice(target: str, stream: TextIO) -> bool:
    """Write one line to ``stream`` (a terminal only: a log or a pipe has nobody waiting) when ``target``'s
    kernels are not cached; True if written."""
    if target.split(":", 1)[0] not in ENTRY_KERNELS or not stream.isatty():
        return False  # a board compiles nothing here
    cached = kernels_cached(target)
    if cached:
        return False
    stream.write("compiling the simulation kernels (numba: once per version of the sources, tens of seconds; "
                 "cached for the next runs)\n" if cached is False else
                 "preparing the simulation kernels (numba: compiling them unless they are cached)\n")
    stream.flush()
    return True
