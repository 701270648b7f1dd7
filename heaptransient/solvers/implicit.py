r"""``solver="heap-implicit"``: TR-BDF2 or backward Euler on a column, through py-pde.

A thin configuration of the one step controller (:mod:`heaptransient.solvers.controller`)
with the schemes of :mod:`heaptransient.solvers.schemes`; the stages run in the compiled
Newton of :mod:`heaptransient.solvers.newton`. Use it through py-pde:
``eq.solve(state, t_range, dt=..., solver="heap-implicit", method="trbdf2")``.
"""

from __future__ import annotations

from heaptransient.solvers.controller import ColumnSolver
from heaptransient.solvers.schemes import C_ERR, GAMMA

__all__ = ["C_ERR", "GAMMA", "ImplicitHeapSolver"]


class ImplicitHeapSolver(ColumnSolver):
    """Adaptive Newton–TR-BDF2 / backward-Euler solver of a :class:`~heaptransient.column.model.HeapFlowPDE`."""

    name = "heap-implicit"
