"""The fluidity column as the solvers see it: steady states, t0, transients, the stopping thickness."""

import math

import numpy as np
import pytest

from heaptransient.column.grid import DepthGrid
from heaptransient.fluidity.model import FluidityColumnPDE, FluiditySolver
from heaptransient.theory.fluidity import FluidityLaw, stopping_thickness
from tests.fluidity.columns import MATERIAL, heap, incline, operator


def test_steady_state_does_not_depend_on_t0():
    """t0 weighs only the fluidity's inertia: the steady heap is the same to 1e-8 whatever it is."""
    states = [heap(cells=80, t0=t0).steady_state()[0] for t0 in (1e-2, 1.0, 100.0)]
    ref = np.max(np.abs(states[1]))
    for y in states[::2]:
        assert np.max(np.abs(y - states[1])) <= 1e-8 * ref


def test_transient_from_rest_relaxes_onto_the_steady_state():
    eq = heap(cells=60)
    steady, _ = eq.steady_state()
    sol, info = eq.solve(eq.make_state(), t_range=4000.0, dt=1e-3, solver="heap-fluidity", ret_info=True, tracker=None)
    y = eq.pack(sol.data)
    n = eq.grid.cells
    assert np.max(np.abs(y[:n] - steady[:n])) <= 1e-4 * np.max(steady[:n])
    assert np.max(np.abs(y[n:] - steady[n:])) <= 1e-4 * np.max(steady[n:])
    assert eq.residual(y) <= 1e-5
    assert info["solver"]["steps"] > 10


def test_creep_tail_is_airys_below_the_flowing_layer():
    """Below z0 = W (tan θ − μs)/μw, g is tiny and μ = tan θ − μw z/W: A² g'' = (μw/W)(z − z0) g, so g ∝ Ai.

    d ln g/dz = k Ai'(x)/Ai(x), k = (μw/(W A²))^(1/3), x = k (z − z0): checked 10–25 d below z0, where
    g has fallen by five decades and u by six and a half (below the absolute tolerance atol·V of a local
    run). Measured: 3.6e-3, 1.6e-3, 1.8e-3 on 200, 400, 800 cells (converged: the remaining 1.7e-3 is
    the flowing layer's pull, not Airy's); closer to z0, 5 % (the g² term still matters).
    """
    from scipy.special import airy

    m, width, tan = MATERIAL, 57.0, 0.4663
    eq = heap(cells=400, width=width, tan_theta=tan, depth=60.0)
    y, _ = eq.steady_state()
    _, g = eq.split(y)
    z = eq.grid.centres
    z0 = width * (tan - m.mu_s) / m.mu_w
    k = (m.mu_w / (width * 0.48**2)) ** (1.0 / 3.0)
    pick = np.nonzero((z > z0 + 10.0) & (z < z0 + 25.0))[0]
    slope = (np.log(g[pick + 1]) - np.log(g[pick - 1])) / (z[pick + 1] - z[pick - 1])
    ai, aip, _, _ = airy(k * (z[pick] - z0))
    u, _ = eq.split(y)
    assert g[pick[-1]] < 1e-5 * g.max() and 0 < u[pick[-1]] < 1e-6 * u[0]
    assert np.max(np.abs(slope / (k * aip / ai) - 1.0)) < 2.5e-3


def test_solver_refuses_a_local_column():
    from heaptransient import Scene
    from heaptransient.column.model import HeapFlowPDE

    with pytest.raises(TypeError, match="FluidityColumnPDE"):
        FluiditySolver(HeapFlowPDE(Scene()))


def test_t0_must_be_positive():
    op = operator(DepthGrid(5.0, 8, "uniform", rigid_bottom=True), 0.45)
    with pytest.raises(ValueError, match="t0"):
        FluidityColumnPDE(op, 0.0, np.zeros(8), np.zeros(8))


def _runs_to(height, tan_theta, **kwargs):
    """(largest g at the end, V_surf) of a layer at rest seeded with g = 1e-4, after a long run."""
    eq = incline(height, tan_theta, **kwargs)
    sol = eq.solve(eq.make_state(), t_range=20000.0, dt=1e-3, solver="heap-fluidity", tracker=None)
    _, g = eq.split(eq.pack(sol.data))
    return float(g.max()), eq.surface_velocity(eq.pack(sol.data))


def _h_stop(tan_theta, surface="neumann"):
    return stopping_thickness(tan_theta, FluidityLaw.from_material(MATERIAL, 0.48), surface=surface)


@pytest.mark.parametrize("degrees", [22.0, 23.0, 25.0, 28.0])
def test_layers_just_thinner_than_h_stop_arrest_and_just_thicker_flow(degrees):
    """Linear stability of the layer at rest (g = 0 at the base, ∂g/∂z = 0 at the surface): h_stop = π A/(2√(tan θ − μs))."""
    tan = math.tan(math.radians(degrees))
    h = _h_stop(tan)
    g_thin, v_thin = _runs_to(0.99 * h, tan)
    g_thick, v_thick = _runs_to(1.01 * h, tan)
    assert g_thin < 1e-6 and v_thin < 1e-6  # decayed from the seed 1e-4
    assert g_thick > 1e-4 and v_thick > 1e-4  # grew from it to a flowing state


def test_two_dirichlet_ends_double_the_stopping_thickness():
    tan = math.tan(math.radians(25.0))
    h = _h_stop(tan, surface="dirichlet")
    assert h == pytest.approx(2 * _h_stop(tan))
    g_thin, _ = _runs_to(0.99 * h, tan, surface="dirichlet")
    g_thick, _ = _runs_to(1.01 * h, tan, surface="dirichlet")
    assert g_thin < 1e-6 < 1e-4 < g_thick
