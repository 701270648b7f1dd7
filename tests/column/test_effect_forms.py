"""Each effect on its own: numpy Jacobian pieces against finite differences, compiled twin against numpy, absent effects.

Fixed columns (ℓ = 1, θ fixed) and moving ones (a heap pivoting about its lip, a plane
stretching with H), the surface moving up (ṡ > 0, deposition) and down (erosion).
"""

import numba
import numpy as np
import pytest

from heaptransient.column.assembler import assemble_column, column_params, evaluate
from heaptransient.column.effects import Bands, Forcing, WallFriction, walls
from heaptransient.column.fed_setup import build_pde
from heaptransient.column.model import HeapFlowPDE
from heaptransient.config.scene import Scene

HEAP = dict(width=57, feed=31.5, length=1000, initial_angle=24.5, cells=24, eps=1e-2)
PLANE = dict(width=57, feed=20, length=1000, incline=25, bottom=15, initial="steady", cells=24, eps=1e-2)
FIXED = dict(cells=24, eps=1e-2, width=57, angle=25.0)


def _column(kind, regularisation="sqrt"):
    if kind == "fixed":
        return HeapFlowPDE(Scene().with_overrides(regularisation=regularisation, **FIXED))
    return build_pde(Scene().with_overrides(regularisation=regularisation, **(HEAP if kind == "heap" else PLANE)))


def _state(eq, seed=0):
    """A rough velocity profile with both signs of shear near the bottom; the surface state of the column."""
    rng = np.random.default_rng(seed)
    zeta = eq.grid.centres / eq.grid.depth
    v = 3.0 * (1 - zeta) ** 2 + 0.05 * rng.standard_normal(eq.cells)
    s = eq.surface if eq.moving else 0.0
    return v, s


def _geo(eq, s, s_dot):
    return eq.geometry.state(s, s_dot) if eq.moving else eq.stress.reference


def _pieces(effect, eq, v, s, s_dot):
    n = eq.cells
    bands = Bands(np.zeros((3, n)), np.zeros(n), np.zeros(n))
    rate = np.zeros(n)
    effect.contribute(v, _geo(eq, s, s_dot), 0.0, rate, bands)
    return rate, bands


CASES = [("fixed", 0.0), ("heap", 0.3), ("heap", -0.3), ("plane", 0.2), ("plane", -0.2)]


@pytest.mark.parametrize("kind, s_dot", CASES)
@pytest.mark.parametrize("regularisation", ["sqrt", "papanastasiou"])
def test_each_effects_derivatives_are_those_of_its_numpy_form(kind, s_dot, regularisation):
    eq = _column(kind, regularisation)
    v, s = _state(eq)
    for effect in eq.effects:
        _, bands = _pieces(effect, eq, v, s, s_dot)
        tri = np.diag(bands.tri[1]) + np.diag(bands.tri[0, 1:], 1) + np.diag(bands.tri[2, :-1], -1)
        fd = np.empty_like(tri)
        for k in range(v.size):
            h = 1e-6 * max(1.0, abs(v[k]))
            up, dn = v.copy(), v.copy()
            up[k] += h
            dn[k] -= h
            fd[:, k] = (effect.force(up, 0.0, _geo(eq, s, s_dot)) - effect.force(dn, 0.0, _geo(eq, s, s_dot))) / (2 * h)
        scale = np.abs(fd).max() + 1e-30
        np.testing.assert_allclose(tri, fd, rtol=1e-5, atol=1e-6 * scale, err_msg=effect.name)
        if not eq.moving:
            continue
        h = 1e-6 * max(1.0, abs(s))
        col = (effect.force(v, 0.0, _geo(eq, s + h, s_dot)) - effect.force(v, 0.0, _geo(eq, s - h, s_dot))) / (2 * h)
        np.testing.assert_allclose(
            bands.col, col, rtol=1e-5, atol=1e-6 * (np.abs(col).max() + 1e-12), err_msg=effect.name
        )
        h = 1e-6
        adv = (effect.force(v, 0.0, _geo(eq, s, s_dot + h)) - effect.force(v, 0.0, _geo(eq, s, s_dot - h))) / (2 * h)
        np.testing.assert_allclose(
            bands.adv, adv, rtol=1e-6, atol=1e-9 * (np.abs(adv).max() + 1e-12), err_msg=effect.name
        )


