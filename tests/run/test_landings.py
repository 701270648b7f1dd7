"""The stored times as the solver's landings: the same run as a stepper handed back to py-pde at every stored time."""

import math

import numpy as np
import pde
import pytest
from pde.trackers.base import FinishedSimulation, TrackerBase
from pde.trackers.interrupts import FixedInterrupts
from stop_runs import stop_after

import heaptransient.solvers.implicit  # noqa: F401  (registers "heap-implicit")
from heaptransient import simulate
from heaptransient.column.model import HeapFlowPDE
from heaptransient.config.scene import Scene
from heaptransient.run.landings import StoredTimes
from heaptransient.solvers.schemes import TRBDF2
from heaptransient.tools import interrupt


def _scene(**more):
    return Scene().with_overrides(cells=40, **more)


class Seen(TrackerBase):
    """A py-pde tracker that keeps every (t, state) it is shown."""

    def __init__(self, interrupts, stop_at=None):
        super().__init__(interrupts=interrupts)
        self.seen, self.stop_at = [], stop_at

    def handle(self, field, t):
        self.seen.append((t, field.data.copy()))
        if self.stop_at is not None and t >= self.stop_at:
            raise FinishedSimulation(f"seen enough at t = {t:g}")


# ------------------------------------------------------------------ StoredTimes
def test_the_landings_are_the_stored_times_after_the_start_and_py_pde_keeps_the_one_at_the_start():
    times = np.array([0.0, 1.0, 2.0, 4.0])
    landings = StoredTimes(times, 1.0, [])
    assert [landings.next_time(t) for t in (1.0, 1.5, 2.0, 3.9)] == [2.0, 2.0, 4.0, 4.0]
    assert landings.next_time(4.0) == math.inf
    np.testing.assert_array_equal(StoredTimes.at_start(times, 1.0), [0.0, 1.0])
    np.testing.assert_array_equal(StoredTimes.at_start(times, 0.5), [0.0])


def test_a_landing_shows_the_state_to_every_tracker_in_order_and_a_stop_becomes_its_reason():
    order = []

    class Named(TrackerBase):
        def __init__(self, name, stop=False):
            super().__init__(interrupts=FixedInterrupts([]))
            self.name, self.stop = name, stop

        def handle(self, field, t):
            order.append((self.name, t))
            if self.stop:
                raise FinishedSimulation("steady at t = 2")

    landings = StoredTimes([1.0, 2.0], 0.0, [Named("recorder"), Named("stop", stop=True), Named("after")])
    assert landings.land(None, 2.0) == "steady at t = 2"
    # as py-pde does, every tracker of the time is handled before the run stops
    assert order == [("recorder", 2.0), ("stop", 2.0), ("after", 2.0)]
    assert StoredTimes([1.0], 0.0, [Named("recorder")]).land(None, 1.0) is None


# ------------------------------------------------------------- the solver's side
def _run(scene, landings):
    """A run from rest to t_end storing at the scene's stored times: by landings, or by a py-pde tracker at each."""
    eq = HeapFlowPDE(scene)
    times = scene.run.store_times(0.0)
    seen = Seen(FixedInterrupts(StoredTimes.at_start(times, 0.0) if landings else times))
    options = {"landings": StoredTimes(times, 0.0, [seen])} if landings else {}
    state = eq.make_state()
    _, info = eq.solve(
        state, t_range=(0.0, scene.run.t_end), dt=1e-4, tracker=[seen], ret_info=True,
        solver="heap-implicit", rtol=scene.numerics.rtol, atol=scene.numerics.atol, **options,
    )  # fmt: skip
    return seen.seen, info


def test_landing_on_the_stored_times_takes_the_steps_of_a_stepper_handed_back_at_each():
    scene = _scene(t_end=600.0)
    landed, info_landed = _run(scene, landings=True)
    handed, info_handed = _run(scene, landings=False)
    assert info_landed["controller"]["solver_duration"]  # both ran
    a, b = info_landed["solver"], info_handed["solver"]
    assert (a["steps"], a["rejected"], a["newton_iterations"]) == (b["steps"], b["rejected"], b["newton_iterations"])
    assert a["history_t"] == b["history_t"]  # every step, to the last bit
    assert [t for t, _ in landed] == [t for t, _ in handed] == list(scene.run.store_times(0.0))
    for (_, u_landed), (_, u_handed) in zip(landed, handed):
        np.testing.assert_array_equal(u_landed, u_handed)
    # the stepper returned to py-pde once, at the end, instead of at every stored time
    assert len(landed) > 100


