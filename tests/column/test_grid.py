"""The depth grid's mappings: graded at the surface, and at a rigid bottom (issue #13 item 5)."""

import math

import numpy as np
import pytest

from heaptransient import Scene
from heaptransient.column.grid import MAPPINGS, DepthGrid, resolve_mapping
from heaptransient.column.model import HeapFlowPDE
from heaptransient.theory.steady import flowing_depth


def test_two_ended_mapping_is_quadratic_at_the_surface_and_graded_at_the_bottom():
    m = MAPPINGS["two-ended"]
    assert m(0.0) == 0.0 and m(1.0) == 1.0
    xi = np.linspace(0.0, 1.0, 100001)
    slope = np.gradient(m(xi), xi)
    assert np.all(np.diff(m(xi)) > 0)  # a mapping: faces stay ordered
    assert slope[-1] == pytest.approx(0.5, abs=1e-4)  # half a uniform cell at the bottom
    assert slope.max() < 1.56  # the largest cell: 1.56 D/N instead of the quadratic grid's 2 D/N
    small = np.array([1e-3, 1e-2])
    assert np.all(np.abs(m(small) / small**2 - 1) <= 1.6 * small)  # ξ² + O(ξ³) at the surface


def test_cells_at_a_rigid_bottom_are_a_quarter_of_the_quadratic_grids():
    graded = DepthGrid(20.0, 2000, "graded", rigid_bottom=True)
    quadratic = DepthGrid(20.0, 2000, "quadratic", rigid_bottom=True)
    assert graded.mapping == "two-ended" and quadratic.mapping == "quadratic"
    # m'(1) = 1/2 against 2, m'(ξ) ~ 2ξ at the surface for both: ratios 1/4 and 1 up to O(1/N)
    assert graded.widths[-1] / quadratic.widths[-1] == pytest.approx(0.25, rel=0.01)
    assert graded.widths[0] / quadratic.widths[0] == pytest.approx(1.0, rel=0.01)
    assert graded.widths.sum() == pytest.approx(20.0, rel=1e-15)
    assert DepthGrid(20.0, 200, "graded").mapping == "quadratic"  # a static bed: no grading there


@pytest.mark.parametrize(
    "overrides, mapping",
    [
        (dict(width=57, angle=25, bottom=15), "two-ended"),  # a plane: the grid bottom is the rigid bottom
        (dict(width=None, bottom=20, angle=24), "two-ended"),
        (dict(width=57, flux=31.5), "quadratic"),  # a pile: the grid ends in the static bed
        (dict(width=57, angle=25, bottom=15, grid="quadratic"), "quadratic"),  # asked for
        (dict(width=57, angle=25, bottom=15, grid="uniform"), "uniform"),
    ],
)
def test_the_scene_grades_the_grid_bottom_only_when_it_is_rigid(overrides, mapping):
    assert HeapFlowPDE(Scene().with_overrides(**overrides)).grid.mapping == mapping


def test_a_bottom_far_below_the_yield_depth_keeps_the_pile_grid():
    h = flowing_depth(math.tan(math.radians(25)), 57, Scene().material.mu_s, Scene().material.mu_w)
    eq = HeapFlowPDE(Scene().with_overrides(width=57, angle=25, bottom=10 * h))
    assert eq.grid.depth < 10 * h and eq.grid.mapping == "quadratic"


def test_an_unknown_mapping_is_refused_with_the_choices():
    with pytest.raises(ValueError, match="graded, quadratic, uniform"):
        resolve_mapping("cubic", rigid_bottom=False)


def test_surface_value_and_integral_of_rows_are_those_of_each_row():
    grid = DepthGrid(20.0, 40, "graded", rigid_bottom=True)
    rows = np.random.default_rng(3).normal(size=(5, 40))
    np.testing.assert_array_equal(grid.surface_value(rows), [grid.surface_value(r) for r in rows])
    np.testing.assert_allclose(
        grid.integrate(rows), [grid.integrate(r) for r in rows], rtol=1e-14
    )  # np.dot of a row and of a matrix: round-off
    # the integral is exact for a constant; the surface value for a linear profile in z
    assert grid.integrate(np.ones(40)) == pytest.approx(20.0, rel=1e-15)
    assert grid.surface_value(3.0 - 0.5 * grid.centres) == pytest.approx(3.0, rel=1e-14)