@pytest.mark.parametrize("kind, s_dot", CASES)
@pytest.mark.parametrize("regularisation", ["sqrt", "capped", "papanastasiou"])
def test_each_compiled_twin_equals_its_numpy_form(kind, s_dot, regularisation):
    eq = _column(kind, regularisation)
    v, s = _state(eq, seed=1)
    n = eq.cells
    y = np.r_[v, s, 0.0] if eq.moving else v
    # the feed that makes ṡ = κ (Q_in − q) what the case asks for
    q_in = s_dot / eq.geometry.kappa + eq.flux(y) if eq.moving else 0.0
    for effect in eq.effects:
        rate, bands = _pieces(effect, eq, v, s, s_dot)
        system = column_params((effect.compiled(),), eq.compiled()[2])
        out, jac, (a, c) = evaluate(system, y, q_in, with_jac=True)
        scale = np.abs(rate).max() + 1e-300
        np.testing.assert_allclose(out[:n], rate, rtol=1e-12, atol=1e-13 * scale, err_msg=effect.name)
        tri = bands.tri.copy()
        tri[0, 0] = tri[2, -1] = 0.0  # the band's unused corners
        np.testing.assert_allclose(jac, tri, rtol=1e-12, atol=1e-13 * (np.abs(tri).max() + 1e-300), err_msg=effect.name)
        if eq.moving:
            np.testing.assert_allclose(a, bands.adv, rtol=1e-12, atol=1e-13 * (np.abs(bands.adv).max() + 1e-300))
            np.testing.assert_allclose(c, bands.col, rtol=1e-11, atol=1e-12 * (np.abs(bands.col).max() + 1e-300))


@pytest.mark.parametrize("kind", ["fixed", "heap", "plane"])
def test_the_compiled_column_equals_the_numpy_column(kind):
    eq = _column(kind)
    v, _ = _state(eq, seed=2)
    y = eq.pack(v / (eq.geometry.scale(eq.surface)[0] if eq.moving else 1.0))
    ref, ref_jac = eq.rate_and_jacobian(y, 0.0)
    out, jac, (a, c) = evaluate(eq.compiled(0.0), y, eq.feed(0.0), with_jac=True)
    np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-13 * np.abs(ref).max())
    if eq.moving:
        np.testing.assert_allclose(a, ref_jac.a, rtol=1e-12, atol=1e-13 * np.abs(ref_jac.a).max())
        np.testing.assert_allclose(c, ref_jac.c, rtol=1e-11, atol=1e-12 * np.abs(ref_jac.c).max())


@pytest.mark.parametrize("kind", ["fixed", "heap", "plane"])
def test_the_columns_compiled_force_is_its_numpy_rate_and_the_newtons_last_bit_for_bit(kind):
    eq = _column(kind)
    v, _ = _state(eq, seed=3)
    y = eq.pack(v / (eq.geometry.scale(eq.surface)[0] if eq.moving else 1.0))
    ref = eq.rate(y, 0.0)
    np.testing.assert_allclose(eq.compiled_force(y, 0.0), ref, rtol=1e-12, atol=1e-13 * np.abs(ref).max())
    out, _, _ = evaluate(eq.compiled(0.0), y, eq.feed(0.0), with_jac=True)  # the assembler a Newton solve calls
    np.testing.assert_array_equal(eq.compiled_force(y, 0.0), out)


@pytest.mark.parametrize("kind", ["fixed", "heap", "plane"])
@pytest.mark.parametrize("regularisation", ["sqrt", "capped", "papanastasiou"])
def test_the_compiled_face_ratios_are_the_numpy_stress_over_pressure(kind, regularisation):
    eq = _column(kind, regularisation)
    v, s = _state(eq, seed=4)
    geo = _geo(eq, s, 0.0)
    _, tau, _ = eq.stress.face_stress(v, geo, derivative=False)
    ref = np.abs(tau) / eq.stress.face_pressure(geo)
    np.testing.assert_allclose(eq.stress.face_ratio(v, geo), ref, rtol=1e-13, atol=0)
    assert np.any(ref > eq.scene.material.mu_s) and np.any(ref < eq.scene.material.mu_s)  # flowing and static faces


