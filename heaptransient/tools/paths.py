"""Output locations, checked before any computing starts.

Every command that writes checks its output first, so that a location that cannot
be written, or one that already holds data, is reported in one line before a
second of computing is spent, and nothing is ever overwritten unless the user
asked for it (``--overwrite``).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from heaptransient.errors import InputError, OutputExistsError


def _first_existing_parent(path: Path) -> Path:
    parent = path
    while not parent.exists():
        if parent.parent == parent:
            break
        parent = parent.parent
    return parent


def _cannot_write(directory: Path) -> str | None:
    """Why nothing can be created in ``directory`` (None if something can).

    Probed with a temporary file, removed at once: the only reliable test
    (``os.access`` is wrong for root and on some file systems).
    """
    try:
        with tempfile.TemporaryFile(dir=directory):
            pass
    except OSError as err:
        return err.strerror or str(err)
    return None


def check_writable_dir(path: str | Path, what: str = "--out") -> Path:
    """Raise :class:`InputError` unless ``path`` is, or can be made as, a writable directory (nothing is created)."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{what} {path}: exists and is not a directory; give a directory path")
    return _check_can_create(path, path, what)


def _check_can_create(path: Path, below: Path, what: str) -> Path:
    """Raise unless something can be created at ``below`` (its nearest existing parent is a writable directory)."""
    parent = _first_existing_parent(below)
    if not parent.is_dir():
        raise InputError(f"{what} {path}: {parent} is a file, not a directory; give a path inside a directory")
    reason = _cannot_write(parent)
    if reason is not None:
        raise InputError(f"{what} {path}: cannot write in {parent} ({reason}); choose another location")
    return path


def check_writable_file(path: str | Path, what: str = "--out") -> Path:
    """Raise :class:`InputError` unless the file ``path`` could be written (nothing is created)."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{what} {path}: is a directory; give a file name")
    if path.exists():
        if not os.access(path, os.W_OK) and os.geteuid() != 0:
            raise InputError(f"{what} {path}: the file is not writable; choose another location")
        return path
    return _check_can_create(path, path.parent, what)


def is_empty_dir(path: Path) -> bool:
    return path.is_dir() and not any(path.iterdir())


def refuse_existing_dir(path: str | Path, *, overwrite: bool, what: str = "--out", hint: str = "") -> Path:
    """Refuse a non-empty directory unless ``overwrite``; checks that it can be written either way.

    ``hint`` is appended to the message (e.g. "it holds an interrupted run: continue
    it with --resume DIR").
    """
    path = check_writable_dir(path, what)
    if path.is_dir() and not is_empty_dir(path) and not overwrite:
        extra = f"; {hint}" if hint else ""
        raise OutputExistsError(
            f"{what} {path}: the directory exists and is not empty{extra}; "
            "give a new directory, or --overwrite to replace its contents"
        )
    return path


def refuse_existing_file(path: str | Path, *, overwrite: bool, what: str = "--out", hint: str = "") -> Path:
    """Refuse an existing file unless ``overwrite``; checks that it can be written either way."""
    path = check_writable_file(path, what)
    if path.exists() and not overwrite:
        extra = f"; {hint}" if hint else ""
        raise OutputExistsError(f"{what} {path}: the file exists{extra}; give a new name, or --overwrite to replace it")
    return path


def safe_name(name: str, what: str = "name") -> str:
    """``name`` if it is safe as one path component (run directories are named after scenes), else InputError."""
    bad = set('/\\:*?"<>|') | {chr(c) for c in range(32)} | {chr(127)}
    if (
        not isinstance(name, str)
        or not name
        or name in (".", "..")
        or name.startswith((".", "-", " "))
        or name.endswith(" ")
        or any(ch in bad for ch in name)
        or len(name) > 150
    ):
        raise InputError(
            f'{what} = {name!r} is invalid: must be a safe file name (1–150 characters, no / \\ : * ? " < > | '
            "or control characters, not starting with '.', '-' or a space), e.g. name=my_run"
        )
    return name


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path``, then rename: readers never see half a file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class AppendOnlyFile:
    """A text file rewritten at once with what it keeps, then appended to durably.

    The file is first replaced atomically by ``kept`` (so a line a crash cut short is
    never continued by the next one); each :meth:`append` is flushed and fsynced
    before it returns: what was appended survives a crash of the process or of the
    machine. Used for a sweep's table and for the run logs of figures and bench.
    """

    def __init__(self, path: str | Path, kept: str) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(self.path, kept)
        self._fh = self.path.open("a", newline="", encoding="utf-8")

    def append(self, text: str) -> None:
        self._fh.write(text)
        self._fh.flush()
        os.fsync(self._fh.fileno())

    def close(self) -> None:
        self._fh.close()

    def __enter__(self) -> AppendOnlyFile:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
