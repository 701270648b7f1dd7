"""Keep numba's disk cache of the compiled column in step with the sources it was compiled from.

numba keys a cached function by the stamp (mtime, size) of its *own* source file
only. The compiled Newton (:mod:`heaptransient.solvers.newton`), the schemes' compiled
steps (:mod:`heaptransient.solvers.schemes`) and the column's assembler (:mod:`heaptransient.column.assembler`) inline the compiled twins of the
effects from other files: after an edit of, say, ``effects/walls.py`` alone numba
would load the old machine code. :func:`refresh` compares the stamps of all those
sources with the ones recorded beside the cache and, when they differ, empties the
cache index of every cached function that inlines them, so they compile afresh once.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from types import ModuleType
from typing import Any

from heaptransient.tools.compiled import CACHE_DIR


def _stamp(modules: list[ModuleType]) -> str:
    parts = []
    for module in modules:
        path = Path(str(module.__file__))
        stat = path.stat()
        parts.append(f"{path}:{stat.st_mtime_ns}:{stat.st_size}")
    return "\n".join(sorted(parts))


def column_sources() -> list[ModuleType]:
    """The modules whose compiled code the column's compiled functions inline."""
    from heaptransient.column import assembler, surface
    from heaptransient.column.effects import advection, base, forcing, gravity, stress, walls
    from heaptransient.solvers import linear, newton, schemes, sparse_newton
    from heaptransient.tools import compiled

    # sparse_newton's band filler inlines nothing of these; it is listed so that every cached kernel of
    # the solvers is refreshed by one rule (tests/column/test_freshness.py walks them). tools.compiled holds
    # no kernel: its options (error model, inlining) are compiled into all of them
    return [
        compiled,
        base,
        gravity,
        stress,
        walls,
        advection,
        forcing,
        surface,
        assembler,
        linear,
        newton,
        schemes,
        sparse_newton,
    ]


def cached_functions(modules: list[ModuleType]) -> list[Any]:
    """The numba dispatchers with a disk cache defined in ``modules``."""
    return [obj for module in modules for obj in vars(module).values() if hasattr(obj, "_cache")]


def refresh(name: str, modules: list[ModuleType], dispatchers: list[Any]) -> bool:
    """Empty the cache of ``dispatchers`` if any source of ``modules`` changed since the last call; True if it did."""
    if CACHE_DIR is None:
        return False
    stamp = _stamp(modules)
    key = hashlib.sha1(stamp.split(":", 1)[0].encode()).hexdigest()[:16]  # one record per checkout
    record = Path(CACHE_DIR) / f"sources-{name}-{key}.txt"
    try:
        if record.read_text(encoding="utf-8") == stamp:
            return False
    except OSError:
        pass
    for dispatcher in dispatchers:
        cache = getattr(dispatcher, "_cache", None)
        if cache is not None and hasattr(cache, "flush"):
            cache.flush()
    try:
        record.write_text(stamp, encoding="utf-8")
    except OSError:
        pass  # an unwritable cache: numba compiles without it anyway
    return True
