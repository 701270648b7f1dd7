r"""The linear systems of an implicit stage, tridiagonal or bordered, behind one compiled interface.

Every Newton iteration and every error filter solves :math:`(\mathrm{diag}(M) - hJ)\,x = b`.

For a fixed surface J is the tridiagonal :math:`T` (LAPACK band layout: ``jac[0]``
super-, ``jac[1]`` main, ``jac[2]`` sub-diagonal) and :math:`M - hT` is symmetric
positive definite (the stress and the wall friction are monotone), so the Thomas
algorithm needs no pivoting.

For a moving surface the state is :math:`y = (v, s, A)` and, with
:math:`a = \partial F/\partial\dot s`, :math:`c = \partial F/\partial s`, the dense row
:math:`r = \partial\dot s/\partial v = -\kappa w` (w the flux weights),

.. math::

    M - hJ = \begin{pmatrix} \tilde A - h\,a\,r^T & -h\,c & 0\\ -h\,r^T & 1 & 0\\ -h\,w^T & 0 & 1\end{pmatrix},
    \qquad \tilde A = \mathrm{diag}(M_v) - hT .

Block elimination: the s-row gives :math:`h\,r\cdot\delta v = \delta s - b_s`, so
:math:`\tilde A\,\delta v = b_v - a b_s + (a + hc)\,\delta s`; with
:math:`x_{1,2} = \tilde A^{-1}(b_v - a b_s,\ a + hc)` (one Thomas sweep, two right-hand sides),

.. math::  \delta s = \frac{b_s + h\,r\cdot x_1}{1 - h\,r\cdot x_2},\qquad
           \delta v = x_1 + x_2\,\delta s,\qquad \delta A = b_A + h\,w\cdot\delta v,

O(N) per solve (the upwind advection keeps :math:`\tilde A` an M-matrix: no pivoting either).
:func:`solve_shifted` picks the form from the size of the right-hand side. The solvers' Newton
iterations and error filters solve by the Thomas algorithm: the filter's matrix is the Newton
matrix at the step's end, as definite as the one the last iteration solved (the pivoted
:func:`_gtsv`, LAPACK's ``dgtsv`` operation for operation, cost 1.5–1.9× as much: 196 against
103 µs bordered on 6400 cells). :class:`ShiftedSystem` solves with partial pivoting, for any J.
"""

from __future__ import annotations

import numpy as np

from heaptransient.tools.compiled import cached_njit


@cached_njit
def _thomas(mass: np.ndarray, scale: float, jac: np.ndarray, rhs: np.ndarray, x: np.ndarray, rhs2: np.ndarray, x2: np.ndarray, two: bool, work: np.ndarray) -> bool:  # fmt: skip
    """x = (diag(mass) - scale·T)⁻¹ rhs (and x2 for rhs2 when ``two``) over the first N rows; False if a pivot vanishes."""
    n = jac.shape[1]
    c = work
    b = mass[0] - scale * jac[1, 0]
    if not b != 0.0:
        return False
    c[0] = (-scale * jac[0, 1] / b) if n > 1 else 0.0
    x[0] = rhs[0] / b
    if two:
        x2[0] = rhs2[0] / b
    for i in range(1, n):
        a = -scale * jac[2, i - 1]
        b = mass[i] - scale * jac[1, i] - a * c[i - 1]
        if not b != 0.0:
            return False
        c[i] = (-scale * jac[0, i + 1] / b) if i + 1 < n else 0.0
        x[i] = (rhs[i] - a * x[i - 1]) / b
        if two:
            x2[i] = (rhs2[i] - a * x2[i - 1]) / b
    for i in range(n - 2, -1, -1):
        x[i] -= c[i] * x[i + 1]
        if two:
            x2[i] -= c[i] * x2[i + 1]
    return True


@cached_njit
def _gtsv(mass: np.ndarray, scale: float, jac: np.ndarray, rhs: np.ndarray, x: np.ndarray, rhs2: np.ndarray, x2: np.ndarray, two: bool, work: np.ndarray) -> bool:  # fmt: skip
    """The same solve by Gaussian elimination with partial pivoting, operation for operation LAPACK's ``dgtsv``.

    :class:`ShiftedSystem` uses it (row interchanges where a sub-diagonal entry outweighs the
    pivot: any J, not only a Newton matrix). ``work`` holds at least 3N values.
    """
    n = jac.shape[1]
    d, du, dl = work[:n], work[n : 2 * n], work[2 * n : 3 * n]
    for i in range(n):
        d[i] = mass[i] - scale * jac[1, i]
        x[i] = rhs[i]
        if two:
            x2[i] = rhs2[i]
    for i in range(n - 1):
        du[i] = -scale * jac[0, i + 1]
        dl[i] = -scale * jac[2, i]
    for i in range(n - 1):
        if abs(d[i]) >= abs(dl[i]):
            if d[i] == 0.0:
                return False
            fact = dl[i] / d[i]
            d[i + 1] = d[i + 1] - fact * du[i]
            x[i + 1] = x[i + 1] - fact * x[i]
            if two:
                x2[i + 1] = x2[i + 1] - fact * x2[i]
            dl[i] = 0.0
        else:  # interchange rows i and i + 1
            fact = d[i] / dl[i]
            d[i] = dl[i]
            temp = d[i + 1]
            d[i + 1] = du[i] - fact * temp
            if i < n - 2:
                dl[i] = du[i + 1]
                du[i + 1] = -fact * dl[i]
            du[i] = temp
            temp = x[i]
            x[i] = x[i + 1]
            x[i + 1] = temp - fact * x[i + 1]
            if two:
                temp = x2[i]
                x2[i] = x2[i + 1]
                x2[i + 1] = temp - fact * x2[i + 1]
    if d[n - 1] == 0.0:
        return False
    _gtsv_back(x, d, du, dl, n)
    if two:
        _gtsv_back(x2, d, du, dl, n)
    return True


