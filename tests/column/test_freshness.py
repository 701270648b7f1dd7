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
