"""Hard cases: each stays finite and ends with a truthful status, checked against what 'correct' means.

See docs/robustness.md for the matrix. Heavy cases are marked slow (`pytest -m slow`).
"""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from heaptransient import simulate
from heaptransient.column.model import HeapFlowPDE, ShallowGridError
from heaptransient.config.scene import Scene

M = Scene().material


def _ok(result, tol=1e-3):
    assert np.all(np.isfinite(result.u))
    assert result.status == "steady"
    errors = result.errors()
    for key in ("v_surf", "q", "h"):
        assert abs(errors[key]) < tol, (key, errors)


def test_narrow_channel_two_grains_wide():
    _ok(simulate(Scene().with_overrides(width=2, flux=0.05)))


def test_bottom_half_a_grain_below_the_surface_is_a_plane_flow():
    result = simulate(Scene().with_overrides(angle=25, bottom=0.5))
    assert result.closed_form.regime == "plane"
    _ok(result)


def test_bottom_far_below_the_flowing_layer_is_a_pile():
    result = simulate(Scene().with_overrides(angle=25, bottom=1000))
    assert result.closed_form.regime == "pile"
    assert result.pde.grid.depth < 100  # the static bed below h is not meshed
    _ok(result)


def test_regularisation_a_thousand_times_stiffer():
    _ok(simulate(Scene().with_overrides(eps=1e-10)))


def test_eight_cells_stay_finite_and_within_the_second_order_bound():
    coarse = simulate(Scene().with_overrides(cells=8))
    fine = simulate(Scene())
    assert coarse.status == "steady"
    bound = 1.5 * fine.errors()["profile"] * (200 / 8) ** 2
    assert coarse.errors()["profile"] < bound


@pytest.mark.slow
def test_ten_thousand_cells():
    _ok(simulate(Scene().with_overrides(cells=10000)), tol=2e-5)


def test_impulsive_start_ten_times_faster_than_steady():
    result = simulate(Scene().with_overrides(initial=10.0))
    _ok(result)
    ke = result.diagnostics["kinetic_energy"]
    assert ke[0] > 50 * ke[-1]  # friction takes the excess out


def test_steps_far_above_the_explicit_limit_are_stable():
    eq = HeapFlowPDE(Scene())
    u = eq.closed_form()
    limit = eq.explicit_dt_limit(u)
    state = eq.make_state(u)
    out = eq.solve(
        state,
        t_range=(0, 1e4 * limit * 50),
        dt=1e4 * limit,
        solver="heap-implicit",
        tracker=None,
        method="euler",
        adaptive=False,
    )
    assert np.all(np.isfinite(out.data))
    assert np.max(np.abs(out.data - u)) < 1e-3 * u.max()  # the steady state stays put


def test_just_above_theta_s_the_regularised_run_says_the_flow_is_below_its_creep():
    result = simulate(Scene().with_overrides(angle=M.theta_s_deg + 1e-4))
    assert result.closed_form.regime == "pile" and result.closed_form.h < 1e-2
    assert np.all(np.isfinite(result.u))
    assert result.status == "arrested"
    assert any("regularisation='exact'" in note for note in result.notes)


def test_just_above_theta_s_the_exact_mode_resolves_the_sub_grain_flow_at_second_order():
    """h ≈ 6e-4 d, V_surf ≈ 7e-12: far below any regularised creep, within reach of the exact yield.

    Truth: the closed form, to the second-order grid error of the exact mode (no
    regularisation floor), so halving the cells must quarter the error.
    """
    errors = []
    for cells in (100, 200):
        result = simulate(Scene().with_overrides(angle=M.theta_s_deg + 1e-4, regularisation="exact", cells=cells))
        assert result.closed_form.h < 1e-3 and result.closed_form.v_surf < 1e-11
        assert result.status == "steady" and np.all(np.isfinite(result.u))
        err = result.errors()
        assert abs(err["v_surf"]) < 1e-3 and abs(err["q"]) < 1e-3 and abs(err["h"]) < 1e-6
        errors.append(abs(err["v_surf"]))
    assert math.log2(errors[0] / errors[1]) == pytest.approx(2.0, abs=0.2)


@pytest.mark.slow
def test_just_below_theta_2_the_deep_layer_reaches_steady_state():
    result = simulate(Scene().with_overrides(angle=M.theta_2_deg - 1e-3, t_end=3e5))
    assert result.closed_form.yield_depth == pytest.approx(1.4 * 57, rel=0.05)
    _ok(result)


