"""The non-local section of a scene: the walls' sign scale it takes, and what that scale costs the steady state."""

from __future__ import annotations

import pytest

from heaptransient import Scene
from heaptransient.fluidity.heap import SECTION_WALL_EPS, wall_sign_scale
from heaptransient.fluidity.section_heap import HeapSectionFluidityPDE

SECTION = dict(model="section", rheology="nonlocal", width=57, angle=24.521, cells=60, cells_y=8)


def test_the_walls_sign_scale_is_the_sections_unless_given():
    scene = Scene().with_overrides(**SECTION)
    assert wall_sign_scale(scene) == SECTION_WALL_EPS
    assert HeapSectionFluidityPDE(scene).operator.wall_eps == SECTION_WALL_EPS
    assert wall_sign_scale(scene.with_overrides(wall_eps=3e-7)) == 3e-7
    column = scene.with_overrides(model="column")
    assert wall_sign_scale(column) == column.numerics.wall_velocity_scale


def test_the_wider_sign_moves_the_steady_section_below_the_runs_tolerance():
    """uε = 1e-5 against 1e-7 (the local law's): the steady V_surf and q within 1e-5 relative (rtol is 1e-4)."""
    states = {}
    for eps in (1e-7, SECTION_WALL_EPS):
        eq = HeapSectionFluidityPDE(Scene().with_overrides(**SECTION, wall_eps=eps))
        y, _ = eq.steady_state()
        states[eps] = (eq.centre_surface_velocity(y), eq.wall_surface_velocity(y), eq.flux(y))
    for fine, wide in zip(states[1e-7], states[SECTION_WALL_EPS]):
        assert wide == pytest.approx(fine, rel=1e-5)
        assert wide != fine  # the scale reaches the walls


def test_a_deep_static_bed_reaches_its_steady_state():
    """W* = 142 at 22.75° on a 98 d grid: below the flowing layer 45 d of static bed where u and g are both
    round-off small. Before the sparse Newton judged convergence on its full update and kept g positive
    (:mod:`heaptransient.solvers.sparse_newton`) this did not converge in 100 pseudo-time steps (20 s);
    now it takes about 20, and the state is steady with g ≥ 0 everywhere."""
    scene = Scene().with_overrides(
        model="section", rheology="nonlocal", width=142, angle=22.75191, grid_depth=98.43, cells=100, cells_y=16
    )
    eq = HeapSectionFluidityPDE(scene)
    y, info = eq.steady_state()
    assert info["steps"] <= 40
    assert eq.residual(y) < 1e-10
    assert eq.fluidity(y).min() >= 0.0
    assert eq.centre_surface_velocity(y) > eq.wall_surface_velocity(y) > 0.0
