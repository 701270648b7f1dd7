r"""The (u, g) state of the fluidity law as the solvers see it, on either geometry (column or section).

:math:`M\dot y = F(y)` for :math:`y = (u, g)`, the velocity and the fluidity at the cell
centres, with :math:`M = \mathrm{diag}(\phi\,m_c,\; t_0\,m_c)`, :math:`m_c` the measure of a cell
(Δz_i in the column, Δy_jΔz_i in the section). :class:`FluidityState` is what both geometries'
PDEs share: the :class:`heaptransient.solvers.protocol.Column` protocol for a fixed surface,
the state as a :class:`pde.FieldCollection` [u, g], the error scales of the creep tail, the
steady residual and the steady state by pseudo-transient continuation
(:func:`heaptransient.solvers.sparse.pseudo_transient_steady`). ``solver="heap-fluidity"``
(:class:`heaptransient.fluidity.model.FluiditySolver`) steps either.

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

from heaptransient.solvers.protocol import FixedDrive
from heaptransient.solvers.sparse import pseudo_transient_steady

if TYPE_CHECKING:
    from heaptransient.solvers.protocol import YieldProblem

CREEP_RESOLUTION = 1e-6
"""The absolute error scale of u and g relative to atol × their references (module docstring)."""


STEADY_RESIDUAL = 1e-6
"""A steady solve whose state has a larger :meth:`FluidityState.residual` is continued from it (:data:`POLISHES` times at most)."""
POLISHES = 3


def creep_scales(cells: int, velocity_scale: float, fluidity_scale: float, creep_resolution: float) -> np.ndarray:
    """The absolute error scale of each unknown of (u, g), ``cells`` of each: ref × ``creep_resolution`` (module docstring)."""
    return np.concatenate([np.full(cells, velocity_scale), np.full(cells, fluidity_scale)]) * creep_resolution


class FluidityState(FixedDrive, PDEBase):
    """The (u, g) state of the fluidity law under a fixed surface (module docstring).

    Parameters
    ----------
    operator : F(y) and its Jacobian (``force``, ``force_and_jacobian``, ``split``, ``phi``, ``sin``)
    t0 : the fluidity's time scale (in √(d/g))
    u0, g0 : initial velocities and fluidities (cell values, in the layout of ``shape``)
    measure : the cells' measures m_c, flat (Δz_i, or Δy_jΔz_i)
    total : the whole measure the residual's RMS norms divide by (the depth D, or span × D)
    shape : the layout of one field (N,) or (N_y, N_z); ``field_grid`` its py-pde grid
    depth : the grid's depth (the flow-through time D/V of the steady continuation)
    velocity_scale, fluidity_scale : references of the error control (V_surf and g at the surface)
    what : the state's name in a steady solve's failure
    """

    explicit_time_dependence = False
    check_implementation = False
    monitor: Any = None
    solver_state: dict[str, Any] | None = None
    solver_info: dict[str, Any] | None = None

    def __init__(
        self,
        operator: Any,
        t0: float,
        u0: Any,
        g0: Any,
        *,
        measure: np.ndarray,
        total: float,
        shape: tuple[int, ...],
        field_grid: Any,
        depth: float,
        velocity_scale: float = 1.0,
        fluidity_scale: float = 1.0,
        creep_resolution: float = CREEP_RESOLUTION,
        what: str = "fluidity state",
    ) -> None:
        super().__init__()
        if not t0 > 0:
            raise ValueError(f"t0 = {t0!r} must be > 0")
        self.operator, self.t0 = operator, float(t0)
        n = int(np.prod(shape))
        self.cells = 2 * n
        """Unknowns of the state (u and g on every cell)."""
        self.phi = operator.phi
        self._measure, self._total, self._shape, self._field_grid = np.ravel(measure), float(total), shape, field_grid
        self._depth, self._what = float(depth), what
        self.mass = np.concatenate([self.phi * self._measure, self.t0 * self._measure])
        self.velocity_scale, self.fluidity_scale = float(velocity_scale), float(fluidity_scale)
        self.creep_resolution = float(creep_resolution)
        self._u0, self._g0 = np.array(u0, dtype=float).ravel(), np.array(g0, dtype=float).ravel()
        if self._u0.size != n or self._g0.size != n:
            raise ValueError(f"u0 and g0 need {n} values each (the grid's cells)")
        self._absolute = creep_scales(n, self.velocity_scale, self.fluidity_scale, self.creep_resolution)
        self._body = self.operator.force(np.zeros(2 * n))[:n]

    # ------------------------------------------------------------ py-pde API
    @property
    def layer_depth(self) -> float:
        """The grid's depth D."""
        return self._depth

    @property
    def field_grid(self) -> Any:
        """The py-pde grid of both fields."""
        return self._field_grid

    def make_state(self, u: Any = None, g: Any = None) -> FieldCollection:
        """A :class:`pde.FieldCollection` (u, g) of cell values (default: the initial ones)."""
        grid, shape = self.field_grid, self._shape
        return FieldCollection(
            [
                ScalarField(grid, np.array(self._u0 if u is None else u, dtype=float).reshape(shape), label="u"),
                ScalarField(grid, np.array(self._g0 if g is None else g, dtype=float).reshape(shape), label="g"),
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
        """y = (u, g), flat, from the collection's data (2, …)."""
        return np.array(u, dtype=float).ravel()

    def unpack_into(self, y: np.ndarray, u: np.ndarray) -> None:
        """The collection's data (2, …) from y."""
        u[...] = y.reshape(u.shape)

    def split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, g) of a state vector, flat."""
        return self.operator.split(np.asarray(y).ravel())  # type: ignore[no-any-return]

    def rate(self, y: np.ndarray, t: float = 0.0, piece: int | None = None) -> np.ndarray:
        """F(y)."""
        return self.operator.force(y)  # type: ignore[no-any-return]

    def compiled(self, t: float = 0.0) -> Any:
        """No compiled assembler: the sparse solver calls the operator."""
        return None

    def error_scale(self, y0: np.ndarray, y1: np.ndarray | None, atol: float, rtol: float) -> np.ndarray:
        """atol·ref·creep_resolution + rtol·|y| per unknown (module docstring)."""
        mag = np.abs(y0) if y1 is None else np.maximum(np.abs(y0), np.abs(y1))
        return atol * self._absolute + rtol * mag  # type: ignore[no-any-return]

    def step_residual(self, y: np.ndarray, t: float, piece: int | None, rate: np.ndarray) -> float:
        """:meth:`force_residual` of the accepted state."""
        return self.force_residual(rate, y)

    def residual(self, y: np.ndarray, t: float = 0.0, piece: int | None = None) -> float:
        """Steady residual of y (:meth:`force_residual`)."""
        return self.force_residual(self.rate(y, t), y)

    def force_residual(self, rate: np.ndarray, y: np.ndarray | None = None) -> float:
        r"""The larger of the momentum imbalance relative to the weight and the fluidity's rate of change
        relative to the fluidity itself.

        Momentum: :math:`\sqrt{\sum F_u^2/m_c\,/\,m}/(\phi\sin\theta)` (m the whole measure: the column's
        :meth:`~heaptransient.column.model.ColumnPDE.force_residual`, and the section's with areas for
        widths). Fluidity: :math:`\|F^g/m_c\| / \|g\|` (measure-weighted RMS norms), i.e.
        :math:`t_0\,|\dot g|/g`, so a layer whose fluidity decays or grows as :math:`e^{\sigma t}` has the
        residual :math:`t_0|\sigma|`, however small g has become (normalised by a fixed g, a slowly
        stopping layer would look steady). Without ``y`` (the state ``rate`` is of) the fluidity rows are
        measured against :attr:`fluidity_scale`.
        """
        n, measure, total = self._measure.size, self._measure, self._total
        momentum = math.sqrt(float(np.dot(rate[:n] ** 2, 1.0 / measure)) / total) / (self.phi * self.operator.sin)
        change = math.sqrt(float(np.dot(rate[n:] ** 2, 1.0 / measure)) / total)
        if y is None:
            size = self.fluidity_scale
        else:
            g = np.ravel(y)[n:]
            size = math.sqrt(float(np.dot(measure, g * g)) / total)
        fluidity = change / size if size > 0 else (0.0 if change == 0 else math.inf)
        return max(momentum, fluidity)

    def yield_problem(self) -> YieldProblem:
        """Not available: exact yield is a local-law scheme."""
        raise NotImplementedError("the exact-yield step is the local μ(I) column's; the fluidity law is regularised")

    def body_force(self, t: float = 0.0) -> np.ndarray:
        """Gravity (and forcing) on the u-rows."""
        return self._body

    # ------------------------------------------------------------ steady state
    def steady_state(
        self, y0: np.ndarray | None = None, tol: float = 1e-11, max_steps: int = 300
    ) -> tuple[np.ndarray, dict]:
        """The steady (u, g) from ``y0`` (default the initial state), by pseudo-transient continuation.

        Steady states do not depend on t0 (it only weighs the fluidity rows of the pseudo-time steps).
        The continuation's Newton stops on a small damped update; where the state it returns still has
        a steady residual above :data:`STEADY_RESIDUAL` (the line search had cut the last step short),
        the continuation is run again from it (at most :data:`POLISHES` times; counts summed).
        """
        y = np.concatenate([self._u0, self._g0]) if y0 is None else np.array(y0, dtype=float).ravel()
        return self._steady(self.operator, y, tol, max_steps)

    def _first_step(self, flow_time: float) -> float | None:
        """The first pseudo-time step of :meth:`steady_state` (None: the continuation's own, a tenth of ``flow_time``)."""
        return None

    def _steady(self, operator: Any, y: np.ndarray, tol: float, max_steps: int) -> tuple[np.ndarray, dict]:
        """:meth:`steady_state` of the state with ``operator`` (of this one's pattern and mass) from ``y``."""
        n = self._measure.size
        scale = np.concatenate([np.full(n, self.velocity_scale), np.full(n, self.fluidity_scale)])
        flow_time = self._depth / self.velocity_scale
        first = self._first_step(flow_time)
        y, info = pseudo_transient_steady(
            operator, self.mass, y, scale, flow_time, tol, max_steps, what=self._what, first_step=first
        )
        for _ in range(POLISHES):
            # the Newton's test is on the damped update: a step the line search cut to almost nothing passes it
            # far from the root (the section's static bed at the walls: residuals of 1e1 … 1e3 were seen)
            if self.force_residual(operator.force(y), y) <= STEADY_RESIDUAL:
                break
            y, more = pseudo_transient_steady(
                operator, self.mass, y, scale, flow_time, tol, max_steps, what=self._what, first_step=first
            )
            info = {key: info[key] + more[key] for key in info}
        return y, info
