"""The column model (heaptransient.column.model): its state vector and the steady residual of a moving surface."""

import numpy as np
import pytest

from heaptransient.column.fed_setup import build_pde
from heaptransient.column.model import HeapFlowPDE
from heaptransient.config.scene import Scene

COLUMNS = {
    "fixed": dict(cells=24, width=57, angle=25.0),
    "heap": dict(width=57, feed=31.5, length=1000, initial_angle=24.5, cells=24),
    "plane": dict(width=57, feed=20, length=1000, incline=25, bottom=15, initial="steady", cells=24),
}


def _column(kind):
    scene = Scene().with_overrides(**COLUMNS[kind])
    return HeapFlowPDE(scene) if kind == "fixed" else build_pde(scene)


def _state_vector(eq, seed=0):
    rng = np.random.default_rng(seed)
    y = eq.pack(1.0 + rng.random(eq.cells))
    if eq.moving:
        y[eq.cells] *= 1.0 + 0.1 * rng.random()  # another surface state than the column's own
    return y


@pytest.mark.parametrize("kind", list(COLUMNS))
def test_unpacking_in_place_gives_unpacks_velocities_and_surface_unknowns_bit_for_bit(kind):
    eq = _column(kind)
    y = _state_vector(eq)
    u_ref, extra_ref = eq.unpack(y)
    u = np.full(eq.cells, np.nan)
    eq.unpack_into(y, u)
    np.testing.assert_array_equal(u, u_ref)
    if eq.moving:
        np.testing.assert_array_equal(eq.extra, extra_ref)
        assert (eq.geometry.scale(y[eq.cells])[0] == 1.0) == (kind == "heap")  # both branches: v = u, v = ℓu


@pytest.mark.parametrize("kind", ["heap", "plane"])
def test_a_moving_surfaces_residual_is_the_larger_of_its_force_and_feed_imbalances(kind):
    eq = _column(kind)
    y = _state_vector(eq, seed=1)
    f = eq.compiled_force(y, 0.0)
    n = eq.cells
    momentum = eq.force_residual(f[:n], eq.geometry.state(float(y[n])))
    q_in = eq.schedule.value(0.0)
    balance = abs(q_in - f[n + 1]) / q_in
    assert eq.residual(y, 0.0) == max(momentum, balance)
    assert eq.residual(y, 0.0, rate=f) == eq.residual(y, 0.0)
    assert momentum != balance
