"""The linear systems of an implicit stage: tridiagonal (Thomas, pivoted) and bordered, against dense solves and LAPACK."""

import numpy as np
import pytest
from scipy.linalg.lapack import dgtsv

from heaptransient.solvers.linear import BorderedJacobian, ShiftedSystem, _gtsv, solve_shifted

EMPTY = np.empty(0)


def _stress_like(n, rng):
    """A negative semi-definite stress Jacobian plus a negative diagonal (walls), as the effects build it."""
    jac = np.zeros((3, n))
    k = rng.random(n)
    jac[1] = -k - np.r_[0.0, k[:-1]] - rng.random(n)
    jac[0, 1:] = k[:-1]
    jac[2, :-1] = k[:-1]
    return jac


def _dense(jac):
    return np.diag(jac[1]) + np.diag(jac[0, 1:], 1) + np.diag(jac[2, :-1], -1)


@pytest.mark.parametrize("n", [1, 2, 7, 200])
@pytest.mark.parametrize("pivot", [False, True])
def test_tridiagonal_solve_equals_a_dense_solve(n, pivot):
    rng = np.random.default_rng(n)
    mass, jac = rng.random(n) + 0.5, _stress_like(n, rng)
    rhs = rng.standard_normal(n)
    x = np.empty(n)
    assert solve_shifted(mass, 3.0, jac, EMPTY, EMPTY, 0.0, EMPTY, rhs, x, np.empty(5 * n), pivot)
    np.testing.assert_allclose(x, np.linalg.solve(np.diag(mass) - 3.0 * _dense(jac), rhs), rtol=1e-12, atol=1e-14)


def test_the_pivoted_solve_is_lapack_dgtsv_to_the_last_bit():
    """Row interchanges included (a general tridiagonal matrix): ShiftedSystem's solve keeps LAPACK's arithmetic."""
    rng = np.random.default_rng(1)
    for _ in range(200):
        n = int(rng.integers(2, 60))
        jac, mass, h = rng.normal(size=(3, n)), rng.uniform(0.01, 2, n), float(rng.uniform(0.1, 3))
        rhs = rng.normal(size=n)
        _, _, _, ref, info = dgtsv(-h * jac[2, :-1], mass - h * jac[1], -h * jac[0, 1:], rhs)
        x = np.empty(n)
        ok = _gtsv(mass, h, jac, rhs, x, rhs, x, False, np.empty(3 * n))
        assert ok == (info == 0)
        if ok:
            np.testing.assert_array_equal(x, ref)


def test_a_singular_matrix_is_reported():
    x = np.empty(2)
    for pivot in (False, True):
        assert not solve_shifted(
            np.zeros(2), 1.0, np.zeros((3, 2)), EMPTY, EMPTY, 0.0, EMPTY, np.ones(2), x, np.empty(10), pivot
        )
    assert ShiftedSystem(np.zeros((3, 2))).solve(np.zeros(2), 1.0, np.ones(2)) is None


def test_bordered_solve_equals_the_dense_solve():
    rng = np.random.default_rng(7)
    n = 30
    tri = rng.normal(size=(3, n))
    tri[1] = -np.abs(tri[1]) - 2.0
    jac = BorderedJacobian(tri, rng.normal(size=n), rng.normal(size=n), 0.3, rng.uniform(0.1, 1.0, n))
    mass = np.r_[rng.uniform(0.5, 2.0, n), 1.0, 1.0]
    rhs = rng.normal(size=n + 2)
    for h in (1e-3, 0.7, 40.0):
        dense = np.diag(mass) - h * jac.dense()
        np.testing.assert_allclose(jac.solve(mass, h, rhs), np.linalg.solve(dense, rhs), rtol=1e-10, atol=1e-12)
