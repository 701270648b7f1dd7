"""The compiled right-hand side for py-pde's stock solvers equals HeapFlowPDE.evolution_rate to round-off."""

import numpy as np
import pytest
from columns import SCENES, profiles

import heaptransient.solvers.implicit  # noqa: F401  (registers "heap-implicit")
from heaptransient.column.effects import Forcing
from heaptransient.column.model import HeapFlowPDE
from heaptransient.column.stock_rhs import StockHeapFlowPDE
from heaptransient.config.scene import Scene


@pytest.mark.parametrize("regularisation", ["sqrt", "capped", "papanastasiou"])
@pytest.mark.parametrize("scene", sorted(SCENES))
@pytest.mark.parametrize("eps", [1e-2, 1e-7])
def test_compiled_rate_equals_numpy_rate(scene, regularisation, eps):
    s = Scene().with_overrides(cells=40, eps=eps, regularisation=regularisation, **SCENES[scene])
    eq = StockHeapFlowPDE(s)
    ref_eq = HeapFlowPDE(s)
    for u in profiles(eq):
        ref = ref_eq.evolution_rate(ref_eq.make_state(u)).data
        # F is a small sum of stresses τ ~ μP: it agrees to the round-off of those terms (the kernel
        # multiplies by reciprocals where the numpy form divides)
        scale = max(np.max(np.abs(ref_eq.stress.face_stress(u)[1])), np.max(np.abs(ref))) or 1.0
        np.testing.assert_allclose(eq.compiled_rate(u), ref, rtol=1e-14, atol=1e-14 * scale)


@pytest.mark.parametrize("regularisation", ["sqrt", "capped", "papanastasiou"])
def test_py_pde_compiled_rhs_equals_numpy_rate(regularisation):
    """Through py-pde's numba backend (which compiles with fastmath flags): equal to round-off."""
    s = Scene().with_overrides(cells=40, eps=1e-5, regularisation=regularisation)
    eq = StockHeapFlowPDE(s)
    rhs = eq.make_pde_rhs(eq.make_state(), backend="numba")
    for u in profiles(eq, seed=1):
        ref = HeapFlowPDE(s).evolution_rate(eq.make_state(u)).data
        np.testing.assert_allclose(rhs(u.copy(), 0.0), ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))


def test_drive_off_and_counter():
    s = Scene().with_overrides(cells=20, eps=1e-4)
    eq = StockHeapFlowPDE(s, drive=False)
    ref = HeapFlowPDE(s, drive=False)
    u = eq.closed_form()
    np.testing.assert_allclose(eq.compiled_rate(u), ref.evolution_rate(ref.make_state(u)).data, rtol=1e-14, atol=1e-14)
    eq.rhs_calls[0] = 0
    rhs = eq.make_pde_rhs(eq.make_state(u), backend="numba")
    rhs(u, 0.0)
    rhs(u, 0.0)
    eq.evolution_rate(eq.make_state(u))
    assert eq.rhs_calls[0] == 3


def test_py_pde_picks_the_numba_backend():
    eq = StockHeapFlowPDE(Scene().with_overrides(cells=20, eps=1e-3))
    assert eq.determine_backend(eq.make_state(), "auto").name == "numba"
    plain = HeapFlowPDE(Scene().with_overrides(cells=20))
    assert plain.determine_backend(plain.make_state(), "auto").name == "numpy"


def test_stock_solver_runs_on_the_compiled_rhs():
    eq = StockHeapFlowPDE(Scene().with_overrides(cells=30, eps=1e-3))
    state = eq.make_state()
    final = eq.solve(state, t_range=20.0, solver="scipy", method="BDF", tracker=None, backend="numba")
    ref = HeapFlowPDE(Scene().with_overrides(cells=30, eps=1e-3))
    out = ref.solve(ref.make_state(), t_range=20.0, solver="heap-implicit", tracker=None, rtol=1e-6, dt=1e-4)
    assert np.max(np.abs(final.data - out.data)) < 1e-3 * eq.velocity_scale


def test_an_explicitly_time_dependent_effect_has_no_stock_form():
    with pytest.raises(NotImplementedError, match="forcing"):
        StockHeapFlowPDE(Scene().with_overrides(cells=10), extra_effects=[Forcing(lambda t: 0.0)])
