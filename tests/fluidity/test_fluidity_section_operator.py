"""The section's fluidity force and Jacobian: the compiled twin, finite differences, the y-uniform limit, the walls."""

import numpy as np
import pytest

from heaptransient.column.grid import DepthGrid
from heaptransient.fluidity.model import column_effects
from heaptransient.fluidity.operator import FluidityOperator
from heaptransient.section.grid import SectionGrid
from heaptransient.section.operator import SectionOperator
from tests.differences import central_jacobian
from tests.fluidity.columns import MATERIAL
from tests.fluidity.sections import CASES, operator, state

BOUNDARY_SETS = [
    {"surface": "neumann", "bottom": "dirichlet", "wall_g": "neumann"},
    {"surface": "dirichlet", "bottom": "neumann", "wall_g": "dirichlet"},
    {"surface": "neumann", "bottom": "neumann", "wall_g": "dirichlet"},
]
"""g at the surface, the grid bottom and the walls: each branch of the kernel once."""


@pytest.mark.parametrize("bc", range(len(BOUNDARY_SETS)))
@pytest.mark.parametrize("variant", ["linear", "saturating"])
@pytest.mark.parametrize("case", list(CASES))
def test_compiled_twin_is_the_numpy_form(case, variant, bc):
    """F to 1e-13 and J's values to round-off, with a negative fluidity (g₊) and a cell held at the saturating cap."""
    op = operator(case, variant=variant, **BOUNDARY_SETS[bc])
    y = state(op)
    n = op.cells
    y[n + 3], y[n + 11] = -2e-3, 1e-4  # a Newton iterate's negative g; a tiny one (μ beyond μ2: the cap)
    f, values = op.force_and_jacobian(y)
    f_np, values_np = op.force_and_jacobian_numpy(y)
    np.testing.assert_allclose(f, f_np, rtol=0, atol=1e-13 * np.abs(f_np).max())
    np.testing.assert_array_equal(op.force(y), f)
    np.testing.assert_allclose(values, values_np, rtol=0, atol=1e-14 * np.abs(values_np).max())


@pytest.mark.parametrize("variant", ["linear", "saturating"])
@pytest.mark.parametrize(("ny", "nz"), [(1, 4), (2, 3), (5, 7)])
@pytest.mark.parametrize("case", list(CASES))
def test_jacobian_is_the_derivative_of_the_force(case, ny, nz, variant):
    bc = BOUNDARY_SETS[(ny + nz) % len(BOUNDARY_SETS)]
    op = operator(case, ny=ny, nz=nz, variant=variant, **bc)
    y = state(op, seed=ny * nz)
    y[op.cells + nz - 1] = -1e-3  # the negative part of g₊ (its derivative 0)
    _, data = op.force_and_jacobian(y)
    jac = op.jacobian_matrix(data).toarray()
    fd = central_jacobian(op.force, y)
    scale = np.abs(jac).max()
    assert np.abs(jac - fd).max() <= 1e-8 * scale, f"{np.abs(jac - fd).max() / scale:.2e}"


def test_pattern_holds_every_entry_once_and_is_the_five_point_blocks():
    op = operator("coulomb", ny=4, nz=5)
    n = 2 * op.cells
    assert op.indptr[-1] == op.nonzeros == op.indices.size
    dense = op.jacobian_matrix(np.arange(1.0, op.nonzeros + 1)).toarray()
    assert np.count_nonzero(dense) == op.nonzeros
    rows = np.repeat(np.arange(n), np.diff(op.indptr))
    assert np.array_equal(op.indices[op.diagonal], rows[op.diagonal]) and np.array_equal(
        rows[op.diagonal], np.arange(n)
    )
    # an inner cell: u and g of itself and its four neighbours, in both the u-row and the g-row
    k = 1 * 5 + 2
    expected = [k - 5, k - 1, k, k + 1, k + 5]
    for row in (k, op.cells + k):
        np.testing.assert_array_equal(
            op.indices[op.indptr[row] : op.indptr[row + 1]], expected + [op.cells + c for c in expected]
        )


