"""Values across the channel: on the centre line and at the wall, exact on the forms they assume."""

import numpy as np
import pytest

from heaptransient.column.grid import DepthGrid
from heaptransient.section.across import centre_value, wall_value
from heaptransient.section.grid import SectionGrid


@pytest.mark.parametrize(("cells_y", "symmetric"), [(6, False), (7, False), (4, True)])
def test_a_profile_per_y_column_gives_one_value_per_depth(cells_y, symmetric):
    """(N_y, N_z) rows: the centre value of a + b s² and the wall value of a linear profile, depth by depth."""
    grid = SectionGrid(DepthGrid(10.0, 5, "uniform"), 12.0, cells_y, symmetric=symmetric, grading=0.3)
    y = grid.y_centres[:, None]
    a, b = np.linspace(1.0, 2.0, 5), np.linspace(0.1, 0.3, 5)
    np.testing.assert_allclose(centre_value(grid, a - b * (y - 6.0) ** 2), a, rtol=1e-13)
    np.testing.assert_allclose(wall_value(grid, a + b * y), a, rtol=1e-13)
    assert isinstance(centre_value(grid, (a - b * (y - 6.0) ** 2)[:, 0]), float)
