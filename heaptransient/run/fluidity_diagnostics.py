r"""Diagnostics of the non-local fluidity column (``rheology=nonlocal``), state by state.

The column's fields (:data:`heaptransient.run.diagnostics.FIELDS`: v_surf, q, h, kinetic
energy, dissipation, gravity power, residual) with the same meanings — ``h`` the static depth,
the deepest depth where μ = |τ|/P reaches μs (:meth:`~heaptransient.fluidity.model.FluidityColumnPDE.static_depth`;
the local law's yield depth, below which the layer creeps) — and the non-local ones:

surface_shear_rate
    |∂u/∂z| at z = 0 (finite with ∂g/∂z = 0 at the surface; 0 with g = 0 there, and in the local law);
creep_length
    the local decay length of the creep tail −1/(d ln u/dz) at :data:`CREEP_DEPTH` below h
    (:meth:`~heaptransient.fluidity.model.FluidityColumnPDE.decay_length`; inf where nothing creeps);
max_fluidity
    the largest g (√(g/d)): it decays to 0 in a layer that stops.

The dissipation is the power of the stress, :math:`\sum_k \tau_k\gamma_k\delta_k` over the faces, plus
the walls' (:meth:`heaptransient.column.effects.Effect.dissipation`): in a steady state it balances the
gravity power :math:`\phi\sin\theta\,q`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heaptransient.run.diagnostics import FIELDS as COLUMN_FIELDS

FIELDS = (*COLUMN_FIELDS, "surface_shear_rate", "creep_length", "max_fluidity")
CREEP_DEPTH = 5.0
"""The creep length is measured this many grain diameters below the static depth h."""


def diagnose(eq: Any, y: np.ndarray, t: float = 0.0) -> dict[str, float]:
    """All diagnostics (:data:`FIELDS`) of the state y = (u, g) of a :class:`~heaptransient.fluidity.model.FluidityColumnPDE`.

    With the signature of the column's :func:`heaptransient.run.diagnostics.diagnose` (the CSV
    rows of a run directory call it so); the state alone decides them, not the time ``t``.
    """
    y = np.asarray(y, dtype=float).ravel()
    u, g = eq.split(y)
    op, grid, phi = eq.operator, eq.grid, eq.phi
    faces = op.faces(u, g)
    bulk = float(np.sum(faces["tau"] * faces["gamma"] * op.spacing))  # τ γ = P γ²/g̃ ≥ 0
    walls = sum(e.dissipation(u) for e in op.effects if e.dissipative)
    q = eq.flux(y)
    h = eq.static_depth(y)
    depth = h + CREEP_DEPTH
    creep = eq.decay_length(y, depth) if 0 < h and depth < grid.depth else math.inf
    return {
        "v_surf": eq.surface_velocity(y),
        "q": q,
        "h": h,
        "kinetic_energy": 0.5 * phi * float(np.dot(grid.widths, u * u)),
        "dissipation": bulk + walls,
        "gravity_power": phi * op.sin * q,
        "residual": eq.residual(y),
        "surface_shear_rate": eq.surface_shear_rate(y),
        "creep_length": creep,
        "max_fluidity": float(np.max(g)),
    }


def diagnose_rows(eq: Any, profiles: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`diagnose` of every stored state (rows of (u, g) pairs)."""
    rows = [diagnose(eq, p) for p in profiles]
    return {key: np.array([row[key] for row in rows]) for key in FIELDS}
