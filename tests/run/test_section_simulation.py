"""``simulate`` of a ``model=section`` scene: the one fixed-surface run on the cross-channel section."""

import math

import numpy as np
import pytest

from heaptransient import Scene, simulate
from heaptransient.column.grid import DepthGrid
from heaptransient.errors import InputError
from heaptransient.run.section_diagnostics import FIELDS, centre_value, diagnose, wall_value
from heaptransient.run.section_result import NOSLIP_NOTE
from heaptransient.section import SectionGrid
from heaptransient.section.flowing_depth import closed_form_flowing_depth, flowing_depths
from heaptransient.section.heap import THETA_SOURCE, HeapSectionPDE

SMALL = {"cells": 24, "eps": 1e-3, "t_store": 2.0}


@pytest.mark.parametrize(("cells_y", "symmetric"), [(8, True), (8, False), (7, False)])
def test_centre_and_wall_values_are_exact_on_their_forms(cells_y, symmetric):
    """a + b (y − W/2)² is recovered on the centre line, a + c y at the wall, on a graded grid."""
    grid = SectionGrid(DepthGrid(10.0, 4, "uniform"), 12.0, cells_y, symmetric=symmetric, grading=0.5)
    y = grid.y_centres
    assert centre_value(grid, 1.5 - 0.25 * (y - 6.0) ** 2) == pytest.approx(1.5, rel=1e-13)
    assert wall_value(grid, 0.7 + 0.3 * y) == pytest.approx(0.7, rel=1e-13)


@pytest.fixture(scope="module")
def frictionless():
    """μw → 0 (1e-300: the scene wants μw > 0) and a rigid bottom: the section from rest is y-uniform and is the column without walls."""
    scene = Scene().with_overrides(width=10, angle=24.0, bottom=12.0, mu_w=1e-300, t_end=6.0, **SMALL)
    column = simulate(scene)
    section = simulate(scene.with_overrides(model="section", cells_y=8))
    return column, section


def test_frictionless_section_runs_as_the_column(frictionless):
    column, section = frictionless
    assert section.status == column.status
    np.testing.assert_array_equal(section.times, column.times)
    assert section.u.shape == (column.times.size, 4, 24)
    scale = np.abs(column.u).max()
    assert scale > 0.1  # it flows
    assert np.abs(section.u - column.u[:, None, :]).max() <= 1e-10 * scale
    # like with like: the section's yield surface is the column's h (both |τ| = μs P); its flowing depth is the
    # column's profile through the same velocity criterion (0 where nothing yields)
    depth = column.pde.grid.depth
    col_h = flowing_depths(column.z, column.u, column.diagnostics["v_surf"], depth)
    col_h = np.where(column.diagnostics["h"] > 0, col_h, 0.0)
    assert col_h.max() > 0.5 * depth  # it measures a flowing layer
    pairs = {key: (key, column.diagnostics[key]) for key in ("v_surf", "q", "kinetic_energy", "dissipation")}
    pairs |= {"gravity_power": ("gravity_power", column.diagnostics["gravity_power"])}
    pairs |= {"h": ("h_yield", column.diagnostics["h"]), "flowing h": ("h", col_h)}
    for name, (key, ref) in pairs.items():
        assert np.abs(section.diagnostics[key] - ref).max() <= 1e-9 * max(np.abs(ref).max(), 1e-30), name
    d = section.diagnostics
    assert np.abs(d["wall_dissipation"]).max() <= 1e-250
    np.testing.assert_allclose(d["v_wall"], d["v_surf"], rtol=1e-10)  # uniform across


def test_section_energy_budget_and_summary_keys():
    """Coulomb walls from rest to steady: gravity power = bulk + wall dissipation there; the summary's keys."""
    scene = Scene().with_overrides(
        model="section", width=19, angle=24.0, bottom=10.0, cells_y=8, t_end=400.0, steady_tol=1e-6, **SMALL
    )
    result = simulate(scene)
    assert result.status == "steady"
    d = result.diagnostics
    assert set(FIELDS) <= set(d)
    gravity, dissipation = d["gravity_power"][-1], d["dissipation"][-1]
    assert abs(gravity - dissipation) <= 1e-5 * gravity
    assert 0 < d["wall_share"][-1] < 1
    assert 0 < d["v_wall"][-1] < d["v_surf"][-1]  # the walls slow the flow
    summary = result.summary()
    for key in ("status", "theta_deg", "t_steady", "q", "v_surf", "h", "v_wall", "h_wall", "closed_form"):
        assert key in summary, key
    assert summary["t_steady"] is not None and summary["theta_source"] == "drive.angle"
    cf = result.pde.steady
    assert summary["closed_form"]["q"] == cf.q
    assert summary["errors"]["q"] == pytest.approx(summary["q"] / cf.q - 1.0)
    # h is the flowing depth, compared with the closed form's by the same velocity criterion
    h_cf = closed_form_flowing_depth(cf.tan_theta, 19.0, scene.material, cf.bottom)
    assert summary["closed_form"]["h_velocity"] == h_cf and summary["closed_form"]["wall"] == "coulomb"
    assert summary["errors"]["h"] == pytest.approx(summary["h"] / h_cf - 1.0)
    assert 0 < summary["h_wall"] < summary["h"] <= 10.0 and 0 < summary["h_yield_wall"] < summary["h_yield"]
    assert len(summary["across"]["v_surf"]) == 4


