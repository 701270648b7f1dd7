r"""``solver="heap-section"``: the column's step controller and schemes on the cross-channel section.

A configuration of :class:`heaptransient.solvers.controller.ColumnSolver` that replaces only
the two places that know the linear system's structure: the Newton solve of a stage
(:func:`heaptransient.section.newton.sparse_newton`, the column's Newton with a sparse
Newton matrix) and the solve of the error filter (:meth:`SectionSolver.solve_newton_matrix`,
the same Newton matrix at the stage's solution). TR-BDF2 and backward Euler, the step sizes,
retries, events and resume state are the column's, unchanged. Use it through py-pde:
``eq.solve(state, t_range, dt=..., solver="heap-section", method="trbdf2", linear="auto")``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from heaptransient.section.newton import NewtonMatrix, sparse_newton
from heaptransient.solvers.controller import ColumnSolver
from heaptransient.solvers.newton import OK

NEWTON_KINDS = ("exact", "chord")

if TYPE_CHECKING:
    from heaptransient.solvers.protocol import Column


class SectionSolver(ColumnSolver):
    """Adaptive Newton–TR-BDF2 / backward-Euler solver of a :class:`~heaptransient.section.model.SectionPDE`.

    ``linear`` chooses the Newton matrix's solve (:data:`heaptransient.section.newton.LINEAR_SOLVERS`);
    ``newton`` is ``"exact"`` (a fresh J and factorisation at every iteration, the column's Newton) or
    ``"chord"`` (the factorisation kept while the step size is unchanged: :class:`NewtonMatrix`).
    """

    name = "heap-section"

    def __init__(self, pde: Column, *, linear: str = "auto", newton: str = "exact", **kwargs: Any) -> None:
        super().__init__(pde, **kwargs)
        if newton not in NEWTON_KINDS:
            raise ValueError(f"newton = {newton!r} is not known; choose one of {', '.join(NEWTON_KINDS)}")
        section: Any = pde  # a SectionPDE (check_column): the Column protocol has no operator
        self.operator = section.operator
        self.newton_matrix = NewtonMatrix(self.operator, pde.mass, linear, reuse=newton == "chord")

    def check_column(self, pde: Column) -> None:
        if not hasattr(pde, "operator") or pde.border is not None:
            raise TypeError(
                f"solver {self.name!r} steps a heaptransient.section.SectionPDE; "
                "step a column with solver='heap-implicit'"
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
        """Solve R(y) = M y − scale·F(y) − const = 0 in place (:func:`~heaptransient.section.newton.sparse_newton`)."""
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
