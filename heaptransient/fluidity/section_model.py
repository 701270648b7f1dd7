r"""The py-pde PDE of the non-local fluidity law in the cross-channel section, in the form the solvers step.

:math:`M\dot y = F(y)` for :math:`y = (u, g)` on a :class:`~heaptransient.section.grid.SectionGrid`
(the force and its Jacobian: :mod:`heaptransient.fluidity.section_operator`), with
:math:`M = \mathrm{diag}(\phi\,\Delta y_j\Delta z_i,\; t_0\,\Delta y_j\Delta z_i)`: every cell row is
:math:`\Delta y_j` times the fluidity column's, so a y-uniform section without wall stress steps
exactly as the column on the same z-grid. The state is a :class:`pde.FieldCollection` [u, g] on
the section's py-pde grid; the protocol, the creep tail's error scales, the residual and the steady
state (pseudo-transient continuation) are :class:`~heaptransient.fluidity.state.FluidityState`'s,
the column's; ``solver="heap-fluidity"`` steps it (SuperLU on the 5-point blocks).

Diagnostics (methods on state arrays): V_surf(y) and its centre-line and wall values
(:mod:`heaptransient.section.across`), the width-averaged flux q, the flowing depth h(y) from the
velocity (:mod:`heaptransient.section.flowing_depth`), the static depth (μ = μs) per y-column, the
surface shear rate per y-column and on the centre line, the centre-line profile u(z) and the creep
tail's decay length on it (:mod:`heaptransient.fluidity.profiles`, the column's), and the energy
budget (:meth:`~heaptransient.fluidity.section_operator.SectionFluidityOperator.power`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heaptransient.fluidity.profiles import decay_length, surface_shear
from heaptransient.fluidity.section_operator import SectionFluidityOperator
from heaptransient.fluidity.state import CREEP_RESOLUTION, FluidityState
from heaptransient.section.across import centre_value, wall_value
from heaptransient.section.flowing_depth import flowing_depths
from heaptransient.section.grid import SectionGrid
from heaptransient.section.heap import continuation_eps
from heaptransient.tools.crossings import first_fall

WALL_EPS_FACTOR = 10.0
"""The steady section's uε ladder steps down by this factor (1e-3, 1e-4, 1e-5 to the default uε).

By 100 (the local section's γ̇ε ladder) the step from 1e-3 to 1e-5 stalled on a thick fast layer
(W* = 57, 30.90°, a 152 d grid: the pseudo-time step cycled between h = 25.6, accepted without
change, and 102, failed, for 300 steps); by 10 the same solve takes 29 steps, 3.4 s."""
CREEP_BELOW = 5.0
"""The creep length is read this many d below the centre line's flowing depth (the column's: 5 d below h)."""

_compiled_sources_checked = False


def section_fluidity_sources() -> list[Any]:
    """The modules whose compiled code the section's fluidity kernel inlines: the column fluidity's, the section's and its own."""
    from heaptransient.fluidity import section_operator
    from heaptransient.fluidity.model import fluidity_sources
    from heaptransient.section.model import section_sources

    return [*fluidity_sources(), *section_sources(), section_operator]


def _check_compiled_sources() -> None:
    """Once per process: recompile the cached kernel if one of its sources changed (:mod:`heaptransient.column.freshness`)."""
    global _compiled_sources_checked
    if not _compiled_sources_checked:
        _compiled_sources_checked = True
        from heaptransient.column import freshness
        from heaptransient.fluidity import section_operator

        sources = section_fluidity_sources()
        freshness.refresh("section-fluidity", sources, freshness.cached_functions([section_operator]))


