"""benchmarks/section_validation.py against independent truths: its θ(Q) root, the symmetry plane, its extrapolations."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

import section_validation as sv  # noqa: E402  (benchmarks/ is not a package)

from heaptransient.column.grid import DepthGrid  # noqa: E402
from heaptransient.section import SectionGrid, SectionPDE  # noqa: E402
from heaptransient.section.steady import steady_section  # noqa: E402

EPS = 0.05
"""ε̂: γ̇ε = ε̂ V/h, uε = ε̂ V of the column (coarse, for speed)."""
X = 1e-3


@pytest.fixture(scope="module")
def root():
    """The section's θ of q = Q* at X = 1e-3 on level 0, and the column beside it."""
    q = X * sv.W_REF**2.5
    col = sv.column_values(q, sv.W_REF)
    depth = 2.0 * col["h"]
    row, u = sv.flux_root(q, 0, EPS, depth, col["tan_theta"], col, None)
    return q, depth, col, row, u


def test_flux_root_gives_a_section_of_flux_q(root):
    """A fresh steady solve from rest at the root's θ carries q = Q* (the root's tolerance 1e-9 on ln q)."""
    q, depth, col, row, _ = root
    eq = sv.build(0, EPS, depth, row["tan_theta"], col["v_surf"], col["h"])
    u, _ = steady_section(eq)
    assert eq.flux(u) == pytest.approx(q, rel=1e-8)
    assert row["tan_theta"] != pytest.approx(col["tan_theta"], rel=1e-3)  # the section's θ is its own


def test_the_full_channel_is_two_half_channels(root):
    """The whole channel (two Coulomb walls, 2 N_y cells) at the root's θ: its wall half is the half grid's u, q = Q*."""
    q, depth, col, row, u_half = root
    ny, nz = sv.BASE
    grid = SectionGrid(DepthGrid(depth, nz, "quadratic"), sv.W_REF, 2 * ny, "coulomb", False, 0.5)
    half_eq = sv.build(0, EPS, depth, row["tan_theta"], col["v_surf"], col["h"])
    eps, wall_eps = half_eq.operator.eps, half_eq.operator.wall_eps
    eq = SectionPDE(grid, sv.MATERIAL, row["tan_theta"], eps=eps, wall_eps=wall_eps, velocity_scale=col["v_surf"])
    u, _ = steady_section(eq)
    rows = u.reshape(grid.shape)
    half = u_half.reshape(ny, nz)
    scale = np.abs(half).max()
    assert np.abs(rows[:ny] - half).max() <= 1e-8 * scale
    assert np.abs(rows[::-1][:ny] - half).max() <= 1e-8 * scale  # and the far half its mirror image
    assert eq.flux(u) == pytest.approx(q, rel=1e-8)


def test_even_and_wall_extrapolations_are_exact_on_their_polynomials():
    y = np.array([0.3, 0.9, 2.0, 3.1, 4.4])
    even = 2.5 - 0.7 * (y - 5.0) ** 2
    assert sv.even_centre(y, even, 5.0) == pytest.approx(2.5, rel=1e-14)
    assert sv.wall_value(y, 1.25 + 0.4 * y) == pytest.approx(1.25, rel=1e-14)


def test_richardson_recovers_the_limit_and_order_of_a_power_sequence():
    values = [3.0 + 0.5 * 2.0 ** (-1.7 * k) for k in range(4)]
    fit = sv.richardson(values, 2.0)
    assert fit["order"] == pytest.approx(1.7, rel=1e-10)
    assert fit["value"] == pytest.approx(3.0, rel=1e-13)
    oscillating = sv.richardson([1.0, 1.1, 1.05], 2.0)
    assert np.isnan(oscillating["order"]) and oscillating["error"] == pytest.approx(0.05)
