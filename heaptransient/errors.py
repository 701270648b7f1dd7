"""The errors that mean "the input is wrong", as opposed to a bug.

The command line prints an :class:`InputError` as one line and exits 2; any other
exception is an internal error and keeps its traceback. Every message names the
field, option or file at fault and says how to fix it.
"""

from __future__ import annotations

from pathlib import Path


class InputError(ValueError):
    """Bad input from the user (a scene field, an option, a path): one line, exit 2."""


class UsageError(InputError):
    """A command line that does not parse (an unknown option, a missing argument)."""


class RunFileError(InputError):
    """A file a command reads is missing, truncated, corrupt or not heaptransient's.

    The message starts with the file's path and says what is wrong with it.
    """

    def __init__(self, path: str | Path, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = Path(path)
        self.problem = problem


class OutputExistsError(InputError):
    """An output location already holds data that the command would change."""
