"""The compiled force, Jacobian, tridiagonal solve and Newton solve against independent references."""

import numpy as np
import pytest
from columns import SCENES, profiles

from heaptransient.column import kernels
from heaptransient.column.effects import Forcing
from heaptransient.column.model import HeapFlowPDE
from heaptransient.config.scene import Scene


def _compiled(eq, u, t=0.0):
    rate, jac = np.empty_like(u), np.empty((3, u.size))
    kernels.assemble(u, eq.body_force(t), *eq.kernel_arguments, rate, jac, True)
    return rate, jac


@pytest.mark.parametrize("regularisation", ["sqrt", "capped", "papanastasiou"])
@pytest.mark.parametrize("scene", sorted(SCENES))
@pytest.mark.parametrize("eps", [1e-2, 1e-7])
def test_compiled_force_and_jacobian_equal_the_numpy_effects(scene, regularisation, eps):
    eq = HeapFlowPDE(Scene().with_overrides(cells=40, eps=eps, regularisation=regularisation, **SCENES[scene]))
    for u in profiles(eq):
        ref_rate, ref_jac = eq.rate_and_jacobian(u)
        rate, jac = _compiled(eq, u)
        np.testing.assert_allclose(rate, ref_rate, rtol=1e-13, atol=1e-14 * np.max(np.abs(ref_rate)))
        scale = np.max(np.abs(ref_jac))
        # the band's unused corners: LAPACK ignores them, the kernel writes zeros
        ref_jac[0, 0] = ref_jac[2, -1] = 0.0
        np.testing.assert_allclose(jac, ref_jac, rtol=1e-13, atol=1e-14 * scale)


def test_body_force_includes_a_time_dependent_forcing():
    force = lambda t: np.full(30, np.sin(t))  # noqa: E731
    eq = HeapFlowPDE(Scene().with_overrides(cells=30), extra_effects=(Forcing(force),))
    u = eq.closed_form()
    for t in (0.0, 0.7, 2.0):
        np.testing.assert_allclose(_compiled(eq, u, t)[0], eq.rate(u, t), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("n", [1, 2, 7, 200])
def test_thomas_solve_equals_a_dense_solve(n):
    rng = np.random.default_rng(n)
    mass = rng.random(n) + 0.5
    jac = np.zeros((3, n))
    k = rng.random(n)  # a negative semi-definite stress Jacobian, as the effects build it
    jac[1] = -k - np.r_[0.0, k[:-1]] - rng.random(n)
    jac[0, 1:] = k[:-1]
    jac[2, :-1] = k[:-1]
    dense = np.diag(mass) - 3.0 * (np.diag(jac[1]) + np.diag(jac[0, 1:], 1) + np.diag(jac[2, :-1], -1))
    rhs = rng.standard_normal(n)
    x = np.empty(n)
    assert kernels.solve_shifted(mass, 3.0, jac, rhs, x, np.empty(n))
    np.testing.assert_allclose(x, np.linalg.solve(dense, rhs), rtol=1e-12, atol=1e-14)


def test_a_singular_matrix_is_reported():
    x = np.empty(2)
    assert not kernels.solve_shifted(np.zeros(2), 1.0, np.zeros((3, 2)), np.ones(2), x, np.empty(2))


@pytest.mark.parametrize("regularisation", ["sqrt", "papanastasiou", "capped"])
def test_newton_solves_a_backward_euler_step_to_its_tolerance(regularisation):
    """From rest, one step of 1e8: the steady state (F(u) = 0, the closed form to the regularisation's creep)."""
    eq = HeapFlowPDE(Scene().with_overrides(cells=80, regularisation=regularisation, eps=1e-6))
    u0 = np.zeros(eq.grid.cells)
    h = 1e8
    u = u0.copy()
    rate, jac, counts = np.empty_like(u), np.empty((3, u.size)), np.zeros(3, dtype=np.int64)
    sc = 1e-9 + 1e-6 * np.ones_like(u)
    status = kernels.newton(
        u, eq.mass * u0, h, eq.mass, sc, 1e-3, 50, eq.body_force(), eq.kernel_arguments, rate, jac, counts
    )
    assert status == kernels.OK and counts[0] > 0 and counts[1] >= counts[0]
    ref_rate, ref_jac = eq.rate_and_jacobian(u)
    np.testing.assert_allclose(rate, ref_rate, rtol=1e-12, atol=1e-14)
    residual = eq.mass * (u - u0) - h * ref_rate
    assert np.max(np.abs(residual)) < 1e-6 * h * np.max(np.abs(eq.body_force()))
    assert u[0] == pytest.approx(eq.steady.v_surf, rel=2e-3)


def test_newton_reports_failure_instead_of_returning_garbage():
    eq = HeapFlowPDE(Scene().with_overrides(cells=40, eps=1e-10))
    u = np.zeros(eq.grid.cells)
    rate, jac, counts = np.empty_like(u), np.empty((3, u.size)), np.zeros(3, dtype=np.int64)
    status = kernels.newton(
        u,
        eq.mass * 0.0,
        1e6,
        eq.mass,
        np.full(u.size, 1e-20),
        1e-3,
        2,
        eq.body_force(),
        eq.kernel_arguments,
        rate,
        jac,
        counts,
    )
    assert status == kernels.FAILED and counts[0] == 2