def test_five_thousand_grains_wide_near_theta_2_reaches_steady_state():
    """A flowing layer ~6800 grains deep: slow (t* ~ 2e7) but steady and on the closed form."""
    result = simulate(Scene().with_overrides(width=5000, angle=M.theta_2_deg - 0.5, t_end=1e8))
    assert result.closed_form.yield_depth > 6000
    _ok(result)


def test_a_run_too_short_for_a_deep_layer_says_so():
    result = simulate(Scene().with_overrides(width=5000, angle=M.theta_2_deg - 0.5, t_end=1e6))
    assert result.status == "unfinished"
    assert any("increase run.t_end" in note for note in result.notes)


@pytest.mark.slow
def test_five_thousand_grains_wide_just_below_theta_2():
    _ok(simulate(Scene().with_overrides(width=5000, angle=M.theta_2_deg - 1e-3, t_end=1e9)))


@pytest.mark.parametrize("angle", [M.theta_2_deg + 2.0, 60.0])
def test_accelerating_runs_continue_to_t_end_finite_and_flagged(angle):
    result = simulate(Scene().with_overrides(angle=angle, t_end=200))
    assert result.status == "accelerating"
    assert result.times[-1] == pytest.approx(200)
    assert np.all(np.isfinite(result.u))


def test_grid_too_shallow_is_reported_with_the_depth_it_needs():
    with pytest.raises(ShallowGridError, match=r"numerics.depth = 10 is invalid: .*h = 26.2.*grid_depth=32"):
        HeapFlowPDE(Scene().with_overrides(grid_depth=10))


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(width=st.floats(5, 600), offset=st.floats(0.05, 0.95), cells=st.integers(40, 200))
@example(width=570.0, offset=0.05, cells=40)
def test_random_steady_scenes_are_finite_and_consistent_with_the_closed_form(width, offset, cells):
    """Within the steady range: status 'steady', and q within the error model of the numerics.

    The error model (docs/numerics.md): discretisation ≈ 1e-4 (200/N)² plus the creep of the
    regularised bed, creep/V_surf with creep = 10 (γ̇ε D + uε). Deep fast layers need a
    t_end that grows with V_surf (t* ≈ 200–3500 V_surf).
    """
    angle = M.theta_s_deg + 0.3 + offset * (M.theta_2_deg - M.theta_s_deg - 0.8)
    scene = Scene().with_overrides(width=width, angle=angle, cells=cells)
    v_surf = scene.steady().v_surf
    result = simulate(scene.with_overrides(t_end=max(2e4, 4000 * v_surf)))
    assert result.closed_form.regime == "pile"
    assert np.all(np.isfinite(result.u))
    assert result.status == "steady"
    creep = scene.numerics.creep_velocity(result.pde.grid.depth)
    assert abs(result.errors()["q"]) < creep / v_surf + 1e-4 * max(1.0, (200 / cells) ** 2)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.sampled_from(["arrest", "accelerate"]), width=st.floats(10, 300), excess=st.floats(0.5, 10))
def test_random_scenes_outside_the_steady_range_get_the_predicted_status(kind, width, excess):
    if kind == "arrest":
        scene = Scene().with_overrides(
            width=width, angle=M.theta_s_deg - excess / 5, initial_angle=M.theta_s_deg + 2, t_end=3000
        )
        expected = "arrested"
    else:
        scene = Scene().with_overrides(width=width, angle=M.theta_2_deg + excess, t_end=300)
        expected = "accelerating"
    result = simulate(scene)
    assert np.all(np.isfinite(result.u))
    assert result.closed_form.regime == ("arrested" if kind == "arrest" else "accelerating")
    assert result.status == expected


def test_a_feed_that_switches_on_and_off_drains_the_heap_and_conserves_mass():
    """Q_in 0 → 10 → 0: the angle rises while fed, then falls monotonically towards θs as the heap drains."""
    scene = Scene().with_overrides(
        width=19, feed_times="0,50,2000,2050,20000", feed_values="0,10,10,0,0", length=1000, initial_angle=22
    )
    result = simulate(scene)
    d, t = result.diagnostics, result.times
    assert np.all(np.isfinite(result.u))
    assert result.mass_error < 1e-10
    theta = d["theta"]
    fed, drained = (t > 100) & (t < 2000), t > 2100
    assert theta[fed].max() > 22  # the feed raised the surface
    assert np.all(np.diff(theta[drained]) <= 1e-12)  # draining: the angle never rises again
    assert np.all(theta[drained] > M.theta_s_deg)  # and it cannot fall below θs while flowing
    assert d["q"][-1] < 0.5 * d["q"][drained][0]
