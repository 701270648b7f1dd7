"""The flowing depth from the velocity (heaptransient.section.flowing_depth): exact on its profiles, convergent in ε."""

import math

import numpy as np
import pytest

from heaptransient.column.grid import DepthGrid
from heaptransient.config.scene import Material
from heaptransient.section import SectionGrid, SectionPDE
from heaptransient.section.flowing_depth import (
    FRACTIONS,
    _closed_form_depth_at,
    closed_form_flowing_depth,
    flowing_depths,
    fraction_depths,
)
from heaptransient.section.steady import steady_section
from heaptransient.theory.steady import steady_state, velocity_profile

MATERIAL = Material()


def test_a_quadratic_base_is_recovered_exactly():
    """u = c (h − z)² above h, 0 below: with the fraction depths on centres, h comes back to rounding."""
    h, c = 7.3, 0.4
    z5, z20 = (h * (1.0 - math.sqrt(f)) for f in FRACTIONS)
    z = np.sort(np.array([0.2, 1.0, 2.5, z20, 4.0, z5, 7.0, 8.0, 9.5]))
    u = np.where(z < h, c * (h - z) ** 2, 0.0)
    top = c * h * h  # V_surf = u(0)
    np.testing.assert_allclose(fraction_depths(z, u[None], [top], FRACTIONS[0]), [z5], rtol=1e-14)
    assert flowing_depths(z, u[None], [top], 10.0)[0] == pytest.approx(h, rel=1e-13)


def test_rows_are_independent_and_the_limits_hold():
    """Several columns at once; no surface velocity: 0; a linear fall to a bottom (a plane) is capped at it."""
    z = np.linspace(0.25, 9.75, 20)
    depth = 10.0
    quad = np.where(z < 6.0, (6.0 - z) ** 2, 0.0)
    linear = depth - z  # u ∝ (D − z): the √u extrapolation would reach 1.1 D
    rows = np.stack([quad, np.zeros_like(z), linear])
    h = flowing_depths(z, rows, [36.0, 0.0, depth], depth)
    assert h[1] == 0.0 and h[2] == depth
    assert h[0] == pytest.approx(6.0, abs=0.1)  # linear interpolation of u between centres: O(Δz²)
    single = flowing_depths(z, quad[None], [36.0], depth)
    assert single[0] == h[0]


def test_closed_form_depths_are_where_the_profile_falls_to_the_fraction():
    """z(f) has V = f V_surf on the closed form, and the estimator lands near the yield depth (u ∝ (h − z)²)."""
    st = steady_state(MATERIAL, 57.0, q=31.5)
    for f in FRACTIONS:
        z = np.array([0.0, _closed_form_depth_at(st.tan_theta, 57.0, MATERIAL, None, f)])
        v = velocity_profile(z, st.tan_theta, 57.0, MATERIAL)
        assert v[1] == pytest.approx(f * v[0], rel=1e-9)
    h = closed_form_flowing_depth(st.tan_theta, 57.0, MATERIAL)
    assert h == pytest.approx(st.h, rel=0.02) and h != st.h
    on_plane = closed_form_flowing_depth(st.tan_theta, 57.0, MATERIAL, bottom=0.5 * st.h)
    assert on_plane == 0.5 * st.h  # the whole layer flows


def _steady_depths(eps_hat):
    """The half section at W* = 57, tan θ of the column at Q* = 31.5 (12 × 24 cells), γ̇ε = ε̂ V/h, uε = ε̂ V."""
    st = steady_state(MATERIAL, 57.0, q=31.5)
    grid = SectionGrid(DepthGrid(2.0 * st.h, 24, "quadratic"), 57.0, 12, "coulomb", True, 0.5)
    u = None
    out = []
    for e in eps_hat:
        eq = SectionPDE(
            grid, MATERIAL, st.tan_theta, eps=e * st.v_surf / st.h, wall_eps=e * st.v_surf, velocity_scale=st.v_surf
        )
        u, _ = steady_section(eq, u)
        out.append((eq.flowing_depths(u)[-1], eq.yield_depths(u)[-1]))  # the column next to the symmetry plane
    return np.array(out)


def test_the_flowing_depth_converges_as_eps_falls_and_the_yield_surface_does_not():
    """ε̂ = 8e-3 … 1.25e-4 (factors 4): the flowing depth's steps shrink ≥ 3× each (order ≥ 0.8); the stress criterion's do not."""
    depths = _steady_depths([8e-3, 2e-3, 5e-4, 1.25e-4])
    steps = np.abs(np.diff(depths, axis=0))
    flowing, yielding = steps[:, 0], steps[:, 1]
    assert np.all(flowing[1:] <= flowing[:-1] / 3.0), flowing
    assert flowing[-1] < 0.002 * depths[-1, 0]
    assert yielding[-1] > 0.5 * yielding[0], yielding  # it drifts on (0.3 d or more per factor 4)
