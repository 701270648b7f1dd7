"""``solver="heap-exact"``: the exact-yield scheme (:class:`heaptransient.solvers.exact_step.ExactEuler`) in the step controller."""

from __future__ import annotations

from typing import TYPE_CHECKING

from heaptransient.solvers.controller import ColumnSolver

if TYPE_CHECKING:
    from heaptransient.solvers.protocol import Column


class ExactHeapSolver(ColumnSolver):
    """Adaptive exact-yield backward Euler of a fixed column (``solver="heap-exact"``)."""

    name = "heap-exact"
    methods = ("exact",)
    aliases = {"euler": "exact"}  # the scheme is an exact-yield backward Euler
    newton_hint = "Try a smaller initial dt or the regularised mode (regularisation='sqrt')."

    def check_column(self, pde: Column) -> None:
        if pde.border is not None:
            raise TypeError(
                "solver 'heap-exact' steps a fixed surface only (exact yield on a moving surface is not supported)"
            )
