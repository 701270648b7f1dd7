"""The one steady stop (heaptransient.run.steady_stop): the first interrupt at or after ``after`` below ``tol``."""

import math
from types import SimpleNamespace

import pytest
from pde.trackers.base import FinishedSimulation

from heaptransient.run.steady_stop import SteadyStop


def _field(value):
    return SimpleNamespace(data=value)


def test_it_stops_at_the_first_residual_below_tol_after_the_last_feed_change():
    stop = SteadyStop(None, 1e-3, 1.0, residual=lambda u, t: u, after=10.0)
    stop.handle(_field(1e-6), 5.0)  # below tol, but before the feed's last change
    stop.handle(_field(1e-2), 12.0)
    assert stop.t_steady is None
    with pytest.raises(FinishedSimulation):
        stop.handle(_field(1e-4), 13.0)
    assert stop.t_steady == 13.0


def test_a_feed_that_stops_is_never_steady():
    stop = SteadyStop(None, 1e-3, 1.0, residual=lambda u, t: 0.0, after=math.inf)
    stop.handle(_field(None), 1e9)
    assert stop.t_steady is None


def test_without_a_residual_it_takes_the_solvers_residual_of_the_step_just_taken():
    eq = SimpleNamespace(residual=lambda u, t: 1.0)  # any state the solver did not just reach: not steady
    stop = SteadyStop(eq, 1e-3, 1.0)
    stop._solver_info = {"history_t": [2.0], "history_residual": [1e-5]}
    stop.handle(_field(None), 1.0)
    assert stop.t_steady is None
    with pytest.raises(FinishedSimulation):
        stop.handle(_field(None), 2.0)


def test_with_a_residual_too_the_state_the_solver_just_reached_takes_the_solvers_residual():
    # a fed run passes its residual for the other states (the initial one); the solver's is the same number
    stop = SteadyStop(None, 1e-3, 1.0, residual=lambda u, t: 1.0)
    stop._solver_info = {"history_t": [2.0], "history_residual": [1e-5]}
    stop.handle(_field(None), 1.0)  # no step ended at t = 1: the residual function's 1.0
    assert stop.t_steady is None
    with pytest.raises(FinishedSimulation):
        stop.handle(_field(None), 2.0)
    assert stop.t_steady == 2.0
