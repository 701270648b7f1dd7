"""The section of a scene (``model=section``): its grid and slope from the scene, the section's θ(Q)."""

import math

import numpy as np
import pytest

from heaptransient import Scene
from heaptransient.column.model import HeapFlowPDE
from heaptransient.section import SectionGrid, SectionPDE
from heaptransient.section.heap import CREEP_HINT, THETA_SOURCE, HeapSectionPDE, continuation_eps
from heaptransient.section.steady import steady_section
from heaptransient.theory.flux_angle import FLUX_RTOL, FluxAngleFailure, secant_flux_angle

SCENE = Scene().with_overrides(model="section", width=19, flux=5, cells=24, cells_y=8, eps=1e-3)


def test_secant_says_why_a_bound_stops_it():
    """q(θs) > Q (a creeping regularised bed) or q(θ2) < Q: the message names the bound and the cause."""
    mu_s, mu_2 = 0.38, 0.64
    with pytest.raises(FluxAngleFailure, match=r"at θs .* carries q = 6 > flux = 5: the creep .* smaller eps"):
        secant_flux_angle(5.0, 0.45, lambda x: 6.0 + (x - mu_s), mu_s, mu_2, what="section", low_hint=CREEP_HINT)
    with pytest.raises(FluxAngleFailure, match=r"at θ2 the steady section carries only q = 4\.26 < flux = 5"):
        secant_flux_angle(5.0, 0.6, lambda x: 4.0 + (x - mu_s), mu_s, mu_2, what="section")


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
    assert eq.theta_source == THETA_SOURCE["angle"] and eq.steady_solves >= 1  # the depth check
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


NARROW = SCENE.with_overrides(width=5, angle=24.0, cells=24, cells_y=8, eps=1e-7)
"""W* = 5 at 24°: the section's centre line flows deeper than the column's grid (1.25 × its h) reaches."""


def test_the_depth_grid_is_deepened_until_the_sections_flow_fits_it():
    """The steady section on the final grid ends above its bottom with the depth_factor margin; a note says so."""
    start = HeapFlowPDE(NARROW).grid.depth
    eq = HeapSectionPDE(NARROW)
    depth = eq.grid.depth.depth
    assert depth >= 2.0 * start and eq.column.grid is eq.grid.depth
    u, _ = steady_section(eq)
    h = eq.flowing_depths(u).max()
    assert NARROW.numerics.depth_factor * h <= depth * (1 + 1e-6)
    on_start = SectionPDE(SectionGrid(HeapFlowPDE(NARROW).grid, 5.0, 4, symmetric=True, grading=0.5), NARROW.material,
                          eq.tan_theta, eps=1e-3)  # fmt: skip
    u_start, _ = steady_section(on_start)  # γ̇ε = 1e-3: the first of the continuation's solves, already at the bottom
    assert on_start.flowing_depths(u_start).max() == pytest.approx(start, rel=1e-12)  # it did reach the bottom there
    assert any("deepened" in note and f"D = {depth:.4g}" in note for note in eq.notes)


def test_a_depth_grid_the_user_gives_is_kept():
    eq = HeapSectionPDE(NARROW.with_overrides(grid_depth=2.5))
    assert eq.grid.depth.depth == 2.5 and eq.steady_solves == 0 and not eq.notes


def test_a_creeping_bed_is_not_chased_down_with_the_grid():
    """γ̇ε = 1e-3 at W* = 5: the creep of the regularised bed reaches any depth; the grid stays, a note says why."""
    scene = NARROW.with_overrides(eps=1e-3)
    eq = HeapSectionPDE(scene)
    assert eq.steady_solves == 1 and eq.grid.depth.depth == HeapFlowPDE(scene).grid.depth
    assert any("would creep at more than 1 %" in note and "smaller eps" in note for note in eq.notes)


def test_wide_channel_whose_regularised_bed_carries_the_flux_by_creep_says_so():
    """γ̇ε = 1e-3 at W* = 2000: the creep at θs already carries more than Q* = 31.5; the note says to lower eps."""
    eq = HeapSectionPDE(
        Scene().with_overrides(width=2000, flux=31.5, cells=24, cells_y=28, eps=1e-3, **{"model": "section"})
    )
    assert eq.theta_source == THETA_SOURCE["column"]
    assert any("at θs the steady section already carries" in n and "smaller eps" in n for n in eq.notes)
