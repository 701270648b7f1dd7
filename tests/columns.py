"""Columns and velocity profiles shared by the tests of the compiled kernels (test_kernels, test_stock_rhs)."""

import numpy as np

SCENES = {
    "pile": {},
    "plane": {"angle": 25.0, "bottom": 15.0},
    "no walls": {"width": None, "angle": 22.0, "bottom": 10.0},
    "uniform grid": {"grid": "uniform", "wall_eps": 1e-3},
}
"""Scene overrides covering the kernels' branches: walls or none, bottom, grid mapping."""


def profiles(eq, seed=0):
    """Rest, the closed form, and a rough profile with both signs of shear and velocity."""
    rng = np.random.default_rng(seed)
    scale = eq.velocity_scale
    return [np.zeros(eq.grid.cells), eq.closed_form(), scale * (rng.standard_normal(eq.grid.cells) + 0.3)]
