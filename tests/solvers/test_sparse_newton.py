"""The sparse Newton: its matrix's solves (SuperLU, banded LAPACK) agree, the banded one needs a banded ordering;
its convergence test is on the full update; it keeps positive unknowns positive."""

import math

import numpy as np
import pytest

from heaptransient.column.grid import DepthGrid
from heaptransient.solvers.newton import FAILED, OK
from heaptransient.solvers.sparse_newton import BOUNDARY_FRACTION, NewtonMatrix, positive_step, sparse_newton
from tests.fluidity.columns import heap, operator
from tests.section.sections import section


def test_banded_and_sparse_lu_solve_the_fluidity_system_alike():
    eq = heap(cells=60)
    y, _ = eq.steady_state()
    _, data = eq.operator.force_and_jacobian(y)
    rhs = np.random.default_rng(0).standard_normal(y.size)
    lu = NewtonMatrix(eq.operator, eq.mass, "lu").solve(0.3, data, rhs)
    banded = NewtonMatrix(eq.operator, eq.mass, "auto")
    assert banded.kind == "banded"
    x = banded.solve(0.3, data, rhs)
    a = NewtonMatrix(eq.operator, eq.mass, "lu").matrix(0.3, data)
    scale = np.abs(a).toarray() @ np.abs(x) + np.abs(rhs)
    assert np.max(np.abs(a @ x - rhs) / scale) < 1e-13  # a backward-stable solve, entry by entry
    assert np.max(np.abs(x - lu)) <= 1e-12 * np.max(np.abs(lu))  # rows span 12 decades: equilibrated, gbsv agrees


def test_the_bands_hold_every_entry_of_the_pattern():
    op = operator(DepthGrid(10.0, 9, "uniform"), 0.45)
    NewtonMatrix(op, np.ones(18), "banded")  # the pattern fits the declared (3, 3) bands
    op.bands = (2, 2)
    with pytest.raises(ValueError, match="wider"):
        NewtonMatrix(op, np.ones(18), "banded")


def test_banded_needs_a_banded_ordering():
    sec = section("coulomb")
    with pytest.raises(ValueError, match="banded ordering"):
        NewtonMatrix(sec.operator, sec.mass, "banded")
    assert NewtonMatrix(sec.operator, sec.mass, "auto").kind == "lu"


class Scalar:
    """F(y) = f(y) on one unknown, in the CSR interface of :func:`sparse_newton` (a 1 × 1 pattern)."""

    indices, indptr, diagonal, nonzeros = np.array([0]), np.array([0, 1]), np.array([0]), 1

    def __init__(self, f, df, positive=None):
        self.f, self.df = f, df
        if positive is not None:
            self.positive = positive

    def force(self, y):
        return np.array([self.f(y[0])])

    def force_and_jacobian(self, y):
        return self.force(y), np.array([self.df(y[0])])


def solve(op, y0, tol=1e-12):
    y, counts = np.array([y0]), np.zeros(3, dtype=np.int64)
    status, _, _ = sparse_newton(op, NewtonMatrix(op, np.zeros(1), "lu"), y, np.zeros(1), 1.0, np.zeros(1),
                                 np.ones(1), tol, 60, counts)  # fmt: skip
    return status, y[0]


def test_a_step_the_line_search_cut_short_is_not_convergence():
    """R = −F = sgn(y)(1 + |y|) jumps over 0 and has no root: the regula falsi walks y onto the jump, where
    the damped update λδ shrinks below any tolerance while the full one stays δ ≈ −1. A test on λδ
    returned OK there (y ≈ 1e-18, |R| = 1); the test on δ: FAILED."""
    status, y = solve(Scalar(lambda y: -math.copysign(1.0 + abs(y), y), lambda y: -1.0), 0.5)
    assert status == FAILED
    assert abs(y) < 1e-6  # it did walk onto the jump, where a test on λδ passes


def test_positive_unknowns_stay_positive_and_still_converge_quadratically():
    """F = 1/y − 1/a: Newton's full step from y > 2a lands at y ≤ 0 (δ = y(1 − y/a)); with the unknown
    declared positive each step keeps y ≥ f·y (:data:`BOUNDARY_FRACTION`) and the root a is reached."""
    a = 1e-3
    f, df = (lambda y: 1.0 / y - 1.0 / a), (lambda y: -1.0 / (y * y))
    status, y = solve(Scalar(f, df, positive=slice(0, 1)), 1.0)
    assert status == OK and y == pytest.approx(a, rel=1e-12)
    status, y = solve(Scalar(f, df), 1.0)
    assert (
        status == FAILED or y <= 0.0
    )  # unguarded, the first full step lands at y = 1 − 999 < 0 and never returns to a


def test_the_positive_step_keeps_the_boundary_fraction():
    y, delta = np.array([1.0, 2.0, 0.0, -1.0]), np.array([-4.0, 1.0, -5.0, -1.0])
    lam = positive_step(y, delta)
    assert lam == pytest.approx((1.0 - BOUNDARY_FRACTION) / 4.0, rel=1e-15)  # the first entry binds
    assert positive_step(y, np.abs(delta)) == 1.0
    assert np.all((y + lam * delta)[y > 0] >= BOUNDARY_FRACTION * y[y > 0] - 1e-15)
