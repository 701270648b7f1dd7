"""The effects of the momentum balance: Jacobians, energy identities, composition."""

import numpy as np
import pytest

from heaptransient.column import effects
from heaptransient.column.model import HeapFlowPDE
from heaptransient.config.scene import Scene
from heaptransient.theory.rheology import REGULARISATIONS


def _random_profile(eq, seed=0):
    rng = np.random.default_rng(seed)
    # a decreasing profile with a few sign changes of the shear rate near the bottom
    z = eq.grid.centres
    return 3.0 * (1 - z / eq.grid.depth) ** 2 + 0.05 * rng.standard_normal(z.size)


def _dense(jac):
    return np.diag(jac[1]) + np.diag(jac[0, 1:], 1) + np.diag(jac[2, :-1], -1)


@pytest.mark.parametrize("kind", [k for k in REGULARISATIONS if k != "capped"])
@pytest.mark.parametrize("width", [57.0, None])
def test_jacobian_matches_finite_differences(kind, width):
    scene = Scene().with_overrides(
        cells=30, regularisation=kind, eps=1e-2, width=width, bottom=None if width else 20.0, angle=25.0
    )
    eq = HeapFlowPDE(scene)
    u = _random_profile(eq)
    _, jac = eq.rate_and_jacobian(u)
    fd = np.empty((u.size, u.size))
    for k in range(u.size):
        step = 1e-6 * max(1.0, abs(u[k]))
        up, dn = u.copy(), u.copy()
        up[k] += step
        dn[k] -= step
        fd[:, k] = (eq.rate(up) - eq.rate(dn)) / (2 * step)
    np.testing.assert_allclose(_dense(jac), fd, rtol=1e-5, atol=1e-6 * np.abs(fd).max())


def test_capped_jacobian_away_from_the_cap():
    scene = Scene().with_overrides(cells=20, regularisation="capped", eps=1e-3)
    eq = HeapFlowPDE(scene)
    u = eq.closed_form() + 0.1  # every face sheared well above eps
    _, jac = eq.rate_and_jacobian(u)
    k = 5
    step = 1e-7
    up, dn = u.copy(), u.copy()
    up[k] += step
    dn[k] -= step
    column = (eq.rate(up) - eq.rate(dn)) / (2 * step)
    np.testing.assert_allclose(_dense(jac)[:, k], column, rtol=1e-5, atol=1e-8)


def test_jacobian_is_symmetric_negative_definite():
    eq = HeapFlowPDE(Scene().with_overrides(cells=40))
    _, jac = eq.rate_and_jacobian(_random_profile(eq))
    dense = _dense(jac)
    np.testing.assert_array_equal(dense, dense.T)
    assert np.max(np.linalg.eigvalsh(dense)) < 0


def test_energy_identity_of_the_semi_discrete_equations():
    """Σ u F(u) = gravity power − stress dissipation − wall work, to round-off."""
    eq = HeapFlowPDE(Scene().with_overrides(cells=50, eps=1e-3))
    u = _random_profile(eq, seed=3)
    total = float(np.dot(u, eq.rate(u)))
    gravity = eq.scene.material.phi * eq.sin_theta * eq.grid.integrate(u)
    wall = sum(-e.power(u, 0.0) for e in eq.effects if isinstance(e, effects.WallFriction))
    assert wall > 0
    budget = gravity - eq.stress.dissipation(u) - wall
    assert total == pytest.approx(budget, rel=1e-12, abs=1e-12 * abs(gravity))


def test_gravity_is_the_weight_of_the_column():
    eq = HeapFlowPDE(Scene().with_overrides(cells=17))
    weight = eq.rate(np.zeros(17)).sum()  # at rest only gravity acts
    m = eq.scene.material
    assert weight == pytest.approx(m.phi * eq.sin_theta * eq.grid.depth, rel=1e-13)


def test_scene_without_walls_has_no_wall_effect_and_never_evaluates_one(monkeypatch):
    calls = {"n": 0}
    original = effects.WallFriction.contribute

    def counting(self, *args, **kwargs):
        calls["n"] += 1
        return original(self, *args, **kwargs)

    monkeypatch.setattr(effects.WallFriction, "contribute", counting)
    from heaptransient import simulate

    walled = simulate(Scene().with_overrides(cells=30, width=19, flux=1))
    assert walled.status == "steady" and calls["n"] > 0  # the counter does count

    calls["n"] = 0
    scene = Scene().with_overrides(cells=30, width=None, bottom=10, angle=24)
    free = simulate(scene)
    assert free.status == "steady"
    assert calls["n"] == 0
    assert not any(isinstance(e, effects.WallFriction) for e in free.pde.effects)
    assert [e.name for e in free.pde.effects] == ["gravity", "stress"]


def test_drive_off_removes_gravity():
    eq = HeapFlowPDE(Scene(), drive=False)
    assert "gravity" not in [e.name for e in eq.effects]
    assert np.all(eq.rate(np.zeros(eq.grid.cells)) == 0)


@pytest.mark.parametrize("kind", REGULARISATIONS)
def test_the_pressure_derivative_from_the_stress_and_its_rate_part_is_the_separate_one(kind):
    """P ∂τ/∂P = τ − (γ̇/2)·(rate part of ∂τ/∂γ̇) (stress.pressure_times_derivative, homogeneity of μ(I)P)
    against the separate form (stress_pressure_derivative) and central differences, for every regularisation;
    the whole ∂τ/∂γ̇ in place of its rate part would be wrong for the regularised laws."""
    from heaptransient.column.effects.stress import (
        KINDS,
        face_law,
        face_stress,
        pressure_times_derivative,
        stress_pressure_derivative,
    )
    from heaptransient.theory.rheology import stress

    rng = np.random.default_rng(7)
    eps = 1e-2
    # shear rates well above, near and below γ̇ε (the cap, the creeping core), of both signs, and 0
    gamma = np.concatenate([rng.uniform(-2.0, 2.0, 60), eps * rng.uniform(-3.0, 3.0, 60), [0.0, eps, -eps]])
    pressure = rng.uniform(0.05, 30.0, gamma.size)
    m = Scene().material
    params = (m.mu_s, m.mu_2, m.i0, eps)
    code = KINDS[kind]
    laws = [face_law(g, p, *params, code, True) for g, p in zip(gamma, pressure)]
    tau = np.array([law[0] for law in laws])
    dtau = np.array([law[1] for law in laws])
    shared = np.array([pressure_times_derivative(g, law[0], law[2]) for g, law in zip(gamma, laws)])

    # τ and ∂τ/∂γ̇ are those of the numpy law
    ref_tau, ref_dtau = stress(gamma, pressure, *params, kind)
    np.testing.assert_allclose(tau, ref_tau, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(dtau, ref_dtau, rtol=1e-14, atol=1e-14)
    separate = pressure * stress_pressure_derivative(gamma, pressure, *params, kind)
    np.testing.assert_allclose(shared, separate, rtol=1e-13, atol=1e-13 * np.abs(separate).max())

    h = 1e-6 * pressure
    up = np.array([face_stress(g, p + d, *params, code, False)[0] for g, p, d in zip(gamma, pressure, h)])
    dn = np.array([face_stress(g, p - d, *params, code, False)[0] for g, p, d in zip(gamma, pressure, h)])
    np.testing.assert_allclose(shared, pressure * (up - dn) / (2 * h), rtol=1e-6, atol=1e-9)

    # the brief form with the whole derivative holds for the exact law only
    assert not np.allclose(tau - 0.5 * gamma * dtau, separate, rtol=1e-6, atol=1e-9)
