"""A layer set moving on a rigid bottom: the early basal boundary layer at the default settings (issue #13 item 5)."""

import numpy as np
import pytest

from heaptransient import Scene, simulate

LAYERS = {"bagnold": dict(width=None, bottom=20, angle=24), "walls": dict(width=57, bottom=15, angle=25)}


def _converged(overrides, **run):
    return simulate(Scene().with_overrides(cells=1600, rtol=1e-8, atol=1e-10, **overrides, **run))


@pytest.mark.parametrize("layer", LAYERS)
def test_surface_velocity_follows_a_converged_solution_from_t_0_1_to_steady_state(layer):
    default = simulate(Scene().with_overrides(**LAYERS[layer]))
    reference = _converged(LAYERS[layer], steady_tol=1e-9)
    assert default.status == reference.status == "steady"
    n = len(default.times)
    np.testing.assert_array_equal(default.times, reference.times[:n])  # the same stored times
    late = default.times >= 0.1
    error = np.abs(default.diagnostics["v_surf"] - reference.diagnostics["v_surf"][:n])[late]
    assert error.max() < 1e-3 * default.closed_form.v_surf


def test_the_default_grid_resolves_the_basal_boundary_layer_at_t_0_1():
    """At t* = 0.1 the shear is confined to ≈ 1 d above the bottom of a 20 d layer.

    The grid's error alone (the time steps converged): the quadratic grid (cells of
    0.2 d at the bottom) had the bottom cell off by 8.6e-3 of V_surf(0.1); graded
    there, the profile is within 1e-3 of it everywhere (6e-4).
    """
    run = dict(t_end=0.1, t_store=0.1)
    default = simulate(Scene().with_overrides(**LAYERS["bagnold"], rtol=1e-8, atol=1e-10, **run))
    reference = _converged(LAYERS["bagnold"], **run)
    assert default.times[-1] == reference.times[-1] == pytest.approx(0.1)
    exact = np.interp(default.z, reference.z, reference.u[-1])
    v_surf = reference.diagnostics["v_surf"][-1]
    assert np.max(np.abs(default.u[-1] - exact)) < 1e-3 * v_surf
