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
