"""The section of a scene (``model=section``): its grid and slope from the scene, the section's θ(Q)."""

import math

import numpy as np
import pytest

from heaptransient import Scene
from heaptransient.section.heap import (
    FLUX_RTOL,
    THETA_SOURCE,
    HeapSectionPDE,
    continuation_eps,
    section_flux_angle,
)
from heaptransient.section.steady import SteadyFailure, steady_section

SCENE = Scene().with_overrides(model="section", width=19, flux=5, cells=24, cells_y=8, eps=1e-3)


@pytest.mark.parametrize("tan0", [0.45, 0.5, 0.6])
def test_secant_finds_the_root_of_a_power_law(tan0):
    """q = 40 (x − μs)^{3/2} carries Q = 5 at x = μs + (1/8)^{2/3} exactly."""
    mu_s, mu_2 = 0.38, 0.64
    x, solves = section_flux_angle(5.0, tan0, lambda x: 40.0 * (x - mu_s) ** 1.5, mu_s, mu_2)
    assert x == pytest.approx(mu_s + 0.125 ** (2 / 3), rel=1e-8)
    assert solves <= 10


def test_secant_gives_up_on_an_unreachable_flux():
    with pytest.raises(SteadyFailure, match="flux"):
        section_flux_angle(5.0, 0.5, lambda x: 1.0, 0.38, 0.64)  # flat: no angle carries it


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
