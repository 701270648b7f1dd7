"""Sections of the fluidity law shared by the fluidity tests."""

import numpy as np

from heaptransient.column.grid import DepthGrid
from heaptransient.fluidity.section_model import SectionFluidityPDE
from heaptransient.fluidity.section_operator import SectionFluidityOperator
from heaptransient.section.grid import SectionGrid
from heaptransient.theory.fluidity import FluidityLaw
from tests.fluidity.columns import MATERIAL

CASES = {
    "coulomb": {"wall": "coulomb", "symmetric": False},
    "coulomb half": {"wall": "coulomb", "symmetric": True},
    "no slip": {"wall": "noslip", "symmetric": False},
    "no slip half": {"wall": "noslip", "symmetric": True},
}
"""The side conditions (the kernel's branches): Coulomb or no-slip walls, with or without the symmetry plane."""


def operator(case, ny=5, nz=7, width=10.0, depth=20.0, tan_theta=0.45, mu_w=None, a=0.48, variant="linear",
             floor=1e-6, wall_eps=1e-2, mapping="quadratic", grading=0.3, **kwargs):  # fmt: skip
    """The section operator of ``case`` (a key of CASES)."""
    grid = SectionGrid(DepthGrid(depth, nz, mapping), width, ny, grading=grading, **CASES[case])
    law = FluidityLaw.from_material(MATERIAL, a, variant)
    mu_w = MATERIAL.mu_w if mu_w is None else mu_w
    return SectionFluidityOperator(grid, MATERIAL.phi, tan_theta, law, floor, mu_w, wall_eps, **kwargs)


def state(op, seed=1):
    """u sheared (γ̇ ≈ 0.15, at μ inside the saturating law's range for g ≈ 0.3) and varying across y; g ≈ 0.3; both perturbed."""
    rng = np.random.default_rng(seed)
    grid = op.grid
    y, z = grid.y_centres[:, None], grid.depth.centres[None, :]
    u = 0.15 * (grid.depth.depth - z) * (1.0 + 0.2 * np.sin(np.pi * (y + 1.0) / grid.width))
    u = u * (1.0 + 0.02 * rng.standard_normal(u.shape))
    g = 0.3 + 0.01 * rng.random(grid.shape)
    return np.concatenate([u.ravel(), g.ravel()])


def heap(case="coulomb half", ny=6, nz=40, width=20.0, depth=30.0, tan_theta=0.45, t0=1.0, seed=1e-3, **kwargs):
    """A walled pile (the section on a static bed) from rest with the local law's g plus ``seed`` in every y-column."""
    from tests.fluidity.columns import local_fluidity

    op = operator(case, ny=ny, nz=nz, width=width, depth=depth, tan_theta=tan_theta, floor=1e-12, wall_eps=1e-7,
                  **kwargs)  # fmt: skip
    g0 = local_fluidity(op.grid.depth, tan_theta, width) + seed
    return SectionFluidityPDE(
        op, t0, np.zeros(op.grid.shape), np.tile(g0, (ny, 1)), velocity_scale=1.0, fluidity_scale=0.3
    )
