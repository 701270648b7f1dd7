r"""The py-pde PDE of the non-local fluidity column, in the form the column's solvers step.

:math:`M\dot y = F(y)` for :math:`y = (u, g)` on a :class:`~heaptransient.column.grid.DepthGrid`
(the force and its Jacobian: :mod:`heaptransient.fluidity.operator`), with
:math:`M = \mathrm{diag}(\phi\Delta z_i,\; t_0\Delta z_i)`. :class:`FluidityColumnPDE` implements
:class:`heaptransient.solvers.protocol.Column` for a fixed surface; ``solver="heap-fluidity"``
(:class:`FluiditySolver`, the sparse configuration of the column's step controller) steps it
with TR-BDF2 or backward Euler, and :meth:`FluidityColumnPDE.steady_state` finds its steady state by
pseudo-transient continuation (:func:`heaptransient.solvers.sparse.pseudo_transient_steady`).

The error control of the creep tail: below the flowing layer u and g decay by many decades
(Airy-like, :mod:`heaptransient.theory.fluidity`). An absolute tolerance atol·V would lose
them; the scales are therefore ``atol·V·creep_resolution + rtol·|u|`` (and the same for g with
its own reference), so that the tail is held to rtol relative accuracy down to
(atol/rtol)·``creep_resolution`` × the surface values (1e-8 at the defaults). Tighter, 1e-8, made
a run from rest fail at t = 0 (W* = 57 at 21.44°, 80 cells: every u = 0, an absolute scale of
1e-16 V no first step meets).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from pde import FieldCollection, PDEBase, ScalarField

from heaptransient.fluidity.operator import FluidityOperator
from heaptransient.solvers.protocol import FixedDrive
from heaptransient.solvers.sparse import SparseSolver, pseudo_transient_steady
from heaptransient.tools.crossings import deepest_crossing

if TYPE_CHECKING:
    from heaptransient.column.effects import Effect
    from heaptransient.column.grid import DepthGrid
    from heaptransient.solvers.protocol import Column, YieldProblem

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


CREEP_RESOLUTION = 1e-6
"""The absolute error scale of u and g relative to atol × their references (module docstring)."""


class FluidityColumnPDE(FixedDrive, PDEBase):
    """The fluidity column under a fixed surface (module docstring).

    Parameters
    ----------
    operator : the column's :class:`~heaptransient.fluidity.operator.FluidityOperator`
    t0 : the fluidity's time scale (in √(d/g))
    u0, g0 : initial velocities and fluidities (cell values)
    velocity_scale, fluidity_scale : references of the error control (V_surf and g at the surface)
    """

    explicit_time_dependence = False
    check_implementation = False
    monitor: Any = None
    solver_state: dict[str, Any] | None = None
    solver_info: dict[str, Any] | None = None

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
        super().__init__()
        _check_compiled_sources()
        if not t0 > 0:
            raise ValueError(f"t0 = {t0!r} must be > 0")
        self.operator, self.grid, self.t0 = operator, operator.grid, float(t0)
        n = self.grid.cells
        self.cells = 2 * n
        """Unknowns of the state (u and g on every cell)."""
        self.phi = operator.phi
        self.mass = np.concatenate([self.phi * self.grid.widths, self.t0 * self.grid.widths])
        self.velocity_scale, self.fluidity_scale = float(velocity_scale), float(fluidity_scale)
        self.creep_resolution = float(creep_resolution)
        self._u0, self._g0 = np.array(u0, dtype=float), np.array(g0, dtype=float)
        if self._u0.size != n or self._g0.size != n:
            raise ValueError(f"u0 and g0 need {n} values each (the grid's cells)")
        self._absolute = (
            np.concatenate([np.full(n, self.velocity_scale), np.full(n, self.fluidity_scale)]) * self.creep_resolution
        )
        self._body = self.operator.force(np.zeros(2 * n))[:n]

    # ------------------------------------------------------------ py-pde API
    @property
    def field_grid(self) -> Any:
        """The py-pde grid of both fields (ξ ∈ [0, 1])."""
        return self.grid.field_grid

    def make_state(self, u: np.ndarray | None = None, g: np.ndarray | None = None) -> FieldCollection:
        """A :class:`pde.FieldCollection` (u, g) of cell values (default: the initial ones)."""
        grid = self.field_grid
        return FieldCollection(
            [
                ScalarField(grid, np.array(self._u0 if u is None else u, dtype=float), label="u"),
                ScalarField(grid, np.array(self._g0 if g is None else g, dtype=float), label="g"),
            ]
        )

    def evolution_rate(self, state: FieldCollection, t: float = 0.0) -> FieldCollection:  # type: ignore[override]
        """dy/dt = M⁻¹ F(y) as fields (for py-pde's stock solvers)."""
        rate = self.operator.force(state.data.ravel()) / self.mass
        out = state.copy()
        out.data[...] = rate.reshape(state.data.shape)
        return out

    # ------------------------------------------------------ the solver protocol
    def pack(self, u: np.ndarray) -> np.ndarray:
        """y = (u, g), flat, from the collection's data (2, N)."""
        return np.array(u, dtype=float).ravel()

    def unpack_into(self, y: np.ndarray, u: np.ndarray) -> None:
        """The collection's data (2, N) from y."""
        u[...] = y.reshape(u.shape)

    def split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, g) of a state vector."""
        return self.operator.split(np.asarray(y).ravel())

    def rate(self, y: np.ndarray, t: float = 0.0, piece: int | None = None) -> np.ndarray:
        """F(y)."""
        return self.operator.force(y)

    def compiled(self, t: float = 0.0) -> Any:
        """No compiled assembler: the sparse solver calls the operator."""
        return None

    def error_scale(self, y0: np.ndarray, y1: np.ndarray | None, atol: float, rtol: float) -> np.ndarray:
        """atol·ref·creep_resolution + rtol·|y| per unknown (module docstring)."""
        mag = np.abs(y0) if y1 is None else np.maximum(np.abs(y0), np.abs(y1))
        return atol * self._absolute + rtol * mag

    def step_residual(self, y: np.ndarray, t: float, piece: int | None, rate: np.ndarray) -> float:
        """:meth:`force_residual` of the accepted state."""
        return self.force_residual(rate, y)

    def residual(self, y: np.ndarray, t: float = 0.0, piece: int | None = None) -> float:
        """Steady residual of y (:meth:`force_residual`)."""
        return self.force_residual(self.rate(y, t), y)

    def force_residual(self, rate: np.ndarray, y: np.ndarray | None = None) -> float:
        r"""The larger of the momentum imbalance relative to the weight (the column's
        :meth:`~heaptransient.column.model.ColumnPDE.force_residual`) and the fluidity's rate of change
        relative to the fluidity itself, :math:`\|F^g/\Delta z\| / \|g\|` (depth-weighted RMS norms):
        :math:`t_0\,|\dot g|/g`, so a layer whose fluidity decays or grows as
        :math:`e^{\sigma t}` has the residual :math:`t_0|\sigma|`, however small g has become
        (normalised by a fixed g, a slowly stopping layer would look steady). Without ``y`` (the state
        ``rate`` is of) the fluidity rows are measured against :attr:`fluidity_scale`.
        """
        n, widths, depth = self.grid.cells, self.grid.widths, self.grid.depth
        momentum = math.sqrt(float(np.dot(rate[:n] ** 2, 1.0 / widths)) / depth) / (self.phi * self.operator.sin)
        change = math.sqrt(float(np.dot(rate[n:] ** 2, 1.0 / widths)) / depth)
        if y is None:
            size = self.fluidity_scale
        else:
            g = np.ravel(y)[n:]
            size = math.sqrt(float(np.dot(widths, g * g)) / depth)
        fluidity = change / size if size > 0 else (0.0 if change == 0 else math.inf)
        return max(momentum, fluidity)

    def yield_problem(self) -> YieldProblem:
        """Not available: exact yield is a local-law scheme."""
        raise NotImplementedError("the exact-yield step is the local μ(I) column's; the fluidity column is regularised")

    def body_force(self, t: float = 0.0) -> np.ndarray:
        """Gravity (and forcing) on the u-rows."""
        return self._body

    # ------------------------------------------------------------ steady state
    def steady_state(
        self, y0: np.ndarray | None = None, tol: float = 1e-11, max_steps: int = 300
    ) -> tuple[np.ndarray, dict]:
        """The steady (u, g) from ``y0`` (default the initial state), by pseudo-transient continuation.

        Steady states do not depend on t0 (it only weighs the fluidity rows of the pseudo-time steps).
        """
        y = np.concatenate([self._u0, self._g0]) if y0 is None else np.array(y0, dtype=float).ravel()
        scale = np.concatenate(
            [np.full(self.grid.cells, self.velocity_scale), np.full(self.grid.cells, self.fluidity_scale)]
        )
        flow_time = self.grid.depth / self.velocity_scale
        return pseudo_transient_steady(
            self.operator, self.mass, y, scale, flow_time, tol, max_steps, what="fluidity column"
        )

    # ------------------------------------------------------------ diagnostics
    def flux(self, y: np.ndarray) -> float:
        r""":math:`q = \int u\,dz`."""
        return float(np.dot(self.grid.widths, np.asarray(y).ravel()[: self.grid.cells]))

    def surface_velocity(self, y: np.ndarray) -> float:
        """V_surf: u extrapolated to z = 0 (the column's rule)."""
        return float(self.grid.surface_value(self.split(y)[0]))

    def surface_shear_rate(self, y: np.ndarray) -> float:
        """|∂u/∂z| at z = 0: γ̇ = μ g on the two shallowest faces, extrapolated linearly to the surface."""
        op = self.operator
        u, g = self.split(y)
        gam = np.abs(op.faces(u, g)["gamma"])
        z1, z2 = self.grid.faces[1], self.grid.faces[2]
        return float(gam[0] - (gam[1] - gam[0]) * z1 / (z2 - z1))

    def static_depth(self, y: np.ndarray) -> float:
        """The deepest depth where μ = |τ|/P reaches μs (linear between cell centres): the local law's yield depth.

        In a steady heap it is W (tan θ − μs)/μw whatever A (statics sets μ(z)); below it the layer creeps.
        """
        mu = self.operator.friction(np.asarray(y).ravel())
        return float(deepest_crossing(self.grid.centres, mu, self.operator.law.mu_s)[0])

    def decay_length(self, y: np.ndarray, depth: float) -> float:
        """−1/(d ln u/dz) at ``depth``: a quadratic through ln u at the four nearest cell centres (inf where u ≤ 0)."""
        u, _ = self.split(y)
        z = self.grid.centres
        near = np.sort(np.argsort(np.abs(z - depth))[:4])
        if np.any(u[near] <= 0):
            return math.inf
        coef = np.polyfit(z[near] - depth, np.log(u[near]), 2)
        slope = coef[1]
        return math.inf if slope >= 0 else float(-1.0 / slope)


class FluiditySolver(SparseSolver):
    """``solver="heap-fluidity"``: adaptive Newton–TR-BDF2 / backward Euler on a :class:`FluidityColumnPDE`."""

    name = "heap-fluidity"

    def check_column(self, pde: Column) -> None:
        if not isinstance(pde, FluidityColumnPDE):
            raise TypeError(f"solver {self.name!r} steps a heaptransient.fluidity.model.FluidityColumnPDE")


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
