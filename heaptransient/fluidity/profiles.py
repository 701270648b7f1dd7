r"""Diagnostics of a velocity profile in depth that the fluidity law makes finite: the surface shear rate, the creep length.

Both geometries read them off a profile u(z) at the cell centres (the fluidity column's, or the
section's centre line):

- :func:`surface_shear`: |∂u/∂z| at z = 0 from the shear rates on the two shallowest faces,
  extrapolated linearly to the surface (the local law's is 0 there; a Neumann surface for g
  gives the non-local law's tan θ g(0));
- :func:`decay_length`: the creep tail's local decay length :math:`-1/(d\ln u/dz)` at a depth,
  from a quadratic through ln u at the four nearest cell centres (inf where u ≤ 0 there or
  does not decay).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt


def surface_shear(gamma: npt.ArrayLike, faces: np.ndarray) -> float | np.ndarray:
    """|γ| extrapolated to z = 0 from faces 1 and 2 (``gamma`` on faces 1..N along the last axis; ``faces`` 0..N)."""
    gam = np.abs(np.asarray(gamma, dtype=float))
    z1, z2 = faces[1], faces[2]
    out = gam[..., 0] - (gam[..., 1] - gam[..., 0]) * z1 / (z2 - z1)
    return float(out) if np.ndim(out) == 0 else out


def decay_length(z: np.ndarray, u: npt.ArrayLike, depth: float) -> float:
    """−1/(d ln u/dz) at ``depth`` from u at the centres ``z`` (module docstring)."""
    u = np.asarray(u, dtype=float)
    near = np.sort(np.argsort(np.abs(z - depth))[:4])
    if np.any(u[near] <= 0):
        return math.inf
    coef = np.polyfit(z[near] - depth, np.log(u[near]), 2)
    slope = coef[1]
    return math.inf if slope >= 0 else float(-1.0 / slope)
