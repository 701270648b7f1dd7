"""The one step controller: the monitor hook for every scheme, declared step state, exact residuals that see u."""

import numpy as np
import pytest

import heaptransient.solvers.exact  # noqa: F401  (registers "heap-exact")
import heaptransient.solvers.fed  # noqa: F401  (registers "heap-fed")
import heaptransient.solvers.implicit  # noqa: F401  (registers "heap-implicit")
from heaptransient.column.fed_setup import build_pde
from heaptransient.column.model import ColumnPDE, HeapFlowPDE
from heaptransient.config.scene import Scene
from heaptransient.solvers.protocol import Column

CONFIGS = [
    ("heap-implicit", {"method": "trbdf2"}, {}),
    ("heap-implicit", {"method": "euler"}, {}),
    ("heap-exact", {}, {"regularisation": "exact"}),
]


def _fixed(**overrides):
    return HeapFlowPDE(Scene().with_overrides(cells=30, width=57, **overrides))


class Monitor:
    """Records every step it is shown; asks once for a refinement, then (optionally) for a stop."""

    def __init__(self, refine_at=2, stop_at=None):
        self.calls, self.refine_at, self.stop_at = [], refine_at, stop_at

    def __call__(self, y0, t0, y1, t1):
        self.calls.append((t0, t1, t1 - t0))
        if len(self.calls) == self.refine_at:
            return "refine"
        if self.stop_at is not None and len(self.calls) == self.stop_at:
            return "enough"
        return None


@pytest.mark.parametrize("solver, options, scene", CONFIGS)
def test_every_scheme_shows_each_step_to_the_monitor(solver, options, scene):
    eq = _fixed(**scene)
    eq.monitor = monitor = Monitor()
    _, info = eq.solve(
        eq.make_state(), t_range=(0.0, 5.0), dt=1e-3, solver=solver, tracker=None, ret_info=True, **options
    )
    info = info["solver"]
    assert len(monitor.calls) == info["steps"] + info["event_refinements"]
    assert info["event_refinements"] == 1
    # the refused step is retried from the same time with a quarter of its size
    (t0, _, dt), (t0_retry, _, dt_retry) = monitor.calls[1], monitor.calls[2]
    assert t0_retry == t0 and dt_retry == pytest.approx(0.25 * dt, rel=1e-14)


@pytest.mark.parametrize("solver, options, scene", CONFIGS)
def test_a_stop_reason_ends_the_run_at_that_step(solver, options, scene):
    eq = _fixed(**scene)
    eq.monitor = Monitor(refine_at=0, stop_at=4)
    final, info = eq.solve(
        eq.make_state(), t_range=(0.0, 50.0), dt=1e-3, solver=solver, tracker=None, ret_info=True, **options
    )
    info = info["solver"]
    assert info["stop"] == "enough" and info["steps"] == 4
    assert eq.solver_state["t"] == info["history_t"][-1] < 50.0


def test_the_fed_column_is_monitored_too():
    eq = build_pde(Scene().with_overrides(width=57, feed=31.5, length=1000, initial_angle=24.5, cells=24))
    eq.monitor = monitor = Monitor()
    _, info = eq.solve(eq.make_state(), t_range=(0.0, 5.0), dt=1e-3, solver="heap-fed", tracker=None, ret_info=True)
    assert len(monitor.calls) == info["solver"]["steps"] + 1


def test_the_step_state_is_declared_by_the_protocol_and_the_column():
    for name in ("solver_state", "solver_info", "monitor"):
        assert name in Column.__annotations__ and name in ColumnPDE.__annotations__
    eq = _fixed()
    assert eq.solver_state is None
    eq.solve(eq.make_state(), t_range=(0.0, 2.0), dt=1e-3, solver="heap-implicit", tracker=None)
    assert eq.solver_state["t"] == pytest.approx(2.0) and eq.solver_state["dt_next"] > 0
    assert eq.solver_info["steps"] > 0


def test_the_exact_residual_is_that_of_the_step_that_ended_at_u():
    """Exact mode: the residual of the state a step ended at is that step's; a state no step ended at has none (inf)."""
    eq = _fixed(regularisation="exact")
    final, info = eq.solve(
        eq.make_state(), t_range=(0.0, 20.0), dt=1e-3, solver="heap-exact", tracker=None, ret_info=True
    )
    u = final.data
    assert eq.residual(u) == info["solver"]["history_residual"][-1] < 1
    assert eq.residual(u * (1 + 1e-9)) == np.inf and eq.residual(np.zeros_like(u)) == np.inf


