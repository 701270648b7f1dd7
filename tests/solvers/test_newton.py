"""The compiled Newton solve of an implicit stage, on a fixed column and on a fed one (exact mass rows)."""

import numpy as np
import pytest

from heaptransient.column.fed_setup import build_pde
from heaptransient.column.model import HeapFlowPDE
from heaptransient.config.scene import Scene
from heaptransient.solvers.newton import FAILED, OK, newton

EMPTY = np.empty(0)


def _solve(eq, y, const, h, sc, tol=1e-3, max_iter=50, t=0.0):
    n = eq.cells
    rate, jac, counts = np.empty_like(y), np.empty((3, n)), np.zeros(3, dtype=np.int64)
    if eq.border is None:
        border, kappa, weights = (EMPTY, EMPTY), 0.0, EMPTY
    else:
        border, kappa, weights = (np.empty(n), np.empty(n)), eq.border.kappa, eq.border.weights
    status = newton(
        eq.compiled(t), y, const, h, eq.mass, sc, tol, max_iter, eq.feed(t), kappa, weights, rate, jac, border, counts
    )
    return status, rate, counts


@pytest.mark.parametrize("regularisation", ["sqrt", "papanastasiou", "capped"])
def test_newton_solves_a_backward_euler_step_to_its_tolerance(regularisation):
    """From rest, one step of 1e8: the steady state (F(u) = 0, the closed form to the regularisation's creep)."""
    eq = HeapFlowPDE(Scene().with_overrides(cells=80, regularisation=regularisation, eps=1e-6))
    u0 = np.zeros(eq.grid.cells)
    h = 1e8
    u = u0.copy()
    status, rate, counts = _solve(eq, u, eq.mass * u0, h, 1e-9 + 1e-6 * np.ones_like(u))
    assert status == OK and counts[0] > 0 and counts[1] >= counts[0]
    np.testing.assert_allclose(rate, eq.rate(u), rtol=1e-12, atol=1e-14)
    residual = eq.mass * (u - u0) - h * eq.rate(u)
    assert np.max(np.abs(residual)) < 1e-6 * h * np.max(np.abs(eq.body_force()))
    assert u[0] == pytest.approx(eq.steady.v_surf, rel=2e-3)


def test_newton_reports_failure_instead_of_returning_garbage():
    eq = HeapFlowPDE(Scene().with_overrides(cells=40, eps=1e-10))
    u = np.zeros(eq.grid.cells)
    status, _, counts = _solve(eq, u, eq.mass * 0.0, 1e6, np.full(u.size, 1e-20), max_iter=2)
    assert status == FAILED and counts[0] == 2


@pytest.mark.parametrize("scene", [
    dict(width=57, feed=31.5, length=1000, initial_angle=24.5, cells=40),
    dict(width=57, feed=20, length=1000, incline=25, bottom=15, initial="steady", cells=40),
])  # fmt: skip
def test_the_fed_newton_keeps_the_mass_rows_exact(scene):
    """One backward-Euler stage of a fed column: s/κ + A grows by exactly h·Q_in, and the stage solves R = 0."""
    eq = build_pde(Scene().with_overrides(**scene))
    y0 = eq.pack(eq.make_state().data)
    h = 2.0
    y = y0.copy()
    sc = eq.error_scale(y0, None, 1e-8, 1e-8)
    status, rate, _ = _solve(eq, y, eq.mass * y0, h, sc, tol=1e-6)
    assert status == OK
    n, kappa = eq.cells, eq.geometry.kappa
    booked = (y[n] - y0[n]) / kappa + (y[n + 1] - y0[n + 1])
    # exact but for the rounding of the stored s and A (s/κ amplifies the last bit of s)
    roundoff = 8 * np.finfo(float).eps * (abs(y[n]) / kappa + abs(y[n + 1]) + h * eq.feed(0.0))
    assert abs(booked - h * eq.feed(0.0)) <= roundoff
    np.testing.assert_allclose(rate, eq.rate(y, 0.0), rtol=1e-10, atol=1e-12 * np.abs(rate).max())
    residual = eq.mass * (y - y0) - h * rate
    assert np.max(np.abs(residual[:n])) < 1e-6 * h * np.abs(rate[:n]).max() + 1e-9
