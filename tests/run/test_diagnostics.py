"""Diagnostics of many stored states at once: the values of the one-state reference, the energy budget."""

import numpy as np
import pytest

from heaptransient import Scene, simulate
from heaptransient.column.effects import Forcing
from heaptransient.column.model import HeapFlowPDE
from heaptransient.run import diagnostics as diag

SCENES = [
    dict(),
    dict(width=None, bottom=20, angle=24),
    dict(width=57, angle=25, bottom=15, regularisation="capped", eps=1e-3),
    dict(width=19, flux=1, regularisation="papanastasiou", eps=1e-4),
]


def _profiles(eq, count=6, seed=0):
    rng = np.random.default_rng(seed)
    base = eq.closed_form(eq.grid.centres)
    return base[None, :] * rng.uniform(0.3, 1.5, (count, 1)) + rng.normal(0, 1e-2 * base.max(), (count, eq.grid.cells))


def _one_state_reference(eq, u, t):
    """Each diagnostic from the model's own numpy pieces (the effects), one state at a time."""
    wall = sum(-e.power(u, t) for e in eq.effects if e.name == "wall friction")
    return {
        "v_surf": eq.grid.surface_value(u),
        "q": eq.grid.integrate(u),
        "h": diag.yield_depth(eq, u),
        "kinetic_energy": 0.5 * eq.scene.material.phi * eq.grid.integrate(u * u),
        "dissipation": eq.stress.dissipation(u) + wall,
        "gravity_power": eq.scene.material.phi * eq.sin_theta * eq.grid.integrate(u),
        "residual": eq.residual(u, t),
    }


@pytest.mark.parametrize("overrides", SCENES)
def test_rows_are_diagnosed_as_each_state_alone(overrides):
    eq = HeapFlowPDE(Scene().with_overrides(**overrides))
    profiles = _profiles(eq)
    rows = diag.diagnose_rows(eq, profiles, np.zeros(len(profiles)))
    for i, u in enumerate(profiles):
        for key, value in _one_state_reference(eq, u, 0.0).items():
            assert rows[key][i] == pytest.approx(value, rel=1e-13, abs=1e-300), key


@pytest.mark.parametrize("overrides", SCENES)
def test_energy_budget_of_every_row(overrides):
    """Σ u_i F_i = gravity power − dissipation: the semi-discrete energy identity, F from the model."""
    eq = HeapFlowPDE(Scene().with_overrides(**overrides))
    profiles = _profiles(eq, seed=1)
    rows = diag.diagnose_rows(eq, profiles, np.zeros(len(profiles)))
    work = np.array([np.dot(u, eq.rate(u)) for u in profiles])
    scale = np.abs(rows["gravity_power"]) + np.abs(rows["dissipation"])
    np.testing.assert_array_less(np.abs(work - (rows["gravity_power"] - rows["dissipation"])), 1e-12 * scale)


def test_a_time_dependent_forcing_is_added_at_each_rows_time():
    scene = Scene().with_overrides(width=19, flux=1)
    forcing = Forcing(lambda t: np.full(HeapFlowPDE(scene).grid.cells, 1e-3 * t))
    eq = HeapFlowPDE(scene, extra_effects=(forcing,))
    profiles, times = _profiles(eq, count=3), np.array([0.0, 1.0, 5.0])
    rows = diag.diagnose_rows(eq, profiles, times)
    for i, (u, t) in enumerate(zip(profiles, times)):
        assert rows["residual"][i] == pytest.approx(eq.residual(u, t), rel=1e-13)
    assert len(set(rows["residual"])) == 3


def test_a_run_stores_the_diagnostics_of_its_stored_states():
    result = simulate(Scene().with_overrides(width=19, flux=1))
    for i in (0, len(result.times) // 2, -1):
        for key, value in diag.diagnose(result.pde, result.u[i], result.times[i]).items():
            assert result.diagnostics[key][i] == pytest.approx(value, rel=1e-13, abs=1e-300), key


def test_the_exact_mode_records_the_residual_of_the_step_at_each_stored_time():
    result = simulate(Scene().with_overrides(regularisation="exact", cells=50, t_end=50))
    history = dict(zip(result.solver_info["history_t"], result.solver_info["history_residual"]))
    stored = result.diagnostics["residual"][1:]  # t = 0 is before any step
    assert np.all([history[t] == r for t, r in zip(result.times[1:], stored)])
