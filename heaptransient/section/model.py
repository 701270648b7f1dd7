r"""The py-pde PDE of the cross-channel section u(y, z, t), in the form the column's solvers step.

.. math::  \phi\,\partial_t u = \phi\sin\theta + \partial_y(\eta\,\partial_y u) + \partial_z(\eta\,\partial_z u),
           \qquad \eta = \mu(I)P/|\nabla u|,\quad P = \phi\cos\theta\,z,\quad I = |\nabla u|/\sqrt P,

on :class:`~heaptransient.section.grid.SectionGrid` (the force and its Jacobian:
:mod:`heaptransient.section.operator`). The state is y = u, the N_y·N_z cell values (j
slowest), with :math:`M\dot y = F(y)`, :math:`M = \phi\,\Delta y_j\Delta z_i`: every cell row is
:math:`\Delta y_j` times the column's, so a y-uniform section steps exactly as the column on the
same z-grid. :class:`SectionPDE` implements :class:`heaptransient.solvers.protocol.Column`
for a fixed surface; ``solver="heap-section"`` (:mod:`heaptransient.section.solver`) steps it
with the column's schemes and step controller.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from pde import PDEBase, ScalarField

from heaptransient.column import freshness
from heaptransient.section.flowing_depth import flowing_depths
from heaptransient.section.grid import SectionGrid
from heaptransient.section.operator import SectionOperator
from heaptransient.solvers.protocol import FixedDrive

if TYPE_CHECKING:
    from heaptransient.solvers.protocol import YieldProblem

_compiled_sources_checked = False


def section_sources() -> list[Any]:
    """The modules whose compiled code the section's kernel inlines (the column's face law among them)."""
    from heaptransient.column.effects import stress
    from heaptransient.section import operator

    return [stress, operator]


def _check_compiled_sources() -> None:
    """Once per process: recompile the cached section kernel if one of its sources changed."""
    global _compiled_sources_checked
    if not _compiled_sources_checked:
        _compiled_sources_checked = True
        sources = section_sources()
        freshness.refresh("section", sources, freshness.cached_functions(sources[1:]))


class SectionPDE(FixedDrive, PDEBase):
    """The cross-channel section under a flat, fixed free surface (module docstring).

    Parameters
    ----------
    grid : the (y, z) grid
    material : μs, μ2, I0, μw, φ (a :class:`heaptransient.config.scene.Material`)
    tan_theta : slope
    eps, kind : the stress regularisation (the column's ``numerics.eps`` and ``regularisation``)
    wall_eps : uε of the Coulomb walls' sign (None: ``eps``, the column's rule)
    mu_w : wall friction (None: the material's)
    u0 : initial velocities, shape (N_y, N_z) or flat (default rest)
    velocity_scale : reference velocity of the absolute tolerance
    drive : include gravity
    """

    explicit_time_dependence = False
    check_implementation = False
    monitor: Any = None
    solver_state: dict[str, Any] | None = None
    solver_info: dict[str, Any] | None = None

    def __init__(
        self,
        grid: SectionGrid,
        material: Any,
        tan_theta: float,
        *,
        eps: float,
        kind: str = "sqrt",
        wall_eps: float | None = None,
        mu_w: float | None = None,
        u0: Any = None,
        velocity_scale: float = 1.0,
        drive: bool = True,
    ) -> None:
        super().__init__()
        _check_compiled_sources()
        self.grid, self.material = grid, material
        self.phi = float(material.phi)
        self.tan_theta = float(tan_theta)
        self.operator = SectionOperator(grid, self.phi, material, tan_theta, eps, kind, wall_eps, mu_w, drive)
        self.cells = grid.cells
        self.mass = self.phi * grid.areas.ravel()
        self.velocity_scale = float(velocity_scale)
        self._u0 = np.zeros(grid.cells) if u0 is None else np.array(u0, dtype=float).ravel()
        if self._u0.size != grid.cells:
            raise ValueError(f"u0 has {self._u0.size} values; the grid has {grid.cells} cells")
        self._body = self.operator.force(np.zeros(grid.cells)) if drive else np.zeros(grid.cells)

    # ------------------------------------------------------------ py-pde API
    @property
    def field_grid(self) -> Any:
        """The py-pde grid of the velocities."""
        return self.grid.field_grid

    def make_state(self, u: Any = None, label: str = "u") -> ScalarField:
        """A :class:`pde.ScalarField` of cell velocities ``u`` (default: the initial ones)."""
        return self.grid.field(self._u0 if u is None else u, label)

    def evolution_rate(self, state: ScalarField, t: float = 0.0) -> ScalarField:  # type: ignore[override]
        """du/dt = M⁻¹ F(u) as a field (for py-pde's stock solvers)."""
        rate = self.operator.force(state.data) / self.mass
        return ScalarField(state.grid, rate.reshape(self.grid.shape), label="du/dt")

    # ------------------------------------------------------ the solver protocol
    def pack(self, u: np.ndarray) -> np.ndarray:
        """y = u, flat."""
        return np.array(u, dtype=float).ravel()

    def unpack_into(self, y: np.ndarray, u: np.ndarray) -> None:
        """u[...] = y in the field's layout."""
        u[...] = y.reshape(u.shape)

    def rate(self, y: np.ndarray, t: float = 0.0, piece: int | None = None) -> np.ndarray:
        """F(y) (compiled)."""
        return self.operator.force(y)

    def compiled(self, t: float = 0.0) -> Any:
        """The compiled kernel's parameters (:func:`heaptransient.section.operator.section_force`)."""
        return self.operator.params

    def error_scale(self, y0: np.ndarray, y1: np.ndarray | None, atol: float, rtol: float) -> np.ndarray:
        """atol·v_ref + rtol·|u| per cell (the column's rule)."""
        mag = np.abs(y0) if y1 is None else np.maximum(np.abs(y0), np.abs(y1))
        return atol * self.velocity_scale + rtol * mag

    def step_residual(self, y: np.ndarray, t: float, piece: int | None, rate: np.ndarray) -> float:
        """:meth:`force_residual` of the accepted state."""
        return self.force_residual(rate)

    def residual(self, y: np.ndarray, t: float = 0.0, piece: int | None = None) -> float:
        """Steady residual of y (:meth:`force_residual`)."""
        return self.force_residual(self.rate(y, t))

    def force_residual(self, rate: np.ndarray) -> float:
        r"""Force imbalance relative to the weight, :math:`\sqrt{\sum F^2/A \,/\, (W_g D)}/(\phi\sin\theta)`.

        The column's :meth:`~heaptransient.column.model.ColumnPDE.force_residual` with areas for
        widths (:math:`W_g` the grid's span): a y-uniform section has the column's residual.
        """
        g = self.grid
        density = float(np.dot(rate * rate, 1.0 / g.areas.ravel())) / (g.span * g.depth.depth)
        return math.sqrt(density) / (self.phi * self.operator.sin)

    def yield_problem(self) -> YieldProblem:
        """Not available: the exact-yield step is the column's (a tridiagonal energy)."""
        raise NotImplementedError(
            "the exact-yield scheme ('heap-exact') steps the column only; step the section with "
            "solver='heap-section' and a regularised stress"
        )

    def body_force(self, t: float = 0.0) -> np.ndarray:
        """Gravity on every cell."""
        return self._body

    # ------------------------------------------------------------ diagnostics
    def flux(self, y: np.ndarray) -> float:
        r"""Width-averaged flux :math:`q = \frac1W\iint u\,dy\,dz`."""
        return self.grid.flux(y)

    def surface_velocity(self, y: np.ndarray) -> np.ndarray:
        """V_surf(y) at the cell centres y_j (extrapolated to z = 0 as the column does)."""
        return self.grid.surface_values(y)

    def flowing_depths(self, y: np.ndarray) -> np.ndarray:
        """h(y), the flowing depth of each column j from its velocity (:mod:`heaptransient.section.flowing_depth`).

        0 where nothing yields (no face of the column reaches |τ| = μs P: a creeping or resting
        column); at most the grid's depth.
        """
        u = np.asarray(y, dtype=float).reshape(self.grid.shape)
        depth = self.grid.depth
        h = flowing_depths(depth.centres, u, self.surface_velocity(u), depth.depth)
        return np.where(self.yield_depths(u) > 0.0, h, 0.0)

    def yield_depths(self, y: np.ndarray) -> np.ndarray:
        """The regularised yield surface: per column j the deepest z-face where |τ| reaches μs P (interpolated between faces).

        Not the flowing depth (:meth:`flowing_depths`): it drifts with the regularisation ε.
        """
        ratio = self.operator.face_ratio(y)
        faces = self.grid.depth.faces[1:]
        mu_s = self.operator.mu_s
        out = np.zeros(self.grid.cells_y)
        for j, row in enumerate(ratio):
            above = np.nonzero(row >= mu_s)[0]
            if above.size == 0:
                continue
            i = above[-1]
            if i == faces.size - 1:
                out[j] = faces[-1]
                continue
            frac = (row[i] - mu_s) / (row[i] - row[i + 1])
            out[j] = faces[i] + frac * (faces[i + 1] - faces[i])
        return out