@cached_njit
def _gtsv_back(b: np.ndarray, d: np.ndarray, du: np.ndarray, dl: np.ndarray, n: int) -> None:
    b[n - 1] = b[n - 1] / d[n - 1]
    if n > 1:
        b[n - 2] = (b[n - 2] - du[n - 2] * b[n - 1]) / d[n - 2]
    for i in range(n - 3, -1, -1):
        b[i] = (b[i] - du[i] * b[i + 1] - dl[i] * b[i + 2]) / d[i]


@cached_njit
def solve_shifted(mass: np.ndarray, scale: float, jac: np.ndarray, a: np.ndarray, c: np.ndarray, kappa: float, weights: np.ndarray, rhs: np.ndarray, x: np.ndarray, work: np.ndarray, pivot: bool) -> bool:  # fmt: skip
    r"""x = (diag(mass) - scale·J)⁻¹ rhs: tridiagonal when rhs has N rows, bordered (module docstring) with N + 2.

    The tridiagonal block is solved by the Thomas algorithm (the Newton iterations and error
    filters: the block is symmetric positive definite, or with the upwind advection an M-matrix) or,
    with ``pivot``, by :func:`_gtsv` (:class:`ShiftedSystem`). ``a``, ``c``, ``kappa``, ``weights`` are the
    border (unused, may be empty, when tridiagonal); ``work`` holds at least 5N
    values. False if the system is singular.
    """
    n = jac.shape[1]
    if rhs.size == n:
        if pivot:
            return _gtsv(mass, scale, jac, rhs, x, rhs, x, False, work)
        return _thomas(mass, scale, jac, rhs, x, rhs, x, False, work)
    b_s, b_a = rhs[n], rhs[n + 1]
    # x2 overwrites its right-hand side in place (both sweeps read row i before they write it): no allocation
    first, x2 = work[3 * n : 4 * n], work[4 * n : 5 * n]
    for i in range(n):
        first[i] = rhs[i] - a[i] * b_s
        x2[i] = a[i] + scale * c[i]
    x1 = x[:n]
    if pivot:
        ok = _gtsv(mass, scale, jac, first, x1, x2, x2, True, work)
    else:
        ok = _thomas(mass, scale, jac, first, x1, x2, x2, True, work)
    if not ok:
        return False
    rx1 = 0.0
    rx2 = 0.0
    for i in range(n):
        r = -kappa * weights[i]  # the row r = -κ w
        rx1 += r * x1[i]
        rx2 += r * x2[i]
    den = 1.0 - scale * rx2
    if den == 0.0 or not np.isfinite(den):
        return False
    ds = (b_s + scale * rx1) / den
    wdv = 0.0
    for i in range(n):
        x1[i] = x1[i] + x2[i] * ds
        wdv += weights[i] * x1[i]
    x[n] = ds
    x[n + 1] = b_a + scale * wdv
    return True


class ShiftedSystem:
    r"""The Newton matrix :math:`\mathrm{diag}(M) - hJ` of one evaluation: T, and the border of a moving surface.

    ``border`` is None (tridiagonal) or ``(a, c, kappa, weights)``.
    """

    def __init__(self, tri: np.ndarray, border: tuple[np.ndarray, np.ndarray, float, np.ndarray] | None = None) -> None:
        self.tri = tri
        self.border = border

    @property
    def size(self) -> int:
        return self.tri.shape[1] + (0 if self.border is None else 2)

    def solve(self, mass: np.ndarray, scale: float, rhs: np.ndarray) -> np.ndarray | None:
        """x with (diag(mass) − scale·J) x = rhs (compiled, O(N)); None if singular."""
        n = self.tri.shape[1]
        a, c, kappa, weights = self.border if self.border is not None else (_EMPTY, _EMPTY, 0.0, _EMPTY)
        x = np.empty(rhs.size)
        ok = solve_shifted(
            mass,
            float(scale),
            self.tri,
            a,
            c,
            float(kappa),
            weights,
            np.ascontiguousarray(rhs),
            x,
            np.empty(5 * n),
            True,
        )
        return x if ok else None

    def dense(self) -> np.ndarray:
        """J as a full matrix (for tests)."""
        tri, n = self.tri, self.tri.shape[1]
        band = np.diag(tri[1]) + np.diag(tri[0, 1:], 1) + np.diag(tri[2, :-1], -1)
        if self.border is None:
            return band
        a, c, kappa, weights = self.border
        out = np.zeros((n + 2, n + 2))
        r = -kappa * weights
        out[:n, :n] = band + np.outer(a, r)
        out[:n, n] = c
        out[n, :n] = r
        out[n + 1, :n] = weights
        return out


_EMPTY = np.empty(0)


class BorderedJacobian(ShiftedSystem):
    r"""∂(F, ṡ, Ȧ)/∂(v, s, A) = [[T + a rᵀ, c, 0], [rᵀ, 0, 0], [wᵀ, 0, 0]] with r = −κ w."""

    def __init__(self, tri: np.ndarray, a: np.ndarray, c: np.ndarray, kappa: float, weights: np.ndarray) -> None:
        super().__init__(tri, (a, c, kappa, weights))
        self.a, self.c, self.kappa, self.weights = a, c, kappa, weights
