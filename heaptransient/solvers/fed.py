r"""``solver="heap-fed"``: the step controller on a column with a moving surface, through py-pde.

The state is :math:`y = (v, s, A)`: N cell values, the surface variable and the outflux
(:class:`heaptransient.column.model.ColumnPDE` with a moving surface). The schemes are those of
``heap-implicit`` (:mod:`heaptransient.solvers.schemes`); the Newton matrix is bordered
(:mod:`heaptransient.solvers.linear`), the surface rows are solved exactly after every
Newton update (:mod:`heaptransient.solvers.newton`: the fed mass is conserved to
round-off), steps land on the feed's knots and ``eq.monitor`` sees every step
(:mod:`heaptransient.solvers.controller`). The field holds u; the surface state (s, A)
is ``eq.extra`` and is advanced with it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from heaptransient.solvers.controller import ColumnSolver
from heaptransient.solvers.linear import BorderedJacobian

if TYPE_CHECKING:
    from heaptransient.solvers.protocol import Column

__all__ = ["BorderedJacobian", "FedHeapSolver"]


class FedHeapSolver(ColumnSolver):
    """Adaptive Newton–TR-BDF2 / backward-Euler solver of a fed column (``solver="heap-fed"``)."""

    name = "heap-fed"
    newton_hint = (
        "Loosen the stress regularisation (numerics.eps), refine the grid "
        "(numerics.cells) or shorten feed changes (a ramp instead of a step)."
    )

    def check_column(self, pde: Column) -> None:
        if pde.border is None:
            raise TypeError(
                "solver 'heap-fed' needs a column with a moving surface (heaptransient.column.fed_setup.build_pde)"
            )
