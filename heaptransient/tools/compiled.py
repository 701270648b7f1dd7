r"""Compiled functions: ``numba.njit`` with a disk cache that lives outside the installed package.

Compiled once per machine into an on-disk cache that lives *outside* the installed
package, so that ``pip uninstall`` leaves nothing behind (numba's default, the
``__pycache__`` beside this file, is not in pip's record: the leftover folder
survived an uninstall and then shadowed a later editable install as an empty
namespace package). The directory, :data:`CACHE_DIR`, is the first usable of

1. ``$HEAPTRANSIENT_CACHE_DIR``;
2. ``$NUMBA_CACHE_DIR`` (numba's own setting, respected if the user set it);
3. the per-user cache, ``$XDG_CACHE_HOME/heaptransient/numba`` (default
   ``~/.cache/heaptransient/numba``; ``~/Library/Caches/...`` on macOS,
   ``%LOCALAPPDATA%\heaptransient\numba`` on Windows);
4. a private per-user folder in the system temporary directory;

where "usable" means it can be created and a file written in it. If none is,
:data:`CACHE_DIR` is None and the kernels compile without a disk cache (a few
seconds at the first call in each process) — never into the package. An
explicitly set directory that cannot be used is reported by a warning. Numba
keeps one sub-folder per source location (``heaptransient_<hash>``), so a
checkout and an installed copy do not share entries; deleting the directory
only costs a recompilation. :func:`cached_njit` is the decorator that puts a
function's cache there (:mod:`heaptransient.column.stock_rhs` uses it too).
"""

from __future__ import annotations

import os
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba as nb
import numba.core.config

# numba sets its configuration attributes at run time (from the environment): no static type knows them
_nb_config: Any = numba.core.config

CACHE_ENV = "HEAPTRANSIENT_CACHE_DIR"
"""Environment variable naming the directory of the compiled-kernel cache."""


def default_cache_dir() -> Path:
    """The per-user cache directory (step 3 of the module docstring); not created here."""
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    if os.path.isabs(xdg):  # the XDG spec: relative values are to be ignored
        base = Path(xdg)
    elif sys.platform == "win32" and os.environ.get("LOCALAPPDATA"):
        base = Path(os.environ["LOCALAPPDATA"])
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path.home() / ".cache"
    return base / "heaptransient" / "numba"


def _usable(path: Path, private: bool = False) -> bool:
    """Whether ``path`` is (or can be made) a directory a file can be written in.

    The same probe numba's locator makes (``makedirs`` + a temporary file), done
    first so that numba never falls back to the in-package ``__pycache__``.
    ``private``: also require that it is ours and not writable by others — numba's
    cache files are pickles, and loading ones planted in a shared temp folder
    would run someone else's code.
    """
    try:
        path.mkdir(parents=True, exist_ok=True, mode=0o700)
        if private and hasattr(os, "getuid"):
            st = path.stat()
            if st.st_uid != os.getuid() or st.st_mode & 0o022:
                return False
        tempfile.TemporaryFile(dir=path).close()
    except (OSError, RuntimeError):  # RuntimeError: Path.home() without a home
        return False
    return True


def _choose_cache_dir() -> Path | None:
    """The directory of the module docstring's list, or None (no disk cache)."""
    for variable in (CACHE_ENV, "NUMBA_CACHE_DIR"):
        value = os.environ.get(variable, "")
        if value:
            path = Path(value).expanduser().absolute()
            if _usable(path):
                return path
            # a user's explicit choice that fails must not pass silently
            warnings.warn(
                f"{variable}={value}: cannot write there; heaptransient's compiled kernels are "
                "cached elsewhere (or not at all)",
                stacklevel=2,
            )
    try:
        path = default_cache_dir()
        if _usable(path):
            return path
    except RuntimeError:  # no home directory
        pass
    user = os.getuid() if hasattr(os, "getuid") else os.environ.get("USERNAME", "user")
    path = Path(tempfile.gettempdir()) / f"heaptransient-numba-{user}"
    return path if _usable(path, private=True) else None


CACHE_DIR: Path | None = _choose_cache_dir()
"""Where the compiled kernels are cached (module docstring); None: not cached on disk."""


def cached_njit(func: Callable | None = None, *, inline: bool = False) -> Any:
    """``numba.njit(cache=True)`` with the cache in :data:`CACHE_DIR` instead of ``__pycache__``.

    Numba picks a function's cache locator once, when the decorator runs
    (``numba.core.caching.CacheImpl`` tries ``UserProvidedCacheLocator``, which
    reads ``numba.config.CACHE_DIR``, before the in-tree ``__pycache__`` one, and
    the locator keeps the path it computed). So ``CACHE_DIR`` is set for the
    decoration only and restored after: other numba code in the process keeps
    its own setting. The locator list is restricted to that one locator too
    (``CACHE_LOCATOR_CLASSES``, read by numba 0.68; a numba without it ignores
    the attribute), so that a directory that became unwritable since
    :data:`CACHE_DIR` was chosen raises instead of falling back into the
    package — and then the function is compiled without a disk cache.
    (The swap is process-global for the instant of one decoration: only a
    thread decorating its own cached function at that very moment could see it.)

    The functions release the GIL (``nogil``: they touch no Python object): one
    Newton solve runs seconds on 10^6 cells, and meanwhile the thread that
    acknowledges Ctrl-C / SIGTERM (:mod:`heaptransient.tools.interrupt`) can run.

    Division follows IEEE (``error_model="numpy"``: x/0 is ±inf or nan, as in numpy) rather
    than raising ZeroDivisionError: numba's check before every division is a branch that kept
    LLVM from vectorising the cell loops (the column's assembly with the Jacobian 4.1 → 3.2 µs
    on 200 cells, the wall friction's loop 1.5 → 0.3 µs). The kernels guard their divisions
    where a zero can occur (a vanishing pivot, P = 0 at the surface) and every solver tests
    its results for non-finite values.

    ``@cached_njit(inline=True)`` marks a small function of scalars that loops call once a
    cell (a face law): numba copies it into each caller (``inline="always"``), where a call
    across compiled libraries is not inlined by LLVM — the μ(I) face law inside the column's
    assembler took 1.5× the time as a call.
    """
    if func is None:
        return lambda f: cached_njit(f, inline=inline)
    options: dict[str, Any] = {"nogil": True, "error_model": "numpy", **({"inline": "always"} if inline else {})}
    if CACHE_DIR is None:
        return nb.njit(**options)(func)
    saved = _nb_config.CACHE_DIR, getattr(_nb_config, "CACHE_LOCATOR_CLASSES", "")
    try:
        _nb_config.CACHE_DIR = str(CACHE_DIR)
        _nb_config.CACHE_LOCATOR_CLASSES = "UserProvidedCacheLocator"
        return nb.njit(cache=True, **options)(func)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return nb.njit(**options)(func)
    finally:
        _nb_config.CACHE_DIR, _nb_config.CACHE_LOCATOR_CLASSES = saved
