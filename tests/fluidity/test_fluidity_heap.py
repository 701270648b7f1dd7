"""The fluidity column of a scene: its start, and what the start lets a fine graded grid do."""

from __future__ import annotations

import math

import numpy as np
import pytest

from heaptransient import Scene, simulate
from heaptransient.fluidity.heap import start_fluidity
from heaptransient.theory.fluidity import FluidityLaw


def test_the_start_takes_the_pressure_no_shallower_than_one_cooperativity_length():
    """g0 = g_loc(μ_static(z), P(max(z, A))) + seed: below A d the local law's, above it flat in P (not ∝ √z)."""
    scene = Scene().with_overrides(rheology="nonlocal", width=57)
    m, tan = scene.material, math.tan(math.radians(25.0))
    law = FluidityLaw.from_material(m, scene.rheology.a, scene.rheology.variant)
    z = np.array([1e-8, 1e-4, 0.2, 0.47, 0.5, 2.0, 10.0])
    u, g = start_fluidity(scene, law, z, tan)
    mu = tan - m.mu_w * z / 57.0
    p = m.phi * math.cos(math.atan(tan)) * np.maximum(z, law.a)
    assert np.all(u == 0.0)
    assert np.allclose(g, law.local_fluidity(mu, p) + scene.rheology.seed, rtol=1e-15, atol=0.0)
    assert g[0] > 0.5 * g[4]  # not the √z of the unclamped pressure: 1e-4 × g(0.5 d) at z = 1e-8


def test_a_fine_graded_grid_takes_its_first_steps_from_rest():
    """30 000 cells graded at the surface (first cell 7e-8 d): with g_loc ∝ √P from z = 0 the error of the
    surface cell's g could not be met ("step size fell below dt_min" at t = 0); now the run reaches t_end."""
    result = simulate(Scene().with_overrides(rheology="nonlocal", width=57, angle=25, cells=30000, t_end=0.02))
    assert result.status == "unfinished" and result.summary()["t_end"] == pytest.approx(0.02)
    assert result.summary()["v_surf"] > 0.0
