"""The one steady stop of a run, fixed or fed: :class:`SteadyStop` ends it once the steady residual is below ``tol``."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from pde.trackers.base import FinishedSimulation, TrackerBase


def recorded_residual(solver_info: dict[str, Any] | None, t: float) -> float | None:
    """The steady residual the solver recorded for the step that ended at t (``info["history_residual"]``,
    from the force it computed there), None if its last step did not end at t."""
    info = solver_info or {}
    history_t = info.get("history_t")
    if history_t and history_t[-1] == t:
        return float(info["history_residual"][-1])
    return None


class SteadyStop(TrackerBase):
    """Stops the run at the first of its interrupts at or after ``after`` where the residual is below ``tol``.

    The residual of a state the solver has just reached is the one the solver recorded
    for that step (``info["history_residual"]``, from the force it computed there); only
    other states (the initial one) are evaluated, by ``residual(u, t)`` (the steady
    residual of the field values u at t) or, without it, ``eq.residual``. A fed run
    passes the residual of its state vector (momentum and feed balance: what its solver
    records, the feed taken on the step's piece, the same from ``after`` on) and ``after``
    = the feed's last change (``inf`` for a feed that stops: such a run arrests, it is
    never steady).
    """

    def __init__(
        self,
        eq: Any,
        tol: float,
        interrupts: Any,
        *,
        residual: Callable[[np.ndarray, float], float] | None = None,
        after: float = -math.inf,
    ) -> None:
        super().__init__(interrupts=interrupts)
        self.eq, self.tol, self.after = eq, tol, after
        self._residual = residual
        self.t_steady: float | None = None
        self._solver_info: dict[str, Any] = {}

    def initialize(self, field: Any, info: dict[str, Any] | None = None) -> float:
        if info is not None:
            self._solver_info = info.get("solver", {})  # the solver's info dict, filled as it steps
        return super().initialize(field, info)

    def residual(self, field: Any, t: float) -> float:
        """The steady residual of the state ``field`` at t."""
        recorded = recorded_residual(self._solver_info, t)
        if recorded is not None:
            return recorded
        if self._residual is not None:
            return self._residual(field.data, t)
        return self.eq.residual(field.data, t)

    def handle(self, field: Any, t: float) -> None:
        if t < self.after:
            return
        if self.residual(field, t) < self.tol:
            self.t_steady = t
            raise FinishedSimulation(f"steady at t = {t:g}")
