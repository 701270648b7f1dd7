"""The fluidity column's force and Jacobian: finite differences, the local root, the body forces written once."""

import math

import numpy as np
import pytest

from heaptransient.column.grid import DepthGrid
from tests.differences import central_jacobian
from tests.fluidity.columns import MATERIAL, local_fluidity, operator


def _state(grid, rng):
    """u sheared at μ ≈ 0.5 (γ̇ ≈ 0.15 for g ≈ 0.3, inside the saturating law's (μs, μ2)), g ≈ 0.3, both perturbed."""
    z, n = grid.centres, grid.cells
    u = 0.15 * (grid.depth - z) * (1.0 + 0.05 * np.sin(z))
    return np.concatenate([u, 0.3 + 0.01 * rng.random(n)])


@pytest.mark.parametrize("variant", ["linear", "saturating"])
@pytest.mark.parametrize(
    ("surface", "bottom"), [("neumann", "dirichlet"), ("dirichlet", "dirichlet"), ("neumann", "neumann")]
)
@pytest.mark.parametrize("mapping", ["quadratic", "uniform"])
def test_jacobian_matches_finite_differences(variant, surface, bottom, mapping):
    grid = DepthGrid(40.0, 12, mapping)
    op = operator(grid, 0.45, width=57.0, wall_eps=1e-2, variant=variant, surface=surface, bottom=bottom, floor=1e-6)
    y = _state(grid, np.random.default_rng(3))
    y[-2] = -2e-3  # g₊ = max(g, 0): the Jacobian of the negative part too
    _, data = op.force_and_jacobian(y)
    jac = op.jacobian_matrix(data).toarray()
    fd = central_jacobian(op.force, y)
    assert np.max(np.abs(jac - fd)) <= 1e-8 * np.max(np.abs(jac))


@pytest.mark.parametrize("variant", ["linear", "saturating"])
@pytest.mark.parametrize(("surface", "bottom"), [("neumann", "dirichlet"), ("dirichlet", "neumann")])
def test_compiled_twin_is_the_numpy_form(variant, surface, bottom):
    """F bit for bit, J to round-off (its block sums in another order), negative fluidities included."""
    grid = DepthGrid(40.0, 16, "quadratic")
    op = operator(grid, 0.45, width=57.0, wall_eps=1e-2, variant=variant, surface=surface, bottom=bottom, floor=1e-6)
    y = _state(grid, np.random.default_rng(5))
    y[-3:] = [-1e-3, 2e-4, -5e-5]  # the deepest fluidities of a Newton iterate may be negative
    f, data = op.force_and_jacobian(y)
    f_np, data_np = op.force_and_jacobian_numpy(y)
    assert np.array_equal(f, f_np) and np.array_equal(op.force(y), f_np)
    assert np.max(np.abs(data - data_np)) <= 1e-15 * np.max(np.abs(data_np))


def test_pattern_holds_every_nonzero_once_and_the_diagonal():
    op = operator(DepthGrid(10.0, 7, "uniform"), 0.45)
    n = 2 * op.cells
    assert op.indptr[-1] == op.nonzeros == op.indices.size
    dense = op.jacobian_matrix(np.arange(1.0, op.nonzeros + 1)).toarray()
    assert np.count_nonzero(dense) == op.nonzeros  # no entry written twice
    assert np.all(np.diff(op.diagonal) > 0) and op.diagonal.size == n
    rows = np.repeat(np.arange(n), np.diff(op.indptr))
    assert np.array_equal(op.indices[op.diagonal], rows[op.diagonal])


@pytest.mark.parametrize("variant", ["linear", "saturating"])
def test_the_local_fluidity_balances_the_force_on_an_incline(variant):
    """A = 0, μ = tan θ (γ̇ = μ g, so the flow rule holds) and g = g_loc: the fluidity rows vanish."""
    m = MATERIAL
    grid = DepthGrid(10.0, 64, "uniform", rigid_bottom=True)
    tan = 0.45
    op = operator(grid, tan, a=0.0, variant=variant, bottom="neumann", floor=1e-300)
    g = local_fluidity(grid, tan, variant=variant)
    # u with −∂u/∂z = μ g on every face (g interpolated there as the operator does), u = 0 at the bottom
    gf = np.append((1 - op.w) * g[:-1] + op.w * g[1:], g[-1])
    u = np.cumsum((tan * gf * op.spacing)[::-1])[::-1]
    f = op.force(np.concatenate([u, g]))
    assert np.allclose(op.friction(np.concatenate([u, g])), tan, rtol=1e-12)
    assert np.max(np.abs(f[64:])) <= 1e-12 * np.max(np.abs(g * grid.widths))
    assert np.all(g > 0) and m.mu_s < tan


def test_momentum_rows_carry_the_columns_gravity_and_walls():
    """With g uniform and u = 0 the u-rows are gravity minus nothing (walls vanish at u = 0): φ sin θ Δz."""
    grid = DepthGrid(20.0, 10, "quadratic")
    op = operator(grid, 0.45, width=57.0)
    y = np.concatenate([np.zeros(10), np.full(10, 0.2)])
    sin = math.sin(math.atan(0.45))
    assert np.allclose(op.force(y)[:10], MATERIAL.phi * sin * grid.widths, rtol=1e-14, atol=0)


def test_static_stress_ratio_is_recovered_from_a_steady_shear():
    """τ = P γ̇/g: a state with γ̇ = μ g everywhere has μ = |τ̄|/P on every cell (the flow rule)."""
    grid = DepthGrid(10.0, 200, "uniform", rigid_bottom=True)
    op = operator(grid, 0.45, floor=1e-300, bottom="neumann")
    g = np.full(200, 0.3)
    mu = 0.45
    u = mu * 0.3 * (10.0 - grid.centres)  # γ̇ = −∂u/∂z = μ g, u = 0 at the bottom
    got = op.friction(np.concatenate([u, g]))
    assert np.allclose(got, mu, rtol=1e-12)  # the surface cell too: τ̄ from τ_0 = 0 and τ_1, P linear in z
