r"""Implicit solver for the fed column (:class:`~heaptransient.column.fed_model.FedColumnPDE`), registered with py-pde.

The state is :math:`y = (v, s, A)`: N cell values, the surface variable and the
outflux. The semi-discrete system :math:`M\dot y = F(y, t)` (M = diag(φΔζ, 1, 1))
is stepped like :class:`heaptransient.solvers.implicit.ImplicitHeapSolver` — TR-BDF2 or
backward Euler, Newton on every implicit stage, the local error filtered through
:math:`(M - dhJ)^{-1}M` — with two differences.

The Newton matrix is bordered. With T tridiagonal, a = ∂F/∂ṡ, c = ∂F/∂s and the
dense row :math:`r = \partial\dot s/\partial v = -\kappa w` (w the flux weights),

.. math::

    M - hJ = \begin{pmatrix} \tilde A - h\,a\,r^T & -h\,c & 0\\ -h\,r^T & 1 & 0\\ -h\,w^T & 0 & 1\end{pmatrix},
    \qquad \tilde A = \mathrm{diag}(M_v) - hT .

Block elimination (:meth:`BorderedJacobian.solve`): the s-row gives
:math:`h\,r\cdot\delta v = \delta s - b_s`, so :math:`\tilde A\,\delta v = b_v - a b_s + (a + hc)\,\delta s`;
with :math:`x_{1,2} = \tilde A^{-1}(b_v - a b_s,\ a + hc)` (one tridiagonal solve with two
right-hand sides),

.. math::  \delta s = \frac{b_s + h\,r\cdot x_1}{1 - h\,r\cdot x_2},\qquad
           \delta v = x_1 + x_2\,\delta s,\qquad \delta A = b_A + h\,w\cdot\delta v,

O(N) per Newton iteration.

Mass is conserved to round-off. The rows of s and A are affine in y (q = w·v), so
after every Newton update they are solved exactly for the current v, and then
:math:`s/\kappa + A` changes over a stage by exactly :math:`h\sum Q_{in}` — for any v,
converged or not. TR-BDF2 integrates a linear :math:`Q_{in}(t)` exactly, and every step
ends on the schedule's knots (a step ending on a jump uses the value before it), so
:math:`m_0 + s/\kappa + A - \int Q_{in}dt` stays at its initial value to round-off.
Backward Euler, :math:`M(y_{n+1} - y_n) = h F(y_{n+1}, t_n + h/2)`, takes the feed at
the step's midpoint, the exact mean of its linear piece (the feed is the system's
only explicit time dependence): it books the exact fed mass too.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from pde.solvers.base import SolverBase
from pde.trackers.base import FinishedSimulation
from scipy.linalg.lapack import dgtsv

from heaptransient.solvers.implicit import (  # the TR-BDF2 coefficients of heap-implicit
    C_ERR,
    GAMMA,
    METHODS,
    STOPPED,
    W0,
    W1,
    D,
    line_search,
    shrink_after_failure,
    shrink_after_rejection,
)
from heaptransient.tools import interrupt

if TYPE_CHECKING:
    from pde.tools.typing import StepperType, TField

    from heaptransient.column.fed_model import FedColumnPDE


class BorderedJacobian:
    r"""∂(F, ṡ, Ȧ)/∂(v, s, A) = [[T + a rᵀ, c, 0], [rᵀ, 0, 0], [wᵀ, 0, 0]] with r = −κ w."""

    def __init__(self, tri: np.ndarray, a: np.ndarray, c: np.ndarray, kappa: float, weights: np.ndarray) -> None:
        self.tri, self.a, self.c, self.kappa, self.weights = tri, a, c, kappa, weights

    def dense(self) -> np.ndarray:
        """The full (N+2)² matrix (for tests)."""
        n = self.tri.shape[1]
        out = np.zeros((n + 2, n + 2))
        out[:n, :n] = np.diag(self.tri[1]) + np.diag(self.tri[0, 1:], 1) + np.diag(self.tri[2, :-1], -1)
        r = -self.kappa * self.weights
        out[:n, :n] += np.outer(self.a, r)
        out[:n, n] = self.c
        out[n, :n] = r
        out[n + 1, :n] = self.weights
        return out

    def solve(self, mass: np.ndarray, scale: float, rhs: np.ndarray) -> np.ndarray | None:
        """Solve (diag(mass) − scale·J) x = rhs in O(N); None if the tridiagonal block is singular."""
        n = self.tri.shape[1]
        h = scale
        b_v, b_s, b_a = rhs[:n], rhs[n], rhs[n + 1]
        diag = mass[:n] - h * self.tri[1]
        upper = -h * self.tri[0, 1:]
        lower = -h * self.tri[2, :-1]
        two = np.empty((n, 2), order="F")
        two[:, 0] = b_v - self.a * b_s
        two[:, 1] = self.a + h * self.c
        _, _, _, x, info = dgtsv(lower, diag, upper, two)
        if info != 0:
            return None
        r = -self.kappa * self.weights
        den = 1.0 - h * float(np.dot(r, x[:, 1]))
        if den == 0.0 or not math.isfinite(den):
            return None
        ds = (b_s + h * float(np.dot(r, x[:, 0]))) / den
        dv = x[:, 0] + x[:, 1] * ds
        out = np.empty(n + 2)
        out[:n] = dv
        out[n] = ds
        out[n + 1] = b_a + h * float(np.dot(self.weights, dv))
        return out


class FedHeapSolver(SolverBase):
    """Adaptive Newton–TR-BDF2 / backward-Euler solver for :class:`~heaptransient.column.fed_model.FedColumnPDE`.

    Use through py-pde: ``eq.solve(state, t_range, dt=..., solver="heap-fed")``. The
    field holds u; the surface state (s, A) is ``eq.extra`` and is advanced with it.
    Before a step is accepted ``eq.monitor(y0, t0, y1, t1)`` (if set) sees it: it may
    return ``"refine"`` (an event lies inside the step and needs a shorter one: the
    step is retried with a quarter of its size) or a reason to stop (the step is
    accepted, the state written, ``info["stop"]`` set and the run ends there through
    py-pde's :class:`~pde.trackers.base.FinishedSimulation`).
    """

    name = "heap-fed"
    pde: FedColumnPDE

    def __init__(
        self,
        pde: FedColumnPDE,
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
    ) -> None:
        super().__init__(pde, backend="numpy")
        if not hasattr(pde, "rate_and_jacobian") or not hasattr(pde, "extra"):
            raise TypeError("solver 'heap-fed' needs a heaptransient.column.fed_model.FedColumnPDE")
        if method not in METHODS:
            raise ValueError(f"method = {method!r} is not known; choose one of {', '.join(METHODS)}")
        self.method, self.order = method, METHODS[method]
        self.adaptive = adaptive
        self.rtol, self.atol = rtol, atol
        self.dt_min, self.dt_max = dt_min, dt_max
        self.newton_tol, self.newton_max_iter = newton_tol, newton_max_iter
        # the step state of an interrupted run (t, y, f, piece, dt_next, dt_last): it continues exactly
        self.resume_state = resume_state

    # -------------------------------------------------------------- Newton
    def _project(self, y: np.ndarray, t: float, piece: int, const: np.ndarray, scale: float) -> None:
        """Solve the affine rows of s and A exactly for the current v (in place)."""
        pde, n = self.pde, self.pde.cells
        q = pde.flux(y)
        y[n] = const[n] + scale * pde.kappa * (pde.schedule.value(t, piece) - q)
        y[n + 1] = const[n + 1] + scale * q

    def _newton(
        self, y: np.ndarray, t: float, piece: int, const: np.ndarray, scale: float, sc: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, BorderedJacobian] | None:
        """Solve R(y) = M y − scale·F(y, t) − const = 0; returns (y, F, J) or None."""
        pde, mass, info, n = self.pde, self.pde.mass, self.info, self.pde.cells
        self._project(y, t, piece, const, scale)
        rate, jac = pde.rate_and_jacobian(y, t, piece)
        info["rhs_evaluations"] += 1
        residual = mass * y - scale * rate - const
        for _ in range(self.newton_max_iter):
            delta = jac.solve(mass, scale, -residual)
            info["newton_iterations"] += 1
            if delta is None or not np.all(np.isfinite(delta)):
                return None
            g0 = float(np.dot(delta[:n], residual[:n]))
            lam, y_new = 1.0, y + delta
            self._project(y_new, t, piece, const, scale)
            rate, jac = pde.rate_and_jacobian(y_new, t, piece)
            info["rhs_evaluations"] += 1
            res_new = mass * y_new - scale * rate - const
            g1 = float(np.dot(delta[:n], res_new[:n]))
            if g0 < 0 and g1 > 0.5 * abs(g0):
                lam = self._line_search(y, delta, g0, g1, t, piece, const, scale)
                y_new = y + lam * delta
                self._project(y_new, t, piece, const, scale)
                rate, jac = pde.rate_and_jacobian(y_new, t, piece)
                info["rhs_evaluations"] += 1
                res_new = mass * y_new - scale * rate - const
            if not np.all(np.isfinite(res_new)):
                return None
            y, residual = y_new, res_new
            step = lam * delta
            if math.sqrt((np.sum((step[:n] / sc[:n]) ** 2) + (step[n] / sc[n]) ** 2) / (n + 1)) <= self.newton_tol:
                return y, rate, jac
        return None

    def _line_search(
        self,
        y: np.ndarray,
        delta: np.ndarray,
        g0: float,
        g1: float,
        t: float,
        piece: int,
        const: np.ndarray,
        scale: float,
    ) -> float:
        """λ in (0, 1) with |δ_v·R_v(y + λδ)| ≤ |g0|/2 (:func:`heaptransient.solvers.implicit.line_search`)."""
        pde, mass, n = self.pde, self.pde.mass, self.pde.cells

        def g(lam: float) -> float:
            trial = y + lam * delta
            self._project(trial, t, piece, const, scale)
            self.info["rhs_evaluations"] += 1
            return float(np.dot(delta[:n], (mass * trial - scale * pde.rate(trial, t, piece) - const)[:n]))

        return line_search(g, g0, g1)

    # ---------------------------------------------------------------- step
    def _scales(self, y0: np.ndarray, y1: np.ndarray | None = None) -> np.ndarray:
        pde, n = self.pde, self.pde.cells
        mag = np.abs(y0) if y1 is None else np.maximum(np.abs(y0), np.abs(y1))
        ell, _ = pde.geometry.scale(y0[n])
        sc = np.empty_like(y0)
        sc[:n] = self.atol * ell * pde.velocity_scale + self.rtol * mag[:n]
        sc[n] = self.atol * pde.state_scale + self.rtol * mag[n]
        sc[n + 1] = 1.0  # the outflux is not error-controlled (it follows q)
        return sc

    def _step(
        self, y0: np.ndarray, f0: np.ndarray, t: float, dt: float, piece: int
    ) -> tuple[np.ndarray, np.ndarray, float] | object | None:
        """One step: (y1, f1, error_norm); None if Newton failed; ``solver.STOPPED`` on a stop request."""
        mass, n = self.pde.mass, self.pde.cells
        sc = self._scales(y0)
        if self.method == "euler":
            # the feed at the step's midpoint: the exact mean of its linear piece
            out = self._newton(y0.copy(), t + 0.5 * dt, piece, mass * y0, dt, sc)
            if out is None:
                return None
            y1, f1, jac = out
            filtered = jac.solve(mass, dt, 0.5 * dt * (f1 - f0))
        else:
            stage = self._newton(y0.copy(), t + GAMMA * dt, piece, mass * y0 + D * dt * f0, D * dt, sc)
            if stage is None:
                return None
            yg, fg, _ = stage
            if interrupt.requested:  # a stage takes seconds on 10^6 cells: stop at the step's start
                return STOPPED
            out = self._newton(yg.copy(), t + dt, piece, mass * (W1 * yg - W0 * y0), D * dt, sc)
            if out is None:
                return None
            y1, f1, jac = out
            raw = 2.0 * C_ERR * dt * (f0 / GAMMA - fg / (GAMMA * (1.0 - GAMMA)) + f1 / (1.0 - GAMMA))
            filtered = jac.solve(mass, D * dt, raw)
        if filtered is None or not np.all(np.isfinite(filtered)):
            return None
        sc1 = self._scales(y0, y1)
        err = math.sqrt((np.sum((filtered[:n] / sc1[:n]) ** 2) + (filtered[n] / sc1[n]) ** 2) / (n + 1))
        return y1, f1, err

    # ------------------------------------------------------- py-pde contract
    def make_stepper(self, state: TField, dt: float | None = None) -> StepperType:
        """Return ``stepper(state, t_start, t_end) -> t_end``; advances ``state.data`` and ``pde.extra``."""
        dt = 1e-3 if dt is None else dt
        info, pde = self.info, self.pde
        info.update(
            dt=float(dt),
            steps=0,
            rejected=0,
            newton_failures=0,
            newton_iterations=0,
            rhs_evaluations=0,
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
            stop=None,
            event_refinements=0,
        )
        exponent = -1.0 / (self.order + 1)
        cache: dict[str, Any] = {"t": None, "y": None, "f": None, "piece": None, "u": None}
        if self.resume_state:
            rs = self.resume_state
            info.update(dt_next=float(rs["dt_next"]), dt_last=float(rs["dt_last"]))
            cache.update(
                t=float(rs["t"]),
                y=np.array(rs["y"]),
                f=None if rs["f"] is None else np.array(rs["f"]),
                piece=rs["piece"],
                u=np.array(state.data),
            )
        pde.solver_info = info  # type: ignore[attr-defined]  # read by checkpoints between steps
        schedule = pde.schedule

        def stepper(state: TField, t_start: float, t_end: float) -> float:
            t = t_start
            if cache["t"] == t and np.array_equal(cache["u"], state.data):
                y = cache["y"]
            else:
                y = pde.pack(state.data)
                cache["f"] = None
            dt_next = info["dt_next"]
            f, f_piece = cache["f"], cache["piece"]
            while t < t_end - 1e-12 * max(1.0, abs(t_end)):
                if interrupt.requested:  # a requested stop happens here, between steps
                    finish(state, t, y, f, f_piece, dt_next)  # the run's checkpoint takes this step boundary
                    interrupt.check()
                t_stop = min(t_end, schedule.next_breakpoint(t))
                dt = min(dt_next, self.dt_max, t_stop - t)
                last = dt >= (t_stop - t) * (1 - 1e-12)
                if last:  # land exactly on the interrupt or the feed's knot: the fed mass is booked exactly
                    dt = t_stop - t
                piece = schedule.piece_of_step(t, t + dt)
                if f is None or f_piece != piece:
                    f = pde.rate(y, t, piece)
                    f_piece = piece
                    info["rhs_evaluations"] += 1
                out = self._step(y, f, t, dt, piece)
                if out is STOPPED:
                    continue
                if out is None:
                    dt_next = shrink_after_failure(
                        self,
                        dt,
                        t,
                        "Loosen the stress regularisation (numerics.eps), refine the grid "
                        "(numerics.cells) or shorten feed changes (a ramp instead of a step).",
                    )
                    continue
                y1: np.ndarray
                f1: np.ndarray
                err: float
                y1, f1, err = out  # type: ignore[misc]  # neither None nor STOPPED: (y1, f1, err)
                if self.adaptive and err > 1.0:
                    dt_next = shrink_after_rejection(self, dt, t, err, exponent)
                    continue
                t1 = t_stop if last else t + dt
                reason = pde.monitor(y, t, y1, t1) if pde.monitor is not None else None
                if reason == "refine":  # an event inside the step: locate it with shorter steps
                    info["event_refinements"] += 1
                    dt_next = 0.25 * dt
                    continue
                y, f, t = y1, f1, t1
                info["steps"] += 1
                info["history_t"].append(t)
                info["history_residual"].append(pde.residual(y, t, piece, rate=f))
                if self.adaptive:
                    grow = 5.0 if err == 0 else min(5.0, max(0.2, 0.9 * err**exponent))
                    dt_next = max(dt_next, dt * grow) if last else dt * grow
                info["dt_last"] = dt
                info["dt_max_accepted"] = max(info["dt_max_accepted"], dt)
                if reason:
                    finish(state, t, y, f, f_piece, dt_next)
                    info["stop"] = reason
                    raise FinishedSimulation(f"{reason} at t = {t:.6g}")
            finish(state, t, y, f, f_piece, dt_next)
            return t

        def finish(
            state: TField, t: float, y: np.ndarray, f: np.ndarray | None, f_piece: int | None, dt_next: float
        ) -> None:
            u, extra = pde.unpack(y)
            state.data[...] = u
            pde.extra[...] = extra
            info["dt_next"] = dt_next
            info["t_reached"] = t
            cache.update(t=t, y=y, f=f, piece=f_piece, u=state.data.copy())
            # what a resumed run needs to take exactly the steps this one takes next
            pde.solver_state = {  # type: ignore[attr-defined]
                "t": t,
                "y": y,
                "f": f,
                "piece": None if f_piece is None else int(f_piece),
                "dt_next": dt_next,  # type: ignore[attr-defined]  # a dynamic attribute
                "dt_last": info["dt_last"],
            }

        return stepper  # type: ignore[return-value]  # StepperType is generic in the field
