r"""The steady section: pseudo-transient continuation, then Newton on F(u) = 0.

:func:`heaptransient.solvers.sparse.pseudo_transient_steady` on the section's operator, with
the flow-through time D/V of its grid depth and velocity scale (why the continuation is
needed: that module's docstring).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from heaptransient.solvers.sparse import SteadyFailure, pseudo_transient_steady

__all__ = ["SteadyFailure", "steady_section"]


def steady_section(
    pde: Any, u0: np.ndarray | None = None, tol: float = 1e-10, max_steps: int = 200, linear: str = "auto"
) -> tuple[np.ndarray, dict[str, int]]:
    """The steady u of the :class:`~heaptransient.section.model.SectionPDE` ``pde`` from ``u0`` (default rest).

    Converged when the RMS of the last Newton update is ≤ ``tol`` × the velocity scale. Returns (u,
    counts: pseudo-time steps, Newton iterations, F evaluations); raises :class:`SteadyFailure`.
    """
    n, v_ref = pde.cells, pde.velocity_scale
    y0 = np.zeros(n) if u0 is None else np.array(u0, dtype=float).ravel()
    flow_time = pde.grid.depth.depth / v_ref
    return pseudo_transient_steady(
        pde.operator, pde.mass, y0, np.full(n, v_ref), flow_time, tol, max_steps, linear, what="section"
    )
