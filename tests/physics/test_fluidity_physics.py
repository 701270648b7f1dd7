"""The non-local fluidity column against independent truths: a boundary-value oracle, the local limit, grid convergence.

The oracle (:func:`heaptransient.theory.fluidity.steady_profile`) solves the steady problem a
different way — the fluidity equation alone under the statics' μ(z), by collocation
(``scipy.integrate.solve_bvp``) in σ = √z — so that the finite-volume column, which solves u
and g together, is checked against a solution that shares none of its discretisation.
"""

import math

import numpy as np
import pytest

from heaptransient.theory.fluidity import FluidityLaw, local_linear_profile, steady_profile
from tests.fluidity.columns import MATERIAL, heap

TAN, WIDTH, DEPTH = 0.4663, 57.0, 60.0


@pytest.fixture(scope="module")
def oracle():
    m = MATERIAL
    return steady_profile(FluidityLaw.from_material(m, 0.48), TAN, WIDTH, m.mu_w, m.phi, DEPTH, tol=1e-10)


@pytest.fixture(scope="module")
def grids():
    out = {}
    for cells in (100, 200, 400):
        eq = heap(cells=cells, width=WIDTH, tan_theta=TAN, depth=DEPTH)
        y, _ = eq.steady_state(tol=1e-12)
        out[cells] = (eq, y)
    return out


def _values(eq, y):
    return np.array([eq.surface_velocity(y), eq.flux(y), eq.surface_shear_rate(y)])


def test_steady_heap_converges_to_the_oracle_at_second_order(oracle, grids):
    """V_surf, q and the surface shear rate: errors 5.0e-4, 1.3e-4, 3.1e-5 (V_surf) on 100, 200, 400 cells."""
    truth = np.array([oracle.surface_velocity, oracle.flux, oracle.surface_shear_rate])
    errors = np.array([np.abs(_values(*grids[n]) / truth - 1.0) for n in (100, 200, 400)])
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all(orders >= 1.8), orders
    assert np.all(errors[-1] < 5e-5)


def test_steady_heap_converges_by_itself_at_second_order(grids):
    """The same without the oracle: Richardson's order from the three grids."""
    v = np.array([_values(*grids[n]) for n in (100, 200, 400)])
    orders = np.log2(np.abs(v[0] - v[1]) / np.abs(v[1] - v[2]))
    assert np.all(orders >= 1.8), orders


def test_the_layer_above_the_static_depth_is_the_statics(grids):
    """μ(z) = tan θ − μw z/W in a steady heap whatever A: μ = μs at z0 = W (tan θ − μs)/μw."""
    eq, y = grids[400]
    z0 = WIDTH * (TAN - MATERIAL.mu_s) / MATERIAL.mu_w
    assert abs(eq.static_depth(y) - z0) < 0.05  # a cell is 0.3 d there; μ is linear between centres


def test_creep_decay_length_is_mesh_independent_once_cells_are_at_most_d(grids):
    """−1/(d ln u/dz) 5 d below z0 with cells of 0.86, 0.43, 0.21 d there: 2.776, 2.768, 2.766."""
    lengths = []
    for n in (100, 200, 400):
        eq, y = grids[n]
        z = eq.static_depth(y) + 5.0
        assert np.interp(z, eq.grid.faces[1:], eq.grid.widths) <= 1.0
        lengths.append(eq.decay_length(y, z))
    assert abs(lengths[0] / lengths[2] - 1.0) < 5e-3
    assert abs(lengths[1] / lengths[2] - 1.0) < 1.5e-3


def test_small_amplitude_gives_the_local_linear_law():
    """A → 0: the steady column tends to the b-linearised local law's closed form, as A^(4/3) (the boundary
    layer (A² W/μw)^(1/3) at the yield depth); at each A it equals the oracle to the discretisation error."""
    m = MATERIAL
    _, v_local, q_local = local_linear_profile(TAN, (m.mu_2 - m.mu_s) / m.i0, m.mu_s, WIDTH, m.mu_w, m.phi, DEPTH)
    errors = []
    for a in (0.04, 0.02):
        eq = heap(cells=800, width=WIDTH, tan_theta=TAN, depth=DEPTH, a=a)
        y, _ = eq.steady_state(tol=1e-12, max_steps=400)
        ref = steady_profile(FluidityLaw.from_material(m, a), TAN, WIDTH, m.mu_w, m.phi, DEPTH, tol=1e-10)
        assert abs(eq.surface_velocity(y) / ref.surface_velocity - 1.0) < 2e-5
        errors.append([eq.surface_velocity(y) / v_local - 1.0, eq.flux(y) / q_local - 1.0])
    errors_a = np.abs(np.array(errors))
    assert np.all(errors_a[0] < 7e-3)
    orders = np.log2(errors_a[0] / errors_a[1])
    assert np.all(orders > 1.1), orders  # A^(4/3) predicted; measured 1.21 (V_surf), 1.26 (q)
    assert math.isfinite(v_local) and v_local > 0