def test_section_arrests_below_theta_s():
    """A spin-down below θs from the column's steady profile at 24°: status arrested, its time set."""
    scene = Scene().with_overrides(
        model="section", width=19, angle=19.0, initial_angle=24.0, bottom=10.0, cells_y=8, t_end=200.0, **SMALL
    )
    result = simulate(scene)
    assert result.status == "arrested"
    assert result.t_arrest is not None and 0 < result.t_arrest < 200.0
    assert result.t_steady is None


def test_section_accelerates_above_theta_2():
    """θ = 34° > θ2 on a pile: status accelerating, the surface acceleration above half cos θ (tan θ − μ2)."""
    scene = Scene().with_overrides(
        model="section", width=19, angle=34.0, cells=24, cells_y=8, eps=1e-3, t_end=60.0, grid_depth=40.0
    )
    result = simulate(scene)
    assert result.status == "accelerating"
    theta = np.radians(34.0)
    floor = np.cos(theta) * (np.tan(theta) - scene.material.mu_2)
    assert result.surface_acceleration >= 0.5 * floor
    assert result.t_accel is not None and result.t_steady is None


def test_noslip_section_at_its_flux_carries_it():
    """No-slip walls, flux=5: the run at the section's θ(Q) relaxes to q = 5; the walls do no work, the bulk all."""
    scene = Scene().with_overrides(
        model="section", wall="noslip", width=19, flux=5.0, cells=24, cells_y=8, eps=1e-3, depth_factor=2.5,
        t_end=3000.0, steady_tol=1e-6,
    )  # fmt: skip
    result = simulate(scene)
    assert result.status == "steady"
    d = result.diagnostics
    assert abs(d["q"][-1] / 5.0 - 1.0) <= 1e-4  # the transient's distance to the steady q: ≈ steady_tol·(flow time)
    assert result.summary()["theta_source"] == THETA_SOURCE["flux"]
    assert result.pde.tan_theta > result.pde.column.tan_theta  # rough walls hold more back than the smooth column's
    np.testing.assert_array_equal(d["v_wall"], 0.0)
    np.testing.assert_array_equal(d["wall_dissipation"], 0.0)
    assert abs(d["gravity_power"][-1] - d["bulk_dissipation"][-1]) <= 1e-5 * d["gravity_power"][-1]
    summary = result.summary()  # the smooth-wall column beside it, labelled, and no "2-D correction" against it
    assert summary["closed_form"]["wall"] == "coulomb" and summary["closed_form"]["v_surf"] > 0
    assert summary["errors"] == {"v_surf": None, "q": None, "h": None}
    assert NOSLIP_NOTE in summary["notes"]


def test_depths_stay_in_the_layer_where_flow_sets_in_across_the_channel():
    """A state flowing in the wall half only: the centre extrapolation of h(y) from a step stays in [0, D]."""
    scene = Scene().with_overrides(model="section", width=19, angle=24.0, bottom=10.0, cells_y=8, **SMALL)
    eq = HeapSectionPDE(scene)
    ny, nz = eq.grid.shape
    steady = np.tile(eq.column.closed_form(), (ny, 1))
    u = steady * (np.arange(ny) < ny - 1)[:, None]  # the column at the centre plane at rest
    d = diagnose(eq, u.ravel())
    for key in ("h", "h_wall", "h_yield", "h_yield_wall"):
        assert 0.0 <= d[key] <= eq.grid.depth.depth, (key, d[key])
    raw = centre_value(eq.grid, eq.flowing_depths(u.ravel()))
    assert raw < 0.0  # what the extrapolation alone gives here


# ------------------------------------------------------------------ hard cases (issue #14)
# W* = 5 and W* = 2000, θ just above θs and just below θ2, no-slip walls, a rigid bottom shallower
# than the layer: each reaches the column's status or says why, never a NaN. Each steady case is
# checked against what 'correct' means: the steady energy budget closes (gravity power = bulk +
# wall dissipation), a flux run carries its flux, the flowing layer fits its grid, and a plane
# flows over its whole layer.
HARD = {"model": "section", "cells": 24, "cells_y": 8}
"""The hard cases' grid (the default γ̇ε = 1e-7)."""


