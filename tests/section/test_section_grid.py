"""The (y, z) grid: its cells tile the channel, the half grid is the wall half of the full one."""

import numpy as np
import pytest

from heaptransient.column.grid import DepthGrid
from heaptransient.errors import InputError
from heaptransient.section import SectionGrid


@pytest.mark.parametrize("grading", [0.0, 0.5])
def test_cells_tile_the_channel(grading):
    grid = SectionGrid(DepthGrid(12.0, 10, "two-ended", rigid_bottom=True), 7.0, 9, grading=grading)
    assert grid.y_faces[0] == 0.0 and grid.y_faces[-1] == 7.0
    assert np.all(grid.y_widths > 0)
    assert grid.areas.sum() == pytest.approx(7.0 * 12.0, rel=1e-14)
    # symmetric about the centre line
    np.testing.assert_allclose(grid.y_faces, 7.0 - grid.y_faces[::-1], rtol=0, atol=1e-14)


def test_grading_shrinks_the_wall_cells():
    uniform = SectionGrid(DepthGrid(5.0, 4), 10.0, 40)
    graded = SectionGrid(DepthGrid(5.0, 4), 10.0, 40, grading=0.6)
    # m'(0) = 1 - a (the first cell holds the mean of m' over it)
    assert graded.y_widths[0] == pytest.approx(0.4 * uniform.y_widths[0], rel=1e-2)


def test_half_grid_is_the_wall_half_of_the_full_grid():
    depth = DepthGrid(5.0, 4)
    full = SectionGrid(depth, 10.0, 12, grading=0.4)
    half = SectionGrid(depth, 10.0, 6, grading=0.4, symmetric=True)
    np.testing.assert_allclose(half.y_faces, full.y_faces[:7], rtol=0, atol=1e-14)
    assert half.span == 5.0
    u = np.outer(np.sin(np.pi * full.y_centres / 10.0), depth.centres)
    assert half.flux(u[:6]) == pytest.approx(full.flux(u), rel=1e-13)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"width": 0.0}, "width"),
        ({"width": None}, "width"),
        ({"cells_y": 2.5}, "cells_y"),
        ({"cells_y": 0}, "cells_y"),
        ({"wall": "rough"}, "wall"),
        ({"grading": 1.0}, "grading"),
    ],
)
def test_bad_grid_names_the_field(kwargs, field):
    args = {"depth": DepthGrid(5.0, 4), "width": 10.0, "cells_y": 4} | kwargs
    with pytest.raises(InputError, match=f"^{field} = ") as error:
        SectionGrid(**args)
    assert "\n" not in str(error.value)
