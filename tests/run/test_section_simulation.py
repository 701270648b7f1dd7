"""``simulate`` of a ``model=section`` scene: the one fixed-surface run on the cross-channel section."""

import numpy as np
import pytest

from heaptransient import Scene, simulate
from heaptransient.column.grid import DepthGrid
from heaptransient.run.section_diagnostics import FIELDS, centre_value, wall_value
from heaptransient.section import SectionGrid
from heaptransient.section.heap import THETA_SOURCE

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
    for key in ("v_surf", "q", "h", "kinetic_energy", "dissipation", "gravity_power"):
        ref = column.diagnostics[key]
        assert np.abs(section.diagnostics[key] - ref).max() <= 1e-9 * max(np.abs(ref).max(), 1e-30), key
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
