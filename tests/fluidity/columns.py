"""Fluidity columns shared by the fluidity tests."""

import math

import numpy as np

from heaptransient.column.grid import DepthGrid
from heaptransient.config.scene import Material
from heaptransient.fluidity.model import FluidityColumnPDE, column_effects
from heaptransient.fluidity.operator import FluidityOperator
from heaptransient.theory.fluidity import FluidityLaw

MATERIAL = Material()
A = 0.48


def operator(grid, tan_theta, width=None, a=A, floor=1e-12, wall_eps=1e-9, variant="linear", **kwargs):
    """The operator of a column on ``grid`` at tan θ (walls when ``width``)."""
    m = MATERIAL
    effects = column_effects(grid, m.phi, tan_theta, m.mu_w, width, wall_eps)
    law = FluidityLaw.from_material(m, a, variant)
    return FluidityOperator(grid, m.phi, tan_theta, law, floor, effects, **kwargs)


def local_fluidity(grid, tan_theta, width=None, variant="linear"):
    """The local law's g at the cell centres under the static stress ratio μ(z)."""
    m = MATERIAL
    z = grid.centres
    mu = tan_theta - (0.0 if width is None else m.mu_w * z / width)
    p = m.phi * math.cos(math.atan(tan_theta)) * z
    return FluidityLaw.from_material(m, A, variant).local_fluidity(mu, p)


def heap(cells=120, width=57.0, tan_theta=0.4663, depth=60.0, t0=1.0, mapping="quadratic", seed=1e-3, **kwargs):
    """A pile between walls, from rest with a seed of fluidity (the local law's g plus ``seed``)."""
    grid = DepthGrid(depth, cells, mapping)
    op = operator(grid, tan_theta, width, **kwargs)
    g0 = local_fluidity(grid, tan_theta, width) + seed
    return FluidityColumnPDE(op, t0, np.zeros(cells), g0, velocity_scale=2.5, fluidity_scale=0.3)


def incline(height, tan_theta, cells=32, t0=1.0, seed=1e-4, **kwargs):
    """A layer of ``height`` on a rigid rough bottom without walls, at rest with a uniform seed of fluidity."""
    grid = DepthGrid(height, cells, "uniform", rigid_bottom=True)
    op = operator(grid, tan_theta, None, **kwargs)
    return FluidityColumnPDE(op, t0, np.zeros(cells), np.full(cells, seed), velocity_scale=1.0, fluidity_scale=0.1)
