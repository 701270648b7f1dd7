r"""The Newton solve of a sparse column: the column's Newton with a sparse Newton matrix.

Used by every state whose Jacobian is not (bordered) tridiagonal: the cross-channel section
(:mod:`heaptransient.section`) and the non-local fluidity column (:mod:`heaptransient.fluidity`),
each through an *operator* with ``force(y)``, ``force_and_jacobian(y)`` (F and J's values on a
fixed CSR pattern: ``indices``, ``indptr``, ``diagonal``, ``nonzeros``).

It solves :math:`R(y) = My - hF(y) - c = 0` exactly as the compiled column Newton
(:func:`heaptransient.solvers.newton.newton`) does — the same full step unless it
overshoots the minimum along δ (:math:`g(1) > |g(0)|/2`, :math:`g(\lambda) = \delta\cdot R(y + \lambda\delta)`),
then the Illinois regula falsi of :func:`~heaptransient.solvers.newton.falsi_point` and
:func:`~heaptransient.solvers.newton.falsi_update` — with F and its Jacobian from the operator's
compiled kernel and the direction from a sparse solve of :math:`(M - hJ)\delta = -R` (:class:`NewtonMatrix`).
Two differences from the column's Newton, both for the fluidity law's static bed, where u and g are
both tiny and μ = γ̇/g is a ratio of two round-off-sized numbers:

* **Converged when the RMS of the full update δ/sc is ≤ tol**, not of the damped λδ: a step the line
  search cut to almost nothing is no sign of a root. (On the column's tridiagonal systems the two
  tests pass the same solves; on the non-local section (W* = 142, 22.75°, 200 × 32 cells) the damped test
  accepted pseudo-time steps of h = 10¹¹ in one iteration at a state with a steady residual of 10⁴.)
* **Positive unknowns stay positive**: an operator may name them (``positive``, a slice: the
  non-local section's names its fluidity g, positive in every solution; the fluidity column's does
  not, where it only cost iterations); the step is then shortened to keep each of them ≥
  :data:`BOUNDARY_FRACTION` of its value (:func:`positive_step`, the interior-point methods'
  fraction to the boundary). Without it Newton's steps drove g below 0 in the static bed, where
  g̃ = √(g₊² + g_ε²) switches the viscosity P/g̃ to P/g_ε (10¹² larger) and Newton cycles; the steady
  section at W* = 142, Q* = 16.5 then did not converge in 300 pseudo-time steps. With both: 18
  steps, 1 s.

Floating-point overflow inside a solve is a failed solve (the caller retries smaller), not an exception.

The Newton matrix is a non-singular M-matrix-like operator (M positive, −hJ with a
negative semi-definite symmetric part) but not symmetric (the tangential gradients):
``"lu"`` factorises it with SuperLU (its pattern is fixed, so the fill-reducing ordering is
the only set-up); ``"amg"`` runs GMRES preconditioned by a pyamg smoothed-aggregation
hierarchy, built at the first iteration of a Newton solve and reused by the later ones
(only the values change, slowly); ``"auto"`` chooses by size (:data:`AMG_FROM`).

With ``reuse`` (the ``"chord"`` Newton of :class:`~heaptransient.solvers.sparse.SparseSolver`)
the factorisation is kept while h is unchanged — across the iterations, the two stages of a
TR-BDF2 step (both have M − dhJ) and the error filter — and refreshed with the current J when an
update fails to shrink by :data:`CHORD_CONTRACTION` or a solve fails. The residual, the line
search and the convergence test are unchanged; only the direction comes from an older J.

Measured (``benchmarks/section_newton_cost.py``, W* = 57, γ̇ε = 10⁻³, graded grids): SuperLU
costs 1 ms at 500 cells, 20 ms at 8700, 320 ms at 7·10⁴ (∝ cells^1.28), the assembly of F
and J 7 ms at 7·10⁴ (∝ cells^1.0); the AMG-GMRES solve is 10–100× slower at every size (the
viscosity varies by 10³ across the yield surface and the graded cells are anisotropic: the
aggregation preconditioner needs hundreds of GMRES iterations), so ``"auto"`` is SuperLU.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heaptransient.solvers.newton import FAILED, OK, falsi_point, falsi_update
from heaptransient.tools.compiled import cached_njit

AMG_FROM = math.inf
"""Cells from which ``"auto"`` uses the AMG-preconditioned GMRES instead of SuperLU: never (measured, module docstring)."""
LINEAR_SOLVERS = ("auto", "lu", "amg", "banded")
BOUNDARY_FRACTION = 0.01
"""An update may take a positive unknown (``operator.positive``) down to this fraction of its value, no further."""
CHORD_CONTRACTION = 0.3
"""With a kept factorisation (``reuse``): an update larger than this fraction of the previous one refreshes it."""


class NewtonMatrix:
    """:math:`A = \\mathrm{diag}(M) - hJ` on the operator's CSR pattern, and solves with it.

    ``operator`` has the CSR pattern (module docstring); ``linear`` one of
    :data:`LINEAR_SOLVERS`.
    """

    def __init__(self, operator: Any, mass: np.ndarray, linear: str = "auto", reuse: bool = False) -> None:
        if linear not in LINEAR_SOLVERS:
            raise ValueError(f"linear = {linear!r} is not known; choose one of {', '.join(LINEAR_SOLVERS)}")
        self.operator, self.mass = operator, mass
        banded = getattr(operator, "band_order", None) is not None
        if linear == "banded" and not banded:
            raise ValueError("linear = 'banded' needs an operator with a banded ordering (band_order, bands)")
        if linear == "auto":
            linear = "banded" if banded else ("amg" if mass.size >= AMG_FROM else "lu")
        self.kind = linear
        if banded:
            self._band_setup(operator)
        self.values = np.empty(operator.nonzeros)
        self._amg: Any = None
        self.setups = 0
        self.reuse = reuse and self.kind == "lu"
        """Keep the factorisation while the scale h is the same (chord Newton; :func:`sparse_newton` refreshes it)."""
        self._factor: tuple[float, Any] | None = None
        self.factorisations = 0

    def refresh(self) -> None:
        """Forget a kept factorisation: the next :meth:`solve` factorises the Jacobian it is given."""
        self._factor = None

    def _band_setup(self, operator: Any) -> None:
        """Where each CSR value and each diagonal entry sits in LAPACK's band storage of the reordered A.

        ``operator.band_order[k]`` is the unknown in position k of an ordering in which A is banded with
        ``operator.bands`` = (lower, upper) diagonals (the fluidity column's (u_i, g_i) pairs: block
        tridiagonal, 3 and 3). Entry (r, c) of the reordered A is ``ab[lower + upper + r − c, c]`` (LAPACK's
        gbsv layout, the first ``lower`` rows room for the LU's fill-in).
        """
        order = np.asarray(operator.band_order)
        lower, upper = operator.bands
        n = order.size
        where = np.empty(n, dtype=np.int64)
        where[order] = np.arange(n)  # the position of each unknown in the banded ordering
        rows = np.repeat(np.arange(n), np.diff(operator.indptr))
        r, c = where[rows], where[operator.indices]
        if np.any(r - c > lower) or np.any(c - r > upper):
            raise ValueError("the operator's pattern is wider than its declared bands")
        # LAPACK's gbsv storage: `lower` rows of room for the fill-in above the band
        self._band = (lower, upper, order, np.zeros((2 * lower + upper + 1, n), order="F"))
        self._band_pos = (lower + upper + r - c) * n + c
        self._band_rows = r
        self._band_where = where

    def matrix(self, scale: float, jac: np.ndarray) -> Any:
        """A as a CSR matrix (its values in :attr:`values`)."""
        from scipy.sparse import csr_matrix

        op = self.operator
        np.multiply(jac, -scale, out=self.values)
        self.values[op.diagonal] += self.mass
        n = self.mass.size
        return csr_matrix((self.values, op.indices, op.indptr), shape=(n, n))

    def new_solve(self) -> None:
        """A new Newton solve begins: the next :meth:`solve` builds a fresh preconditioner."""
        self._amg = None

    def solve(self, scale: float, jac: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
        """A⁻¹ rhs for the Jacobian values ``jac``; None if singular or not converged."""
        if self.kind == "lu":
            return self._lu(scale, jac, rhs)
        if self.kind == "banded":
            return self._banded(scale, jac, rhs)
        return self._krylov(self.matrix(scale, jac), rhs)

    def _banded(self, scale: float, jac: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
        """LAPACK's banded LU (dgbsv, partial pivoting) on the reordered A: O(N) for a block-tridiagonal A.

        Each row is first divided by its diagonal (:func:`fill_band`): the fluidity column's rows span
        twelve decades (the viscosity P/g of the static bed), and unscaled pivoting gave a componentwise
        backward error of 1e-10 where SuperLU's is 1e-15; scaled, the two agree.
        """
        from scipy.linalg import lapack

        lower, upper, order, ab = self._band
        b = np.empty(rhs.size)
        if not fill_band(ab, b, self._band_pos, self._band_rows, self._band_where, self.operator.diagonal,
                         order, self.mass, jac, rhs, scale, lower + upper):  # fmt: skip
            return None
        _, _, x, info = lapack.dgbsv(lower, upper, ab, b, overwrite_ab=True, overwrite_b=True)
        if info != 0:  # exactly singular
            return None
        out = np.empty_like(rhs)
        out[order] = x
        return out if np.all(np.isfinite(out)) else None

    def _lu(self, scale: float, jac: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
        from scipy.sparse import csc_matrix
        from scipy.sparse.linalg import splu

        kept = self._factor
        if kept is not None and kept[0] == scale:
            lu = kept[1]
        else:
            a = self.matrix(scale, jac)
            op = self.operator
            # the CSR arrays of A read as CSC are Aᵀ: factorise that and solve the transposed system
            transposed = csc_matrix((a.data, op.indices, op.indptr), shape=a.shape)
            try:
                lu = splu(transposed, permc_spec="MMD_AT_PLUS_A", options={"SymmetricMode": True})
            except RuntimeError:  # exactly singular
                return None
            self.factorisations += 1
            self._factor = (scale, lu) if self.reuse else None
        x = lu.solve(rhs, trans="T")
        return x if np.all(np.isfinite(x)) else None

    def _krylov(self, a: Any, rhs: np.ndarray) -> np.ndarray | None:
        import pyamg
        from scipy.sparse.linalg import gmres

        if self._amg is None:
            self._amg = pyamg.smoothed_aggregation_solver(a, symmetry="nonsymmetric", max_coarse=500)
            self.setups += 1
        x, info = gmres(a, rhs, M=self._amg.aspreconditioner(cycle="V"), rtol=1e-12, atol=0.0, restart=40, maxiter=10)
        if info != 0 or not np.all(np.isfinite(x)):
            return None
        return np.asarray(x)


def sparse_newton(
    operator: Any,
    matrix: NewtonMatrix,
    y: np.ndarray,
    const: np.ndarray,
    scale: float,
    mass: np.ndarray,
    sc: np.ndarray,
    tol: float,
    max_iter: int,
    counts: np.ndarray,
) -> tuple[int, np.ndarray, np.ndarray]:
    """Solve M y − scale·F(y) − const = 0 in place from ``y`` (module docstring).

    Returns (:data:`~heaptransient.solvers.newton.OK` or ``FAILED``, F(y), the Jacobian's
    values at y); ``counts`` += (Newton iterations, F evaluations, J evaluations).
    """
    with np.errstate(over="ignore", invalid="ignore"):  # an overflowing update is a failed solve (checked below)
        positive = getattr(operator, "positive", None)
        rate, jac = operator.force_and_jacobian(y)
        res = mass * y - scale * rate - const
        counts[1] += 1
        counts[2] += 1
        matrix.new_solve()
        last_norm = math.inf
        for _ in range(max_iter):
            delta = matrix.solve(scale, jac, -res)
            counts[0] += 1
            if delta is None or not np.all(np.isfinite(delta)):
                return FAILED, rate, jac
            g0 = float(np.dot(delta, res))  # < 0: descent
            lam = 1.0 if positive is None else positive_step(y[positive], delta[positive])
            trial = y + lam * delta
            rate, jac = operator.force_and_jacobian(trial)
            res_new = mass * trial - scale * rate - const
            counts[1] += 1
            counts[2] += 1
            g1 = float(np.dot(delta, res_new))
            if g0 < 0 and g1 > 0.5 * abs(g0):
                # regula falsi on the increasing g(λ) = δ·R(y + λδ)
                lo, g_lo, hi, g_hi, side = 0.0, g0, lam, g1, 0
                for _ in range(30):
                    lam = falsi_point(lo, g_lo, hi, g_hi)
                    trial = y + lam * delta
                    res_new = mass * trial - scale * operator.force(trial) - const
                    counts[1] += 1
                    value = float(np.dot(delta, res_new))
                    if abs(value) <= 0.5 * abs(g0):
                        break
                    lo, g_lo, hi, g_hi, side = falsi_update(lo, g_lo, hi, g_hi, side, lam, value)
                trial = y + lam * delta
                rate, jac = operator.force_and_jacobian(trial)
                res_new = mass * trial - scale * rate - const
                counts[1] += 1
                counts[2] += 1
            if not np.all(np.isfinite(res_new)):
                return FAILED, rate, jac
            norm = math.sqrt(float(np.mean((delta / sc) ** 2)))  # the undamped update: a cut step is no convergence
            y[:] = trial
            res = res_new
            if norm <= tol:
                return OK, rate, jac
            if matrix.reuse and norm > CHORD_CONTRACTION * last_norm:
                matrix.refresh()  # a kept factorisation that no longer contracts: the next solve takes the current J
            last_norm = norm
        matrix.refresh()
        return FAILED, rate, jac


def positive_step(y: np.ndarray, delta: np.ndarray) -> float:
    """The largest λ ≤ 1 that keeps every positive entry of ``y`` at least :data:`BOUNDARY_FRACTION` of itself.

    The fraction-to-the-boundary rule of interior-point methods, for unknowns that are positive in
    every solution (the fluidity g): λ = min(1, min over y > 0, δ < 0 of −(1 − f) y/δ). Entries that
    are already ≤ 0 do not restrict λ.
    """
    shrink = (delta < 0.0) & (y > 0.0)
    if not np.any(shrink):
        return 1.0
    return min(1.0, float(np.min(-(1.0 - BOUNDARY_FRACTION) * y[shrink] / delta[shrink])))


@cached_njit
def fill_band(
    ab: np.ndarray,
    b: np.ndarray,
    pos: np.ndarray,
    rows: np.ndarray,
    where: np.ndarray,
    diagonal: np.ndarray,
    order: np.ndarray,
    mass: np.ndarray,
    jac: np.ndarray,
    rhs: np.ndarray,
    scale: float,
    centre: int,
) -> bool:
    """ab ← D (M − scale·J) and b ← D rhs in the banded ordering, D = 1/|diagonal| per row; False if a diagonal is 0.

    ``pos`` and ``rows`` place each CSR value in ``ab`` (flat, row-major index over its (rows, N) shape) and
    name its row in the banded ordering; ``where`` is each unknown's position there; ``centre`` the row of
    the diagonal (lower + upper).
    """
    n = mass.size
    inv = np.empty(n)
    for i in range(n):
        d = abs(mass[i] - scale * jac[diagonal[i]])
        if d == 0.0 or not math.isfinite(d):
            return False
        inv[where[i]] = 1.0 / d
    width = ab.shape[0]
    for r in range(width):
        for c in range(n):
            ab[r, c] = 0.0
    for j in range(pos.size):
        r = pos[j] // n
        c = pos[j] - r * n
        ab[r, c] = -scale * jac[j] * inv[rows[j]]
    for i in range(n):
        k = where[i]
        ab[centre, k] += mass[i] * inv[k]
        b[k] = rhs[i] * inv[k]
    return True