@pytest.mark.parametrize("variant", ["linear", "saturating"])
@pytest.mark.parametrize(("surface", "bottom"), [("neumann", "dirichlet"), ("dirichlet", "neumann")])
@pytest.mark.parametrize("symmetric", [False, True])
def test_y_uniform_state_is_the_column_times_the_cell_width(symmetric, surface, bottom, variant):
    """μw = 0, wall_g neumann: every row is Δy_j × the fluidity column's (u and g, F and J) on the same z-grid.

    J in the sense of y-uniform perturbations: the columns of J summed over j (the y-couplings, the
    viscous uu and the Laplacian's gg, sum to zero) are Δy_j × the column's J.
    """
    depth = DepthGrid(30.0, 12, "quadratic")
    grid = SectionGrid(depth, 10.0, 6, wall="coulomb", symmetric=symmetric, grading=0.3)
    op = operator("coulomb half" if symmetric else "coulomb", ny=6, nz=12, depth=30.0, mu_w=0.0, variant=variant,
                  surface=surface, bottom=bottom)  # fmt: skip
    assert np.array_equal(op.grid.y_widths, grid.y_widths)
    effects = column_effects(depth, MATERIAL.phi, 0.45, MATERIAL.mu_w, None, 1e-2)
    col = FluidityOperator(depth, MATERIAL.phi, 0.45, op.law, 1e-6, effects, surface=surface, bottom=bottom)
    n, ny = depth.cells, grid.cells_y
    z = depth.centres
    u = 0.15 * (depth.depth - z) * (1.0 + 0.05 * np.sin(z))
    g = 0.3 + 0.01 * np.random.default_rng(2).random(n)
    g[-2] = -1e-3  # g₊ in both
    f_col, v_col = col.force_and_jacobian(np.concatenate([u, g]))
    f_sec, v_sec = op.force_and_jacobian(np.concatenate([np.tile(u, ny), np.tile(g, ny)]))
    dy = grid.y_widths
    expected = np.concatenate([np.outer(dy, f_col[:n]).ravel(), np.outer(dy, f_col[n:]).ravel()])
    np.testing.assert_allclose(f_sec, expected, rtol=0, atol=1e-15 * np.abs(expected).max())
    j_sec = op.jacobian_matrix(v_sec).toarray().reshape(2, ny, n, 2, ny, n).sum(axis=4)
    j_col = col.jacobian_matrix(v_col).toarray().reshape(2, n, 2, n)
    expected_j = np.einsum("j,aibk->ajibk", dy, j_col)
    scale = np.abs(op.jacobian_matrix(v_sec).data).max()  # the y-couplings' entries, larger than the column's
    assert np.abs(j_sec - expected_j).max() <= 1e-15 * scale


@pytest.mark.parametrize("symmetric", [False, True])
def test_coulomb_walls_are_the_sections_wall_force(symmetric):
    """The u-rows' wall term is the local section's (:meth:`SectionOperator.wall_forces`, the same code)."""
    case = "coulomb half" if symmetric else "coulomb"
    op = operator(case, wall_eps=0.05)
    off = operator(case, wall_eps=0.05, mu_w=0.0)
    y = state(op)
    y[: op.cells] -= 0.5  # some wall cells slide backwards: the sign
    local = SectionOperator(op.grid, MATERIAL.phi, MATERIAL, 0.45, eps=1e-3, wall_eps=0.05)
    walls = op.force(y)[: op.cells] - off.force(y)[: op.cells]
    scale = np.abs(op.force(y)).max()  # the difference of two forces: their round-off
    np.testing.assert_allclose(walls, local.wall_forces(y[: op.cells]).ravel(), rtol=0, atol=1e-14 * scale)
    assert np.any(walls > 0) and np.any(walls < 0)


def test_friction_is_the_static_stress_ratio_of_a_shear_along_z():
    """τ = P ∇u/g̃: u with −∂u/∂z = μ g (g uniform, no y-variation) has |τ̄|/P = μ on every cell (the flow rule)."""
    op = operator("coulomb half", ny=3, nz=50, depth=10.0, mu_w=0.0, floor=1e-300, bottom="neumann", mapping="uniform")
    mu, g = 0.45, 0.3
    z = op.grid.depth.centres
    u = np.tile(mu * g * (10.0 - z), 3)
    np.testing.assert_allclose(op.friction(np.concatenate([u, np.full(u.size, g)])), mu, rtol=1e-12)


def test_laplacian_of_a_uniform_fluidity_is_zero_with_neumann_conditions():
    """∇²g = 0 for a constant g where no face drains it (Neumann everywhere); a Dirichlet wall drains the wall cells only."""
    for wall_g, drained in (("neumann", 0), ("dirichlet", 2)):
        op = operator("no slip", ny=5, nz=6, surface="neumann", bottom="neumann", wall_g=wall_g)
        rows = np.nonzero(np.abs(op.laplacian @ np.ones(op.cells)) > 1e-14)[0]
        assert np.unique(rows // 6).size == drained
