r"""What a section run reports at each stored time (:data:`FIELDS`), from the field u(y, z) on its grid.

For a state u of a :class:`~heaptransient.section.heap.HeapSectionPDE` (W_g the span of
its grid, W or W/2):

- ``v_surf``, ``h``: the surface velocity V_surf(y) (each y-column extrapolated to z = 0,
  :meth:`~heaptransient.section.grid.SectionGrid.surface_values`) and the flowing depth h(y)
  (:meth:`~heaptransient.section.model.SectionPDE.flowing_depths`: from the velocity,
  h = 2 z(5 %) − z(20 %) of the local V_surf, :mod:`heaptransient.section.flowing_depth`; the
  definition that converges as ε → 0) on the centre line y = W/2: both are even about it, so
  :math:`a + b\,s^2` (s = y − W/2) through the two y-columns nearest it on one side gives the
  value there to :math:`O(\Delta y^4)` relative to the curvature
  (:func:`heaptransient.section.across.centre_value`; a cell centred on it gives its own value);
- ``v_wall``, ``h_wall``: the same at the wall y = 0, extrapolated linearly in y from the two
  wall columns (:func:`heaptransient.section.across.wall_value`, the column's rule at the surface; a depth extrapolated
  across the step where flow sets in, 0 in one column and deep in the next, is kept within the
  layer [0, D]); ``v_wall`` is the
  wall's slip velocity at the surface, 0 on a no-slip wall (its condition, not an
  extrapolation);
- ``h_yield``, ``h_yield_wall``: the regularised yield surface |τ| = μs P
  (:meth:`~heaptransient.section.model.SectionPDE.yield_depths`) on the centre line and at the
  wall, as ``h``: the column's ``h`` is this stress criterion, so these are what a column run
  on the same grid and ε compares with; they drift with ε (in the creeping bed |τ|/P hovers
  near μs), so they are not the flowing depth;
- ``q``: the width-averaged flux :math:`\frac{1}{W_g}\iint u\,dy\,dz` (midpoint rule);
- ``kinetic_energy``: :math:`\frac{1}{2W_g}\iint\phi u^2\,dy\,dz`, per unit width as the column's;
- ``gravity_power``, ``bulk_dissipation``, ``wall_dissipation``: the terms of
  :meth:`~heaptransient.section.operator.SectionOperator.power` per unit width (gravity −
  bulk − wall = Σ u F(u)/W_g: the discrete budget :math:`dE/dt` = gravity power −
  dissipation holds exactly); ``dissipation`` their sum, ``wall_share`` the wall's part
  of it (0 when nothing dissipates). The wall term is the Coulomb walls' sliding friction: a
  no-slip wall does no work (u = 0 there), its drag is the shear of the wall layer, in the bulk;
- ``residual``: :meth:`~heaptransient.section.model.SectionPDE.force_residual`, the
  column's residual with areas for widths.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from heaptransient.section.across import centre_value, wall_value

__all__ = [
    "FIELDS",
    "centre_value",
    "diagnose",
    "diagnose_rows",
    "diagnose_state",
    "profiles_across",
    "section_scalars",
    "wall_value",
]

FIELDS = (
    "v_surf",
    "q",
    "h",
    "v_wall",
    "h_wall",
    "h_yield",
    "h_yield_wall",
    "kinetic_energy",
    "dissipation",
    "bulk_dissipation",
    "wall_dissipation",
    "wall_share",
    "gravity_power",
    "residual",
)
"""The diagnostics of every stored state of a section run (the column's names first where they mean the same)."""


def profiles_across(eq: Any, u: npt.ArrayLike, yield_depths: Any = None) -> dict[str, np.ndarray]:
    """V_surf(y), the flowing depth h(y) and the yield surface h_yield(y) at the cell centres y_j of state u.

    ``yield_depths`` (default ``eq.yield_depths``) gives h_yield(y): the non-local section's is its static depth.
    """
    v = np.asarray(u, dtype=float).ravel()
    depths = eq.yield_depths if yield_depths is None else yield_depths
    return {
        "y": np.array(eq.grid.y_centres),
        "v_surf": eq.surface_velocity(v),
        "h": eq.flowing_depths(v),
        "h_yield": depths(v),
    }


def diagnose_state(eq: Any, u: npt.ArrayLike) -> dict[str, float]:
    """All scalar diagnostics (:data:`FIELDS`) of one state u of the section ``eq``."""
    v = np.asarray(u, dtype=float).ravel()
    return section_scalars(eq.grid, eq.phi, v, profiles_across(eq, v), eq.operator.power(v), eq.flux(v), eq.residual(v))


def section_scalars(
    grid: Any,
    phi: float,
    v: np.ndarray,
    across: dict[str, np.ndarray],
    power: dict[str, float],
    flux: float,
    residual: float,
) -> dict[str, float]:
    """:data:`FIELDS` from a state's field u (flat), its profiles across (:func:`profiles_across`'s keys),
    its energy terms (``gravity``, ``bulk``, ``wall``), flux and residual: what either law's section reports."""
    span = grid.span
    gravity, bulk = power["gravity"] / span, power["bulk"] / span
    wall = power["wall"] / span + 0.0  # no Coulomb wall: −0.0 becomes 0
    dissipation = bulk + wall
    noslip = grid.wall == "noslip"
    depth = grid.depth.depth

    def layer(
        value: float,
    ) -> float:  # the extrapolated depth of a step across y (the onset of flow) stays in the layer
        return min(max(value, 0.0), depth)

    return {
        "v_surf": centre_value(grid, across["v_surf"]),
        "q": flux,
        "h": layer(centre_value(grid, across["h"])),
        "v_wall": 0.0 if noslip else wall_value(grid, across["v_surf"]),
        "h_wall": layer(wall_value(grid, across["h"])),
        "h_yield": layer(centre_value(grid, across["h_yield"])),
        "h_yield_wall": layer(wall_value(grid, across["h_yield"])),
        "kinetic_energy": 0.5 * phi * float(np.sum(grid.areas.ravel() * v * v)) / span,
        "dissipation": dissipation,
        "bulk_dissipation": bulk,
        "wall_dissipation": wall,
        "wall_share": wall / dissipation if dissipation > 0 else 0.0,
        "gravity_power": gravity,
        "residual": residual,
    }


def diagnose(eq: Any, u: npt.ArrayLike, t: float = 0.0) -> dict[str, float]:
    """:func:`diagnose_state` with the signature of the column's :func:`heaptransient.run.diagnostics.diagnose`."""
    return diagnose_state(eq, u)


def diagnose_rows(eq: Any, profiles: npt.ArrayLike, times: Sequence[float] = ()) -> dict[str, np.ndarray]:
    """:func:`diagnose_state` of every stored state (rows of ``profiles``), as arrays keyed by :data:`FIELDS`."""
    rows = [diagnose_state(eq, u) for u in np.asarray(profiles, dtype=float).reshape(-1, eq.grid.cells)]
    return {key: np.array([row[key] for row in rows], dtype=float) for key in FIELDS}
