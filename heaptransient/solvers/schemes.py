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

Each regularised scheme has two forms side by side: ``step`` in Python on the
controller's hooks (``_newton``, ``solve_newton_matrix``: any linear structure, e.g. a
second geometry's sparse Newton), and its compiled twin (:func:`trbdf2_first`,
:func:`trbdf2_second`, :func:`euler_step`) that the column's controller calls instead
(:meth:`fused`): the same operations in the same order on the compiled Newton, so a step
costs no Python between its stages. The two agree to round-off (the error norm's sum
runs in another order) and take the same Newton iterations (tests/solvers/test_schemes.py).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from heaptransient.solvers.linear import solve_shifted
from heaptransient.solvers.newton import FAILED, OK, newton
from heaptransient.tools import interrupt
from heaptransient.tools.compiled import cached_njit

if TYPE_CHECKING:
    from heaptransient.solvers.controller import ColumnSolver

GAMMA = 2.0 - math.sqrt(2.0)
D = GAMMA / 2.0
W1 = 1.0 / (GAMMA * (2.0 - GAMMA))
W0 = (1.0 - GAMMA) ** 2 / (GAMMA * (2.0 - GAMMA))
C_ERR = (-3.0 * GAMMA**2 + 4.0 * GAMMA - 2.0) / (12.0 * (2.0 - GAMMA))
STOPPED = object()
"""What a step returns when a stop was requested between its stages: the step is dropped."""
SPLIT_ABOVE = 50_000
"""Unknowns above which TR-BDF2's compiled twin runs its stages as two calls, so that a stop request between
them is honoured (a stage takes tens of ms there); below, one call (:func:`trbdf2_step`) saves the Python between."""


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

    def fused(self, y0: np.ndarray, f0: np.ndarray, t: float, dt: float, piece: int | None) -> Any:
        """:meth:`step` by the compiled twin on the column's compiled Newton (None: the scheme has none)."""
        return self.step(y0, f0, t, dt, piece)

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

    def fused(self, y0: np.ndarray, f0: np.ndarray, t: float, dt: float, piece: int | None) -> Any:
        s = self.solver
        pde, counts, base = s.pde, s._counts, s.absolute_scale(y0)
        q_g, q_1 = (0.0, 0.0) if s._border is None else (pde.feed(t + GAMMA * dt, piece), pde.feed(t + dt, piece))
        m = y0.size
        yg, fg, y1, f1 = np.empty(m), np.empty(m), np.empty(m), np.empty(m)
        counts[:] = 0
        first = pde.compiled(t + GAMMA * dt)
        evaluated = s.jacobian_holds(first, y0, q_g)
        if m <= SPLIT_ABOVE:
            second = pde.compiled(t + dt)
            status, err = trbdf2_step(
                first, second, second is first and q_1 == q_g, evaluated, y0, f0, dt, pde.mass, base, s.rtol,
                s.newton_tol, s.newton_max_iter, q_g, q_1, s._kappa, s._weights, yg, fg, y1, f1, s._jac, s._parts,
                counts, s._work,
            )  # fmt: skip
            s.count_newton(counts)
            s.jacobian_is(second if status == OK else None, y1, q_1)
            return (y1, f1, err) if status == OK else None
        status = trbdf2_first(
            first, y0, f0, dt, pde.mass, base, s.rtol, s.newton_tol, s.newton_max_iter,
            q_g, s._kappa, s._weights, yg, fg, s._jac, s._parts, counts, evaluated,
        )  # fmt: skip
        s.count_newton(counts)
        counts[:] = 0
        s.jacobian_is(None, y1, q_g)
        if status == OK and interrupt.requested:  # a stage takes seconds on 10^6 cells: stop at the step's start
            return STOPPED
        if status == OK:
            system = pde.compiled(t + dt)
            status, err = trbdf2_second(
                system, y0, f0, yg, fg, dt, pde.mass, base, s.rtol, s.newton_tol, s.newton_max_iter,
                q_1, s._kappa, s._weights, y1, f1, s._jac, s._parts, counts, s._work, system is first and q_1 == q_g,
            )  # fmt: skip
            s.jacobian_is(system if status == OK else None, y1, q_1)
        s.count_newton(counts)
        return (y1, f1, err) if status == OK else None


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

    def fused(self, y0: np.ndarray, f0: np.ndarray, t: float, dt: float, piece: int | None) -> Any:
        s = self.solver
        pde, counts = s.pde, s._counts
        q_in = 0.0 if s._border is None else pde.feed(t + 0.5 * dt, piece)
        y1, f1 = np.empty(y0.size), np.empty(y0.size)
        counts[:] = 0
        system = pde.compiled(t + dt)
        status, err = euler_step(
            system, y0, f0, dt, pde.mass, s.absolute_scale(y0), s.rtol, s.newton_tol, s.newton_max_iter, q_in,
            s._kappa, s._weights, y1, f1, s._jac, s._parts, counts, s._work, s.jacobian_holds(system, y0, q_in),
        )  # fmt: skip
        s.count_newton(counts)
        s.jacobian_is(system if status == OK else None, y1, q_in)
        return (y1, f1, err) if status == OK else None


