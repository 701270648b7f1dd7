"""The py-pde solver of the exact-yield mode (``regularisation = "exact"``).

Adaptive backward Euler whose every step is the exact minimiser of the incremental
energy (:class:`heaptransient.column.exact_step.ExactStep`). The active sets of a step are
seeded by a regularised Newton step (the scene's γ̇ε, the predictor only); the
local error is estimated from the second difference of successive states,
:math:`\\tfrac12\\,|\\Delta u_n - (h_n/h_{n-1})\\Delta u_{n-1}|`. Backward Euler of a
convex energy is unconditionally stable and, with the drive off, never raises the
kinetic energy, for any step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from pde.solvers.base import SolverBase

from heaptransient.column.exact_step import ExactStep
from heaptransient.solvers.implicit import ImplicitHeapSolver, shrink_after_failure, shrink_after_rejection
from heaptransient.tools import interrupt

if TYPE_CHECKING:
    from pde.tools.typing import StepperType, TField

    from heaptransient.column.model import HeapFlowPDE


class ExactHeapSolver(SolverBase):
    """Adaptive exact-yield backward Euler for :class:`~heaptransient.column.model.HeapFlowPDE` (``solver="heap-exact"``)."""

    name = "heap-exact"
    pde: HeapFlowPDE

    def __init__(
        self,
        pde: HeapFlowPDE,
        *,
        backend: str = "numpy",
        adaptive: bool = True,
        rtol: float = 1e-4,
        atol: float = 1e-6,
        dt_min: float = 1e-12,
        dt_max: float = math.inf,
        method: str = "euler",
        resume_state: dict[str, Any] | None = None,
        monitor: Callable[[np.ndarray, float, np.ndarray, float], str | None] | None = None,
    ) -> None:
        super().__init__(pde, backend="numpy")
        if not hasattr(pde, "rate_and_jacobian"):
            raise TypeError("solver 'heap-exact' needs a heaptransient.HeapFlowPDE")
        self.adaptive, self.rtol, self.atol = adaptive, rtol, atol
        self.dt_min, self.dt_max = dt_min, dt_max
        self.exact = ExactStep(pde)
        self.predictor = ImplicitHeapSolver(pde, method="euler", rtol=rtol, atol=atol)
        num = pde.scene.numerics
        self.tol_gamma, self.tol_u = 10.0 * num.eps, 10.0 * num.wall_velocity_scale
        self.resume_state = resume_state
        # monitor(u0, t0, u1, t1) sees each step before it is accepted; "refine" retries it shorter
        self.monitor = monitor

    def _predict(self, u0: np.ndarray, t: float, dt: float, sc: np.ndarray) -> np.ndarray:
        self.predictor.info.update(self.info)
        out = self.predictor._newton(u0.copy(), t + dt, self.pde.mass * u0, dt, sc)
        for key in ("rhs_evaluations", "jacobian_evaluations", "newton_iterations"):
            self.info[key] = self.predictor.info[key]
        return u0 if out is None else out[0]

    def make_stepper(self, state: TField, dt: float | None = None) -> StepperType:
        dt = 1e-3 if dt is None else dt
        info = self.info
        info.update(
            dt=float(dt),
            dt_next=float(dt),
            steps=0,
            rejected=0,
            newton_failures=0,
            newton_iterations=0,
            rhs_evaluations=0,
            jacobian_evaluations=0,
            active_set_passes=0,
            event_refinements=0,
            dt_adaptive=self.adaptive,
            method="exact-euler",
            order=1,
            stochastic=False,
            backend="numpy",
            history_t=[],
            history_residual=[],
            dt_last=float(dt),
            dt_max_accepted=0.0,
        )
        pde = self.pde
        memory: dict[str, Any] = {"t": None, "du": None, "dt": None}
        if self.resume_state:
            rs = self.resume_state
            info["dt_next"] = float(rs["dt_next"])
            if rs.get("du") is not None:
                memory.update(t=float(rs["t"]), du=np.asarray(rs["du"], dtype=float), dt=float(rs["dt_prev"]))

        def stepper(state: TField, t_start: float, t_end: float) -> float:
            u = state.data
            t = t_start
            dt_next = info["dt_next"]
            if memory["t"] != t:
                memory.update(du=None, dt=None)
            while t < t_end - 1e-12 * max(1.0, abs(t_end)):
                if interrupt.requested:  # a requested stop happens here, between steps
                    finish(state, t, u, dt_next)  # the run's checkpoint takes this step boundary
                    interrupt.check()
                dt = min(dt_next, self.dt_max, t_end - t)
                last = dt >= t_end - t
                sc = self.atol * pde.velocity_scale + self.rtol * np.abs(u)
                guess = self._predict(u, t, dt, sc)
                if interrupt.requested:  # after the predictor's Newton: drop the step, stop at its start
                    continue
                passes = self.exact.passes
                u1 = self.exact.step(u, dt, t + dt, guess, self.tol_gamma, self.tol_u)
                info["active_set_passes"] += self.exact.passes - passes
                if u1 is None or not np.all(np.isfinite(u1)):
                    dt_next = shrink_after_failure(
                        self, dt, t, "Try a smaller initial dt or the regularised mode (regularisation='sqrt')."
                    )
                    continue
                du = u1 - u
                err = 0.0
                if self.adaptive and memory["du"] is not None:
                    est = 0.5 * (du - (dt / memory["dt"]) * memory["du"])
                    scale = self.atol * pde.velocity_scale + self.rtol * np.maximum(np.abs(u), np.abs(u1))
                    err = math.sqrt(np.mean((est / scale) ** 2))
                    if err > 1.0:
                        dt_next = shrink_after_rejection(self, dt, t, err, -0.5)
                        continue
                t1 = t_end if last else t + dt
                if self.monitor is not None and self.monitor(u, t, u1, t1) == "refine":
                    info["event_refinements"] += 1  # an event inside the step: locate it with shorter steps
                    dt_next = 0.25 * dt
                    continue
                u = u1
                t = t1
                memory.update(du=du, dt=dt)
                info["steps"] += 1
                residual = pde.force_residual(pde.mass * du / dt)
                pde.step_residual = residual
                info["history_t"].append(t)
                info["history_residual"].append(residual)
                if self.adaptive:  # a fixed step stays fixed (as in heap-implicit)
                    grow = 5.0 if err == 0 else min(5.0, max(0.2, 0.9 * err**-0.5))
                    # a step clipped to t_end says nothing about the next one
                    dt_next = max(dt_next, dt * grow) if last else dt * grow
                info["dt_last"] = dt
                info["dt_max_accepted"] = max(info["dt_max_accepted"], dt)
            finish(state, t, u, dt_next)
            return t

        def finish(state: TField, t: float, u: np.ndarray, dt_next: float) -> None:
            state.data[...] = u
            info["dt_next"] = dt_next
            memory["t"] = t
            pde.solver_state = {"t": t, "dt_next": dt_next, "du": memory["du"], "dt_prev": memory["dt"]}  # type: ignore[attr-defined]  # a dynamic attribute

        return stepper  # type: ignore[return-value]  # StepperType is generic in the field
