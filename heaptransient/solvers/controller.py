r"""The adaptive step controller of every heaptransient solver; the schemes plug into it.

It integrates :math:`M\dot y = F(y, t)` of a :class:`~heaptransient.solvers.protocol.Column`
through py-pde (a :class:`pde.solvers.base.SolverBase`: ``eq.solve(state, t_range,
solver=NAME, ...)``), one step of a :class:`~heaptransient.solvers.schemes.Scheme` at a time:

* **step size.** A step is accepted when its error estimate ``err`` (RMS relative to
  ``atol·ref + rtol·|y|``) is ≤ 1 and the next one is :math:`h\,\min(5, \max(0.2, 0.9\,\mathrm{err}^{-1/(p+1)}))`;
  a rejected step is retried with :math:`h\max(0.2, 0.9\,\mathrm{err}^{-1/(p+1)})`. With
  ``adaptive=False`` the step stays what it is (and a rejection or failure is an error).
* **failures.** A stage whose Newton iteration fails (no convergence, a singular or
  non-finite step) is retried with a quarter of the step; below ``dt_min``
  :class:`pde.solvers.base.ConvergenceError` says what to change.
* **landing.** A step never crosses the column's breakpoints (the knots of a feed
  schedule, :meth:`~heaptransient.solvers.protocol.Column.next_breakpoint`), the
  ``landings`` (:class:`~heaptransient.solvers.protocol.Landings`: the stored times, shown
  the state there without a return to py-pde) nor the end of the call; a step clipped to
  them says nothing about the next step size. A landing is therefore stepped exactly as
  the end of a call: handing the stepper back at every stored time or landing on them
  in one call takes the same steps.
* **events.** Before a step is accepted ``pde.monitor(y0, t0, y1, t1)`` (if set) sees it:
  ``"refine"`` retries it with a quarter of its size (an event inside it needs a
  shorter step), a string is a reason to stop (the step is accepted, ``info["stop"]``
  set, and the run ends through py-pde's :class:`~pde.trackers.base.FinishedSimulation`).
* **interrupts.** A requested stop (:mod:`heaptransient.tools.interrupt`) is honoured
  between steps and between the stages of a step (the step is then dropped).
* **history and resume.** ``info`` counts steps, rejections, Newton iterations and
  failures and records the steady residual after every step; at every boundary it
  hands back, the controller writes :attr:`~heaptransient.solvers.protocol.Column.solver_state`:
  what a resumed run (``resume_state=``) needs to take exactly the steps this one takes next.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from pde.solvers.base import ConvergenceError, SolverBase
from pde.trackers.base import FinishedSimulation

from heaptransient.solvers.exact_step import ExactEuler
from heaptransient.solvers.linear import solve_shifted
from heaptransient.solvers.newton import OK, column_rate, newton
from heaptransient.solvers.schemes import STOPPED, TRBDF2, BackwardEuler, Scheme
from heaptransient.tools import interrupt

if TYPE_CHECKING:
    from pde.tools.typing import StepperType, TField

    from heaptransient.solvers.protocol import Column, Landings

NEWTON_HINT = (
    "Loosen the stress regularisation (increase numerics.eps), refine the grid (numerics.cells) "
    "or start from a smoother initial profile."
)
_EMPTY = np.empty(0)
SCHEMES: dict[str, type[Scheme]] = {"trbdf2": TRBDF2, "euler": BackwardEuler, "exact": ExactEuler}
"""The schemes by ``method`` name."""


class ColumnSolver(SolverBase):
    """The one step controller (module docstring); subclasses name a configuration for py-pde."""

    name = ""
    methods: ClassVar[tuple[str, ...]] = ("trbdf2", "euler")
    """The schemes this configuration offers (keys of :data:`SCHEMES`)."""
    aliases: ClassVar[dict[str, str]] = {}
    """Other names a configuration accepts for its schemes."""
    newton_hint: ClassVar[str] = NEWTON_HINT
    pde: Column  # type: ignore[assignment]  # a Column is a py-pde PDEBase (heaptransient.column.model.ColumnPDE)

    def __init__(
        self,
        pde: Column,
        *,
        backend: str = "numpy",
        method: str | None = None,
        adaptive: bool = True,
        rtol: float = 1e-4,
        atol: float = 1e-6,
        dt_min: float = 1e-12,
        dt_max: float = math.inf,
        newton_tol: float = 1e-3,
        newton_max_iter: int = 25,
        resume_state: dict[str, Any] | None = None,
        first_step: float | None = None,
        landings: Landings | None = None,
    ) -> None:
        super().__init__(pde, backend="numpy")  # type: ignore[arg-type]  # a Column is a PDEBase
        if not hasattr(pde, "compiled"):
            raise TypeError(
                f"solver {self.name!r} needs a heaptransient.HeapFlowPDE (a heaptransient column); "
                "use py-pde's own solvers for other equations"
            )
        self.check_column(pde)
        method = self.aliases.get(method, method) if method is not None else self.methods[0]
        if method not in self.methods:
            raise ValueError(f"method = {method!r} is not known; choose one of {', '.join(self.methods)}")
        self.scheme: Scheme = SCHEMES[method](self)
        self.method = method
        self.order = self.scheme.order
        self.adaptive = adaptive
        self.rtol, self.atol = rtol, atol
        self.dt_min, self.dt_max = dt_min, dt_max
        self.newton_tol, self.newton_max_iter = newton_tol, newton_max_iter
        self.resume_state = resume_state  # solver_state of an interrupted run, to continue it exactly
        # the first step when it is not py-pde's dt: py-pde fires a tracker within dt/2 of its time,
        # so the dt it is given must stay below the gap to the next stored time
        self.first_step = first_step
        self.landings = landings  # times the stepper lands on and reports without returning to py-pde
        self._stop: str | None = None  # a landing's reason to stop, raised at the next stepper call
        self._counts = np.zeros(3, dtype=np.int64)
        self._border = pde.border
        n = pde.cells
        # the Newton matrix of the last solve: the error filter reads it before the next solve overwrites it
        self._jac = np.empty((3, n))
        self._parts = (_EMPTY, _EMPTY) if self._border is None else (np.empty(n), np.empty(n))
        self._kappa: float = 0.0 if self._border is None else self._border.kappa
        self._weights: np.ndarray = _EMPTY if self._border is None else self._border.weights
        self._work = np.empty(5 * n)
        # the compiled column and the state whose F and J the compiled Newton's buffers hold (jacobian_holds)
        self._evaluated_at: tuple[Any, np.ndarray, float] | None = None
        # (t, rejections) of the step from t last rejected: a second rejection shrinks it five-fold
        self._rejection: tuple[float, int] | None = None
        self._absolute: np.ndarray | None = None
        # the compiled steps run on this class's linear systems, not on those a subclass brings
        self._fused = (
            type(self)._newton is ColumnSolver._newton
            and type(self).solve_newton_matrix is ColumnSolver.solve_newton_matrix
        )

    def check_column(self, pde: Column) -> None:
        """Refuse a column this configuration cannot step (TypeError naming the solver)."""

    # -------------------------------------------------------------- Newton
    def _newton(
        self,
        y: np.ndarray,
        t: float,
        piece: int | None,
        const: np.ndarray,
        scale: float,
        sc: np.ndarray,
        t_feed: float | None = None,
    ) -> tuple[np.ndarray, np.ndarray, Any] | None:
        """Solve R(y) = M y − scale·F(y, t) − const = 0 in place; (y, F(y), the Newton matrix's parts) or None.

        The whole iteration is one compiled call (:func:`heaptransient.solvers.newton.newton`)
        on the column's compiled assembler; ``t_feed`` (default t) is when the feed is taken.
        """
        pde, counts, border = self.pde, self._counts, self._border
        rate, jac, parts = np.empty_like(y), self._jac, self._parts
        self._evaluated_at = None  # the Python form overwrites the buffers the compiled steps reuse
        counts[:] = 0
        q_in = 0.0 if border is None else pde.feed(t if t_feed is None else t_feed, piece)
        status = newton(
            pde.compiled(t), y, const, scale, pde.mass, sc, self.newton_tol, self.newton_max_iter,
            q_in, self._kappa, self._weights, rate, jac, parts, counts,
        )  # fmt: skip
        self.count_newton(counts)
        if status != OK:
            return None
        system = (jac, None if border is None else (parts[0], parts[1], self._kappa, self._weights))
        return y, rate, system

    def solve_newton_matrix(self, system: Any, scale: float, raw: np.ndarray) -> np.ndarray | None:
        """(M − scale·J)⁻¹ raw with J of the last Newton solve (``system`` from :meth:`_newton`); None if singular.

        The schemes filter their raw error estimates through it. This and :meth:`_newton`
        are the only places that know the linear system's structure (tridiagonal or
        bordered here): a geometry with another structure overrides the two.
        """
        jac, border = system
        a, c, kappa, weights = (
            (self._parts[0], self._parts[1], self._kappa, self._weights)
            if border is not None
            else (_EMPTY, _EMPTY, 0.0, _EMPTY)
        )
        x = np.empty(raw.size)
        ok = solve_shifted(self.pde.mass, scale, jac, a, c, kappa, weights, raw, x, self._work, False)
        return x if ok else None

    def rate(self, y: np.ndarray, t: float, piece: int | None) -> np.ndarray:
        """F(y, t) a step starts from: the compiled column's on this class's linear algebra (the numbers a
        Newton solve of the compiled steps ends with, to the last bit), else the column's numpy form."""
        return column_rate(self.pde, y, t, piece) if self._fused else self.pde.rate(y, t, piece)

    def jacobian_holds(self, system: Any, y: np.ndarray, q_in: float) -> bool:
        """Whether the Newton matrix buffer holds J(y) of the compiled column ``system`` at the feed ``q_in`` (and the rate F(y) was handed on).

        An accepted step of a compiled scheme ends with its last evaluation at y1 (:meth:`jacobian_is`);
        the next step starts from that very array on the same column (no explicit time
        dependence) and, on a moving surface, the same feed (a constant one), so its first Newton
        evaluation is skipped: the same numbers, one assembly fewer a step. A rejected or failed
        step, or any other array, evaluates anew.
        """
        held = self._evaluated_at
        return held is not None and held[0] is system and held[1] is y and held[2] == q_in

    def jacobian_is(self, system: Any, y: np.ndarray, q_in: float) -> None:
        """The compiled Newton's buffers now hold F and J at ``y`` of ``system`` with the feed ``q_in`` (None: nothing known)."""
        self._evaluated_at = None if system is None else (system, y, q_in)

    def count_newton(self, counts: np.ndarray) -> None:
        """Add a compiled Newton's (iterations, F evaluations, J evaluations) to ``info``."""
        info = self.info
        info["newton_iterations"] += int(counts[0])
        info["rhs_evaluations"] += int(counts[1])
        info["jacobian_evaluations"] += int(counts[2])

    def absolute_scale(self, y0: np.ndarray) -> np.ndarray:
        """The absolute part of the error scales at y0: the column's ``error_scale`` with rtol = 0 (fixed for a run
        on a fixed surface)."""
        if self._border is not None or self._absolute is None:
            base = self.pde.error_scale(y0, None, self.atol, 0.0)
            if self._border is not None:
                return base
            self._absolute = base
        return self._absolute

    def _step(self, y0: np.ndarray, f0: np.ndarray | None, t: float, dt: float, piece: int | None) -> Any:
        """One step of the scheme: (y1, f1, err), None if a Newton solve failed, :data:`STOPPED` on a stop request.

        On the column's own linear systems the scheme's compiled twin (``Scheme.fused``) takes it;
        a subclass with other linear algebra (its own :meth:`_newton`) runs the Python form on its hooks.
        """
        if self._fused and f0 is not None:
            return self.scheme.fused(y0, f0, t, dt, piece)
        return self.scheme.step(y0, f0, t, dt, piece)

    def error_norm(self, estimate: np.ndarray, sc: np.ndarray) -> float:
        """RMS of ``estimate/sc`` over the error-controlled unknowns (finite scales)."""
        if self._border is None:
            return math.sqrt(np.mean((estimate / sc) ** 2))
        n = self.pde.cells
        return math.sqrt((np.sum((estimate[:n] / sc[:n]) ** 2) + (estimate[n] / sc[n]) ** 2) / (n + 1))

    # -------------------------------------------------------- step sizes
    def shrink_after_failure(self, dt: float, t: float) -> float:
        """Step size after a failed implicit solve: a quarter, or ConvergenceError saying what to change."""
        self.info["newton_failures"] += 1
        dt_next = dt * 0.25
        if not self.adaptive or dt_next < self.dt_min:
            raise ConvergenceError(f"{self.name}: Newton failed at t = {t:.6g} with dt = {dt:.3g}. {self.newton_hint}")
        return dt_next

    def shrink_after_rejection(self, dt: float, t: float, err: float) -> float:
        r"""Step size after a step whose error estimate ``err`` exceeded 1 (or ConvergenceError below dt_min).

        :math:`h\max(0.2,\ 0.9\,\mathrm{err}^{-1/(p+1)})`, the rule of an error that falls like
        :math:`h^{p+1}`; from the second rejection of the step from t on, 0.2 h (as CVODE's
        ``CVodeSetNumFailsEtaMaxErrFail`` default: after two error-test failures the step shrinks
        at least five-fold). A start from rest, where the stress turns from static to flowing
        within the first step, has an error that falls like :math:`h^{0.9}`: the first rule alone
        took seven rejections there (the fed heap of docs/performance.md on 1600 cells, each a
        Newton solve of 20–30 iterations), with the second three. The bound depends on the count
        alone, not on the error's value: an order read from two errors would carry their
        round-off into every later step size (two forms of one run, equal to round-off, drifted
        apart by 1e-8). The count is part of the resume state.
        """
        self.info["rejected"] += 1
        dt_next = dt * max(0.2, 0.9 * err**self.scheme.exponent)
        count = self._rejection[1] + 1 if self._rejection is not None and self._rejection[0] == t else 1
        self._rejection = (t, count)
        if count >= 2:
            dt_next = min(dt_next, 0.2 * dt)
        if dt_next < self.dt_min:
            raise ConvergenceError(
                f"{self.name}: step size fell below dt_min = {self.dt_min:g} at t = {t:.6g}; "
                "loosen numerics.rtol/atol or the regularisation numerics.eps"
            )
        return dt_next

    # ------------------------------------------------------- py-pde contract
    def make_stepper(self, state: TField, dt: float | None = None) -> StepperType:
        """Return ``stepper(state, t_start, t_end) -> t_end``; advances ``state.data`` (and the column's surface)."""
        dt = 1e-3 if dt is None else dt
        info, pde, scheme = self.info, self.pde, self.scheme
        info.update(
            dt=float(dt),
            steps=0,
            rejected=0,
            newton_failures=0,
            newton_iterations=0,
            rhs_evaluations=0,
            jacobian_evaluations=0,
            dt_adaptive=self.adaptive,
            method=scheme.label,
            order=self.order,
            stochastic=False,
            backend="numpy",
            history_t=[],
            history_residual=[],
            dt_last=float(dt),
            dt_next=float(dt if self.first_step is None else self.first_step),
            dt_max_accepted=0.0,
            stop=None,
            event_refinements=0,
        )
        info.update(scheme.counters())
        moving = self._border is not None
        cache: dict[str, Any] = {"t": None, "y": None, "f": None, "piece": None, "u": None}
        rs = self.resume_state
        if rs:
            info["dt_next"] = float(rs["dt_next"])
            if "dt_last" in rs:
                info["dt_last"] = float(rs["dt_last"])
            if rs.get("y") is not None:
                f = rs.get("f")
                cache.update(
                    t=float(rs["t"]),
                    y=np.array(rs["y"]),
                    f=None if f is None else np.array(f),
                    piece=rs.get("piece"),
                    u=np.array(state.data),
                )
            if rs.get("rejection") is not None:
                t_r, count = rs["rejection"]
                self._rejection = (float(t_r), int(count))
            scheme.restore(rs)
        pde.solver_info = info  # read by checkpoints between steps

        landings = self.landings
        history_t, history_residual = info["history_t"], info["history_residual"]

        def stepper(state: TField, t_start: float, t_end: float) -> float:
            t = t_start
            if self._stop is not None:  # a landing stopped the run: py-pde has run its trackers of that time
                raise FinishedSimulation(self._stop)
            if cache["t"] == t and np.array_equal(cache["u"], state.data):
                y, f, f_piece = cache["y"], cache["f"], cache["piece"]  # first-same-as-last
            else:
                y, f, f_piece = pde.pack(state.data), None, None
            scheme.begin(t)
            dt_next = info["dt_next"]
            t_land = math.inf if landings is None else landings.next_time(t)
            while t < t_end - 1e-12 * max(1.0, abs(t_end)):
                if interrupt.requested:  # a requested stop happens here, between steps
                    finish(state, t, y, f, f_piece, dt_next)  # the run's checkpoint takes this step boundary
                    interrupt.check()
                t_stop = min(t_end, pde.next_breakpoint(t), t_land)
                dt = min(dt_next, self.dt_max, t_stop - t)
                last = dt >= (t_stop - t) * (1 - 1e-12)
                if last:  # land exactly on the end or a knot (a feed's mass is booked exactly)
                    dt = t_stop - t
                piece = pde.piece_of_step(t, t + dt)
                if scheme.needs_rate and (f is None or f_piece != piece):
                    f = self.rate(y, t, piece)
                    f_piece = piece
                    info["rhs_evaluations"] += 1
                out = self._step(y, f, t, dt, piece)
                if out is STOPPED:
                    continue
                if out is None:
                    dt_next = self.shrink_after_failure(dt, t)
                    continue
                y1, f1, err = out
                if self.adaptive and err > 1.0:
                    dt_next = self.shrink_after_rejection(dt, t, err)
                    continue
                t1 = t_stop if last else t + dt
                monitor = pde.monitor
                reason = monitor(y, t, y1, t1) if monitor is not None else None
                if reason == "refine":  # an event inside the step: locate it with shorter steps
                    info["event_refinements"] += 1
                    dt_next = 0.25 * dt
                    continue
                residual = scheme.accept(y, y1, f1, t1, dt, piece)
                y, f, t = y1, f1, t1
                info["steps"] += 1
                history_t.append(t)
                history_residual.append(residual)
                if self.adaptive:
                    grow = 5.0 if err == 0 else min(5.0, max(0.2, 0.9 * err**scheme.exponent))
                    # a step clipped to the end, a knot or a landing says nothing about the next one
                    dt_next = max(dt_next, dt * grow) if last else dt * grow
                info["dt_last"] = dt
                if dt > info["dt_max_accepted"]:
                    info["dt_max_accepted"] = dt
                if reason:
                    finish(state, t, y, f, f_piece, dt_next)
                    info["stop"] = reason
                    raise FinishedSimulation(f"{reason} at t = {t:.6g}")
                if t == t_land:
                    assert landings is not None
                    # the state of the landing for its trackers, and what resumes there (a fed run's checkpoint
                    # is written at every stored state): as if the stepper had returned at t
                    finish(state, t, y, f, f_piece, dt_next, landing=True)
                    stop = landings.land(state, t)
                    t_land = landings.next_time(t)
                    if stop is not None:  # py-pde's own trackers of t run first; the next call raises
                        self._stop = stop
                        break
            finish(state, t, y, f, f_piece, dt_next)
            return t

        def finish(
            state: TField,
            t: float,
            y: np.ndarray,
            f: np.ndarray | None,
            f_piece: int | None,
            dt_next: float,
            landing: bool = False,
        ) -> None:
            pde.unpack_into(y, state.data)
            info["dt_next"] = dt_next
            info["t_reached"] = t
            if not landing:  # the state the next stepper call may start from (first-same-as-last)
                cache.update(t=t, y=y, f=f, piece=f_piece, u=state.data.copy())
            # what a resumed run needs to take exactly the steps this one takes next
            solver_state: dict[str, Any] = {"t": t}
            if moving:
                solver_state.update(y=y, f=f, piece=None if f_piece is None else int(f_piece))
            solver_state["dt_next"] = dt_next
            if self._rejection is not None and self._rejection[0] == t:  # a stop between two attempts of a step
                solver_state["rejection"] = list(self._rejection)
            if moving:
                solver_state["dt_last"] = info["dt_last"]
            solver_state.update(scheme.state(t))
            pde.solver_state = solver_state

        return stepper  # type: ignore[return-value]  # StepperType is generic in the field
