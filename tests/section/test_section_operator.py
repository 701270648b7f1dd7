"""The section's compiled force against its numpy form, and its exact Jacobian against finite differences."""

import numpy as np
import pytest
from sections import CASES, section

from heaptransient.section.stencil import pattern
from tests.differences import central_jacobian


def _profiles(eq, seed):
    rng = np.random.default_rng(seed)
    ny, nz = eq.grid.shape
    smooth = np.outer(np.sin(np.pi * (eq.grid.y_centres + 1.0) / 12.0), 1.0 - eq.grid.depth.centres / 20.0)
    return [np.zeros(eq.cells), smooth.ravel(), rng.standard_normal(eq.cells) + 0.3]


@pytest.mark.parametrize("kind", ["sqrt", "capped", "papanastasiou"])
@pytest.mark.parametrize("case", list(CASES))
def test_compiled_force_is_the_numpy_form(case, kind):
    eq = section(case, kind=kind)
    for u in _profiles(eq, 1):
        expected = eq.operator.force_numpy(u)
        got = eq.operator.force(u)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-13 * np.abs(expected).max())
        f, _ = eq.operator.force_and_jacobian(u)
        np.testing.assert_array_equal(f, got)


@pytest.mark.parametrize(("ny", "nz"), [(1, 3), (2, 5), (5, 7), (8, 4)])
@pytest.mark.parametrize("case", list(CASES))
def test_jacobian_is_the_derivative_of_the_force(case, ny, nz):
    eq = section(case, ny=ny, nz=nz, kind="sqrt", eps=0.05, wall_eps=0.05)
    op = eq.operator
    for u in _profiles(eq, ny * nz)[1:]:  # not rest: μ(I) has a kink in |∇u| there that differences cannot resolve
        _, data = op.force_and_jacobian(u)
        jac = op.jacobian_matrix(data).toarray()
        fd = central_jacobian(op.force, u)
        scale = np.abs(jac).max()
        assert np.abs(jac - fd).max() <= 1e-7 * scale, f"{case} {ny}x{nz}: {np.abs(jac - fd).max() / scale:.2e}"


def test_jacobian_pattern_is_the_3x3_block():
    indptr, indices, pos, diagonal = pattern(4, 5)
    assert indptr[-1] == (3 * 4 - 2) * (3 * 5 - 2)  # neighbours along each direction: 3 inside, 2 at the ends
    row = 1 * 5 + 2  # an inner cell: all 9
    np.testing.assert_array_equal(indices[indptr[row] : indptr[row + 1]], [1, 2, 3, 6, 7, 8, 11, 12, 13])
    np.testing.assert_array_equal(indices[diagonal], np.arange(20))
    assert pos[0, 0, 1] == -1  # no neighbour beyond the wall


def test_y_uniform_force_is_the_column_times_the_cell_width():
    """The width-independent limit at the residual level: a y-uniform u has Δy_j times the column's force."""
    from heaptransient.column.model import HeapFlowPDE
    from heaptransient.config.scene import Scene

    scene = Scene().with_overrides(width=None, angle=24.0, bottom=12.0, cells=20, eps=1e-3)
    col = HeapFlowPDE(scene)
    from heaptransient.section import SectionGrid, SectionPDE

    for wall in ("coulomb", "noslip"):
        grid = SectionGrid(col.grid, 9.0, 5, wall=wall, grading=0.3)
        sec = SectionPDE(grid, scene.material, col.tan_theta, eps=1e-3, mu_w=0.0)
        u = 0.7 * col.closed_form() + 0.1
        f = sec.rate(np.tile(u, 5)).reshape(grid.shape)
        expected = np.outer(grid.y_widths, col.rate(u))
        if wall == "coulomb":
            np.testing.assert_allclose(f, expected, rtol=0, atol=1e-14 * np.abs(expected).max())
        else:  # no slip: the wall cells lose their shear into the walls, the inner cells are the column's
            np.testing.assert_allclose(f[1:-1], expected[1:-1], rtol=0, atol=1e-14 * np.abs(expected).max())


def test_sliding_walls_average_to_the_column_wall_friction():
    """Uniform sliding between Coulomb walls: the width-summed force over W is the column's with −2μw P/W s(u)."""
    from heaptransient.column.model import HeapFlowPDE
    from heaptransient.config.scene import Scene
    from heaptransient.section import SectionGrid, SectionPDE

    width = 19.0
    for symmetric in (False, True):
        scene = Scene().with_overrides(width=width, angle=27.0, bottom=10.0, cells=16, eps=1e-3, wall_eps=1e-2)
        col = HeapFlowPDE(scene)
        grid = SectionGrid(col.grid, width, 6, symmetric=symmetric, grading=0.2)
        sec = SectionPDE(grid, scene.material, col.tan_theta, eps=1e-3, wall_eps=1e-2)
        u = 0.5 * col.closed_form() + 0.05  # sliding everywhere: u ≫ uε
        f = sec.rate(np.tile(u, 6)).reshape(grid.shape)
        averaged = f.sum(axis=0) / grid.span
        expected = col.rate(u)
        np.testing.assert_allclose(averaged, expected, rtol=0, atol=1e-14 * np.abs(expected).max())
