"""The steady section by pseudo-time continuation and Newton."""

import numpy as np
import pytest
from sections import section

from heaptransient.column.model import HeapFlowPDE
from heaptransient.config.scene import Scene
from heaptransient.section import SectionGrid, SectionPDE
from heaptransient.section.steady import SteadyFailure, steady_section


def test_frictionless_steady_section_is_the_steady_column():
    """μw = 0, rigid bottom: the steady section is uniform in y and every row is a steady state of the column."""
    scene = Scene().with_overrides(width=None, angle=24.0, bottom=12.0, cells=30, eps=1e-3)
    col = HeapFlowPDE(scene)
    grid = SectionGrid(col.grid, 10.0, 5, grading=0.3)
    sec = SectionPDE(grid, scene.material, col.tan_theta, eps=1e-3, mu_w=0.0, velocity_scale=col.velocity_scale)
    u, _ = steady_section(sec)
    rows = u.reshape(grid.shape)
    assert np.abs(rows - rows.mean(axis=0)).max() <= 1e-12 * rows.max()
    assert col.force_residual(col.rate(rows[2])) < 1e-10
    # the discrete Bagnold profile: the closed form to the grid's second-order error
    np.testing.assert_allclose(rows[2], col.closed_form(), rtol=0, atol=2e-3 * rows.max())


def test_steady_residual_vanishes_and_walls_slow_the_flow():
    eq = section("coulomb half", ny=8, nz=16, depth=8.0, eps=1e-3)
    u, info = steady_section(eq)
    assert eq.residual(u) < 1e-9
    v = eq.surface_velocity(u)
    assert np.all(np.diff(v) > 0)  # faster towards the centre line
    assert info["newton_iterations"] < 60


def test_a_hopeless_start_says_so():
    eq = section("no slip", ny=4, nz=6, eps=1e-3)
    with pytest.raises(SteadyFailure, match="pseudo-time steps"):
        steady_section(eq, max_steps=1)
