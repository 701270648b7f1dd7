"""Events located where they happen (issue #13 item 5): the arrest crossing, statuses that carry only their own times."""

import math

import numpy as np
import pytest

from heaptransient import Scene, simulate
from heaptransient.column.model import HeapFlowPDE
from heaptransient.run import diagnostics as diag
from heaptransient.run.events import EVENT_TIME_TOL, FixedRunMonitor, log_crossing_time, log_interpolate, peak_speed

SPIN_DOWN = dict(width=57, angle=20, initial_angle=25)  # `heaptransient run width=57 angle=20 initial_angle=25`


def _crossing_with_tiny_fixed_steps(scene, dt, t_stop):
    """The crossing of max|u| below the creep velocity, from fixed steps of ``dt`` and log-interpolation between them.

    An independent estimate: no adaptive step, no refinement, no stored times.
    """
    from heaptransient.solvers import implicit as _  # noqa: F401  (registers "heap-implicit")

    eq = HeapFlowPDE(scene)
    creep = diag.creep_velocity(eq)
    samples = [(0.0, peak_speed(eq.make_state().data))]

    def record(u0, t0, u1, t1):
        samples.append((t1, peak_speed(u1)))

    eq.monitor = record  # sees every step (solvers.protocol.Column.monitor)
    eq.solve(eq.make_state(), t_range=(0.0, t_stop), dt=dt, solver="heap-implicit", adaptive=False, tracker=[])
    t, peak = np.array(samples).T
    i = int(np.nonzero(peak <= creep)[0][0])
    return log_interpolate(t[i - 1], peak[i - 1], t[i], peak[i], creep)


def test_arrest_time_does_not_depend_on_the_storage():
    # before: the first stored time after the crossing, 35.87, 36.0, 35.83 and 35.52 for these four
    times = []
    for run in (dict(), dict(t_store=1.0), dict(t_end=100.0), dict(t_store=0.37, t_end=50.0)):
        result = simulate(Scene().with_overrides(**SPIN_DOWN, **run))
        assert result.status == "arrested" and result.t_steady is None
        times.append(result.t_arrest)
    assert max(times) - min(times) < 1e-4, times  # the floor is 1e-3


def test_arrest_time_is_the_crossing_of_an_independent_fixed_step_run():
    """At the default settings, t_arrest is the crossing of a fixed-step run to well within 1e-3 (the floor).

    An arrested scene's absolute tolerance is rtol times the creep velocity
    (:class:`~heaptransient.column.model.HeapFlowPDE`): with atol·1 √(gd) the trajectory itself
    put the crossing 0.7–1.0e-3 late. The reference (TR-BDF2, dt = 2e-3) is itself 3e-4 early
    (against rtol = 1e-7, atol = 1e-9: 35.26067; the default run is 4e-5 late).
    """
    reference = _crossing_with_tiny_fixed_steps(Scene().with_overrides(**SPIN_DOWN), dt=2e-3, t_stop=35.6)
    assert 35.0 < reference < 35.5
    for run in (dict(), dict(t_store=1.0), dict(t_end=100.0)):
        result = simulate(Scene().with_overrides(**SPIN_DOWN, **run))
        assert abs(result.t_arrest - reference) < 5e-4, (run, result.t_arrest, reference)


def test_exact_mode_arrest_is_located_inside_the_step():
    scenes = [
        Scene().with_overrides(**SPIN_DOWN, regularisation="exact", cells=50, **run) for run in ({}, dict(t_store=2.0))
    ]
    runs = [simulate(scene) for scene in scenes]
    assert all(r.status == "arrested" for r in runs)
    assert abs(runs[0].t_arrest - runs[1].t_arrest) < 1e-3 * runs[0].t_arrest
    for r in runs:  # exactly at rest from the arrest on, moving just before it
        before = r.times < r.t_arrest - 1e-3
        assert np.all(r.u[~before][1:] == 0) and np.max(np.abs(r.u[before][-1])) > 0


