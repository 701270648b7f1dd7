"""The implicit solver: py-pde integration, temporal order, error control, failure handling, energy."""

import math

import numpy as np
import pde
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from pde.solvers.base import ConvergenceError

from heaptransient.column.effects import Forcing
from heaptransient.column.model import HeapFlowPDE
from heaptransient.config.scene import Scene
from heaptransient.solvers.implicit import C_ERR, ImplicitHeapSolver


def _manufactured(cells=40, eps=1e-3, width=57.0):
    """A PDE whose exact discrete solution is u(t) = (1 + sin t / 2) U(z) (forcing from the full operator)."""
    scene = Scene().with_overrides(cells=cells, eps=eps, width=width, angle=25.0)
    base = HeapFlowPDE(scene)
    shape = 2.0 * (1.0 - (base.grid.centres / base.grid.depth) ** 2) + 0.5

    def exact(t):
        return (1.0 + 0.5 * math.sin(t)) * shape

    def force(t):
        return base.mass * 0.5 * math.cos(t) * shape - base.rate(exact(t), t)

    return HeapFlowPDE(scene, extra_effects=[Forcing(force)]), exact


def _run(eq, u0, t_range, **kwargs):
    state = eq.make_state(u0)
    out, info = eq.solve(state, t_range=t_range, solver="heap-implicit", tracker=None, ret_info=True, **kwargs)
    return out.data, info["solver"]


def test_solver_is_registered_with_py_pde():
    assert "heap-implicit" in pde.solvers.registered_solvers()


def test_solver_drives_py_pde_trackers_and_storage():
    eq = HeapFlowPDE(Scene().with_overrides(cells=40, width=19, flux=1))
    storage = pde.MemoryStorage()
    eq.solve(eq.make_state(), t_range=50.0, dt=1e-3, solver="heap-implicit", tracker=[storage.tracker(10.0)])
    assert storage.times == pytest.approx([0, 10, 20, 30, 40, 50])
    assert np.all(np.isfinite(storage.data))


@pytest.mark.parametrize("method, order", [("euler", 1.0), ("trbdf2", 2.0)])
def test_temporal_order_on_a_manufactured_solution(method, order):
    eq, exact = _manufactured()
    t_end = 2.0
    errors = []
    steps = [10, 20, 40, 80]
    for n in steps:
        u, info = _run(eq, exact(0.0), t_end, dt=t_end / n, method=method, adaptive=False)
        assert info["steps"] == n
        errors.append(np.max(np.abs(u - exact(t_end))))
    slope = -np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert slope == pytest.approx(order, abs=0.15)
    # and an absolute bound, not only a rate: the problem is contractive (J is negative
    # definite), so the global error is at most the sum of the local errors, n C dt^{p+1}
    # max|u^{(p+1)}| with C = 1/2 (backward Euler) or |C_ERR| (TR-BDF2); |u^{(p+1)}| ≤ max U / 2.
    dt = t_end / steps[-1]
    constant = 0.5 if order == 1 else abs(C_ERR)
    bound = t_end * constant * dt**order * 0.5 * np.max(exact(math.pi / 2)) / 1.5
    assert errors[-1] <= bound


@pytest.mark.parametrize("method, order", [("euler", 1), ("trbdf2", 2)])
def test_adaptive_error_follows_the_tolerance(method, order):
    """Per-step control of a p-th order method: global error ∝ tol^{p/(p+1)}."""
    eq, exact = _manufactured()
    tolerances = [1e-3, 1e-4, 1e-5, 1e-6]
    errors = []
    for tol in tolerances:
        u, _ = _run(eq, exact(0.0), 3.0, dt=1e-3, method=method, rtol=tol, atol=tol)
        errors.append(np.max(np.abs(u - exact(3.0))) / np.max(np.abs(exact(3.0))))
    slope = np.polyfit(np.log(tolerances), np.log(errors), 1)[0]
    assert slope == pytest.approx(order / (order + 1), abs=0.12)
    assert errors[-1] < (1e-2 if order == 1 else 1e-5)


def test_failed_newton_steps_are_retried_smaller():
    eq = HeapFlowPDE(Scene().with_overrides(cells=60, width=19, flux=1))
    u, info = _run(eq, eq.initial_velocity(), 100.0, dt=50.0, newton_max_iter=3)
    assert info["newton_failures"] > 0
    assert np.all(np.isfinite(u)) and u.max() > 0


def test_a_step_that_cannot_succeed_is_reported_with_what_to_change():
    eq = HeapFlowPDE(Scene().with_overrides(cells=60))
    with pytest.raises(ConvergenceError, match="numerics.eps"):
        _run(eq, eq.initial_velocity(), 100.0, dt=50.0, newton_max_iter=1, dt_min=1.0)


def test_never_returns_a_nan_silently():
    scene = Scene().with_overrides(cells=20)
    base = HeapFlowPDE(scene)
    poison = Forcing(lambda t: np.full(base.grid.cells, np.nan if t > 1.0 else 0.0))
    eq = HeapFlowPDE(scene, extra_effects=[poison])
    with np.errstate(invalid="ignore"), pytest.raises(ConvergenceError):
        _run(eq, eq.initial_velocity(), 5.0, dt=0.1)


def test_rejects_a_pde_it_cannot_compile():
    with pytest.raises(TypeError, match="needs a heaptransient.HeapFlowPDE"):
        ImplicitHeapSolver(pde.DiffusionPDE())


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    cells=st.integers(8, 60),
    log_eps=st.floats(-7, -1),
    log_dt=st.floats(-3, 3),
    method=st.sampled_from(["euler", "trbdf2"]),
    seed=st.integers(0, 2**16),
)
@example(cells=78 - 30, log_eps=-6.2, log_dt=-0.26, method="euler", seed=20)
def test_kinetic_energy_never_rises_without_drive(cells, log_eps, log_dt, method, seed):
    """With gravity off every accepted step dissipates, whatever step size is asked for."""
    eq = HeapFlowPDE(Scene().with_overrides(cells=cells, eps=10**log_eps), drive=False)
    rng = np.random.default_rng(seed)
    u = rng.uniform(0, 5, cells) * np.linspace(1, 0.1, cells)
    dt = 10**log_dt
    energies = [0.5 * np.dot(eq.mass, u * u)]
    for k in range(3):
        u, info = _run(eq, u, (k * dt, (k + 1) * dt), dt=dt, method=method)
        energies.append(0.5 * np.dot(eq.mass, u * u))
    assert np.all(np.diff(energies) <= 1e-14 * energies[0])
    assert np.all(np.isfinite(u))