class SectionFluidityPDE(FluidityState):
    """The fluidity law in the cross-channel section under a fixed surface (module docstring).

    Parameters
    ----------
    operator : the :class:`~heaptransient.fluidity.section_operator.SectionFluidityOperator`
    t0 : the fluidity's time scale (in √(d/g))
    u0, g0 : initial velocities and fluidities, shape (N_y, N_z) or flat
    velocity_scale, fluidity_scale : references of the error control (V_surf and g at the surface)
    """

    def __init__(
        self,
        operator: SectionFluidityOperator,
        t0: float,
        u0: Any,
        g0: Any,
        *,
        velocity_scale: float = 1.0,
        fluidity_scale: float = 1.0,
        creep_resolution: float = CREEP_RESOLUTION,
    ) -> None:
        _check_compiled_sources()
        self.grid: SectionGrid = operator.grid
        grid = self.grid
        super().__init__(
            operator, t0, u0, g0, measure=grid.areas.ravel(), total=grid.span * grid.depth.depth, shape=grid.shape,
            field_grid=grid.field_grid, depth=grid.depth.depth, velocity_scale=velocity_scale,
            fluidity_scale=fluidity_scale, creep_resolution=creep_resolution, what="section's fluidity state",
        )  # fmt: skip
        self.operator: SectionFluidityOperator = operator
        self.tan_theta = operator.tan_theta

    def steady_state(
        self, y0: np.ndarray | None = None, tol: float = 1e-11, max_steps: int = 300
    ) -> tuple[np.ndarray, dict]:
        """The steady (u, g) (:meth:`FluidityState.steady_state`); from rest between Coulomb walls continued in uε.

        The walls' regularised sign is as sharp as uε (1e-7 by default): from the initial state the
        pseudo-time continuation did not converge in 300 steps at W* = 57 (200 × 6 cells at 25.08°),
        but does in a few from the steady state at a coarser uε — as the local section continues in
        γ̇ε (:func:`heaptransient.section.heap.continuation_eps`, its ladder from 1e-3 down, here by
        factors of :data:`WALL_EPS_FACTOR`). Counts are summed over the ladder. With ``y0`` no continuation.
        """
        if y0 is not None or self.grid.wall != "coulomb" or self.operator.mu_w == 0.0:
            return super().steady_state(y0, tol, max_steps)
        y = np.concatenate([self._u0, self._g0])
        total: dict[str, int] = {}
        for eps in continuation_eps(self.operator.wall_eps, WALL_EPS_FACTOR):
            op = self.operator if eps == self.operator.wall_eps else self.operator.with_wall_eps(eps)
            y, info = self._steady(op, y, tol, max_steps)
            total = {key: total.get(key, 0) + info[key] for key in info}
        return y, total

    def _first_step(self, flow_time: float) -> float:
        """A tenth of the shorter of the flow-through time and t0, the fluidity's own time scale.

        A first step of a tenth of the flow-through time alone (2.2 t0 at W* = 57, 25°) drove g negative
        (−0.29) in the flowing layer, where g < 0 then grows (S = α g with α > 0): the continuation stalled
        on some slopes and not on others a round-off away.
        """
        return 0.1 * min(flow_time, self.t0)

    # ------------------------------------------------------------ fields
    def velocity(self, y: np.ndarray) -> np.ndarray:
        """u(y, z), shape (N_y, N_z)."""
        return self.split(y)[0].reshape(self.grid.shape)

    def fluidity(self, y: np.ndarray) -> np.ndarray:
        """g(y, z), shape (N_y, N_z)."""
        return self.split(y)[1].reshape(self.grid.shape)

    # ------------------------------------------------------------ diagnostics
    def flux(self, y: np.ndarray) -> float:
        r"""Width-averaged flux :math:`q = \frac{1}{W_g}\iint u\,dy\,dz` (W_g the grid's span)."""
        return self.grid.flux(self.velocity(y))

    def surface_velocity(self, y: np.ndarray) -> np.ndarray:
        """V_surf(y) at the cell centres y_j (each y-column extrapolated to z = 0, the column's rule)."""
        return self.grid.surface_values(self.velocity(y))

    def centre_surface_velocity(self, y: np.ndarray) -> float:
        """V_surf on the centre line y = W/2 (:func:`heaptransient.section.across.centre_value`)."""
        return float(centre_value(self.grid, self.surface_velocity(y)))

    def wall_surface_velocity(self, y: np.ndarray) -> float:
        """V_surf at the wall y = 0: the Coulomb wall's slip (extrapolated in y), 0 on a no-slip wall."""
        if self.grid.wall == "noslip":
            return 0.0
        return float(wall_value(self.grid, self.surface_velocity(y)))

    def flowing_depths(self, y: np.ndarray) -> np.ndarray:
        """h(y): the flowing depth of each y-column from its velocity (:mod:`heaptransient.section.flowing_depth`)."""
        u, depth = self.velocity(y), self.grid.depth
        return flowing_depths(depth.centres, u, self.surface_velocity(y), depth.depth)

    def centre_flowing_depth(self, y: np.ndarray) -> float:
        """h on the centre line (within the layer [0, D])."""
        return min(max(float(centre_value(self.grid, self.flowing_depths(y))), 0.0), self.grid.depth.depth)

    def wall_flowing_depth(self, y: np.ndarray) -> float:
        """h at the wall (extrapolated in y from the two wall columns; within the layer [0, D])."""
        return min(max(float(wall_value(self.grid, self.flowing_depths(y))), 0.0), self.grid.depth.depth)

    def static_depths(self, y: np.ndarray) -> np.ndarray:
        """Per y-column the depth where μ = |τ̄|/P first falls to μs below the surface (linear between centres;
        :func:`~heaptransient.tools.crossings.first_fall`: the top of the static bed, whatever the bed below does)."""
        mu = self.operator.friction(y).reshape(self.grid.shape)
        return first_fall(self.grid.depth.centres, mu, self.operator.law.mu_s)

    def surface_shear_rates(self, y: np.ndarray) -> np.ndarray:
        """|∂u/∂z| at z = 0 per y-column: the shear rates of the two shallowest z-faces, extrapolated (the column's rule)."""
        return np.asarray(surface_shear(self.operator.shear_rates(y), self.grid.depth.faces))

    def centre_surface_shear_rate(self, y: np.ndarray) -> float:
        """The surface shear rate on the centre line (where ∂u/∂y = 0: |∇u| = |∂u/∂z|)."""
        return float(centre_value(self.grid, self.surface_shear_rates(y)))

    def centre_profile(self, y: np.ndarray) -> np.ndarray:
        """u(z) on the centre line at the depth centres (:func:`~heaptransient.section.across.centre_value` per depth)."""
        return np.asarray(centre_value(self.grid, self.velocity(y)))

    def creep_length(self, y: np.ndarray, below: float = CREEP_BELOW) -> float:
        """The creep tail's decay length −1/(d ln u/dz) on the centre line ``below`` d under its flowing depth.

        :func:`heaptransient.fluidity.profiles.decay_length` of :meth:`centre_profile`; inf where nothing
        creeps there (u ≤ 0, or the depth lies beyond the grid).
        """
        depth = self.centre_flowing_depth(y) + below
        if not 0.0 < depth < self.grid.depth.depth:
            return math.inf
        return decay_length(self.grid.depth.centres, self.centre_profile(y), depth)

    def power(self, y: np.ndarray) -> dict[str, float]:
        """The energy budget's terms (gravity power, bulk and wall dissipation) of the operator."""
        return self.operator.power(y)