def test_simulate_stores_what_a_py_pde_storage_tracker_at_every_stored_time_stores():
    scene = _scene()
    result = simulate(scene)
    assert result.status == "steady" and result.times.size > 100
    eq = HeapFlowPDE(scene)
    storage = pde.MemoryStorage()
    times = scene.run.store_times(0.0)
    eq.solve(
        eq.make_state(), t_range=(0.0, float(result.times[-1])), dt=1e-4,
        tracker=[storage.tracker(interrupts=FixedInterrupts(times))],
        solver="heap-implicit", rtol=scene.numerics.rtol, atol=scene.numerics.atol,
    )  # fmt: skip
    np.testing.assert_array_equal(result.times, storage.times)
    np.testing.assert_array_equal(result.u, np.array(storage.data))


def test_the_callers_trackers_see_every_stored_time_and_the_steady_one_before_the_run_stops():
    scene = _scene()
    times = scene.run.store_times(0.0)
    seen = Seen(FixedInterrupts(times))  # as a progress bar, the CSV rows and the checkpoints of a run directory
    result = simulate(scene, trackers=[seen])
    assert result.status == "steady"
    assert [t for t, _ in seen.seen] == list(result.times)  # the steady time too: py-pde's trackers run first
    np.testing.assert_array_equal(np.array([u for _, u in seen.seen]), result.u)
    assert result.t_steady <= result.times[-1]


def test_a_tracker_of_the_caller_may_stop_the_run_at_a_stored_time():
    scene = _scene()
    times = scene.run.store_times(0.0)
    result = simulate(scene, trackers=[Seen(FixedInterrupts(times), stop_at=50.0)])
    stop = times[times >= 50.0][0]
    assert result.times[-1] == stop and result.status != "steady"


def test_a_stop_between_stored_times_keeps_every_state_stored_before_it():
    scene = _scene()
    full = simulate(scene)
    # SIGTERM in the middle of the run, between two stored times (graceful() clears the request after)
    with interrupt.graceful(), stop_after(TRBDF2, "fused", 60):
        stopped = simulate(scene)
    assert stopped.status == "interrupted"
    t_stop = stopped.stopped_at[0]
    kept = full.times[full.times <= t_stop]
    assert 10 < kept.size < full.times.size
    np.testing.assert_array_equal(stopped.times, kept)
    np.testing.assert_array_equal(stopped.u, full.u[: kept.size])
    for key in ("v_surf", "q", "h", "residual"):
        np.testing.assert_array_equal(stopped.diagnostics[key], full.diagnostics[key][: kept.size])


FED = dict(cells=40, width=57, feed=31.5, length=1000, initial_angle=24.5, t_end=300.0)
PLANE_TO_PILE = dict(
    width=57, incline=25, feed=25, feed_to=38, feed_duration=4e5, length=1000, initial="steady", t_end=6e5, cells=60
)


@pytest.mark.parametrize("overrides", [FED, PLANE_TO_PILE], ids=["heap", "plane then pile"])
def test_a_fed_run_lands_on_its_stored_times_and_takes_the_steps_of_a_stepper_handed_back_at_each(overrides):
    scene = Scene().with_overrides(**overrides)
    landed = simulate(scene)
    seen = Seen(FixedInterrupts(scene.run.store_times(0.0)))  # py-pde hands the stepper back at every stored time
    handed = simulate(scene, trackers=[seen])
    for key in ("steps", "rejected", "newton_failures", "newton_iterations"):
        assert landed.solver_info[key] == handed.solver_info[key], key
    assert landed.phases == handed.phases and landed.status == handed.status
    np.testing.assert_array_equal(landed.times, handed.times)
    np.testing.assert_array_equal(landed.u, handed.u)
    for key, values in handed.diagnostics.items():
        np.testing.assert_array_equal(landed.diagnostics[key], values, err_msg=key)
    assert landed.times.size > 200
