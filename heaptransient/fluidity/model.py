r"""The py-pde PDE of the non-local fluidity column, in the form the column's solvers step.

:math:`M\dot y = F(y)` for :math:`y = (u, g)` on a :class:`~heaptransient.column.grid.DepthGrid`
(the force and its Jacobian: :mod:`heaptransient.fluidity.operator`), with
:math:`M = \mathrm{diag}(\phi\Delta z_i,\; t_0\Delta z_i)`. :class:`FluidityColumnPDE` implements
:class:`heaptransient.solvers.protocol.Column` for a fixed surface; ``solver="heap-fluidity"``
(:class:`FluiditySolver`, the sparse configuration of the column's step controller) steps it
with TR-BDF2 or backward Euler, and :meth:`FluidityColumnPDE.steady_state` finds its steady state by
pseudo-transient continuation (:func:`heaptransient.solvers.sparse.pseudo_transient_steady`).

The protocol, the error scales of the creep tail, the residual and the steady state are the
(u, g) state's of either geometry (:mod:`heaptransient.fluidity.state`); here are what is the
column's: its grid, its operator and its diagnostics.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from heaptransient.fluidity.operator import FluidityOperator
from heaptransient.fluidity.profiles import decay_length, surface_shear
from heaptransient.fluidity.state import CREEP_RESOLUTION, FluidityState
from heaptransient.solvers.sparse import SparseSolver
from heaptransient.tools.crossings import first_fall

if TYPE_CHECKING:
    from heaptransient.column.effects import Effect
    from heaptransient.column.grid import DepthGrid
    from heaptransient.solvers.protocol import Column

__all__ = ["CREEP_RESOLUTION", "FluidityColumnPDE", "FluiditySolver", "column_effects", "fluidity_sources"]

_compiled_sources_checked = False


def fluidity_sources() -> list[Any]:
    """The modules whose compiled code the fluidity kernel inlines: the column's (its u-row effects and assembler) and its own."""
    from heaptransient.column import freshness
    from heaptransient.fluidity import operator

    return [*freshness.column_sources(), operator]


def _check_compiled_sources() -> None:
    """Once per process: recompile the cached fluidity kernel if one of its sources changed."""
    global _compiled_sources_checked
    if not _compiled_sources_checked:
        _compiled_sources_checked = True
        from heaptransient.column import freshness
        from heaptransient.fluidity import operator

        freshness.refresh("fluidity", fluidity_sources(), freshness.cached_functions([operator]))


class FluidityColumnPDE(FluidityState):
    """The fluidity column under a fixed surface (module docstring; the protocol and the steady state:
    :class:`~heaptransient.fluidity.state.FluidityState`).

    Parameters
    ----------
    operator : the column's :class:`~heaptransient.fluidity.operator.FluidityOperator`
    t0 : the fluidity's time scale (in √(d/g))
    u0, g0 : initial velocities and fluidities (cell values)
    velocity_scale, fluidity_scale : references of the error control (V_surf and g at the surface)
    """

    def __init__(
        self,
        operator: FluidityOperator,
        t0: float,
        u0: np.ndarray,
        g0: np.ndarray,
        *,
        velocity_scale: float = 1.0,
        fluidity_scale: float = 1.0,
        creep_resolution: float = CREEP_RESOLUTION,
    ) -> None:
        _check_compiled_sources()
        self.grid: DepthGrid = operator.grid
        grid = self.grid
        super().__init__(
            operator, t0, u0, g0, measure=grid.widths, total=grid.depth, shape=(grid.cells,),
            field_grid=grid.field_grid, depth=grid.depth, velocity_scale=velocity_scale,
            fluidity_scale=fluidity_scale, creep_resolution=creep_resolution, what="fluidity column",
        )  # fmt: skip
        self.operator: FluidityOperator = operator

    # ------------------------------------------------------------ diagnostics
    def flux(self, y: np.ndarray) -> float:
        r""":math:`q = \int u\,dz`."""
        return float(np.dot(self.grid.widths, np.asarray(y).ravel()[: self.grid.cells]))

    def surface_velocity(self, y: np.ndarray) -> float:
        """V_surf: u extrapolated to z = 0 (the column's rule)."""
        return float(self.grid.surface_value(self.split(y)[0]))

    def surface_shear_rate(self, y: np.ndarray) -> float:
        """|∂u/∂z| at z = 0: γ̇ = μ g on the two shallowest faces, extrapolated linearly to the surface."""
        u, g = self.split(y)
        return float(surface_shear(self.operator.faces(u, g)["gamma"], self.grid.faces))

    def static_depth(self, y: np.ndarray) -> float:
        """The depth where μ = |τ|/P first falls to μs below the surface (linear between cell centres): the local law's yield depth.

        In a steady heap it is W (tan θ − μs)/μw whatever A (statics sets μ(z)); below it the layer creeps.
        (:func:`~heaptransient.tools.crossings.first_fall`, as the section's static depth.)
        """
        mu = self.operator.friction(np.asarray(y).ravel())
        return float(first_fall(self.grid.centres, mu, self.operator.law.mu_s)[0])

    def decay_length(self, y: np.ndarray, depth: float) -> float:
        """−1/(d ln u/dz) at ``depth`` (:func:`heaptransient.fluidity.profiles.decay_length`; inf where u ≤ 0)."""
        return decay_length(self.grid.centres, self.split(y)[0], depth)


class FluiditySolver(SparseSolver):
    """``solver="heap-fluidity"``: adaptive Newton–TR-BDF2 / backward Euler on a fluidity state
    (:class:`FluidityColumnPDE`, or the section's :class:`~heaptransient.fluidity.section_model.SectionFluidityPDE`)."""

    name = "heap-fluidity"

    def check_column(self, pde: Column) -> None:
        if not isinstance(pde, FluidityState):
            raise TypeError(
                f"solver {self.name!r} steps a fluidity state: a heaptransient.fluidity.model.FluidityColumnPDE "
                "or a heaptransient.fluidity.section_model.SectionFluidityPDE"
            )


def column_effects(
    grid: DepthGrid, phi: float, tan_theta: float, mu_w: float, width: float | None, eps_u: float
) -> tuple[Effect, ...]:
    """Gravity and (with a width) the Coulomb walls of the column, set on the fixed surface at tan θ."""
    from heaptransient.column.effects import Gravity, SurfaceState, WallFriction

    theta = math.atan(tan_theta)
    effects: list[Effect] = [Gravity(grid, phi)]
    if width is not None:
        effects.append(WallFriction(grid, phi, mu_w, width, eps_u))
    for effect in effects:
        effect.reference = SurfaceState(1.0, 0.0, math.sin(theta), math.cos(theta))
        effect.cells = grid.cells
    return tuple(effects)