def _steady(result, flux=None):
    """Finite, steady, the budget closed at the last state, the layer above the grid's bottom (or a plane)."""
    assert np.all(np.isfinite(result.u))
    assert all(np.all(np.isfinite(v)) for v in result.diagnostics.values())
    assert result.status == "steady", result.summary()["notes"]
    d = result.diagnostics
    gravity = d["gravity_power"][-1]
    assert abs(gravity - d["dissipation"][-1]) <= 1e-4 * gravity
    summary = result.summary()
    for key in ("v_surf", "q", "h", "v_wall", "h_wall", "h_yield", "h_yield_wall", "theta_deg"):
        assert math.isfinite(summary[key]), key
    if flux is not None:
        assert abs(summary["q"] / flux - 1.0) <= 1e-4
    depth = result.pde.grid.depth.depth
    if result.scene.bottom.depth is None:
        assert summary["h"] < depth
    return summary


def test_narrow_channel_five_grains_wide():
    summary = _steady(simulate(Scene().with_overrides(width=5, flux=1.0, **HARD)), flux=1.0)
    assert summary["theta_source"] == THETA_SOURCE["flux"]


def test_wide_channel_two_thousand_grains_deepens_its_grid():
    """X = Q*/W*^(5/2) ≈ 2e-7: the centre line flows far deeper than the column's grid (1.25 h_col) reaches."""
    scene = Scene().with_overrides(width=2000, flux=31.5, cells=24, cells_y=28, model="section")
    result = simulate(scene)
    summary = _steady(result, flux=31.5)
    assert summary["h"] > 1.25 * summary["closed_form"]["h"]  # deeper than the column's grid was
    assert any("deepened" in note for note in summary["notes"])


def test_just_above_theta_s_needs_a_fine_grid_and_says_how_fine():
    with pytest.raises(InputError, match=r"numerics\.cells_y = 24 is invalid: .*wall layer.*give cells_y ≥ 92"):
        Scene().with_overrides(model="section", width=19, angle=21.0)


def test_just_above_theta_s():
    """θ = 21° (θs = 20.9°), W* = 19: a layer 0.2 d deep in the column, several times deeper in the section."""
    result = simulate(Scene().with_overrides(width=19, angle=21.0, model="section", cells=24, cells_y=92))
    summary = _steady(result)
    assert summary["h"] > summary["closed_form"]["h_velocity"]


def test_just_below_theta_2_reaches_the_columns_status():
    """θ = 32.7° (θ2 = 32.76°): the slowest approach to steady; section and column both steady by t* = 1e5."""
    scene = Scene().with_overrides(width=19, angle=32.7, cells=24, t_end=1e5)
    column = simulate(scene)
    section = simulate(scene.with_overrides(model="section", cells_y=8))
    assert column.status == "steady"
    _steady(section)


def test_noslip_narrow_channel():
    result = simulate(Scene().with_overrides(width=5, angle=24.0, wall="noslip", **HARD))
    summary = _steady(result)
    assert np.all(result.diagnostics["wall_dissipation"] == 0.0) and summary["v_wall"] == 0.0
    assert NOSLIP_NOTE in summary["notes"] and summary["errors"]["h"] is None


def test_noslip_above_theta_2_accelerates():
    scene = Scene().with_overrides(width=19, angle=34.0, wall="noslip", t_end=60.0, grid_depth=40.0, eps=1e-3, **HARD)
    result = simulate(scene)
    assert np.all(np.isfinite(result.u))
    assert result.status == "accelerating" and result.t_accel is not None
    assert any("W(tan θ − μ2)/μw" in n and "smooth Coulomb walls" in n for n in result.summary()["notes"])


@pytest.mark.parametrize("wall", ["coulomb", "noslip"])
def test_rigid_bottom_shallower_than_the_layer_flows_over_all_of_it(wall):
    """z_b = 10 below a pile layer 26 deep: a plane flow; h is the whole layer, as the closed form's."""
    scene = Scene().with_overrides(width=57, angle=25.0, bottom=10.0, wall=wall, **HARD)
    assert scene.steady().regime == "plane"
    summary = _steady(simulate(scene))
    assert summary["h"] == 10.0 and summary["closed_form"]["h_velocity"] == 10.0
    if wall == "coulomb":
        assert summary["errors"]["h"] == 0.0


def test_rigid_bottom_shallower_than_the_layer_at_a_flux():
    _steady(simulate(Scene().with_overrides(width=57, flux=31.5, bottom=10.0, **HARD)), flux=31.5)
