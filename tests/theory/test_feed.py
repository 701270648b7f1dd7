"""Feeds (issue #4), the parts that need no time stepping: schedules, scenes, closed forms, Jacobians.

Independent truths: quadrature of the schedule, the steady flux of the paper
(heaptransient.theory.steady), finite differences of the semi-discrete rate, a dense
linear solve.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad

from heaptransient import Scene, SceneError
from heaptransient.column.effects.stress import stress_pressure_derivative
from heaptransient.column.fed_setup import build_pde, output_grid, pile_from_plane
from heaptransient.config.scene import FEED_OVERRIDES, Feed
from heaptransient.theory import steady as st
from heaptransient.theory.fed_steady import (
    plane_depth,
    regime,
    regime_map,
    steady_for_feed,
    threshold_flux,
)
from heaptransient.theory.feed import FeedSchedule
from heaptransient.theory.rheology import stress

M = Scene().material
TAN25 = math.tan(math.radians(25.0))


# ------------------------------------------------------------------ schedules
SCHEDULES = {
    "constant": dict(flux=12.0),
    "step": dict(flux=12.0, flux_to=30.0, time=50.0),
    "ramp": dict(flux=12.0, flux_to=30.0, time=50.0, duration=120.0),
    "table": dict(times=(10.0, 40.0, 41.0, 200.0), values=(5.0, 20.0, 0.0, 7.0)),
}


@pytest.mark.parametrize("kind", SCHEDULES)
def test_fed_mass_is_the_exact_integral_of_the_schedule(kind):
    feed = Feed(**SCHEDULES[kind])
    assert feed.kind == kind
    sched = FeedSchedule.from_feed(feed)
    knots = list(sched.breakpoints)
    for t0, t1 in [(0.0, 7.3), (3.0, 45.0), (0.0, 500.0), (49.0, 51.0), (100.0, 171.0)]:
        points = [k for k in knots if t0 < k < t1]
        exact = quad(sched.value, t0, t1, points=points or None, epsabs=1e-13, epsrel=1e-13, limit=200)[0]
        assert sched.integral(t0, t1) == pytest.approx(exact, rel=1e-12, abs=1e-11)


def test_a_step_is_right_continuous_and_a_step_ending_on_it_sees_the_value_before():
    sched = FeedSchedule.from_feed(Feed(flux=12.0, flux_to=30.0, time=50.0))
    assert sched.value(50.0) == 30.0 and sched.value(np.nextafter(50.0, 0)) == 12.0
    assert sched.value(50.0, sched.piece_of_step(40.0, 50.0)) == 12.0
    assert sched.value(50.0, sched.piece_of_step(50.0, 60.0)) == 30.0
    assert sched.next_breakpoint(10.0) == 50.0 and sched.next_breakpoint(50.0) == math.inf
    assert sched.last_change == 50.0 and sched.final == 30.0


def test_a_table_starting_late_holds_its_first_value_and_the_ramp_is_linear():
    sched = FeedSchedule.from_feed(Feed(times=(10.0, 20.0), values=(4.0, 8.0)))
    assert sched.value(0.0) == sched.value(10.0) == 4.0 and sched.value(15.0) == 6.0 and sched.value(99.0) == 8.0
    ramp = FeedSchedule.from_feed(Feed(flux=10.0, flux_to=20.0, time=100.0, duration=50.0))
    assert ramp.value(125.0) == 15.0 and ramp.maximum() == 20.0 and ramp.maximum(0.0, 110.0) == pytest.approx(12.0)


# --------------------------------------------------------------------- scenes
INVALID_FEEDS = [
    (dict(flux=-1.0), "feed.flux", "must be ≥ 0"),
    (dict(kind="spiral"), "feed.kind", "choose one of"),
    (dict(kind="step"), "feed.flux_to", "a step feed needs the flux it goes to"),
    (dict(flux_to=-3.0), "feed.flux_to", "must be ≥ 0"),
    (dict(kind="constant", flux_to=3.0), "feed.flux_to", "only a step or a ramp"),
    (dict(time=-1.0, flux_to=3.0), "feed.time", "must be ≥ 0"),
    (dict(kind="ramp", flux_to=3.0), "feed.duration", "a ramp needs a duration > 0"),
    (dict(duration=5.0), "feed.duration", "only a ramp has a duration"),
    (dict(duration=-5.0, flux_to=3.0), "feed.duration", "must be ≥ 0"),
    (dict(times=(0.0, 5.0), values=(1.0,)), "feed.times", "of the same length"),
    (dict(times=(0.0, 5.0, 5.0), values=(1.0, 2.0, 3.0)), "feed.times", "must increase strictly"),
    (dict(times="0,a", values="1,2"), "feed.times", "comma-separated numbers"),
    (dict(times=(0.0, 1.0), values=(1.0, -2.0)), "feed.values", "must be ≥ 0"),
    (dict(values=(1.0, 2.0)), "feed.times", "only a table feed has times and values"),
    (dict(length=0.0), "feed.length", "must be > 0"),
    (dict(length=100.0, position=150.0), "feed.position", "must be ≤ 100"),
    (dict(position=0.0), "feed.position", "must be > 0"),
    (dict(incline=90.0), "feed.incline", "must be < 90"),
    (dict(incline=0.0), "feed.incline", "must be > 0"),
]


@pytest.mark.parametrize(
    "kwargs, path, rule", INVALID_FEEDS, ids=[f"{p}-{i}" for i, (_, p, _) in enumerate(INVALID_FEEDS)]
)
def test_invalid_feed_fields_name_the_field_and_the_rule(kwargs, path, rule):
    with pytest.raises(SceneError, match=rf"^{re_escape(path)} = .* is invalid: .*{re_escape(rule)}"):
        Feed(**kwargs)


def re_escape(text):
    import re

    return re.escape(text)


def test_every_feed_field_has_an_invalid_case():
    import dataclasses

    covered = {p.split(".")[1] for _, p, _ in INVALID_FEEDS}
    assert {f.name for f in dataclasses.fields(Feed)} <= covered


def test_flat_names_build_and_change_a_feed_from_command_line_strings():
    scene = Scene().with_overrides(feed="31.5", length="2000", initial_angle="24", incline="25")
    assert scene.feed == Feed(flux=31.5, length=2000.0, incline=25.0) and scene.run.initial_angle == 24.0
    step = scene.with_overrides(feed_to="40", feed_time="100")
    assert step.feed.kind == "step" and step.feed.flux_to == 40.0
    ramp = step.with_overrides(feed_duration="500")
    assert ramp.feed.kind == "ramp"
    table = Scene().with_overrides(feed_times="0,100,300", feed_values="1,5,2", position="400")
    assert table.feed.kind == "table" and table.feed.times == (0.0, 100.0, 300.0) and table.feed.flux == 1.0
    assert table.feed.column_position == 400.0 and Scene().with_overrides(feed=3).feed.column_position == 1000.0
    assert scene.with_overrides(feed="none").feed is None
    assert set(FEED_OVERRIDES) >= {"feed", "length", "incline", "position", "feed_kind"}


def test_scene_round_trips_through_its_dict_with_a_feed():
    scene = Scene().with_overrides(feed=10, feed_to=20, feed_time=5, feed_duration=50, incline=24, bottom=12)
    assert Scene.from_dict(scene.to_dict()) == scene


@pytest.mark.parametrize(
    "overrides, match",
    [
        (dict(length=100), "this changes a feed and the scene has none: set feed=Q"),
        (dict(feed=10, flux=3), "flux set the drive, which a fed scene does not use"),
        (dict(feed=10, angle=25), "angle set the drive"),
        (dict(feed="none", length=3), "feed=none removes the feed"),
        (dict(feed=10, width="none", bottom=20), "channel.width = None is invalid: a fed heap needs side walls"),
        (dict(feed=10, bottom=20), "bottom.depth = 20.0 is invalid: a fed heap rests on its own static bed"),
        (dict(feedd=10), "Did you mean 'feed'"),
    ],
)
def test_fed_scene_errors_say_what_to_do(overrides, match):
    with pytest.raises(SceneError, match=re_escape(match)):
        Scene().with_overrides(**overrides)


def test_scenes_without_a_feed_are_unchanged():
    assert Scene().feed is None
    assert Scene().steady() == st.steady_state(M, 57.0, q=31.5)


# --------------------------------------------------------------- closed forms
@pytest.mark.parametrize("q", [0.5, 5.0, 20.0, 30.0, 31.4])
def test_plane_depth_inverts_the_plane_flux(q):
    depth = plane_depth(q, TAN25, 57.0, M)
    assert st.flux(TAN25, 57.0, M, bottom=depth) == pytest.approx(q, rel=1e-13)
    assert depth < st.flowing_depth(TAN25, 57.0, M.mu_s, M.mu_w)


def test_the_plane_carries_at_most_the_pile_flux_and_its_depth_tends_to_h():
    q_b = threshold_flux(TAN25, 57.0, M)
    assert q_b == st.flux(TAN25, 57.0, M)
    h = st.flowing_depth(TAN25, 57.0, M.mu_s, M.mu_w)
    assert plane_depth(q_b * (1 - 1e-10), TAN25, 57.0, M) == pytest.approx(h, rel=1e-4)
    with pytest.raises(ValueError, match="not below the plane's largest flux"):
        plane_depth(q_b * 1.001, TAN25, 57.0, M)


def test_wall_free_plane_depth_is_bagnolds():
    depth = plane_depth(7.0, TAN25, None, M)
    i = float((TAN25 - M.mu_s) * M.i0 / (M.mu_2 - TAN25))
    rate = i * math.sqrt(M.phi * math.cos(math.radians(25.0)))
    assert 0.4 * rate * depth**2.5 == pytest.approx(7.0, rel=1e-13)


def test_regime_map_boundaries_are_the_closed_form_fluxes():
    width = 57.0
    angles = [15.0, 20.0, 22.0, 25.0, 30.0, 32.0, 34.0]
    q_max = st.max_flux(width, M)
    fluxes = [1.0, 30.0, 100.0, 0.999 * q_max, 1.001 * q_max]
    table = regime_map(width, M, angles, fluxes)
    for i, a in enumerate(angles):
        tan_b = math.tan(math.radians(a))
        for j, q in enumerate(fluxes):
            if tan_b > M.mu_2:
                expected = "accelerating"
            elif tan_b > M.mu_s and q < st.flux(tan_b, width, M):
                expected = "plane"
            else:
                expected = "pile" if q <= q_max else "accelerating"
            assert table[i, j] == expected, (a, q)
    assert regime(10.0, width, M) == "pile" and regime(1.01 * q_max, width, M) == "accelerating"
    assert regime(0.0, width, M, TAN25) == "arrested"


def test_steady_state_of_a_feed_is_the_plane_below_the_threshold_and_the_pile_above():
    plane = steady_for_feed(20.0, 57.0, M, TAN25)
    assert plane.regime == "plane" and plane.q == 20.0 and plane.theta_deg == pytest.approx(25.0)
    assert plane.bottom == pytest.approx(plane_depth(20.0, TAN25, 57.0, M))
    pile = steady_for_feed(40.0, 57.0, M, TAN25)
    assert pile.regime == "pile" and pile.tan_theta == pytest.approx(st.angle_from_flux(40.0, 57.0, M), rel=1e-14)
    assert pile.theta_deg > 25.0
    scene = Scene().with_overrides(feed=20, incline=25)
    assert scene.steady() == plane


# ---------------------------------------------------------- derivatives
@pytest.mark.parametrize("kind", ["sqrt", "capped", "papanastasiou"])
def test_pressure_derivative_of_the_stress_matches_finite_differences(kind):
    rng = np.random.default_rng(4)
    gamma = rng.uniform(-2.0, 2.0, 200)
    gamma[:5] = [0.0, 1e-4, -1e-4, 3e-2, -3e-2]
    pressure = rng.uniform(0.5, 30.0, 200)
    params = (M.mu_s, M.mu_2, M.i0, 1e-2, kind)
    h = 1e-6 * pressure
    fd = (stress(gamma, pressure + h, *params)[0] - stress(gamma, pressure - h, *params)[0]) / (2 * h)
    np.testing.assert_allclose(stress_pressure_derivative(gamma, pressure, *params), fd, rtol=1e-6, atol=1e-9)


def _scenes():
    heap = Scene().with_overrides(width=57, feed=31.5, length=1000, initial_angle=24.5, cells=24, eps=1e-2)
    plane = Scene().with_overrides(
        width=57, feed=20, length=1000, incline=25, bottom=15, initial="steady", cells=24, eps=1e-2
    )
    return heap, plane


def _states():
    """(pde, state) of a heap, a plane and a pile on the incline, each depositing and eroding."""
    heap, plane = _scenes()
    out = []
    for factor in (0.9, 2.0):  # q below the feed (deposition) and above it (erosion)
        for scene in (heap, plane):
            eq = build_pde(scene)
            y = eq.pack(eq.make_state().data)
            y[: eq.cells] *= factor
            out.append((eq, y))
        eq = build_pde(plane)
        y = eq.pack(eq.make_state().data)
        y[: eq.cells] *= factor
        pile = pile_from_plane(eq, y, output_grid(plane, eq.schedule, eq))
        y2 = pile.pack(pile.make_state().data)
        y2[pile.cells] = 0.05
        out.append((pile, y2))
    return out


@pytest.mark.parametrize("index", range(6), ids=["heap+", "plane+", "pile+", "heap-", "plane-", "pile-"])
def test_bordered_jacobian_is_the_derivative_of_the_rate(index):
    eq, y = _states()[index]
    rate, jac = eq.rate_and_jacobian(y, 0.0)
    assert (eq.surface_rate(y, 0.0) > 0) == (index < 3)
    dense = jac.dense()
    fd = np.empty_like(dense)
    for k in range(y.size):
        h = 1e-8 * max(1.0, abs(y[k]))
        yp, ym = y.copy(), y.copy()
        yp[k] += h
        ym[k] -= h
        fd[:, k] = (eq.rate(yp, 0.0) - eq.rate(ym, 0.0)) / (2 * h)
    scale = np.abs(dense) + 1e-3 * np.abs(dense).max()
    assert np.max(np.abs(fd - dense) / scale) < 1e-4
    assert np.all(dense[:, -1] == 0)  # nothing depends on the outflux
