"""The one driver loop (heaptransient.run.driver): phases, the first dt of a resumed phase, the solver of a column."""

import numpy as np
import pytest
from pde.trackers.base import TrackerBase
from pde.trackers.interrupts import FixedInterrupts

from heaptransient import Scene
from heaptransient.column.fed_setup import build_pde
from heaptransient.column.model import HeapFlowPDE
from heaptransient.run.driver import Phase, drive, first_dt, solver_options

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


def test_a_resumed_phase_starts_with_a_dt_below_the_gap_to_its_next_stored_time():
    later = np.array([3.0, 4.0])
    assert first_dt(1e-4, 2.5, later, resumed=False) == 1e-4
    assert first_dt(1e-4, 2.5, later, resumed=True) == 1e-4
    assert first_dt(1e-4, 2.99999, later, resumed=True) == pytest.approx(1e-3 * 1e-5)
    assert first_dt(1e-4, 2.99999, later[:0], resumed=True) == 1e-4


def test_each_column_gets_its_solver():
    fixed = HeapFlowPDE(SCENE)
    exact = HeapFlowPDE(SCENE.with_overrides(regularisation="exact"))
    fed = build_pde(Scene().with_overrides(width=57, feed=31.5, length=1000, initial_angle=24.5))
    assert solver_options(fixed, SCENE.numerics)["solver"] == "heap-implicit"
    assert solver_options(exact, SCENE.numerics)["solver"] == "heap-exact"
    assert "method" not in solver_options(exact, SCENE.numerics)
    assert solver_options(fed, SCENE.numerics)["solver"] == "heap-fed"
