"""Exact yield: static zones exactly at rest, no regularisation floor, finite-time arrest."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from heaptransient import simulate
from heaptransient.column.model import HeapFlowPDE
from heaptransient.config.scene import Scene
from heaptransient.run.diagnostics import front_depth


def exact(**overrides):
    return Scene().with_overrides(regularisation="exact", **overrides)


def test_static_zone_is_exactly_at_rest_and_the_layer_above_flows():
    result = simulate(exact(cells=100))
    assert result.status == "steady"
    u, z = result.u[-1], result.z
    h = result.closed_form.yield_depth
    assert np.all(u[z > h] == 0.0)  # exactly, not small
    assert np.all(u[z < 0.97 * h] > 0)
    assert abs(result.errors()["h"]) < 1e-5


def test_steady_profile_and_yield_front_converge_with_discretisation_error_only():
    cells = np.array([50, 100, 200])
    results = [simulate(exact(cells=int(n), steady_tol=1e-9)) for n in cells]
    errors = np.array([r.errors()["profile"] for r in results])
    order = -np.polyfit(np.log(cells), np.log(errors), 1)[0]
    assert order >= 1.8
    assert errors[-1] < 6e-5
    # the yield depth of the stress (|τ|/P = μs) is exact to the steady tolerance;
    # the kinematic front (first exactly static cell) converges at first order
    h = results[0].closed_form.yield_depth
    assert all(abs(r.final["h"] / h - 1) < 1e-7 for r in results)
    fronts = np.array([abs(front_depth(r.pde, r.u[-1]) / h - 1) for r in results])
    assert -np.polyfit(np.log(cells), np.log(fronts), 1)[0] >= 0.9
    assert fronts[-1] < 2e-3


def test_no_dependence_on_how_deep_the_grid_reaches():
    """Same cell size in the flowing layer, grids reaching 1.25 h and 3 h: the same answer."""
    shallow = simulate(exact(grid="uniform", depth_factor=1.25, cells=50, steady_tol=1e-10))
    deep = simulate(exact(grid="uniform", depth_factor=3.0, cells=120, steady_tol=1e-10))
    for key in ("v_surf", "q"):
        assert deep.final[key] == pytest.approx(shallow.final[key], rel=1e-6)


def test_regularised_modes_approach_the_exact_one_as_eps_vanishes():
    ref = simulate(exact(cells=100)).final["q"]
    gaps = [
        abs(simulate(Scene().with_overrides(cells=100, eps=eps)).final["q"] / ref - 1) for eps in (1e-4, 1e-5, 1e-6)
    ]
    assert gaps[0] > gaps[1] > gaps[2]
    assert gaps[-1] < 1e-4


@pytest.mark.parametrize("bottom", [10.0, 20.0])
def test_plane_flows_match_the_closed_form(bottom):
    result = simulate(exact(cells=100, angle=25, bottom=bottom))
    assert result.status == "steady"
    assert result.errors()["profile"] < 3e-4


def test_arrest_below_theta_s_in_finite_time():
    result = simulate(exact(cells=60, angle=20, initial_angle=25, grid_depth=40, t_end=500))
    assert result.status == "arrested"
    assert 0 < result.t_arrest < 500
    assert np.all(result.u[-1] == 0.0)
    ke = result.diagnostics["kinetic_energy"]
    assert np.all(np.diff(ke) <= 0)


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cells=st.integers(8, 40), log_dt=st.floats(-3, 3), seed=st.integers(0, 2**16))
def test_unconditionally_stable_energy_never_rises_without_drive(cells, log_dt, seed):
    eq = HeapFlowPDE(exact(cells=cells), drive=False)
    rng = np.random.default_rng(seed)
    u = rng.uniform(-1, 5, cells)
    dt = 10.0**log_dt
    state = eq.make_state(u)
    energies = [0.5 * np.dot(eq.mass, u * u)]
    for k in range(3):
        state = eq.solve(
            state, t_range=(k * dt, (k + 1) * dt), dt=dt, solver="heap-exact", tracker=None, adaptive=False
        )
        assert np.all(np.isfinite(state.data))
        energies.append(0.5 * np.dot(eq.mass, state.data**2))
    assert np.all(np.diff(energies) <= 1e-13 * energies[0])


@pytest.mark.slow
@pytest.mark.parametrize("width", [19, 57, 142, 283, 570])
def test_paper_widths_reach_the_closed_form(width):
    result = simulate(exact(width=width, flux=31.5))
    assert result.status == "steady"
    for key in ("v_surf", "q", "h"):
        assert abs(result.errors()[key]) < 1e-3


@pytest.mark.parametrize("solver", ["heap-exact", "heap-implicit"])
def test_a_fixed_step_stays_fixed(solver):
    """adaptive=False: dt = 0.1 on t ∈ [0, 1] is ten steps (the exact solver used to grow it: 3 steps)."""
    import heaptransient.solvers.exact  # noqa: F401  (registers both solvers with py-pde)

    scene = exact(cells=40) if solver == "heap-exact" else Scene().with_overrides(cells=40)
    eq = HeapFlowPDE(scene)
    extra = {"method": "euler"} if solver == "heap-implicit" else {}
    _, info = eq.solve(
        eq.make_state(),
        t_range=(0.0, 1.0),
        dt=0.1,
        solver=solver,
        tracker=None,
        adaptive=False,
        ret_info=True,
        **extra,
    )
    assert info["solver"]["steps"] == 10
    assert info["solver"]["dt_max_accepted"] == pytest.approx(0.1, rel=1e-12)
