"""``solver="heap-section"``: the sparse solver (:class:`heaptransient.solvers.sparse.SparseSolver`) on the section.

Use it through py-pde:
``eq.solve(state, t_range, dt=..., solver="heap-section", method="trbdf2", linear="auto")``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from heaptransient.solvers.sparse import SparseSolver

if TYPE_CHECKING:
    from heaptransient.solvers.protocol import Column


class SectionSolver(SparseSolver):
    """Adaptive Newton–TR-BDF2 / backward-Euler solver of a :class:`~heaptransient.section.model.SectionPDE`."""

    name = "heap-section"

    def check_column(self, pde: Column) -> None:
        if not hasattr(pde, "operator") or not hasattr(pde, "yield_depths") or pde.border is not None:
            raise TypeError(
                f"solver {self.name!r} steps a heaptransient.section.SectionPDE; "
                "step a column with solver='heap-implicit'"
            )
