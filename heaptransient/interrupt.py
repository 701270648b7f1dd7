"""Graceful interrupts: Ctrl-C and SIGTERM stop a run between two time steps.

A signal that raised inside an HDF5 write could leave the storage corrupt. Inside
:func:`graceful`, SIGINT and SIGTERM only set :data:`requested`; the solvers check it
before every step and raise ``KeyboardInterrupt`` there, where nothing is being
written — py-pde's controller then finalises the trackers and storages. A second
signal raises at once (for a run that does not step any more).
"""

from __future__ import annotations

import signal
from contextlib import contextmanager

requested = False


def check():
    """Raise KeyboardInterrupt if a stop was requested (called by the solvers between steps)."""
    if requested:
        raise KeyboardInterrupt


@contextmanager
def graceful():
    """Within the block, SIGINT and SIGTERM request a stop instead of raising anywhere."""
    global requested

    def handler(signum, frame):
        global requested
        if requested:
            raise KeyboardInterrupt
        requested = True

    requested = False
    try:
        previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        requested = False
