"""The one driver loop (heaptransient.run.driver): phases, the first dt of a resumed phase, the solver of a column."""

import numpy as np
import pytest
from pde.trackers.base import TrackerBase
from pde.trackers.interrupts import FixedInterrupts

from heaptransient import Scene
from heaptransient.column.fed_setup import build_pde
from heaptransient.column.model import HeapFlowPDE
from heaptransient.run.driver import Phase, drive, first_dt, solve_phase, solver_options

SCENE = Scene().with_overrides(cells=30, t_end=4.0)


class _Landing(TrackerBase):
    """Does nothing at its times: the solver lands on them, as on a phase's end."""

    def handle(self, field, t):
        pass


class _Plan:
    """Phases [0, t_1], [t_1, t_2], …: each goes on from the last one's state and solver state."""

    def __init__(self, eq, ends):
        self.eq, self.ends, self.done = eq, list(ends), 0

    def phase(self, state, t0, t1, resume_state):
        options = solver_options(self.eq, SCENE.numerics)
        return Phase(self.eq, state, t0, t1, 1e-4, [], None, resume_state=resume_state, options=options)

    def first(self):
        return self.phase(self.eq.make_state(), 0.0, self.ends[0], None)

    def after(self, outcome):
        self.done += 1
        if self.done == len(self.ends):
            return None
        t0, t1 = self.ends[self.done - 1], self.ends[self.done]
        return self.phase(outcome.final.copy(), t0, t1, dict(self.eq.solver_state))


def test_phases_that_go_on_from_each_other_take_the_steps_of_one_solve_landing_at_their_ends():
    eq = HeapFlowPDE(SCENE)
    outcomes, wall = drive(_Plan(eq, [1.0, 2.5, 4.0]))
    assert len(outcomes) == 3 and wall > 0 and not any(o.interrupted for o in outcomes)
    split_t = [t for o in outcomes for t in o.info["history_t"]]
    one = HeapFlowPDE(SCENE)
    final, info = one.solve(
        one.make_state(), t_range=(0.0, 4.0), dt=1e-4, tracker=[_Landing(FixedInterrupts([1.0, 2.5]))],
        ret_info=True, **solver_options(one, SCENE.numerics),
    )  # fmt: skip
    assert split_t == info["solver"]["history_t"]
    np.testing.assert_array_equal(outcomes[-1].final.data, final.data)
    assert outcomes[-1].t_reached == 4.0 and outcomes[-1].stop is None


def test_py_pde_is_handed_a_dt_below_the_gap_to_the_next_stored_time():
    later = np.array([3.0, 4.0])
    assert first_dt(1e-4, 2.5, later) == 1e-4
    assert first_dt(1e-4, 2.99999, later) == pytest.approx(1e-3 * 1e-5)
    assert first_dt(1e-4, 2.99999, later[:0]) == 1e-4
    assert first_dt(50.0, 1985.1, np.array([1990.0])) == pytest.approx(1e-3 * 4.9)


def test_a_phase_with_a_long_first_step_stores_the_next_time_at_that_time():
    """A fed run's next phase starts with the last step of the one before (here 0.5): py-pde, given that
    as its dt, fired the stored time 0.1 at the phase's start t = 0 (a row at 0, none at 0.1)."""
    import pde

    eq = HeapFlowPDE(SCENE)
    later = np.array([0.1, 0.6])
    storage = pde.MemoryStorage()
    phase = Phase(
        eq, eq.make_state(), 0.0, 0.6, first_dt(0.5, 0.0, later), [storage.tracker(FixedInterrupts(later))],
        None, options=solver_options(eq, SCENE.numerics), first_step=0.5,
    )  # fmt: skip
    outcome = solve_phase(phase)
    assert storage.times == pytest.approx([0.1, 0.6], abs=1e-12)
    assert outcome.info["history_t"][0] <= 0.1 + 1e-12  # the first step was the long one, cut at the stored time
    assert outcome.info["dt_max_accepted"] >= 0.1 - 1e-12


def test_each_column_gets_its_solver():
    fixed = HeapFlowPDE(SCENE)
    exact = HeapFlowPDE(SCENE.with_overrides(regularisation="exact"))
    fed = build_pde(Scene().with_overrides(width=57, feed=31.5, length=1000, initial_angle=24.5))
    assert solver_options(fixed, SCENE.numerics)["solver"] == "heap-implicit"
    assert solver_options(exact, SCENE.numerics)["solver"] == "heap-exact"
    assert "method" not in solver_options(exact, SCENE.numerics)
    assert solver_options(fed, SCENE.numerics)["solver"] == "heap-fed"
