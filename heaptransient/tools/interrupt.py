"""Graceful interrupts: Ctrl-C and SIGTERM stop a run between two time steps.

A signal that raised inside an HDF5 write could leave the storage corrupt. Inside
:func:`graceful`, SIGINT and SIGTERM only set :data:`requested`; the solvers look
at it before every step (and between the stages of one) and raise
:class:`StopRequested` there, where nothing is being written and the state is
that of a step boundary — py-pde's controller then finalises the trackers and
storages, and the run directory keeps that state in its checkpoint. A second
signal raises ``KeyboardInterrupt`` at once (for a run that does not step any more).

The first signal is acknowledged at once through ``graceful(on_request=...)``,
called with the signal number (the command line prints a line; this module never
prints). "At once" cannot rely on the Python handler alone: CPython runs it in the
main thread between two bytecodes, so it waits for a compiled Newton solve, which
takes seconds on 10^6 cells. The C-level handler, however, writes the signal's
number to :func:`signal.set_wakeup_fd` immediately; a watcher thread blocked on
that socket wakes up and calls ``on_request`` as soon as it gets the GIL — at
once while the main thread runs Python or a compiled kernel (they release the
GIL, :mod:`heaptransient.column.kernels`), later only behind a C call that holds it.
Measured on 10^6 cells: 0.2–6 ms while stepping (inside a compiled Newton solve
of 2–5 s), up to 0.3 s during the setup (the JSON encoding of the HDF5
attributes holds the GIL); on 5·10^6 cells 3 ms.
"""

from __future__ import annotations

import signal
import socket
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType

requested = False
"""Whether a stop was requested (by a signal inside :func:`graceful`, or set by a caller)."""

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class StopRequested(KeyboardInterrupt):
    """Raised by :func:`check` at a step boundary once a stop was requested.

    A ``KeyboardInterrupt`` (py-pde's controller catches it and finalises the
    trackers), told apart from one raised anywhere by a second signal: only this
    one comes from a point where the solver's state is consistent.
    """


def check() -> None:
    """Raise :class:`StopRequested` if a stop was requested (called by the solvers between steps)."""
    if requested:
        raise StopRequested


class _Watch:
    """The state of one :func:`graceful` block: the acknowledgement and the signals seen."""

    def __init__(self, on_request: Callable[[int], None] | None) -> None:
        self.on_request = on_request
        self.seen = 0  # stop signals read from the wakeup socket by the watcher thread
        self.handled = 0  # calls of the Python handler
        self.over = False  # the run's stepping is over (a nested block ended): a signal raises at once
        self._lock = threading.RLock()  # re-entrant: a handler may interrupt the main thread inside it
        self._acknowledged = False
        self._reader: socket.socket | None = None
        self._writer: socket.socket | None = None
        self._thread: threading.Thread | None = None
        self._previous_fd: int | None = None

    def acknowledge(self, signum: int) -> None:
        """Call ``on_request(signum)`` the first time only (from the watcher or the handler, whichever is first)."""
        with self._lock:
            if self._acknowledged or self.over:  # after the stepping nothing finishes a step: no notice
                return
            self._acknowledged = True
        if self.on_request is not None:
            try:
                self.on_request(signum)
            except Exception:  # noqa: BLE001  a failing notice (e.g. a closed stderr) must not crash the run
                pass

    # -------------------------------------------------------- watcher thread
    def start(self) -> None:
        """Route the signal numbers to a socket read by a watcher thread (main thread only)."""
        self._reader, self._writer = socket.socketpair()
        self._writer.setblocking(False)  # set_wakeup_fd needs it; the C handler must never block
        try:
            self._previous_fd = signal.set_wakeup_fd(self._writer.fileno(), warn_on_full_buffer=False)
        except (ValueError, OSError):
            self._close_sockets()
            return
        self._thread = threading.Thread(target=self._run, name="heaptransient-stop-watcher", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        reader = self._reader  # set before the thread starts; stop() may clear the attribute, not this socket
        if reader is None:
            return
        while True:
            try:
                data = reader.recv(64)
            except OSError:
                return
            if not data:
                return
            for byte in data:
                if byte == 0:  # stop(): no signal has number 0
                    return
                if byte in STOP_SIGNALS:
                    self.seen += 1
                    self.acknowledge(byte)

    def stop(self) -> None:
        """Give the wakeup fd back and end the watcher thread."""
        if self._previous_fd is not None:
            try:
                signal.set_wakeup_fd(self._previous_fd)
            except (ValueError, OSError):
                pass
            self._previous_fd = None
        if self._thread is not None:
            try:
                if self._writer is not None:
                    self._writer.send(b"\0")
            except OSError:
                pass
            self._thread.join(timeout=1.0)
            self._thread = None
        self._close_sockets()

    def _close_sockets(self) -> None:
        for sock in (self._reader, self._writer):
            if sock is not None:
                sock.close()
        self._reader = self._writer = None


_watch: _Watch | None = None  # the active graceful() block


@contextmanager
def graceful(on_request: Callable[[int], None] | None = None) -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM request a stop instead of raising anywhere.

    ``on_request(signum)`` is called once, on the first signal, at once (from a
    watcher thread, see the module docstring; it must be thread-safe — printing a
    line is). A second signal raises ``KeyboardInterrupt`` in the main thread,
    also when both arrived during one long compiled call. Blocks nest: an inner
    block (a run's stepping inside the block of its setup) keeps the outer one's
    handlers and only adds its ``on_request`` if the outer had none; once it has
    ended, a signal raises ``KeyboardInterrupt`` at once (the plots after a run
    stop at the first Ctrl-C, as outside any block). Outside the main thread
    signals are left alone.
    """
    global requested, _watch

    if threading.current_thread() is not threading.main_thread():
        yield  # signals reach the main thread only: leave them (and a run there) alone
        return
    if _watch is not None:
        outer = _watch
        if outer.on_request is None:
            outer.on_request = on_request
        try:
            yield
        finally:
            outer.over = True
        return
    watch = _Watch(on_request)

    def handler(signum: int, frame: FrameType | None) -> None:
        global requested
        watch.handled += 1
        watch.acknowledge(signum)
        # two signals that came during one long C call reach this handler once: the
        # watcher counted both
        if requested or watch.seen > 1 or watch.over:
            raise KeyboardInterrupt
        requested = True

    requested = False
    try:
        previous = {sig: signal.signal(sig, handler) for sig in STOP_SIGNALS}
    except ValueError:  # not the main interpreter: leave signals alone
        yield
        return
    watch.start()
    _watch = watch
    try:
        yield
    finally:
        _watch = None
        watch.stop()
        for sig, old in previous.items():
            signal.signal(sig, old)
        requested = False
