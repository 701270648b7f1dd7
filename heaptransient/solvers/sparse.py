r"""``solver="heap-sparse"``: the column's step controller and schemes on a sparse Newton matrix.

A configuration of :class:`heaptransient.solvers.controller.ColumnSolver` that replaces only
the two places that know the linear system's structure: the Newton solve of a stage
(:func:`heaptransient.solvers.sparse_newton.sparse_newton`, the column's Newton with a sparse
Newton matrix) and the solve of the error filter (:meth:`SparseSolver.solve_newton_matrix`,
the same Newton matrix at the stage's solution). TR-BDF2 and backward Euler, the step sizes,
retries, events and resume state are the column's, unchanged. It steps any state whose
``operator`` has the CSR interface of :mod:`heaptransient.solvers.sparse_newton`: the
cross-channel section (``"heap-section"``) and the non-local fluidity column
(``"heap-fluidity"``) name their configurations of it.

:func:`pseudo_transient_steady` finds the steady state of such a state by pseudo-transient
continuation (backward-Euler steps :math:`M(y - y_n) = hF(y)` with h growing fourfold after
every converged step and falling fourfold after a failed one), then Newton on F(y) = 0 once
:math:`h \ge` :data:`SWITCH_TIMES` flow-through times: Newton on F = 0 alone from rest wanders
when the stress is sharply regularised (viscosities decades apart), and converges
quadratically from so close.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from heaptransient.solvers.controller import ColumnSolver
from heaptransient.solvers.newton import OK
from heaptransient.solvers.sparse_newton import NewtonMatrix, sparse_newton

NEWTON_KINDS = ("exact", "chord")
SWITCH_TIMES = 100.0
"""h (in flow-through times) from which the steady Newton is tried."""

if TYPE_CHECKING:
    from heaptransient.solvers.protocol import Column


class SteadyFailure(RuntimeError):
    """The steady iteration did not converge."""


class SparseSolver(ColumnSolver):
    """Adaptive Newton–TR-BDF2 / backward-Euler solver of a state with a sparse Jacobian (an ``operator``).

    ``linear`` chooses the Newton matrix's solve (:data:`heaptransient.solvers.sparse_newton.LINEAR_SOLVERS`);
    ``newton`` is ``"exact"`` (a fresh J and factorisation at every iteration, the column's Newton) or
    ``"chord"`` (the factorisation kept while the step size is unchanged: :class:`NewtonMatrix`).
    """

    name = "heap-sparse"

    def __init__(self, pde: Column, *, linear: str = "auto", newton: str = "exact", **kwargs: Any) -> None:
        super().__init__(pde, **kwargs)
        if newton not in NEWTON_KINDS:
            raise ValueError(f"newton = {newton!r} is not known; choose one of {', '.join(NEWTON_KINDS)}")
        sparse: Any = pde  # check_column: the Column protocol has no operator
        self.operator = sparse.operator
        self.newton_matrix = NewtonMatrix(self.operator, pde.mass, linear, reuse=newton == "chord")

    def check_column(self, pde: Column) -> None:
        if not hasattr(pde, "operator") or pde.border is not None:
            raise TypeError(
                f"solver {self.name!r} steps a state with a sparse operator (a section or a fluidity column); "
                "step a local-rheology column with solver='heap-implicit'"
            )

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
        """Solve R(y) = M y − scale·F(y) − const = 0 in place (:func:`~heaptransient.solvers.sparse_newton.sparse_newton`)."""
        pde, info, counts = self.pde, self.info, self._counts
        counts[:] = 0
        status, rate, jac = sparse_newton(
            self.operator, self.newton_matrix, y, const, scale, pde.mass, sc,
            self.newton_tol, self.newton_max_iter, counts,
        )  # fmt: skip
        info["newton_iterations"] += int(counts[0])
        info["rhs_evaluations"] += int(counts[1])
        info["jacobian_evaluations"] += int(counts[2])
        if status != OK:
            return None
        return y, rate, jac

    def solve_newton_matrix(self, system: Any, scale: float, raw: np.ndarray) -> np.ndarray | None:
        """(M − scale·J)⁻¹ raw with J at the last Newton solution (``system``: its values on the CSR pattern).

        The chord Newton filters with its kept factorisation (J from within the step).
        """
        self.newton_matrix.new_solve()
        return self.newton_matrix.solve(scale, system, raw)


def pseudo_transient_steady(
    operator: Any,
    mass: np.ndarray,
    y0: np.ndarray,
    sc: np.ndarray,
    flow_time: float,
    tol: float = 1e-10,
    max_steps: int = 200,
    linear: str = "auto",
    what: str = "state",
    first_step: float | None = None,
) -> tuple[np.ndarray, dict[str, int]]:
    """The steady y of :math:`M\\dot y = F(y)` (``operator.force``) from ``y0`` (module docstring).

    Converged when the RMS of the last Newton update relative to ``sc`` is ≤ ``tol``;
    ``flow_time`` sets the first pseudo-time step (a tenth of it, or ``first_step``) and the switch to Newton.
    Returns (y, counts: pseudo-time steps, Newton iterations, F evaluations); raises
    :class:`SteadyFailure` naming ``what``.
    """
    n = mass.size
    y = np.array(y0, dtype=float)
    zero = np.zeros(n)
    counts = np.zeros(3, dtype=np.int64)
    h, steps = (0.1 * flow_time if first_step is None else first_step), 0
    stepping, steady = NewtonMatrix(operator, mass, linear), NewtonMatrix(operator, zero, linear)
    while steps < max_steps:
        if h >= SWITCH_TIMES * flow_time:
            trial = y.copy()
            status, _, _ = sparse_newton(operator, steady, trial, zero, 1.0, zero, sc, tol, 30, counts)
            if status == OK:
                return trial, _info(steps, counts)
        trial = y.copy()
        status, _, _ = sparse_newton(
            operator, stepping, trial, mass * y, h, mass, sc + 1e-3 * np.abs(y), 1e-6, 25, counts
        )
        steps += 1
        if status == OK:
            y, h = trial, 4.0 * h
        else:
            h *= 0.25
    raise SteadyFailure(f"the steady {what} did not converge in {max_steps} pseudo-time steps ({_info(steps, counts)})")


def _info(steps: int, counts: np.ndarray) -> dict[str, int]:
    return {"steps": steps, "newton_iterations": int(counts[0]), "rhs_evaluations": int(counts[1])}
