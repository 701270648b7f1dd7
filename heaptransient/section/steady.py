r"""The steady section: pseudo-transient continuation, then Newton on F(u) = 0.

Newton on :math:`F(u) = 0` alone, from rest, wanders when the regularisation is sharp
(γ̇ε = 10⁻³ gives viscosities 10³ apart, and the discrete F, with its one-sided tangential
gradients, is not the gradient of an energy the line search could descend). So the steady
state is approached by backward-Euler steps :math:`M(u - u_n) = hF(u)` (each solved by
:func:`heaptransient.section.newton.sparse_newton`) with h growing fourfold after every
converged step and falling fourfold after a failed one; once :math:`h \ge h_{\rm switch}`
(:data:`SWITCH_TIMES` flow-through times :math:`D/V`), Newton with M = 0 finishes from the
last step — quadratically, from so close.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from heaptransient.section.newton import NewtonMatrix, sparse_newton
from heaptransient.solvers.newton import OK

SWITCH_TIMES = 100.0
"""h (in flow-through times D/V) from which the steady Newton is tried."""


class SteadyFailure(RuntimeError):
    """The steady iteration did not converge."""


def steady_section(
    pde: Any, u0: np.ndarray | None = None, tol: float = 1e-10, max_steps: int = 200, linear: str = "auto"
) -> tuple[np.ndarray, dict[str, int]]:
    """The steady u of the :class:`~heaptransient.section.model.SectionPDE` ``pde`` from ``u0`` (default rest).

    Converged when the RMS of the last Newton update is ≤ ``tol`` × the velocity scale. Returns (u,
    counts: pseudo-time steps, Newton iterations, F evaluations); raises :class:`SteadyFailure`.
    """
    op, mass, n = pde.operator, pde.mass, pde.cells
    y = np.zeros(n) if u0 is None else np.array(u0, dtype=float).ravel()
    zero = np.zeros(n)
    counts = np.zeros(3, dtype=np.int64)
    v_ref = pde.velocity_scale
    sc = np.full(n, v_ref)
    flow_time = pde.grid.depth.depth / v_ref
    h, steps = 0.1 * flow_time, 0
    stepping, steady = NewtonMatrix(op, mass, linear), NewtonMatrix(op, zero, linear)
    while steps < max_steps:
        if h >= SWITCH_TIMES * flow_time:
            trial = y.copy()
            status, _, _ = sparse_newton(op, steady, trial, zero, 1.0, zero, sc, tol, 30, counts)
            if status == OK:
                return trial, _info(steps, counts)
        trial = y.copy()
        status, _, _ = sparse_newton(op, stepping, trial, mass * y, h, mass, sc + 1e-3 * np.abs(y), 1e-6, 25, counts)
        steps += 1
        if status == OK:
            y, h = trial, 4.0 * h
        else:
            h *= 0.25
    raise SteadyFailure(
        f"the steady section did not converge in {max_steps} pseudo-time steps ({_info(steps, counts)})"
    )


def _info(steps: int, counts: np.ndarray) -> dict[str, int]:
    return {"steps": steps, "newton_iterations": int(counts[0]), "rhs_evaluations": int(counts[1])}