# ------------------------------------------------------------------ compiled twins
@cached_njit
def _scale_into(base: np.ndarray, rtol: float, y0: np.ndarray, y1: np.ndarray, sc: np.ndarray) -> None:
    """sc = base + rtol·max(|y0|, |y1|): the column's ``error_scale`` with its absolute part ``base``."""
    for i in range(sc.size):
        sc[i] = base[i] + rtol * max(abs(y0[i]), abs(y1[i]))


@cached_njit
def _filtered_norm(
    mass: np.ndarray, scale: float, jac: np.ndarray, parts: tuple[np.ndarray, np.ndarray], kappa: float,
    weights: np.ndarray, raw: np.ndarray, base: np.ndarray, rtol: float, y0: np.ndarray, y1: np.ndarray,
    work: np.ndarray,
) -> tuple[int, float]:  # fmt: skip
    """(status, err): the controller's ``error_norm`` of (M − scale·J)⁻¹ raw with the scales of (y0, y1)."""
    m, n = raw.size, jac.shape[1]
    x, sc = np.empty(m), np.empty(m)
    if not solve_shifted(mass, scale, jac, parts[0], parts[1], kappa, weights, raw, x, work, False):
        return FAILED, 0.0
    for i in range(m):
        if not math.isfinite(x[i]):
            return FAILED, 0.0
    _scale_into(base, rtol, y0, y1, sc)
    total = 0.0
    for i in range(n):
        r = x[i] / sc[i]
        total += r * r
    if m == n:
        return OK, math.sqrt(total / n)
    r = x[n] / sc[n]  # the surface variable s; the outflux A is not error-controlled
    return OK, math.sqrt((total + r * r) / (n + 1))


@cached_njit
def trbdf2_first(
    system: Any, y0: np.ndarray, f0: np.ndarray, dt: float, mass: np.ndarray, base: np.ndarray, rtol: float,
    tol: float, max_iter: int, q_in: float, kappa: float, weights: np.ndarray, yg: np.ndarray, fg: np.ndarray,
    jac: np.ndarray, parts: tuple[np.ndarray, np.ndarray], counts: np.ndarray, evaluated: bool = False,
) -> int:  # fmt: skip
    """The trapezoidal stage of :meth:`TRBDF2.step`: yg, F(yg) from y0, F0 (Newton from y0).

    ``evaluated``: ``jac`` (and ``parts``) hold J(y0) of this compiled column at this feed and F0
    is its F(y0) (the step before ended at y0 on it,
    :meth:`~heaptransient.solvers.controller.ColumnSolver.jacobian_holds`): the Newton's first
    evaluation is skipped, bit for bit the same numbers.
    """
    m = y0.size
    sc, const = np.empty(m), np.empty(m)
    _scale_into(base, rtol, y0, y0, sc)
    hd = D * dt
    for i in range(m):
        const[i] = mass[i] * y0[i] + hd * f0[i]
        yg[i] = y0[i]
        fg[i] = f0[i]
    return newton(
        system, yg, const, hd, mass, sc, tol, max_iter, q_in, kappa, weights, fg, jac, parts, counts, evaluated
    )


