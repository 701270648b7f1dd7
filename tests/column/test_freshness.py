"""The cached column code is recompiled when any source it inlines changes (numba watches only a function's own file)."""

import os
import types

from heaptransient.column import freshness


class _Cache:
    def __init__(self):
        self.flushed = 0

    def flush(self):
        self.flushed += 1


def test_a_changed_source_empties_the_caches_of_the_functions_that_inline_it(tmp_path, monkeypatch):
    monkeypatch.setattr(freshness, "CACHE_DIR", tmp_path / "cache")
    (tmp_path / "cache").mkdir()
    sources = []
    for name in ("walls", "newton"):
        path = tmp_path / f"{name}.py"
        path.write_text("x = 1\n")
        module = types.ModuleType(name)
        module.__file__ = str(path)
        sources.append(module)
    dispatcher = types.SimpleNamespace(_cache=_Cache())
    assert freshness.refresh("t", sources, [dispatcher])  # first sight: no record, start clean
    assert not freshness.refresh("t", sources, [dispatcher])  # nothing changed
    assert dispatcher._cache.flushed == 1
    stat = os.stat(sources[0].__file__)
    os.utime(sources[0].__file__, ns=(stat.st_atime_ns, stat.st_mtime_ns + 10**9))  # an edit of one callee
    assert freshness.refresh("t", sources, [dispatcher])
    assert dispatcher._cache.flushed == 2
    assert not freshness.refresh("t", sources, [dispatcher])


def test_the_column_sources_cover_every_module_with_a_compiled_twin():
    names = {m.__name__.rsplit(".", 1)[-1] for m in freshness.column_sources()}
    assert {"gravity", "stress", "walls", "advection", "forcing", "surface", "assembler", "newton", "linear"} <= names
    assert all(
        freshness.cached_functions([m]) for m in freshness.column_sources() if m.__name__.endswith(("walls", "newton"))
    )


def test_every_cached_kernel_of_the_column_and_the_solvers_is_refreshed():
    """A module of column/ or solvers/ with a disk-cached kernel inlines the column's code (the schemes' compiled
    steps inline the Newton, which inlines the assembler and the effects): it must be among the refreshed sources.
    stock_rhs refreshes its own kernel with the same sources."""
    import importlib
    import pkgutil

    import heaptransient.column
    import heaptransient.solvers

    sources = set(freshness.column_sources())
    for package in (heaptransient.column, heaptransient.solvers):
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            module = importlib.import_module(info.name)
            own = [d for d in freshness.cached_functions([module]) if d.py_func.__module__ == info.name]
            if info.name.endswith(".stock_rhs") or not own:  # (imported kernels are their own module's)
                continue
            assert module in sources, f"{info.name} has cached kernels but is not refreshed with the column's sources"
