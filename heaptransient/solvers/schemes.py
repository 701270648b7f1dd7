r"""The implicit schemes of the step controller (:mod:`heaptransient.solvers.controller`).

A scheme advances :math:`M\dot y = F(y, t)` by one step h and estimates its local
error; the controller decides. Both regularised schemes solve their implicit stages
with the compiled Newton (:meth:`~heaptransient.solvers.controller.ColumnSolver._newton`)
and filter the raw error estimate through the Newton matrix :math:`(M - dhJ)^{-1}M`,
so that stiff, decayed components do not force small steps.

``"trbdf2"`` (:class:`TRBDF2`; second order, L-stable; Bank et al. 1985, Hosea & Shampine 1996)
    with :math:`\gamma = 2-\sqrt2` and :math:`d = \gamma/2`, a trapezoidal stage
    :math:`M(y_\gamma - y_n) = d\,h\,(F_n + F_\gamma)` and a BDF2 stage
    :math:`M(y_{n+1} - w_1 y_\gamma + w_0 y_n) = d\,h\,F_{n+1}`,
    :math:`w_1 = 1/(\gamma(2-\gamma))`, :math:`w_0 = (1-\gamma)^2/(\gamma(2-\gamma))`.
    Both stages have the Newton matrix :math:`M - d h J`. The local error
    :math:`C h^3 y'''`, :math:`C = (-3\gamma^2 + 4\gamma - 2)/(12(2-\gamma))`, is
    estimated from the divided difference of :math:`F_n, F_\gamma, F_{n+1}`. A linear
    feed :math:`Q_{in}(t)` is integrated exactly.
``"euler"`` (:class:`BackwardEuler`; first order, L-stable)
    :math:`M(y_{n+1} - y_n) = h F(y_{n+1}, t_n + h)`, local error
    :math:`\tfrac h2 (F_{n+1} - F_n)` filtered through :math:`(M - hJ)^{-1}`. The feed
    is taken at the step's midpoint, the exact mean of its linear piece, so the fed
    mass is booked exactly too. With the drive off it never raises the kinetic energy.

The exact-yield step (:class:`heaptransient.solvers.exact_step.ExactEuler`) is a third scheme.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from heaptransient.tools import interrupt

if TYPE_CHECKING:
    from heaptransient.solvers.controller import ColumnSolver

GAMMA = 2.0 - math.sqrt(2.0)
D = GAMMA / 2.0
W1 = 1.0 / (GAMMA * (2.0 - GAMMA))
W0 = (1.0 - GAMMA) ** 2 / (GAMMA * (2.0 - GAMMA))
C_ERR = (-3.0 * GAMMA**2 + 4.0 * GAMMA - 2.0) / (12.0 * (2.0 - GAMMA))
STOPPED = object()
"""What a step returns when a stop was requested between its stages: the step is dropped."""


class Scheme:
    """One step of size h from (y0, F0) at t; the controller's hooks around it."""

    label = ""
    """``info["method"]``."""
    order = 1
    needs_rate = True
    """Whether the step uses F(y0) (the controller keeps it first-same-as-last)."""

    def __init__(self, solver: ColumnSolver) -> None:
        self.solver = solver

    @property
    def exponent(self) -> float:
        """Of the step-size rule: err^(−1/(p+1))."""
        return -1.0 / (self.order + 1)

    def step(self, y0: np.ndarray, f0: np.ndarray | None, t: float, dt: float, piece: int | None) -> Any:
        """(y1, F(y1), err), None if a Newton solve failed, :data:`STOPPED` on a stop request between stages."""
        raise NotImplementedError

    def accept(self, y0: np.ndarray, y1: np.ndarray, f1: Any, t1: float, dt: float, piece: int | None) -> float:
        """The step y0 → y1 is accepted; returns the steady residual to record."""
        return self.solver.pde.step_residual(y1, t1, piece, f1)

    def counters(self) -> dict[str, Any]:
        """Extra ``info`` counters of the scheme."""
        return {}

    def begin(self, t: float) -> None:
        """A stepper call starts at t."""

    def state(self, t: float) -> dict[str, Any]:
        """The scheme's part of the resume state."""
        return {}

    def restore(self, resume_state: dict[str, Any]) -> None:
        """Take the scheme's part of a resume state."""

    def _scales(self, y0: np.ndarray, y1: np.ndarray | None = None) -> np.ndarray:
        s = self.solver
        return s.pde.error_scale(y0, y1, s.atol, s.rtol)

    def _filter(self, system: Any, scale: float, raw: np.ndarray) -> np.ndarray | None:
        """(M − scale·J)⁻¹ raw, J of the last Newton evaluation (``system`` from ``_newton``)."""
        return self.solver.solve_newton_matrix(system, scale, raw)

    def _finish(self, y0: np.ndarray, y1: np.ndarray, f1: np.ndarray, filtered: np.ndarray | None) -> Any:
        if filtered is None or not np.all(np.isfinite(filtered)):
            return None
        return y1, f1, self.solver.error_norm(filtered, self._scales(y0, y1))


class TRBDF2(Scheme):
    """The TR-BDF2 step (module docstring)."""

    label = "trbdf2"
    order = 2

    def step(self, y0: np.ndarray, f0: np.ndarray | None, t: float, dt: float, piece: int | None) -> Any:
        assert f0 is not None
        solver, mass = self.solver, self.solver.pde.mass
        sc = self._scales(y0)
        stage = solver._newton(y0.copy(), t + GAMMA * dt, piece, mass * y0 + D * dt * f0, D * dt, sc)
        if stage is None:
            return None
        yg, fg, _ = stage
        if interrupt.requested:  # a stage takes seconds on 10^6 cells: stop at the step's start
            return STOPPED
        out = solver._newton(yg.copy(), t + dt, piece, mass * (W1 * yg - W0 * y0), D * dt, sc)
        if out is None:
            return None
        y1, f1, system = out
        raw = 2.0 * C_ERR * dt * (f0 / GAMMA - fg / (GAMMA * (1.0 - GAMMA)) + f1 / (1.0 - GAMMA))
        return self._finish(y0, y1, f1, self._filter(system, D * dt, raw))


class BackwardEuler(Scheme):
    """The backward-Euler step (module docstring)."""

    label = "euler"
    order = 1

    def step(self, y0: np.ndarray, f0: np.ndarray | None, t: float, dt: float, piece: int | None) -> Any:
        assert f0 is not None
        solver, mass = self.solver, self.solver.pde.mass
        sc = self._scales(y0)
        out = solver._newton(y0.copy(), t + dt, piece, mass * y0, dt, sc, t_feed=t + 0.5 * dt)
        if out is None:
            return None
        y1, f1, system = out
        return self._finish(y0, y1, f1, self._filter(system, dt, 0.5 * dt * (f1 - f0)))