@cached_njit
def trbdf2_second(
    system: Any, y0: np.ndarray, f0: np.ndarray, yg: np.ndarray, fg: np.ndarray, dt: float, mass: np.ndarray,
    base: np.ndarray, rtol: float, tol: float, max_iter: int, q_in: float, kappa: float, weights: np.ndarray,
    y1: np.ndarray, f1: np.ndarray, jac: np.ndarray, parts: tuple[np.ndarray, np.ndarray], counts: np.ndarray,
    work: np.ndarray, same_column: bool,
) -> tuple[int, float]:  # fmt: skip
    """The BDF2 stage and the filtered error of :meth:`TRBDF2.step`: (status, err); y1, F(y1) in place.

    ``same_column``: the stage's compiled column is the first stage's (no explicit time
    dependence) and, on a moving surface, its feed too, so F(yg) and J(yg) — where the first
    stage's Newton ended, still in ``fg``, ``jac`` and ``parts`` — are the second's first
    evaluation, bit for bit.
    """
    m = y0.size
    sc, const, raw = np.empty(m), np.empty(m), np.empty(m)
    _scale_into(base, rtol, y0, y0, sc)
    hd = D * dt
    for i in range(m):
        const[i] = mass[i] * (W1 * yg[i] - W0 * y0[i])
        y1[i] = yg[i]
        f1[i] = fg[i]
    status = newton(system, y1, const, hd, mass, sc, tol, max_iter, q_in, kappa, weights, f1, jac, parts, counts, same_column)  # fmt: skip
    if status != OK:
        return FAILED, 0.0
    k, g2, g3 = 2.0 * C_ERR * dt, GAMMA * (1.0 - GAMMA), 1.0 - GAMMA
    for i in range(m):
        raw[i] = k * (f0[i] / GAMMA - fg[i] / g2 + f1[i] / g3)
    return _filtered_norm(mass, hd, jac, parts, kappa, weights, raw, base, rtol, y0, y1, work)


@cached_njit
def trbdf2_step(
    first: Any, second: Any, same_column: bool, evaluated: bool, y0: np.ndarray, f0: np.ndarray, dt: float, mass: np.ndarray,
    base: np.ndarray, rtol: float, tol: float, max_iter: int, q_g: float, q_1: float, kappa: float,
    weights: np.ndarray, yg: np.ndarray, fg: np.ndarray, y1: np.ndarray, f1: np.ndarray, jac: np.ndarray,
    parts: tuple[np.ndarray, np.ndarray], counts: np.ndarray, work: np.ndarray,
) -> tuple[int, float]:  # fmt: skip
    """Both stages of :meth:`TRBDF2.step` in one call (:func:`trbdf2_first`, then :func:`trbdf2_second`): (status, err).

    ``first`` and ``second`` are the compiled columns at the two stages' times;
    ``same_column`` that they are one (no explicit time dependence) with one feed (:func:`trbdf2_second`);
    ``evaluated`` that ``jac`` holds J(y0) of ``first`` (:func:`trbdf2_first`). ``counts`` adds up the Newton counts of both stages.
    """
    status = trbdf2_first(first, y0, f0, dt, mass, base, rtol, tol, max_iter, q_g, kappa, weights, yg, fg, jac, parts, counts, evaluated)  # fmt: skip
    if status != OK:
        return status, 0.0
    return trbdf2_second(
        second, y0, f0, yg, fg, dt, mass, base, rtol, tol, max_iter, q_1, kappa, weights, y1, f1, jac, parts,
        counts, work, same_column,
    )  # fmt: skip


@cached_njit
def euler_step(
    system: Any, y0: np.ndarray, f0: np.ndarray, dt: float, mass: np.ndarray, base: np.ndarray, rtol: float,
    tol: float, max_iter: int, q_in: float, kappa: float, weights: np.ndarray, y1: np.ndarray, f1: np.ndarray,
    jac: np.ndarray, parts: tuple[np.ndarray, np.ndarray], counts: np.ndarray, work: np.ndarray,
    evaluated: bool = False,
) -> tuple[int, float]:  # fmt: skip
    """:meth:`BackwardEuler.step` compiled: (status, err); y1, F(y1) in place (``evaluated``: as :func:`trbdf2_first`)."""
    m = y0.size
    sc, const, raw = np.empty(m), np.empty(m), np.empty(m)
    _scale_into(base, rtol, y0, y0, sc)
    for i in range(m):
        const[i] = mass[i] * y0[i]
        y1[i] = y0[i]
        f1[i] = f0[i]
    if newton(system, y1, const, dt, mass, sc, tol, max_iter, q_in, kappa, weights, f1, jac, parts, counts, evaluated) != OK:  # fmt: skip
        return FAILED, 0.0
    half = 0.5 * dt
    for i in range(m):
        raw[i] = half * (f1[i] - f0[i])
    return _filtered_norm(mass, dt, jac, parts, kappa, weights, raw, base, rtol, y0, y1, work)
