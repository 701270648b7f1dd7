r"""The non-local section of a scene: :class:`HeapSectionFluidityPDE`, the fluidity law across the channel.

Built from a scene with ``model=section`` and ``rheology=nonlocal``; :func:`heaptransient.run.simulation.simulate`
runs it (:mod:`heaptransient.run.section_fluidity_simulation`). What it shares:

* with the fluidity column (:mod:`heaptransient.fluidity.heap`): the law
  (:class:`~heaptransient.theory.fluidity.FluidityLaw` of the material, ``rheology.a``, the
  variant), the depth grid (:func:`~heaptransient.fluidity.heap.fluidity_depth`: a rigid bottom, or
  ``numerics.depth``, or on a pile 1.5 local yield depths plus 6 Airy lengths; graded as
  ``numerics.grid``), the start (u = 0, g = the local law's fluidity of the static stress ratio plus
  ``rheology.seed``, in every y-column), the g conditions at the surface and a rigid bottom (a
  pile's grid bottom: g = 0), the references of the error control, and the slope: the drive's
  angle, or for ``flux=…`` the section's own non-local θ(Q) (the secant of
  :func:`~heaptransient.fluidity.heap.flux_angle` on :meth:`~SectionFluidityPDE.steady_state` solves
  from the local closed form's θ(Q));
* with the local section (:mod:`heaptransient.section.heap`): the (y, z) grid
  (``numerics.section_cells_y`` cells graded towards the walls,
  :data:`~heaptransient.config.scene.WALL_GRADING`; the half channel when ``numerics.half``), the
  walls (``channel.wall``: Coulomb with μw and uε = :func:`~heaptransient.fluidity.heap.wall_sign_scale`, 1e-5
  unless ``numerics.wall_eps`` is given; or no slip).

New here: the fluidity's condition at the walls, ``rheology.wall`` (``fluidity_wall=neumann|dirichlet``).

The depth grid starts as the fluidity column's; the section's centre line flows deeper than the
column (its walls are a y-distance away), so on a pile whose depth is left to that rule the steady
section at the slope is solved and the grid deepened once where the centre line's flowing depth
and its creep tail need it (:meth:`HeapSectionFluidityPDE._deepen`, noted);
:meth:`HeapSectionFluidityPDE.depth_note` says when a state's still reach the bottom.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heaptransient.column.grid import DepthGrid
from heaptransient.config.scene import WALL_GRADING
from heaptransient.errors import InputError
from heaptransient.fluidity.heap import (
    AIRY_LENGTHS,
    DEPTH_FACTOR,
    creep_velocity,
    fluidity_depth,
    flux_angle,
    start_fluidity,
    wall_sign_scale,
)
from heaptransient.fluidity.section_model import SectionFluidityPDE
from heaptransient.fluidity.section_operator import SectionFluidityOperator
from heaptransient.section.grid import SectionGrid
from heaptransient.solvers.sparse import SteadyFailure
from heaptransient.theory.fluidity import FluidityLaw

THETA_SOURCE = {
    "angle": "drive.angle",
    "flux": "the non-local section's θ(Q): the angle at which its steady state carries drive.flux (secant)",
    "column": "the local column's θ(Q): the non-local section's θ(Q) was not found (see the notes)",
}
"""Where the slope of a non-local section comes from (``theta_source``)."""


class HeapSectionFluidityPDE(SectionFluidityPDE):
    """The non-local section of ``scene`` (module docstring); ``steady`` is the local column's closed form beside it."""

    exact = False
    moving = False
    nonlocal_law = True

    def __init__(self, scene: Any, *, tan_theta: float | None = None) -> None:
        m, num, rh = scene.material, scene.numerics, scene.rheology
        if num.model != "section" or not rh.nonlocal_law:
            raise InputError(
                f"numerics.model = {num.model!r}, rheology.law = {rh.law!r}: the non-local section needs "
                "model=section and rheology=nonlocal"
            )
        self.scene, self.steady = scene, scene.steady()
        self.law = FluidityLaw.from_material(m, rh.a, rh.variant)
        self.notes: list[str] = []
        """What the user should know of how the section was set up (the θ(Q) search)."""
        self.theta_source, self.steady_solves = THETA_SOURCE["angle"], 0
        self.last_steady: tuple[float, np.ndarray] | None = None
        """The θ(Q) search's last steady solve, (tan θ, y) (:func:`~heaptransient.fluidity.heap.flux_angle`)."""
        local_tan = self.steady.tan_theta
        self._grid(fluidity_depth(scene, self.law, local_tan))
        if tan_theta is None:
            tan_theta = self._slope(local_tan)
            sized = scene.bottom.depth is None and num.depth is None and self.steady.regime == "pile"
            if sized:
                tan_theta = self._deepen(tan_theta, local_tan)
        self._build(float(tan_theta))

    def _grid(self, depth: float) -> None:
        """The section's grid on a depth grid ``depth`` deep (``numerics.cells``, ``numerics.grid``)."""
        scene, num = self.scene, self.scene.numerics
        z = DepthGrid(depth, num.cells, num.grid, rigid_bottom=scene.bottom.depth is not None)
        self.section_grid = SectionGrid(
            z, float(scene.width), num.section_cells_y, scene.channel.wall, num.half, WALL_GRADING
        )

    def _slope(self, local_tan: float, start: float | None = None) -> float:
        """The drive's angle, or the non-local section's θ(Q) on the current grid (its secant from ``start``, default ``local_tan``)."""
        scene = self.scene
        if scene.drive.flux is not None and self.steady.regime in ("pile", "plane"):
            return flux_angle(self, scene.drive.flux, local_tan, THETA_SOURCE, "non-local section", start)
        return local_tan

    def _deepen(self, tan_theta: float, local_tan: float) -> float:
        """On a pile sized by the column's rule: deepen the grid once if the section's flow needs it (module docstring).

        The centre line flows deeper than the column (its walls are a y-distance away): the steady
        section at the slope is solved and, where its centre line's flowing depth h plus
        :data:`~heaptransient.fluidity.heap.AIRY_LENGTHS` Airy lengths passes the grid's bottom, the grid
        becomes :data:`~heaptransient.fluidity.heap.DEPTH_FACTOR` h + that many Airy lengths deep (the
        column's rule with h for the local yield depth), the θ(Q) search redone on it from the
        shallower grid's θ(Q); a note says so.
        """
        self._build(tan_theta)
        if self.last_steady is not None and self.last_steady[0] == tan_theta:
            y = self.last_steady[1]  # the θ(Q) secant has just solved this slope on this grid
        else:
            try:
                y, _ = self.steady_state()
            except SteadyFailure:
                return tan_theta
            self.steady_solves += 1
        depth = self.section_grid.depth.depth
        need = DEPTH_FACTOR * self.centre_flowing_depth(y) + AIRY_LENGTHS * self.airy_length
        if need <= depth:
            return tan_theta
        self._grid(need)
        self.notes.append(
            f"the section's centre line flows deeper than the column's grid holds with its creep tail (D = {depth:.4g}): "
            f"the depth grid was deepened to D = {need:.4g}"
        )
        solves = self.steady_solves
        tan = self._slope(local_tan, tan_theta)  # the secant from the shallower grid's θ(Q): a few solves, not a search
        self.steady_solves += solves
        return tan

    @property
    def airy_length(self) -> float:
        """(A² W/μw)^(1/3): the creep tail's scale below the flowing layer (0 without wall friction)."""
        m = self.scene.material
        return (self.law.a**2 * float(self.scene.width) / m.mu_w) ** (1.0 / 3.0) if m.mu_w > 0 else 0.0

    def _operator(self, tan_theta: float) -> SectionFluidityOperator:
        scene, m, rh = self.scene, self.scene.material, self.scene.rheology
        bottom = rh.bottom if scene.bottom.depth is not None else "dirichlet"  # a pile's grid bottom is static bed
        return SectionFluidityOperator(
            self.section_grid, m.phi, tan_theta, self.law, rh.floor, m.mu_w, wall_sign_scale(scene),
            surface=rh.surface, bottom=bottom, wall_g=rh.wall,
        )  # fmt: skip

    def _build(self, tan_theta: float) -> None:
        """The operator, the start and the references at slope ``tan_theta`` (each step of the θ(Q) search)."""
        op = self._operator(tan_theta)
        grid = self.section_grid
        u0, g0 = start_fluidity(self.scene, self.law, grid.depth.centres, tan_theta)
        v = self.steady.v_surf
        v_ref = v if v is not None and math.isfinite(v) and v > 0 else 1.0
        g_ref = max(float(np.max(g0)), 1e-3)
        tile = (grid.cells_y, 1)
        super().__init__(
            op, self.scene.rheology.t0, np.tile(u0, tile), np.tile(g0, tile), velocity_scale=v_ref, fluidity_scale=g_ref
        )
        theta = math.atan(tan_theta)
        self.sin_theta, self.cos_theta = math.sin(theta), math.cos(theta)  # the run's acceleration bound asks them

    @property
    def creep_velocity(self) -> float:
        """Below it the run counts as arrested: the fluidity column's level (:func:`~heaptransient.fluidity.heap.creep_velocity`) of the grid's depth."""
        return creep_velocity(self.scene, self.grid.depth.depth)

    @property
    def theta_deg(self) -> float:
        """The slope in degrees."""
        return math.degrees(math.atan(self.tan_theta))

    def closed_form(self, z: np.ndarray | None = None) -> np.ndarray:
        """The local law's closed-form steady column (the paper's) at depths ``z`` (default the depth centres)."""
        from heaptransient.theory.steady import velocity_profile

        z = self.grid.depth.centres if z is None else z
        s = self.scene
        return velocity_profile(z, self.steady.tan_theta, s.width, s.material, s.bottom.depth)

    def depth_note(self, y: np.ndarray) -> str | None:
        """A note when the centre line's flowing depth plus :data:`~heaptransient.fluidity.heap.AIRY_LENGTHS`
        Airy lengths of creep tail reaches the grid's bottom (None when it fits, or on a rigid bottom)."""
        h = self.centre_flowing_depth(y)
        depth = self.grid.depth.depth
        if self.scene.bottom.depth is not None or h + AIRY_LENGTHS * self.airy_length <= depth:
            return None
        return (
            f"the centre line's flowing layer (h = {h:.4g}) and its creep tail ({AIRY_LENGTHS:g} Airy lengths, "
            f"{AIRY_LENGTHS * self.airy_length:.3g}) reach the grid's bottom (D = {depth:.4g}): give grid_depth=…"
        )