def test_a_column_without_the_protocol_is_refused():
    import pde

    from heaptransient.solvers.implicit import ImplicitHeapSolver

    with pytest.raises(TypeError, match="heap-implicit"):
        ImplicitHeapSolver(pde.DiffusionPDE())
    with pytest.raises(TypeError, match="heap-exact"):
        build_pde(Scene().with_overrides(width=57, feed=31.5, length=1000, initial_angle=24.5, cells=24)).solve(
            np.zeros(24), t_range=1.0, solver="heap-exact"
        )


# ---------------------------------------------------------- rejected steps
def _solver(resume_state=None):
    """A fixed column's controller, ready to step (its counters set)."""
    from heaptransient.solvers.implicit import ImplicitHeapSolver

    eq = _fixed()
    solver = ImplicitHeapSolver(eq, resume_state=resume_state)
    solver.make_stepper(eq.make_state(), dt=1e-4)
    return solver


def _attempts_to_accept(solver, err_of, dt0=1e-4, t=0.0):
    """Step sizes tried from t until the model error err_of(dt) is at most 1, by the solver's rejection rule."""
    dts = [dt0]
    while err_of(dts[-1]) > 1.0 and len(dts) < 50:
        dts.append(solver.shrink_after_rejection(dts[-1], t, err_of(dts[-1])))
    return dts


@pytest.mark.parametrize("k", [0.9, 3.0])
def test_from_the_second_rejection_of_a_step_on_it_shrinks_at_least_five_fold(k):
    def err_of(dt):  # k = 0.9: a start from rest, the error falls like dt^0.9; k = 3: like TR-BDF2's h^3
        return 7.66 * (dt / 1e-4) ** k

    def standard(dt):
        return dt * max(0.2, 0.9 * err_of(dt) ** (-1 / 3))

    dts = _attempts_to_accept(_solver(), err_of)
    assert dts[1] == pytest.approx(standard(dts[0]), rel=1e-14)  # the first rejection: the usual rule
    for before, after in zip(dts[1:-1], dts[2:]):
        assert after == pytest.approx(min(standard(before), 0.2 * before), rel=1e-14)
    # the usual rule alone would take 6 rejections at k = 0.9; at k = 3 it needs one, as this one
    assert len(dts) - 1 == (2 if k == 0.9 else 1)
    assert err_of(dts[-1]) <= 1.0


def test_the_first_rejection_of_each_step_keeps_the_usual_rule_and_the_second_bounds_it():
    solver = _solver()
    assert solver.shrink_after_rejection(1e-3, 0.0, 8.0) == pytest.approx(1e-3 * 0.9 / 2.0)
    # a rejection of the step from another time is a first rejection again
    assert solver.shrink_after_rejection(1e-3, 1.0, 8.0) == pytest.approx(1e-3 * 0.9 / 2.0)
    # the second, whatever its error: at least five-fold
    assert solver.shrink_after_rejection(5e-4, 1.0, 1.01) == pytest.approx(0.2 * 5e-4)
    assert solver.shrink_after_rejection(1e-4, 1.0, 500.0) == pytest.approx(0.2 * 1e-4)


def test_a_stop_between_two_attempts_of_a_step_keeps_the_rejection_in_the_resume_state():
    from stop_runs import stop_after

    from heaptransient import simulate
    from heaptransient.solvers.controller import ColumnSolver
    from heaptransient.tools import interrupt

    scene = Scene().with_overrides(cells=40, width=57, feed=31.5, length=1000, initial_angle=24.5, t_end=1.0)
    with interrupt.graceful(), stop_after(ColumnSolver, "shrink_after_rejection", 1):  # a start from rest: rejected
        result = simulate(scene)
    assert result.status == "interrupted"
    state = result.pde.solver_state
    assert state["rejection"] == [state["t"], 1]


def test_a_resume_between_two_attempts_of_a_step_shrinks_as_the_run_it_continues():
    solver = _solver()
    solver.shrink_after_rejection(1e-4, 2.0, 7.0)  # the first attempt from t = 2, rejected; then a stop
    resumed = _solver(resume_state={"t": 2.0, "dt_next": 2e-5, "rejection": [2.0, 1]})
    fresh = _solver()
    second = solver.shrink_after_rejection(5e-5, 2.0, 3.5)
    assert resumed.shrink_after_rejection(5e-5, 2.0, 3.5) == second < fresh.shrink_after_rejection(5e-5, 2.0, 3.5)
