"""The cross-channel section against independent truths: a manufactured solution, the energy budget, self-similarity."""

import numpy as np
import pytest

from heaptransient.column.grid import DepthGrid
from heaptransient.config.scene import Material
from heaptransient.section import SectionGrid, SectionPDE
from heaptransient.section.operator import SectionOperator
from heaptransient.section.steady import steady_section
from heaptransient.solvers.newton import OK
from heaptransient.solvers.sparse_newton import NewtonMatrix, sparse_newton
from heaptransient.theory.rheology import stress

MATERIAL = Material()
W, D, U = 8.0, 6.0, 2.0
NODES, WEIGHTS = np.polynomial.legendre.leggauss(6)


def _exact(y, z):
    return U * np.sin(np.pi * y / W) * np.cos(np.pi * z / (2 * D))


def _gradient(y, z):
    return (
        U * np.pi / W * np.cos(np.pi * y / W) * np.cos(np.pi * z / (2 * D)),
        -U * np.pi / (2 * D) * np.sin(np.pi * y / W) * np.sin(np.pi * z / (2 * D)),
    )


def _face_integral(op, a, b, fixed, along_y):
    """∫ η ∂_n u along faces from a to b (Gauss, 6 points) at the fixed coordinate(s) ``fixed``: the exact flux."""
    s = 0.5 * (a + b) + 0.5 * (b - a) * NODES[:, None]
    y, z = (s, fixed) if along_y else (fixed, s)
    gy, gz = _gradient(y, z)
    g = np.hypot(gy, gz)
    p = op.phi * op.cos * z
    tau, _ = stress(g, p, op.mu_s, op.mu_2, op.i0, op.eps, op.kind)
    eta = np.where(g > 0, tau / np.where(g > 0, g, 1.0), op.mu_s * p / op.eps)
    return 0.5 * (b - a) * np.sum(WEIGHTS[:, None] * eta * (gz if along_y else gy), axis=0)


def _manufactured_error(n, mapping, grading, symmetric):
    """L∞ error of the steady section with the source that makes u = U sin(πy/W) cos(πz/2D) exact.

    The source of each cell is its exact net flux (the divergence theorem, each face integrated
    by Gauss quadrature) plus gravity: no second derivative of the law is needed.
    """
    grid = SectionGrid(DepthGrid(D, n, mapping), W, n // 2 if symmetric else n, "noslip", symmetric, grading)
    op = SectionOperator(grid, MATERIAL.phi, MATERIAL, 0.5, 0.3, "sqrt")
    yf, zf = grid.y_faces, grid.depth.faces
    source = op.phi * op.sin * grid.areas
    for j in range(grid.cells_y):
        source[j] += _face_integral(op, yf[j], yf[j + 1], zf[1:], True) - _face_integral(
            op, yf[j], yf[j + 1], zf[:-1], True
        )
    for i in range(n):
        source[:, i] += _face_integral(op, zf[i], zf[i + 1], yf[1:], False) - _face_integral(
            op, zf[i], zf[i + 1], yf[:-1], False
        )
    # F(u) = source: R = −F(u) + source with no mass and unit step
    u = np.zeros(grid.cells)
    zero = np.zeros(grid.cells)
    counts = np.zeros(3, dtype=np.int64)
    status, _, _ = sparse_newton(
        op, NewtonMatrix(op, zero, "lu"), u, -source.ravel(), 1.0, zero, np.full(grid.cells, 1e-9), 1e-2, 50, counts
    )
    assert status == OK
    exact = _exact(grid.y_centres[:, None], grid.depth.centres[None, :])
    return float(np.abs(u.reshape(grid.shape) - exact).max())


@pytest.mark.parametrize(
    ("mapping", "grading", "symmetric"), [("uniform", 0.0, False), ("quadratic", 0.3, False), ("quadratic", 0.3, True)]
)
def test_manufactured_solution_converges_at_second_order(mapping, grading, symmetric):
    errors = np.array([_manufactured_error(n, mapping, grading, symmetric) for n in (8, 16, 32)])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders >= 1.8), f"L∞ errors {errors}, orders {orders}"
    assert errors[-1] < 3e-3, f"L∞ errors {errors}"


@pytest.mark.parametrize("wall", ["coulomb", "noslip"])
def test_steady_energy_budget_closes(wall):
    """Steady: the power of gravity = dissipation in the bulk + on the walls (each term computed on its own)."""
    grid = SectionGrid(DepthGrid(8.0, 16, "quadratic"), 10.0, 8, wall, True, 0.3)
    eq = SectionPDE(grid, MATERIAL, 0.45, eps=1e-3)
    u, _ = steady_section(eq)
    power = eq.operator.power(u)
    assert power["gravity"] > 0.1 and power["bulk"] > 0
    if wall == "coulomb":
        assert power["wall"] > 0.05 * power["gravity"]  # the walls take their share
    else:
        assert power["wall"] == 0.0
    imbalance = power["gravity"] - power["bulk"] - power["wall"]
    assert abs(imbalance) <= 1e-6 * power["gravity"], power


@pytest.mark.parametrize("wall", ["coulomb", "noslip"])
def test_self_similar_in_the_width(wall):
    """(W, θ) and (4W, θ) on grids scaled by 4: u × 4^{3/2}, q × 4^{5/2}, with γ̇ε × 4^{1/2} and uε × 4^{3/2}.

    The regularisation is the only scale of the model: with γ̇ε = 10⁻³ kept fixed the two
    differ by 3–6 % in u and 7–10 % in q at W = 10 (measured); scaled as the shear rate and the
    velocity they agree.
    """
    k = 4.0

    def steady(scale):
        grid = SectionGrid(DepthGrid(8.0 * scale, 16, "quadratic"), 10.0 * scale, 8, wall, True, 0.3)
        eq = SectionPDE(
            grid, MATERIAL, 0.45, eps=1e-3 * scale**0.5, wall_eps=1e-3 * scale**1.5, velocity_scale=scale**1.5
        )
        u, _ = steady_section(eq)
        return eq, u

    small, u_small = steady(1.0)
    large, u_large = steady(k)
    assert np.abs(u_large / k**1.5 - u_small).max() <= 1e-5 * np.abs(u_small).max()
    assert large.flux(u_large) / k**2.5 == pytest.approx(small.flux(u_small), rel=1e-5)
    np.testing.assert_allclose(large.yield_depths(u_large) / k, small.yield_depths(u_small), rtol=1e-5)
