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
