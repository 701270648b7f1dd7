"""The section of a scene (``model=section``): its grid and slope from the scene, the section's θ(Q)."""

import math

import numpy as np
import pytest

from heaptransient import Scene
from heaptransient.section.heap import THETA_SOURCE, HeapSectionPDE, continuation_eps
from heaptransient.section.steady import steady_section
from heaptransient.theory.flux_angle import FLUX_RTOL

SCENE = Scene().with_overrides(model="section", width=19, flux=5, cells=24, cells_y=8, eps=1e-3)


def test_flux_scene_runs_at_the_sections_angle():
    """The steady section at the angle found carries drive.flux; the column's angle is kept beside it."""
    eq = HeapSectionPDE(SCENE)
    assert eq.theta_source == THETA_SOURCE["flux"] and eq.steady_solves >= 2
    u, _ = steady_section(eq)
    assert abs(eq.flux(u) / 5.0 - 1.0) <= 10 * FLUX_RTOL
    assert eq.tan_theta != eq.column.tan_theta
    assert eq.grid.depth is eq.column.grid and eq.grid.shape == (4, 24)


def test_angle_scene_keeps_its_angle_and_starts_from_the_columns_profile():
    scene = SCENE.with_overrides(angle=24.0, initial="steady", half=False)
    eq = HeapSectionPDE(scene)
    assert eq.theta_source == THETA_SOURCE["angle"] and eq.steady_solves == 0
    assert math.degrees(math.atan(eq.tan_theta)) == pytest.approx(24.0, rel=1e-14)
    u0 = eq.make_state().data
    assert u0.shape == (8, 24)
    np.testing.assert_array_equal(u0, np.tile(eq.column.closed_form(), (8, 1)))


@pytest.mark.parametrize(
    ("eps", "expected"), [(1e-2, [1e-2]), (1e-3, [1e-3]), (1e-7, [1e-3, 1e-5, 1e-7]), (3e-6, [1e-3, 1e-5, 3e-6])]
)
def test_continuation_reaches_the_scenes_eps(eps, expected):
    steps = continuation_eps(eps)
    assert steps == pytest.approx(expected, rel=1e-12) and steps[-1] == eps
