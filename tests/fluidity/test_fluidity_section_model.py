"""The section's fluidity state as the solvers see it: the column's limit, t0, the solver, the diagnostics, the scene."""

import math

import numpy as np
import pytest

from heaptransient.column.grid import DepthGrid
from heaptransient.config.scene import Scene, SceneError
from heaptransient.fluidity.model import FluidityColumnPDE, FluiditySolver, column_effects
from heaptransient.fluidity.operator import FluidityOperator
from heaptransient.fluidity.section_heap import HeapSectionFluidityPDE
from heaptransient.fluidity.section_model import SectionFluidityPDE
from heaptransient.section.across import centre_value
from tests.fluidity.columns import MATERIAL
from tests.fluidity.sections import heap, operator


@pytest.mark.parametrize("case", ["coulomb", "coulomb half"])
def test_y_uniform_run_steps_as_the_fluidity_column(case):
    """μw = 0 and a y-uniform start: the same TR-BDF2 steps as the column (heap-fluidity) and the same state to 1e-12."""
    tan, n, ny = 0.4663, 30, 4
    depth = DepthGrid(30.0, n, "uniform", rigid_bottom=True)
    op = operator(case, ny=ny, nz=n, depth=30.0, tan_theta=tan, mu_w=0.0, floor=1e-12, wall_eps=1e-7, mapping="uniform")
    law = op.law
    col_op = FluidityOperator(
        depth, MATERIAL.phi, tan, law, 1e-12, column_effects(depth, MATERIAL.phi, tan, 0.0, None, 1e-7)
    )
    assert np.array_equal(op.grid.depth.centres, depth.centres)  # the same z-grid, built alike
    g0 = np.full(n, 1e-3)
    col = FluidityColumnPDE(col_op, 1.0, np.zeros(n), g0, velocity_scale=2.0, fluidity_scale=0.3)
    sec = SectionFluidityPDE(op, 1.0, np.zeros((ny, n)), np.tile(g0, (ny, 1)), velocity_scale=2.0, fluidity_scale=0.3)
    runs = []
    for eq in (col, sec):
        state, info = eq.solve(
            eq.make_state(), t_range=200.0, dt=1e-3, solver="heap-fluidity", ret_info=True, tracker=None
        )
        runs.append((eq.split(eq.pack(state.data)), info["solver"]))
    (u_c, g_c), info_c = runs[0]
    (u_s, g_s), info_s = runs[1]
    assert info_s["steps"] == info_c["steps"] > 50
    assert info_s["newton_iterations"] == info_c["newton_iterations"]
    assert np.abs(u_s.reshape(ny, n) - u_c).max() <= 1e-12 * np.abs(u_c).max()
    assert np.abs(g_s.reshape(ny, n) - g_c).max() <= 1e-12 * np.abs(g_c).max()
    assert u_c.max() > 1.0  # it flowed


def test_steady_state_does_not_depend_on_t0():
    """t0 weighs only the fluidity rows of the pseudo-time steps: the steady section is the same to 1e-8."""
    states = [heap(t0=t0).steady_state(tol=1e-13)[0] for t0 in (1e-2, 1.0, 100.0)]
    ref = np.max(np.abs(states[1]))
    for y in states[::2]:
        assert np.max(np.abs(y - states[1])) <= 1e-8 * ref


def test_solver_refuses_a_local_section_and_steps_a_fluidity_section():
    from heaptransient.section.heap import HeapSectionPDE

    with pytest.raises(TypeError, match="SectionFluidityPDE"):
        FluiditySolver(HeapSectionPDE(Scene().with_overrides(model="section", cells=20, eps=1e-3)))
    assert FluiditySolver(heap()).newton_matrix.kind == "lu"  # SuperLU on the 5-point blocks


def test_diagnostics_on_forms_they_hold_exactly():
    """Centre-line and wall values of a + b s² and of a linear V_surf(y); the creep length of u = e^{−z/L}: L."""
    eq = heap(case="coulomb", ny=8, nz=60, width=20.0, depth=30.0)
    grid = eq.grid
    y, z = grid.y_centres[:, None], grid.depth.centres[None, :]
    length = 2.5
    u = (1.5 - 0.002 * (y - 10.0) ** 2) * np.exp(-z / length)  # even about the centre line, V_surf = 1.5 − …
    state = np.concatenate([u.ravel(), np.full(grid.cells, 0.1)])
    v = eq.surface_velocity(state)
    assert eq.centre_surface_velocity(state) == pytest.approx(float(centre_value(grid, v)), rel=1e-15)
    assert eq.centre_profile(state)[0] == pytest.approx(1.5 * math.exp(-z[0, 0] / length), rel=1e-13)
    assert eq.creep_length(state) == pytest.approx(length, rel=1e-9)
    assert eq.flux(state) == pytest.approx(grid.flux(u), rel=0)
    linear = np.concatenate(
        [np.outer(0.7 + 0.3 * grid.y_centres, np.ones(grid.cells_z)).ravel(), np.full(grid.cells, 0.1)]
    )
    assert eq.wall_surface_velocity(linear) == pytest.approx(0.7, rel=1e-13)


def _scene(**kw):
    return Scene().with_overrides(model="section", rheology="nonlocal", width=19, cells=30, cells_y=8, **kw)


def test_the_scene_holds_a_nonlocal_section_and_its_wall_condition():
    """The PDE is built from the scene with its fluidity wall condition (its runs: tests/run/test_section_fluidity_simulation.py)."""
    scene = _scene(angle=24.0, fluidity_wall="dirichlet")
    assert scene.rheology.wall == "dirichlet"
    eq = HeapSectionFluidityPDE(scene)
    assert eq.operator.wall_g == "dirichlet" and eq.grid.shape == (4, 30) and eq.theta_deg == pytest.approx(24.0)
    with pytest.raises(SceneError, match="rheology.wall = 'robin'"):
        _scene(fluidity_wall="robin")


def test_flux_scene_finds_the_sections_own_angle():
    """flux=…: the secant on the non-local section's steady solves carries Q* (to the secant's tolerance)."""
    eq = HeapSectionFluidityPDE(_scene(flux=3.0))
    assert "non-local section's θ(Q)" in eq.theta_source and eq.steady_solves >= 2
    y, _ = eq.steady_state()
    assert eq.flux(y) == pytest.approx(3.0, rel=1e-4)
    assert eq.depth_note(y) is None


def test_steady_from_rest_at_w57_converges_where_a_large_first_step_stalled():
    """W* = 57 at the local θ(Q* = 31.5), the default 200 × 12 grid: with a first pseudo-time step of 0.1 D/V
    (2.2 t0) the fluidity went negative in the flowing layer and the continuation stalled for 300 steps (for this
    velocity scale; a round-off away it converged); the first step is now 0.1 min(D/V, t0)."""
    scene = Scene().with_overrides(model="section", rheology="nonlocal", width=57, flux=31.5)
    eq = HeapSectionFluidityPDE(scene, tan_theta=scene.steady().tan_theta)
    y, info = eq.steady_state()
    assert eq.residual(y) < 1e-6 and info["steps"] < 40
    assert np.all(eq.split(y)[1] > 0)
