r"""An adaptive implicit solver for :class:`~heaptransient.column.model.HeapFlowPDE`, registered with py-pde.

The semi-discrete system :math:`M\dot u = F(u, t)` is stiff: the regularised
static zone has a diffusivity :math:`\sim\mu_s P/\dot\gamma_\varepsilon`, so an
explicit step would have to shrink like :math:`\dot\gamma_\varepsilon\,\Delta z^2/(\mu_s P)`.
Each step here solves its implicit stages with Newton's method on the exact
tridiagonal Jacobian :math:`J = \partial F/\partial u` assembled by the effects
(O(N) per iteration; the whole iteration runs compiled, :mod:`heaptransient.column.kernels`).

``method="trbdf2"`` (second order, L-stable; Bank et al. 1985, Hosea & Shampine 1996)
    with :math:`\gamma = 2-\sqrt2` and :math:`d = \gamma/2`, a trapezoidal stage
    :math:`M(u_\gamma - u_n) = d\,h\,(F_n + F_\gamma)` and a BDF2 stage
    :math:`M(u_{n+1} - w_1 u_\gamma + w_0 u_n) = d\,h\,F_{n+1}`,
    :math:`w_1 = 1/(\gamma(2-\gamma))`, :math:`w_0 = (1-\gamma)^2/(\gamma(2-\gamma))`.
    Both stages have the Newton matrix :math:`M - d h J`. The local error
    :math:`C h^3 u'''`, :math:`C = (-3\gamma^2 + 4\gamma - 2)/(12(2-\gamma))`, is
    estimated from the divided difference of :math:`F_n, F_\gamma, F_{n+1}` and
    filtered through :math:`(M - d h J)^{-1}M` so that stiff, decayed components
    do not force small steps.
``method="euler"`` (backward Euler, first order, L-stable)
    :math:`M(u_{n+1} - u_n) = h F_{n+1}`; local error :math:`\tfrac h2 (F_{n+1} - F_n)`
    filtered through :math:`(M - hJ)^{-1}`. With the drive off it never raises the
    kinetic energy, for any h.

The step is accepted when the RMS of the error relative to
``atol·v_ref + rtol·|u|`` is ≤ 1 and resized by the usual
:math:`0.9\,\mathrm{err}^{-1/(p+1)}` rule. A stage whose Newton iteration does not
converge, diverges or produces a non-finite value is rejected and retried with a
quarter of the step; below ``dt_min`` the solver raises
:class:`pde.solvers.base.ConvergenceError` saying what to change. ``self.info``
records steps, rejections, Newton iterations and failures, and the history of the
steady residual per accepted step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from pde.solvers.base import ConvergenceError, SolverBase
from scipy.linalg.lapack import dgtsv

from heaptransient.column import kernels
from heaptransient.tools import interrupt

if TYPE_CHECKING:
    from pde.tools.typing import StepperType, TField

    from heaptransient.column.model import HeapFlowPDE

    class AdaptiveSolver(Protocol):
        """What the step-size rules read: the three solvers here (static typing only)."""

        name: str
        info: dict[str, Any]
        adaptive: bool
        dt_min: float


GAMMA = 2.0 - math.sqrt(2.0)
D = GAMMA / 2.0
W1 = 1.0 / (GAMMA * (2.0 - GAMMA))
W0 = (1.0 - GAMMA) ** 2 / (GAMMA * (2.0 - GAMMA))
C_ERR = (-3.0 * GAMMA**2 + 4.0 * GAMMA - 2.0) / (12.0 * (2.0 - GAMMA))
METHODS = {"trbdf2": 2, "euler": 1}
STOPPED = object()
"""What ``_step`` returns when a stop was requested between its stages: the step is dropped."""


NEWTON_HINT = (
    "Loosen the stress regularisation (increase numerics.eps), refine the grid (numerics.cells) "
    "or start from a smoother initial profile."
)


def shrink_after_failure(solver: AdaptiveSolver, dt: float, t: float, hint: str = NEWTON_HINT) -> float:
    """Step size after a failed implicit solve: a quarter, or ConvergenceError saying what to change."""
    solver.info["newton_failures"] += 1
    dt_next = dt * 0.25
    if not solver.adaptive or dt_next < solver.dt_min:
        raise ConvergenceError(f"{solver.name}: Newton failed at t = {t:.6g} with dt = {dt:.3g}. {hint}")
    return dt_next


def shrink_after_rejection(solver: AdaptiveSolver, dt: float, t: float, err: float, exponent: float) -> float:
    """Step size after a step whose error estimate ``err`` exceeded 1 (or ConvergenceError below dt_min)."""
    solver.info["rejected"] += 1
    dt_next = dt * max(0.2, 0.9 * err**exponent)
    if dt_next < solver.dt_min:
        raise ConvergenceError(
            f"{solver.name}: step size fell below dt_min = {solver.dt_min:g} at t = {t:.6g}; "
            "loosen numerics.rtol/atol or the regularisation numerics.eps"
        )
    return dt_next


def line_search(g: Callable[[float], float], g0: float, g1: float, max_iter: int = 30) -> float:
    """λ in (0, 1) with |g(λ)| ≤ |g0|/2 for an increasing g with g(0) = g0 < 0 < g1 = g(1).

    Regula falsi with the Illinois modification (the retained end's value is halved
    when the same side is kept twice), λ kept a little inside the bracket: the rule
    of :func:`heaptransient.column.kernels.falsi_point` and :func:`~heaptransient.column.kernels.falsi_update`,
    which the compiled Newton uses too.
    """
    lo, g_lo, hi, g_hi, side, lam = 0.0, g0, 1.0, g1, 0, 0.5
    for _ in range(max_iter):
        lam = kernels.falsi_point(lo, g_lo, hi, g_hi)
        value = g(lam)
        if abs(value) <= 0.5 * abs(g0):
            return lam
        lo, g_lo, hi, g_hi, side = kernels.falsi_update(lo, g_lo, hi, g_hi, side, lam, value)
    return lam


def _solve(mass: np.ndarray, scale: float, jac: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
    """Solve (diag(mass) - scale·J) x = rhs for tridiagonal J in band layout."""
    diag = mass - scale * jac[1]
    upper = -scale * jac[0, 1:]
    lower = -scale * jac[2, :-1]
    _, _, _, x, info = dgtsv(lower, diag, upper, rhs)
    if info != 0:
        return None
    return x


class ImplicitHeapSolver(SolverBase):
    """Adaptive Newton–TR-BDF2 / backward-Euler solver for :class:`~heaptransient.column.model.HeapFlowPDE`.

    Use through py-pde: ``eq.solve(state, t_range, dt=..., solver="heap-implicit", method="trbdf2")``.
    """

    name = "heap-implicit"
    pde: HeapFlowPDE

    def __init__(
        self,
        pde: HeapFlowPDE,
        *,
        backend: str = "numpy",
        method: str = "trbdf2",
        adaptive: bool = True,
        rtol: float = 1e-4,
        atol: float = 1e-6,
        dt_min: float = 1e-12,
        dt_max: float = math.inf,
        newton_tol: float = 1e-3,
        newton_max_iter: int = 25,
        resume_state: dict[str, Any] | None = None,
        monitor: Callable[[np.ndarray, float, np.ndarray, float], str | None] | None = None,
    ) -> None:
        super().__init__(pde, backend="numpy")
        try:
            self._kernel_args = pde.kernel_arguments  # what the compiled Newton needs
        except AttributeError:
            raise TypeError(
                "solver 'heap-implicit' needs a heaptransient.HeapFlowPDE; use py-pde's own solvers for other equations"
            ) from None
        if method not in METHODS:
            raise ValueError(f"method = {method!r} is not known; choose one of {', '.join(METHODS)}")
        self.method = method
        self.order = METHODS[method]
        self.adaptive = adaptive
        self.rtol, self.atol = rtol, atol
        self.dt_min, self.dt_max = dt_min, dt_max
        self.newton_tol, self.newton_max_iter = newton_tol, newton_max_iter
        self.resume_state = resume_state  # solver_state of an interrupted run, to continue it exactly
        # monitor(u0, t0, u1, t1) sees each step before it is accepted; "refine" retries it shorter
        self.monitor = monitor
        self._counts = np.zeros(3, dtype=np.int64)

    # -------------------------------------------------------------- Newton
    def _newton(
        self, u: np.ndarray, t: float, const: np.ndarray, scale: float, sc: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """Solve R(u) = M u - scale·F(u, t) - const = 0; returns (u, F(u), J) or None when it fails.

        R is the gradient of a strictly convex function (the stress and the wall
        friction are monotone, so J is symmetric negative semi-definite and
        M - scale·J is positive definite). Each Newton direction δ is therefore a
        descent direction, and g(λ) = δ·R(u + λδ) increases with λ: a full step is
        taken unless it overshoots the minimum along δ (g(1) > |g(0)|/2), in which
        case λ is found by regula falsi on g (:func:`line_search`). Newton with this
        line search converges from any start, even where the regularised stress
        turns from -μsP to +μsP within a shear rate γ̇ε. The iteration runs compiled,
        in one call (:func:`heaptransient.column.kernels.newton`); ``u`` is overwritten.
        """
        pde, info, counts = self.pde, self.info, self._counts
        rate, jac = np.empty_like(u), np.empty((3, u.size))
        counts[:] = 0
        status = kernels.newton(
            u,
            const,
            scale,
            pde.mass,
            sc,
            self.newton_tol,
            self.newton_max_iter,
            pde.body_force(t),
            self._kernel_args,
            rate,
            jac,
            counts,
        )
        info["newton_iterations"] += int(counts[0])
        info["rhs_evaluations"] += int(counts[1])
        info["jacobian_evaluations"] += int(counts[2])
        return (u, rate, jac) if status == kernels.OK else None

    # ---------------------------------------------------------------- step
    def _step(
        self, u0: np.ndarray, f0: np.ndarray, t: float, dt: float
    ) -> tuple[np.ndarray, np.ndarray, float] | object | None:
        """One step of size dt; returns (u1, f1, error_norm), None if Newton failed, :data:`STOPPED` on a stop."""
        mass = self.pde.mass
        sc = self.atol * self.pde.velocity_scale + self.rtol * np.abs(u0)
        if self.method == "euler":
            out = self._newton(u0.copy(), t + dt, mass * u0, dt, sc)
            if out is None:
                return None
            u1, f1, jac = out
            raw = 0.5 * dt * (f1 - f0)
            filtered = _solve(mass, dt, jac, raw)
        else:
            stage = self._newton(u0.copy(), t + GAMMA * dt, mass * u0 + D * dt * f0, D * dt, sc)
            if stage is None:
                return None
            ug, fg, _ = stage
            if interrupt.requested:  # each stage takes seconds on 10^6 cells: stop at the step's start
                return STOPPED
            out = self._newton(ug.copy(), t + dt, mass * (W1 * ug - W0 * u0), D * dt, sc)
            if out is None:
                return None
            u1, f1, jac = out
            raw = 2.0 * C_ERR * dt * (f0 / GAMMA - fg / (GAMMA * (1.0 - GAMMA)) + f1 / (1.0 - GAMMA))
            filtered = _solve(mass, D * dt, jac, raw)
        if filtered is None or not np.all(np.isfinite(filtered)):
            return None
        sc1 = self.atol * self.pde.velocity_scale + self.rtol * np.maximum(np.abs(u0), np.abs(u1))
        return u1, f1, math.sqrt(np.mean((filtered / sc1) ** 2))

    # ------------------------------------------------------- py-pde contract
    def make_stepper(self, state: TField, dt: float | None = None) -> StepperType:
        """Return ``stepper(state, t_start, t_end) -> t_end`` advancing ``state.data`` in place."""
        if dt is None:
            dt = 1e-3
        info = self.info
        info.update(
            dt=float(dt),
            steps=0,
            rejected=0,
            newton_failures=0,
            newton_iterations=0,
            rhs_evaluations=0,
            jacobian_evaluations=0,
            event_refinements=0,
            dt_adaptive=self.adaptive,
            method=self.method,
            order=self.order,
            stochastic=False,
            backend="numpy",
            history_t=[],
            history_residual=[],
            dt_last=float(dt),
            dt_next=float(dt),
            dt_max_accepted=0.0,
        )
        if self.resume_state:
            info["dt_next"] = float(self.resume_state["dt_next"])
        pde = self.pde
        exponent = -1.0 / (self.order + 1)
        cache: dict[str, Any] = {"t": None, "f": None}

        def stepper(state: TField, t_start: float, t_end: float) -> float:
            u = state.data
            t = t_start
            # the running step lives in "dt_next": py-pde's controller reads info["dt"]
            # to size its tracker tolerance, which must stay small
            dt_next = info["dt_next"]
            if cache["t"] == t and cache["f"] is not None:
                f = cache["f"]  # first-same-as-last: F at the end of the previous call
            else:
                f = pde.rate(u, t)
                info["rhs_evaluations"] += 1
            while t < t_end - 1e-12 * max(1.0, abs(t_end)):
                if interrupt.requested:  # a requested stop happens here, between steps
                    finish(state, t, u, f, dt_next)  # the run's checkpoint takes this step boundary
                    interrupt.check()
                dt = min(dt_next, self.dt_max, t_end - t)
                last = dt >= t_end - t
                out = self._step(u, f, t, dt)
                if out is STOPPED:
                    continue
                if out is None:
                    dt_next = shrink_after_failure(self, dt, t)
                    continue
                u1: np.ndarray
                f1: np.ndarray
                err: float
                u1, f1, err = out  # type: ignore[misc]  # neither None nor STOPPED: (u1, f1, err)
                if self.adaptive and err > 1.0:
                    dt_next = shrink_after_rejection(self, dt, t, err, exponent)
                    continue
                t1 = t_end if last else t + dt
                if self.monitor is not None and self.monitor(u, t, u1, t1) == "refine":
                    info["event_refinements"] += 1  # an event inside the step: locate it with shorter steps
                    dt_next = 0.25 * dt
                    continue
                u, f = u1, f1
                t = t1
                info["steps"] += 1
                info["history_t"].append(t)
                info["history_residual"].append(pde.force_residual(f))
                if self.adaptive:
                    grow = 5.0 if err == 0 else min(5.0, max(0.2, 0.9 * err**exponent))
                    # a step clipped to t_end says nothing about the next one
                    dt_next = max(dt_next, dt * grow) if last else dt * grow
                info["dt_last"] = dt
                info["dt_max_accepted"] = max(info["dt_max_accepted"], dt)
            finish(state, t, u, f, dt_next)
            return t

        def finish(state: TField, t: float, u: np.ndarray, f: np.ndarray, dt_next: float) -> None:
            state.data[...] = u
            info["dt_next"] = dt_next
            # what a resumed run needs to take exactly the steps this one would have taken
            pde.solver_state = {"t": t, "dt_next": dt_next}  # type: ignore[attr-defined]  # a dynamic attribute
            cache["t"], cache["f"] = t, f

        return stepper  # type: ignore[return-value]  # StepperType is generic in the field
