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

CONTINUATION_EPS = 1e-3
"""The sharpest γ̇ε the steady section is solved at from rest; sharper ones start from the last (:func:`continuation_eps`)."""


def continuation_eps(eps: float) -> list[float]:
    """The γ̇ε of the steady solves that reach ``eps``: from :data:`CONTINUATION_EPS` down by factors of 100.

    From rest the pseudo-time continuation of :func:`~heaptransient.section.steady.steady_section`
    does not converge at the column's default γ̇ε = 1e-7 in its 200 steps (viscosities 10⁷ apart);
    from the steady state at a 100 times coarser γ̇ε it takes a few (W* = 57, 200 × 12 cells:
    5 steps at each of 1e-3, 1e-5, 1e-7, 0.6 s in all).
    """
    out = [max(eps, CONTINUATION_EPS)]
    while out[-1] != eps:
        step = out[-1] / 100.0
        out.append(eps if step <= eps * (1.0 + 1e-9) else step)  # ends on eps itself (1e-5/100 is a hair above 1e-7)
    return out


class HeapSectionPDE(SectionPDE):
    """The cross-channel section of ``scene`` (module docstring); ``column`` is the scene's 1-D column."""

    exact = False
    """No exact-yield mode: the section needs a regularised stress (the scene refuses ``regularisation=exact``)."""
    moving = False
    """A fixed surface."""

    def __init__(self, scene: Any, *, drive: bool = True, tan_theta: float | None = None) -> None:
        column = HeapFlowPDE(scene)
        num = scene.numerics
        grid = SectionGrid(
            column.grid, float(scene.width), num.section_cells_y, scene.channel.wall, num.half, WALL_GRADING
        )
        self.notes: list[str] = []
        """What the user should know of how the section was set up (the θ(Q) search)."""
        self.theta_source = THETA_SOURCE["angle"]
        self.steady_solves = 0
        """Steady solves of the θ(Q) search (0 for a drive angle)."""
        if tan_theta is None:
            tan_theta = column.tan_theta
            if scene.drive.flux is not None and column.steady.regime in ("pile", "plane"):
                tan_theta = self._flux_angle(scene, column, grid)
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

    def _flux_angle(self, scene: Any, column: HeapFlowPDE, grid: SectionGrid) -> float:
        """The section's θ(Q) on ``grid`` (:func:`~heaptransient.theory.flux_angle.secant_flux_angle`), or the column's if none is found (noted)."""
        num, m = scene.numerics, scene.material

        def steady_flux(tan: float) -> float:
            u: np.ndarray | None = None
            for eps in continuation_eps(num.eps):
                eq = SectionPDE(
                    grid, m, tan, eps=eps, kind=num.regularisation,
                    wall_eps=eps if num.wall_eps is None else num.wall_eps, velocity_scale=column.velocity_scale,
                )  # fmt: skip
                solved, _ = steady_section(eq, u0=u)
                u = solved
            return eq.flux(solved)

        try:
            tan, self.steady_solves = secant_flux_angle(scene.drive.flux, column.tan_theta, steady_flux, m.mu_s, m.mu_2)
        except (SteadyFailure, FluxAngleFailure) as err:
            self.notes.append(f"the section's θ(Q) was not found ({err}): the run is at the column's θ(Q)")
            self.theta_source = THETA_SOURCE["column"]
            return column.tan_theta
        self.theta_source = THETA_SOURCE["flux"]
        return tan

    @property
    def theta_deg(self) -> float:
        """The slope in degrees."""
        return math.degrees(math.atan(self.tan_theta))

    def closed_form(self, z: np.ndarray | None = None) -> np.ndarray:
        """The column's closed-form steady profile at depths ``z`` (default the cell centres in depth)."""
        return self.column.closed_form(z)
