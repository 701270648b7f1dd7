r"""The section of a scene: :class:`HeapSectionPDE`, the cross-channel section a ``model=section`` scene runs.

The scene's column (:class:`heaptransient.column.model.HeapFlowPDE`) gives what the two
models share: the depth grid (graded at the surface and at a rigid bottom, sized from the
closed form's yield depth), the velocity scale of the error control and the closed form
the section is compared with. The slope is the drive's angle; for ``flux=…`` it is the
*section's* θ(Q), the angle at which the steady section on the run's grid carries that
flux (:func:`heaptransient.theory.flux_angle.secant_flux_angle`, a secant on the steady solves of
:func:`heaptransient.section.steady.steady_section` from the column's θ(Q), each continued in
γ̇ε from 1e-3 down to the scene's, :func:`continuation_eps`; each a fraction of the transient
run's cost), or, should that search fail, the column's θ(Q) with
a note (:attr:`HeapSectionPDE.theta_source`). Across the
channel the grid is :class:`~heaptransient.section.grid.SectionGrid` with
``numerics.section_cells_y`` cells graded towards the walls
(:data:`heaptransient.config.scene.WALL_GRADING`), on the half channel when ``numerics.half``.
The initial state is the column's initial profile in every y-column (rest by default).

The depth grid starts as the column's; the section's centre line flows deeper than the
column's, so on a pile whose grid depth is left to ``depth_factor`` the steady section at the
slope is checked and, where its flowing depth reaches the grid's bottom, the grid is deepened
(:meth:`HeapSectionPDE._slope_and_grid`; not for the creep of a coarsely regularised bed).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heaptransient.column.model import HeapFlowPDE
from heaptransient.config.scene import WALL_GRADING
from heaptransient.section.grid import SectionGrid
from heaptransient.section.model import SectionPDE
from heaptransient.section.steady import SteadyFailure, steady_section
from heaptransient.theory.flux_angle import FluxAngleFailure, secant_flux_angle

THETA_SOURCE = {
    "angle": "drive.angle",
    "flux": "the section's θ(Q): the angle at which the steady section carries drive.flux (secant on steady solves)",
    "column": "the column's θ(Q): the steady section's θ(Q) was not found (see the notes)",
}
"""Where the slope of a section run comes from (``theta_source`` of its summary)."""

CREEP_HINT = "the creep of the regularised static bed carries it; use a smaller eps (e.g. the default 1e-7)"
"""Why a steady section at θs can carry more than the flux asked for, and what to change."""
CREEP_SHARE = 0.1
"""The grid is deepened only while its arrest velocity (10× the bed's creep, ``Numerics.creep_velocity``) stays below this × V_surf."""
MAX_DEEPEN = 4
"""How many times the depth grid may be deepened for the section's flowing layer (:meth:`HeapSectionPDE._slope_and_grid`)."""

CONTINUATION_EPS = 1e-3
"""The sharpest γ̇ε the steady section is solved at from rest; sharper ones start from the last (:func:`continuation_eps`)."""


def continuation_eps(eps: float, factor: float = 100.0) -> list[float]:
    """The γ̇ε of the steady solves that reach ``eps``: from :data:`CONTINUATION_EPS` down by ``factor`` each.

    From rest the pseudo-time continuation of :func:`~heaptransient.section.steady.steady_section`
    does not converge at the column's default γ̇ε = 1e-7 in its 200 steps (viscosities 10⁷ apart);
    from the steady state at a 100 times coarser γ̇ε it takes a few (W* = 57, 200 × 12 cells:
    5 steps at each of 1e-3, 1e-5, 1e-7, 0.6 s in all).
    """
    out = [max(eps, CONTINUATION_EPS)]
    while out[-1] != eps:
        step = out[-1] / factor
        out.append(eps if step <= eps * (1.0 + 1e-9) else step)  # ends on eps itself (1e-5/100 is a hair above 1e-7)
    return out


def _section_grid(scene: Any, column: HeapFlowPDE) -> SectionGrid:
    """The section's grid of ``scene`` on the depth grid of ``column``."""
    num = scene.numerics
    return SectionGrid(column.grid, float(scene.width), num.section_cells_y, scene.channel.wall, num.half, WALL_GRADING)


class HeapSectionPDE(SectionPDE):
    """The cross-channel section of ``scene`` (module docstring); ``column`` is the scene's 1-D column."""

    exact = False
    """No exact-yield mode: the section needs a regularised stress (the scene refuses ``regularisation=exact``)."""
    moving = False
    """A fixed surface."""

    def __init__(self, scene: Any, *, drive: bool = True, tan_theta: float | None = None) -> None:
        column = HeapFlowPDE(scene)
        num = scene.numerics
        grid = _section_grid(scene, column)
        self.notes: list[str] = []
        """What the user should know of how the section was set up (the θ(Q) search, a deepened grid)."""
        self.theta_source = THETA_SOURCE["angle"]
        self.steady_solves = 0
        """Steady solves of the θ(Q) search and of the depth check (0 for a drive angle on a fixed grid)."""
        self.depth_noted = False
        """Whether a note already says why the flowing layer does not fit the grid (the creep of the bed)."""
        self._last_steady: tuple[float, SectionPDE, np.ndarray] | None = None
        """(tan θ, PDE, u) of the θ(Q) search's last steady solve, when it is at the root found."""
        if tan_theta is None:
            tan_theta, column, grid = self._slope_and_grid(scene, column, grid)
        super().__init__(
            grid,
            scene.material,
            tan_theta,
            eps=num.eps,
            kind=num.regularisation,
            wall_eps=num.wall_velocity_scale,
            u0=np.tile(column.initial_velocity(), (grid.cells_y, 1)),
            velocity_scale=column.velocity_scale,
            drive=drive,
        )
        self.scene, self.column, self.steady = scene, column, column.steady
        theta = math.atan(self.tan_theta)
        self.sin_theta, self.cos_theta = math.sin(theta), math.cos(theta)

    def _slope_and_grid(
        self, scene: Any, column: HeapFlowPDE, grid: SectionGrid
    ) -> tuple[float, HeapFlowPDE, SectionGrid]:
        """The slope (the drive's angle, or the section's θ(Q)) and the grid deep enough for the section's flow.

        The column's depth grid is sized from the closed form's h; the section's centre line flows
        deeper (up to twice and more in wide channels and near θs). On a pile with the depth grid
        left to ``depth_factor``, the steady section at the slope is solved; where its flowing depth
        reaches the grid's bottom (whose no-slip face would hold the flow up), the grid is deepened
        (doubled, then to ``depth_factor`` × the steady section's h; at most :data:`MAX_DEEPEN` times,
        the θ(Q) search redone on each), and a note says so. A layer that deepens with the grid is
        the creep of the regularised bed, not flow: the grid is not deepened where the bed of the
        deeper grid would creep at more than 1 % of the steady section's V_surf (:data:`CREEP_SHARE`),
        nor beyond :data:`MAX_DEEPEN`; a note says why and what to change.
        """
        regime = column.steady.regime
        flux = scene.drive.flux is not None and regime in ("pile", "plane")
        sized = regime == "pile" and scene.numerics.depth is None and scene.bottom.depth is None
        factor, start, deepened = scene.numerics.depth_factor, column.grid.depth, 0
        while True:
            self._last_steady = None
            tan = self._flux_angle(scene, column, grid) if flux else column.tan_theta
            if not sized or self.theta_source == THETA_SOURCE["column"]:
                break
            depth = grid.depth.depth
            try:
                eq, u = (
                    self._last_steady[1:]
                    if self._last_steady is not None
                    else self._steady_at(scene, column, grid, tan)
                )
            except SteadyFailure:
                break
            h = float(eq.flowing_depths(u).max())
            reaches = h >= depth * (1.0 - 1e-9)
            if not reaches and (not deepened or factor * h <= depth * (1.0 + 1e-9)):
                break
            deeper = 2.0 * depth if reaches else 1.05 * factor * h
            v_surf = float(eq.surface_velocity(u).max())
            if deepened == MAX_DEEPEN or scene.numerics.creep_velocity(deeper) > CREEP_SHARE * v_surf:
                self.notes.append(
                    f"the steady section's flowing layer (h = {h:.4g}) does not fit the grid (D = {depth:.4g}), and "
                    + (
                        f"still deepens with it after {MAX_DEEPEN} deepenings"
                        if deepened == MAX_DEEPEN
                        else f"on a grid {deeper:.4g} deep the regularised bed would creep at more than 1 % of its "
                        f"V_surf = {v_surf:.4g}"
                    )
                    + ": it is the creep of the regularised bed (eps); use a smaller eps, or give grid_depth=…"
                )
                self.depth_noted = True
                break
            column = HeapFlowPDE(scene.with_overrides(grid_depth=deeper))
            grid = _section_grid(scene, column)
            deepened += 1
        if deepened:
            self.notes.append(
                f"the steady section's flowing layer reached the grid's bottom (D = {start:.4g}, sized from the "
                f"closed form's h): the depth grid was deepened ({deepened}×) to D = {grid.depth.depth:.4g}"
            )
        return tan, column, grid

    def _steady_at(
        self, scene: Any, column: HeapFlowPDE, grid: SectionGrid, tan: float
    ) -> tuple[SectionPDE, np.ndarray]:
        """The steady section at tan θ on ``grid``, continued in γ̇ε to the scene's (:func:`continuation_eps`)."""
        num, m = scene.numerics, scene.material
        u: np.ndarray | None = None
        for eps in continuation_eps(num.eps):
            eq = SectionPDE(
                grid, m, tan, eps=eps, kind=num.regularisation,
                wall_eps=eps if num.wall_eps is None else num.wall_eps, velocity_scale=column.velocity_scale,
            )  # fmt: skip
            u, _ = steady_section(eq, u0=u)
        self.steady_solves += 1
        assert u is not None  # continuation_eps is never empty
        return eq, u

    def _flux_angle(self, scene: Any, column: HeapFlowPDE, grid: SectionGrid) -> float:
        """The section's θ(Q) on ``grid`` (:func:`~heaptransient.theory.flux_angle.secant_flux_angle`), or the column's if none is found (noted)."""
        m = scene.material

        def steady_flux(tan: float) -> float:
            eq, u = self._steady_at(scene, column, grid, tan)
            self._last_steady = (tan, eq, u)
            return eq.flux(u)

        try:
            tan, _ = secant_flux_angle(
                scene.drive.flux, column.tan_theta, steady_flux, m.mu_s, m.mu_2, what="section", low_hint=CREEP_HINT
            )
        except (SteadyFailure, FluxAngleFailure) as err:
            self.notes.append(f"the section's θ(Q) was not found ({err}): the run is at the column's θ(Q)")
            self.theta_source = THETA_SOURCE["column"]
            return column.tan_theta
        self.theta_source = THETA_SOURCE["flux"]
        if self._last_steady is not None and self._last_steady[0] != tan:
            self._last_steady = None  # the secant's last solve is not at its root (it returned an earlier point)
        return tan

    @property
    def theta_deg(self) -> float:
        """The slope in degrees."""
        return math.degrees(math.atan(self.tan_theta))

    def closed_form(self, z: np.ndarray | None = None) -> np.ndarray:
        """The column's closed-form steady profile at depths ``z`` (default the cell centres in depth)."""
        return self.column.closed_form(z)
