"""From rest to the paper's steady states: floors of the transient solver (issue: transient solver)."""

import math

import numpy as np
import pytest

from heaptransient import simulate
from heaptransient.config.scene import Scene
from heaptransient.theory.steady import flowing_depth


@pytest.mark.parametrize("width", [19, 57, 283, 570])
@pytest.mark.parametrize("flux", [1.0, 31.5, 89.0])
def test_pile_relaxes_from_rest_to_the_closed_form(width, flux):
    result = simulate(Scene().with_overrides(width=width, flux=flux))
    assert result.status == "steady"
    errors = result.errors()
    for key in ("v_surf", "q", "h"):
        assert abs(errors[key]) < 1e-3, (key, errors)
    assert errors["profile"] < 1e-3


@pytest.mark.parametrize("bottom", [10.0, 15.0, 20.0])
def test_plane_flow_is_the_upper_part_of_the_pile_profile(bottom):
    result = simulate(Scene().with_overrides(width=57, angle=25, bottom=bottom))
    assert result.closed_form.regime == "plane"
    assert result.status == "steady"
    errors = result.errors()
    assert abs(errors["v_surf"]) < 1e-3 and abs(errors["q"]) < 1e-3
    assert errors["profile"] < 1e-3


def test_bottom_below_the_yield_depth_changes_nothing():
    h = flowing_depth(math.tan(math.radians(25)), 57, Scene().material.mu_s, Scene().material.mu_w)
    pile = simulate(Scene().with_overrides(width=57, angle=25))
    deep = simulate(Scene().with_overrides(width=57, angle=25, bottom=1.3 * h))
    assert deep.closed_form.regime == "pile"
    assert deep.final["v_surf"] == pytest.approx(pile.final["v_surf"], rel=1e-3)
    assert abs(deep.errors()["h"]) < 1e-3


def test_wall_free_plane_reaches_bagnold():
    result = simulate(Scene().with_overrides(width=None, bottom=20, angle=24))
    assert result.status == "steady"
    assert result.errors()["profile"] < 1e-3


def _profile_error(cells, **scene):
    result = simulate(Scene().with_overrides(cells=cells, eps=1e-10, steady_tol=1e-10, **scene))
    assert result.status == "steady"
    return result.errors()["profile"]


@pytest.mark.parametrize("scene", [dict(width=57, flux=31.5), dict(width=57, angle=25, bottom=15)])
def test_steady_profile_converges_at_second_order_in_the_maximum_norm(scene):
    cells = np.array([50, 100, 200, 400])
    errors = np.array([_profile_error(int(n), **scene) for n in cells])
    order = -np.polyfit(np.log(cells), np.log(errors), 1)[0]
    assert order >= 1.8
    assert np.all(np.diff(errors) < 0)
    assert errors[-1] < 3e-5  # absolute bound at the finest grid (relative to V_surf)


def test_default_steps_far_beyond_the_explicit_limit_with_few_newton_iterations():
    summary = simulate(Scene()).summary()["solver"]
    assert summary["dt_over_explicit_limit"] > 1e3
    assert summary["mean_newton_per_step"] < 12  # two implicit stages per step


def test_regularisation_error_shrinks_with_eps():
    errs = [
        abs(simulate(Scene().with_overrides(width=570, flux=1, eps=eps)).errors()["q"]) for eps in (1e-5, 1e-6, 1e-7)
    ]
    assert errs[0] > errs[1] > errs[2]
    # creep of the static zone: the error is proportional to eps
    assert errs[0] / errs[1] == pytest.approx(10, rel=0.3)


def test_arrest_below_theta_s_is_reported_with_its_time():
    scene = Scene().with_overrides(angle=20, initial_angle=25, grid_depth=40, t_end=2000)
    result = simulate(scene)
    assert result.closed_form.regime == "arrested"
    assert result.status == "arrested"
    assert 0 < result.t_arrest < 2000
    assert result.t_steady is None and result.t_accel is None  # only the times of its status
    assert np.max(np.abs(result.u[-1])) < 1e-4 * np.max(np.abs(result.u[0]))
    # kinetic energy decays monotonically once gravity cannot balance friction
    ke = result.diagnostics["kinetic_energy"]
    assert np.all(np.diff(ke) <= 1e-12 * ke[0])


def test_acceleration_above_theta_2_is_flagged_and_stays_finite():
    m = Scene().material
    angle = m.theta_2_deg + 2.0
    result = simulate(Scene().with_overrides(width=57, angle=angle, t_end=300))
    assert result.status == "accelerating"
    assert np.all(np.isfinite(result.u))
    expected_depth = 57 * (math.tan(math.radians(angle)) - m.mu_2) / m.mu_w
    assert result.accel_depth == pytest.approx(expected_depth, rel=1e-12)
    assert result.surface_acceleration > 0
    assert result.t_accel is not None and result.t_accel < 300
    # the velocity keeps growing to the end
    assert result.diagnostics["v_surf"][-1] > result.diagnostics["v_surf"][len(result.times) // 2]


def test_unfinished_when_t_end_is_too_short():
    result = simulate(Scene().with_overrides(t_end=20))
    assert result.status == "unfinished"
    assert result.t_steady is None


def test_result_carries_the_storage_and_time_series():
    result = simulate(Scene().with_overrides(width=19, flux=1))
    assert len(result.storage) == len(result.times) == result.u.shape[0]
    assert np.all(np.diff(result.times) > 0)
    np.testing.assert_array_equal(result.storage[-1].data, result.u[-1])
    assert result.times[0] == 0.0 and np.all(result.u[0] == 0)
    s = result.summary()
    for key in ("status", "t_steady", "v_surf", "q", "h", "theta_deg", "errors"):
        assert key in s
    assert s["t_steady"] <= s["t_end"]
