"""The stored times of a run as the solver's landings: the recorder and the steady stop handled inside the stepper.

A run stores its state at ≈ 200 times (``run.store_times``: geometric, ×1.05) and at
the default settings takes about one step per stored time. Handing the stepper back
to py-pde's controller at each of them costs its tracker loop (and the stepper's
entry and exit) at every step. :class:`StoredTimes` is the
:class:`~heaptransient.solvers.protocol.Landings` of a run instead: the solver lands
on the stored times after ``t_start`` itself (the same steps: a landing is stepped
as the end of a stepper call) and hands each state to the trackers given here —
the recorder first, the steady stop last, as py-pde would call them — without
returning. Those trackers stay py-pde trackers for the rest (their ``initialize``
and ``finalize``, and a stored time at ``t_start`` itself, which py-pde handles
before the first step); the caller's trackers (progress bar, CSV rows, checkpoints)
are still called by py-pde at their own times.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np


class StoredTimes:
    """The stored times after ``t_start`` as landings; at each, ``trackers`` handle the state in order.

    A tracker that stops the run (:class:`~pde.trackers.base.FinishedSimulation`, the
    steady stop) makes :meth:`land` return its message: the solver stops there (py-pde
    handles its own trackers of that time, then the run ends). The trackers after it are
    still handled, as py-pde handles every tracker of a time before it stops.
    """

    def __init__(self, times: Sequence[float] | np.ndarray, t_start: float, trackers: Sequence[Any]) -> None:
        self.times = [float(t) for t in np.asarray(times, dtype=float) if t > t_start]
        self.trackers = list(trackers)
        self._next = 0  # index of the first landing not yet passed

    @staticmethod
    def at_start(times: Sequence[float] | np.ndarray, t_start: float) -> np.ndarray:
        """The stored times py-pde still handles itself: those at (or before) ``t_start``, before the first step."""
        times = np.asarray(times, dtype=float)
        return times[times <= t_start]

    def next_time(self, t: float) -> float:
        times, i = self.times, self._next
        while i < len(times) and times[i] <= t:
            i += 1
        self._next = i
        return times[i] if i < len(times) else math.inf

    def land(self, state: Any, t: float) -> str | None:
        stop = None
        for tracker in self.trackers:
            try:
                tracker.handle(state, t)
            except StopIteration as err:  # what py-pde's tracker loop catches (FinishedSimulation)
                stop = str(err)
        return stop
