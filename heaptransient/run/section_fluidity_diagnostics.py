r"""Diagnostics of the non-local section (``model=section rheology=nonlocal``), state by state.

For a state y = (u, g) of a :class:`~heaptransient.fluidity.section_heap.HeapSectionFluidityPDE`: the
section's fields (:data:`heaptransient.run.section_diagnostics.FIELDS`, with the same meanings and
the same centre-line and wall rules, :func:`~heaptransient.run.section_diagnostics.section_scalars`)
— ``h`` the flowing depth from the velocity, ``h_yield`` and ``h_yield_wall`` the static depth, the
deepest depth where μ = |τ̄|/P reaches μs
(:meth:`~heaptransient.fluidity.section_model.SectionFluidityPDE.static_depths`: the yield surface
of the local law, below which the non-local layer creeps) — and the fluidity column's non-local ones
(:data:`heaptransient.run.fluidity_diagnostics.FIELDS`), on the centre line:

surface_shear_rate
    |∂u/∂z| at z = 0 on the centre line (finite with ∂g/∂z = 0 at the surface; 0 in the local law);
creep_length
    the creep tail's local decay length −1/(d ln u/dz) on the centre line
    :data:`~heaptransient.fluidity.section_model.CREEP_BELOW` d below its flowing depth h
    (:meth:`~heaptransient.fluidity.section_model.SectionFluidityPDE.creep_length`; inf where nothing creeps);
max_fluidity
    the largest g (√(g/d)) in the section: it decays to 0 in a layer that stops.

The energy terms are :meth:`~heaptransient.fluidity.section_operator.SectionFluidityOperator.power`'s
per unit width (gravity − bulk − wall = Σ u F^u/W_g: zero at a steady state).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from heaptransient.run import section_diagnostics

FIELDS = (*section_diagnostics.FIELDS, "surface_shear_rate", "creep_length", "max_fluidity")
"""The section's diagnostics and the non-local ones (the fluidity column's names)."""


def profiles_across(eq: Any, y: npt.ArrayLike) -> dict[str, np.ndarray]:
    """V_surf(y), the flowing depth h(y) and the static depth as h_yield(y) at the cell centres y_j of state y."""
    return section_diagnostics.profiles_across(eq, y, eq.static_depths)


def diagnose_state(eq: Any, y: npt.ArrayLike) -> dict[str, float]:
    """All diagnostics (:data:`FIELDS`) of one state y = (u, g) of the non-local section ``eq``."""
    state = np.asarray(y, dtype=float).ravel()
    u, g = eq.split(state)
    section = section_diagnostics.section_scalars(
        eq.grid, eq.phi, u, profiles_across(eq, state), eq.power(state), eq.flux(state), eq.residual(state)
    )
    return {
        **section,
        "surface_shear_rate": eq.centre_surface_shear_rate(state),
        "creep_length": eq.creep_length(state),
        "max_fluidity": float(np.max(g)),
    }


def diagnose(eq: Any, y: npt.ArrayLike, t: float = 0.0) -> dict[str, float]:
    """:func:`diagnose_state` with the signature of the column's :func:`heaptransient.run.diagnostics.diagnose` (the CSV rows)."""
    return diagnose_state(eq, y)


def diagnose_rows(eq: Any, profiles: npt.ArrayLike) -> dict[str, np.ndarray]:
    """:func:`diagnose_state` of every stored state (rows of (u, g) pairs), as arrays keyed by :data:`FIELDS`."""
    rows = [diagnose_state(eq, y) for y in np.asarray(profiles, dtype=float).reshape(-1, eq.cells)]
    return {key: np.array([row[key] for row in rows], dtype=float) for key in FIELDS}