def test_monitor_refines_a_long_step_and_interpolates_in_a_short_one():
    eq = HeapFlowPDE(Scene().with_overrides(**SPIN_DOWN))
    creep = diag.creep_velocity(eq)
    u_fast, u_slow = np.full(eq.grid.cells, 2 * creep), np.full(eq.grid.cells, 0.5 * creep)
    monitor = FixedRunMonitor(eq, u_fast)
    assert monitor.t_arrest is None
    assert monitor(u_fast, 1.0, u_slow, 1.0 + 10 * EVENT_TIME_TOL) == "refine"
    assert monitor.t_arrest is None  # a refused step changes nothing
    dt = 0.5 * EVENT_TIME_TOL
    assert monitor(u_fast, 1.0, u_slow, 1.0 + dt) is None
    # log max|u| falls from log 2c to log c/2 linearly: it passes log c half way
    assert monitor.t_arrest == pytest.approx(1.0 + 0.5 * dt, abs=1e-15)
    assert monitor(u_slow, 1.0 + dt, u_fast, 2.0) is None and monitor.t_arrest is None  # flowing again
    assert FixedRunMonitor(eq, u_slow, t_start=3.0).t_arrest == 3.0  # at rest from the start


def test_log_crossing_time_interpolates_an_exponential_exactly():
    t = np.array([0.0, 1.0, 3.0, 7.0])
    values = np.exp(-2.0 * t)
    assert log_crossing_time(t, values, math.exp(-5.0)) == pytest.approx(2.5, rel=1e-14)
    assert log_crossing_time(t, values, 1e-30) is None
    assert log_crossing_time(t, values, math.exp(-5.0), after=2.0) == 3.0  # no sample before it after 2


TIME_KEYS = ("t_steady", "t_arrest", "t_accel")


@pytest.mark.parametrize(
    "overrides, status, own",
    [
        (dict(width=19, flux=1), "steady", {"t_steady"}),
        (SPIN_DOWN, "arrested", {"t_arrest"}),
        (dict(width=57, angle=34.76, t_end=300), "accelerating", {"t_accel"}),
        (dict(t_end=20), "unfinished", set()),
    ],
)
def test_a_status_carries_only_its_own_times(overrides, status, own):
    result = simulate(Scene().with_overrides(**overrides))
    summary = result.summary()
    assert result.status == status
    for key in TIME_KEYS:  # every key is there, null unless it belongs to the status
        assert key in summary
        assert (summary[key] is not None) == (key in own), (key, summary[key])
    assert (summary["accel_depth"] is not None) == (status == "accelerating")


def test_a_restored_monitor_decides_as_the_one_it_was_saved_from():
    """A resumed run's monitor takes over the memory of the interrupted run's (checkpointed with its step state)."""
    eq = HeapFlowPDE(Scene().with_overrides(cells=30, width=57, angle=20, initial_angle=25))
    u = eq.initial_velocity()
    creep = diag.creep_velocity(eq)
    steps = [(0.0, u), (1.0, 0.5 * u), (2.0, u * creep / peak_speed(u) * 0.5)]  # flowing, slower, below creep
    saved = FixedRunMonitor(eq, u, 0.0)
    for (t0, u0), (t1, u1) in zip(steps[:1], steps[1:2]):
        assert saved(u0, t0, u1, t1) is None
    memory = saved.state()
    restored = FixedRunMonitor(eq, steps[1][1] * 0.0, 1.0)  # built from another state: at rest, "arrested" at 1
    assert restored.t_arrest == 1.0
    restored.restore(memory)
    assert restored.state() == memory and restored.t_arrest is None
    (t0, u0), (t1, u1) = steps[1], steps[2]
    assert restored(u0, t0, u1, t1) == saved(u0, t0, u1, t1) == "refine"  # the fall to creep lies in a long step


@pytest.mark.parametrize("shape", [(7,), (3, 5), (2, 40)])
def test_peak_speed_is_the_largest_magnitude_of_any_array(shape):
    rng = np.random.default_rng(3)
    for u in (rng.normal(size=shape), -np.abs(rng.normal(size=shape)), np.abs(rng.normal(size=shape)), np.zeros(shape)):
        assert peak_speed(u) == np.max(np.abs(u))
    sliced = rng.normal(size=(4, 9))[:, 2]  # not contiguous
    assert peak_speed(sliced) == np.max(np.abs(sliced))