@pytest.mark.parametrize("kind", ["heap", "plane"])
def test_the_face_ratios_of_a_block_of_states_are_each_states_own_bit_for_bit(kind):
    eq = _column(kind)
    rows, ells, coss = [], [], []
    for seed, shift in enumerate([0.0, 0.05, -0.02]):  # three surface states: ℓ and θ differ row by row
        v, s = _state(eq, seed=seed)
        s = s + shift * (1.0 if kind == "heap" else s)
        geo = _geo(eq, s, 0.0)
        rows.append((v, geo))
        ells.append(geo.ell)
        coss.append(geo.cos)
    ys = np.array([np.r_[v, 0.0, 0.0] for v, _ in rows])  # the state vectors' surface entries are not read
    block = eq.stress.face_ratio_rows(ys, np.array(ells), np.array(coss), eq.cells)
    for k, (v, geo) in enumerate(rows):
        np.testing.assert_array_equal(block[k], eq.stress.face_ratio(v, geo))
    assert not np.array_equal(block[0], block[1])  # the rows are not one state thrice


def test_a_forcing_is_evaluated_at_the_time_asked():
    force = lambda t: np.full(30, np.sin(t))  # noqa: E731
    eq = HeapFlowPDE(Scene().with_overrides(cells=30), extra_effects=(Forcing(force),))
    u = eq.closed_form()
    for t in (0.0, 0.7, 2.0):
        np.testing.assert_allclose(evaluate(eq.compiled(t), u), eq.rate(u, t), rtol=1e-13, atol=1e-13)


def _specialisation(eq):
    """The signature of the assembler compiled for the column ``eq``."""
    evaluate(eq.compiled(), np.zeros(eq.cells), with_jac=True)
    column_type = numba.typeof(eq.compiled())
    return next(sig for sig in assemble_column.signatures if sig[0] == column_type)


def test_an_absent_effect_is_absent_from_the_compiled_assembler():
    """Kernel level: the specialisation compiled for a column without walls has no wall parameters and no wall code."""
    free = HeapFlowPDE(Scene().with_overrides(cells=20, width=None, bottom=10, angle=24))
    walled = HeapFlowPDE(Scene().with_overrides(cells=20, width=57))
    assert not any(isinstance(e, WallFriction) for e in free.effects)
    free_sig, walled_sig = _specialisation(free), _specialisation(walled)
    wall_tag = numba.typeof(walls.TAG)  # the type the walls' parameters start with

    def first_types(sig):  # of the parameters of every effect in the specialisation
        return [effect.types[0] for effect in sig[0].types[1].types]

    assert wall_tag not in first_types(free_sig) and wall_tag in first_types(walled_sig)
    # the code: the walls' cell function is in the walled specialisation only (compiled afresh here:
    # a specialisation loaded from numba's disk cache keeps no IR to inspect)
    fresh = numba.njit(assemble_column.py_func)
    for eq in (free, walled):
        y = np.zeros(eq.cells)
        fresh(eq.compiled(), y, 0.0, (np.empty(eq.cells), np.empty((3, eq.cells)), np.empty(0), np.empty(0)), True)
    free_code, walled_code = fresh.inspect_llvm(free_sig), fresh.inspect_llvm(walled_sig)
    assert "add_walls" in walled_code and "add_stress" in walled_code
    assert "add_walls" not in free_code and "add_stress" in free_code


def test_effects_declare_whether_they_dissipate():
    """The energy budget by flags: Σ u F = gravity power − Σ dissipations of the dissipative effects."""
    eq = HeapFlowPDE(Scene().with_overrides(cells=50, eps=1e-3, width=57))
    u, _ = _state(eq, seed=3)
    total = float(np.dot(u, eq.rate(u)))
    dissipation = [e.dissipation(u) for e in eq.effects if e.dissipative]
    assert [e.name for e in eq.effects if e.dissipative] == ["stress", "wall friction"]
    assert all(d > 0 for d in dissipation)
    gravity = eq.scene.material.phi * eq.sin_theta * eq.grid.integrate(u)
    assert total == pytest.approx(gravity - sum(dissipation), rel=1e-12, abs=1e-12 * abs(gravity))
    for effect in eq.effects:  # a force's power is Σ u F^e
        assert effect.power(u) == pytest.approx(float(np.dot(u, effect.force(u))), rel=1e-14)
