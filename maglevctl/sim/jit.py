"""Is the compiled loop in numba's cache? The first run after an install (or after the loop's
source changed) compiles it, which takes seconds; `maglevctl run` says so before it waits.

Numba keeps one index file per cached function (``__pycache__/*.nbi``, or under
``NUMBA_CACHE_DIR``) and finds no entry when the source file's stamp changed. A function
whose index holds no entry for its current source will be compiled on its first call.
"""

from __future__ import annotations

import importlib

LOOP_FUNCTIONS = (("maglevctl.sim.kernel", "run"), ("maglevctl.sim.noise", "draw_block"))
"""The compiled entry points of the simulator (the inlined helpers compile into them); a run
adds its reductions' (cli/run_cmd.py)."""

COMPILING = "compiling the simulation loop (the first run after an install; numba caches it for the next)..."
"""The line printed (on stderr) before a command that will compile."""


def is_cached(dispatcher) -> bool:
    """True when numba's cache holds an entry for ``dispatcher``'s current source; False
    when it will compile (no cache file, a stale one, or caching off). A maglevctl.compiled
    Kernel is cached when the install compiled it, else as its JIT is."""
    from maglevctl.compiled import Kernel

    if isinstance(dispatcher, Kernel):
        if dispatcher.compiled:
            return True
        dispatcher = dispatcher.jit
    cache = getattr(dispatcher, "_cache", None)
    cache_file = getattr(cache, "_cache_file", None)
    if cache_file is None:  # a NullCache: caching is off, every process compiles
        return False
    try:
        return bool(cache_file._load_index())  # {} when missing or stamped for another source
    except Exception:  # numba's private layout changed: say nothing rather than something wrong
        return True


def is_cold(functions=LOOP_FUNCTIONS) -> bool:
    """True when some of ``functions`` ((module, name) pairs) will compile on their first call."""
    for module, name in functions:
        if not is_cached(getattr(importlib.import_module(module), name)):
            return True
    return False
