r"""The fluidity column of a scene: :class:`HeapFluidityPDE`, what a ``rheology=nonlocal`` scene runs.

From the scene (:class:`heaptransient.config.scene.Rheology` holds the law's fields):

* **the law** — :class:`heaptransient.theory.fluidity.FluidityLaw` of the material with A and the variant;
* **the slope** — the drive's angle, or for ``flux=…`` the *non-local* θ(Q): the angle at which
  the steady fluidity column on the run's grid carries that flux
  (:func:`heaptransient.theory.flux_angle.secant_flux_angle` on :meth:`~FluidityColumnPDE.steady_state`
  solves from the local closed form's θ(Q); ``theta_source`` says which);
* **the grid** — a rigid bottom's depth, or ``numerics.depth``, or on a pile
  :data:`DEPTH_FACTOR` × the local yield depth z0 = W (tan θ − μs)/μw plus :data:`AIRY_LENGTHS`
  Airy lengths (A² W/μw)^(1/3), the scale of the creep tail below z0
  (:func:`heaptransient.theory.fluidity.heap_threshold`); graded at the surface (and at a rigid bottom)
  as the column's (``numerics.grid``);
* **the walls** — the column's Coulomb effect, with the column's uε (``numerics.wall_eps``);
* **the start** — at rest, with the local law's fluidity of the static stress ratio
  μ(z) = tan θ − μw z/W (at the pressure no shallower than A d: :func:`start_fluidity`) plus
  ``rheology.seed`` (g = 0 is a fixed point: a layer never starts from it).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heaptransient.column.grid import DepthGrid
from heaptransient.fluidity.model import FluidityColumnPDE, column_effects
from heaptransient.fluidity.operator import FluidityOperator
from heaptransient.solvers.sparse import SteadyFailure
from heaptransient.theory.fluidity import FluidityLaw
from heaptransient.theory.flux_angle import FluxAngleFailure, secant_flux_angle

DEPTH_FACTOR = 1.5
"""A pile's grid reaches this many local yield depths z0 …"""
AIRY_LENGTHS = 6.0
"""… plus this many Airy lengths (A² W/μw)^(1/3): the creep tail has fallen by ten decades there (deeper grids
only add cells of creep far below the solver's resolution: at W* = 57, 94 d instead of 64 d changes q by 5e-5)."""

THETA_SOURCE = {
    "angle": "drive.angle",
    "flux": "the non-local θ(Q): the angle at which the steady fluidity column carries drive.flux (secant)",
    "column": "the local column's θ(Q): the non-local θ(Q) was not found (see the notes)",
}
"""Where the slope of a non-local run comes from (``theta_source`` of its summary)."""


def fluidity_depth(scene: Any, law: FluidityLaw, tan_theta: float) -> float:
    """The grid depth of ``scene`` at slope ``tan_theta`` (module docstring)."""
    if scene.bottom.depth is not None:
        return float(scene.bottom.depth)
    if scene.numerics.depth is not None:
        return float(scene.numerics.depth)
    m, width = scene.material, float(scene.width)
    z0 = width * (tan_theta - m.mu_s) / m.mu_w
    airy = (law.a**2 * width / m.mu_w) ** (1.0 / 3.0)
    if z0 <= 0:
        return width  # below θs nothing flows: a static pile one channel width deep shows it
    return DEPTH_FACTOR * z0 + AIRY_LENGTHS * airy


SECTION_WALL_EPS = 1e-5
r"""uε of a non-local section's Coulomb walls when ``numerics.wall_eps`` is unset (:func:`wall_sign_scale`)."""


def wall_sign_scale(scene: Any) -> float:
    r"""uε of the walls' regularised sign s(u) = u/√(u² + uε²) in a non-local run: ``numerics.wall_eps`` if given.

    Unset, the column takes the local law's (``numerics.wall_velocity_scale``: γ̇ε, 1e-7), and the
    section :data:`SECTION_WALL_EPS`. Why the section differs: there the wall's stress μw P s(u)
    enters the stress ratio μ of the wall cells, so the fluidity's source switches with s(u) as each
    wall cell starts to slide — with uε = 1e-7 a run from rest (W* = 57, 24.52°, 200 × 12 cells)
    took 887 steps to t* = 20, 302 rejected, 152 s; 583/154 at 1e-6, 338/16 at 1e-5, 307/5 at 1e-4
    (the column: 311/6). The steady state moves by what the sign's width allows: from 1e-7 to 1e-5,
    V_surf by 1e-6 (relative, centre and wall), q by 3.7e-6, the creep length by 5e-4 — below the
    run's rtol = 1e-4. (Where the section's g-source does not see the wall stress, in the column, μ
    is the depth's only.)
    """
    num = scene.numerics
    if num.wall_eps is not None or num.model != "section":
        return float(num.wall_velocity_scale)
    return SECTION_WALL_EPS


def creep_velocity(scene: Any, depth: float) -> float:
    """Below it a run counts as arrested: 10 (g_ε μ2 D + uε), the creep of the floor and of the walls' sign (D = ``depth``)."""
    return 10.0 * (scene.rheology.floor * scene.material.mu_2 * depth + wall_sign_scale(scene))


def start_fluidity(scene: Any, law: FluidityLaw, z: np.ndarray, tan_theta: float) -> tuple[np.ndarray, np.ndarray]:
    """u = 0 and g = g_loc(μ_static(z), P(max(z, A d))) + ``rheology.seed`` at the depths ``z`` (module docstring: the start).

    The pressure is taken no shallower than one cooperativity length A d: g_loc ∝ √P has an infinite
    gradient at the surface, which a Neumann surface cannot hold, and on graded grids whose first
    cells are thinner than ≈ 1e-6 d the start's error could not be controlled (W* = 57, 25°, 30 000
    cells, first cell 7e-8 d: "step size fell below dt_min" at t = 0; the error of the surface cell's g
    fell only as dt^0.25). The fluidity is non-local over A d anyway.
    """
    m = scene.material
    mu = tan_theta - (m.mu_w * z / scene.width if scene.width is not None else 0.0)
    p = m.phi * math.cos(math.atan(tan_theta)) * np.maximum(z, law.a)
    g0 = np.nan_to_num(law.local_fluidity(np.minimum(mu, m.mu_2), p), posinf=0.0, nan=0.0)
    return np.zeros_like(z), g0 + scene.rheology.seed


def flux_angle(
    eq: Any, flux: float, local_tan: float, sources: dict[str, str], what: str, start: float | None = None
) -> float:
    """The non-local θ(Q) of ``eq`` on its grid, or the local one if none is found (noted on ``eq.notes``).

    A secant (:func:`~heaptransient.theory.flux_angle.secant_flux_angle`) on ``eq``'s steady solves
    (``eq._build(tan)`` then ``eq.steady_state()``, ``eq.flux``) from ``start`` (default the local θ(Q)); keeps
    the last solve as ``eq.last_steady`` = (tan θ, y) (the secant's last solve is at the angle it returns); sets
    ``eq.steady_solves`` and ``eq.theta_source`` (from ``sources``, keyed as :data:`THETA_SOURCE`).
    """
    m = eq.scene.material

    def steady_flux(tan: float) -> float:
        eq._build(tan)
        y, _ = eq.steady_state()
        eq.last_steady = (tan, y)
        return float(eq.flux(y))

    try:
        first = local_tan if start is None else start
        tan, eq.steady_solves = secant_flux_angle(flux, first, steady_flux, m.mu_s, m.mu_2, what=what)
    except (SteadyFailure, FluxAngleFailure) as err:
        eq.notes.append(f"the non-local θ(Q) was not found ({err}): the run is at the local column's θ(Q)")
        eq.theta_source = sources["column"]
        return local_tan
    eq.theta_source = sources["flux"]
    return float(tan)


class HeapFluidityPDE(FluidityColumnPDE):
    """The fluidity column of ``scene`` (module docstring); ``steady`` is the local law's closed form beside it."""

    exact = False
    moving = False
    nonlocal_law = True

    def __init__(self, scene: Any, *, tan_theta: float | None = None) -> None:
        m, num, rh = scene.material, scene.numerics, scene.rheology
        self.scene, self.steady = scene, scene.steady()
        self.law = FluidityLaw.from_material(m, rh.a, rh.variant)
        self.notes: list[str] = []
        self.theta_source, self.steady_solves = THETA_SOURCE["angle"], 0
        self.last_steady: tuple[float, np.ndarray] | None = None
        """The θ(Q) search's last steady solve, (tan θ, y) (:func:`flux_angle`)."""
        local_tan = self.steady.tan_theta
        depth = fluidity_depth(scene, self.law, local_tan)
        rigid = scene.bottom.depth is not None
        self.depth_grid = DepthGrid(depth, num.cells, num.grid, rigid_bottom=rigid)
        if tan_theta is None:
            tan_theta = local_tan
            if scene.drive.flux is not None and self.steady.regime in ("pile", "plane"):
                tan_theta = self._flux_angle(scene.drive.flux, local_tan)
        self._build(float(tan_theta))

    def _operator(self, tan_theta: float) -> FluidityOperator:
        scene, m = self.scene, self.scene.material
        grid = self.depth_grid
        effects = column_effects(grid, m.phi, tan_theta, m.mu_w, scene.width, scene.numerics.wall_velocity_scale)
        rh = scene.rheology
        bottom = rh.bottom if scene.bottom.depth is not None else "dirichlet"  # a pile's grid bottom is static bed
        return FluidityOperator(grid, m.phi, tan_theta, self.law, rh.floor, effects, surface=rh.surface, bottom=bottom)

    def _build(self, tan_theta: float) -> None:
        op = self._operator(tan_theta)
        u0, g0 = start_fluidity(self.scene, self.law, self.depth_grid.centres, tan_theta)
        v = self.steady.v_surf
        v_ref = v if v is not None and math.isfinite(v) and v > 0 else 1.0
        g_ref = max(float(np.max(g0)), 1e-3)
        super().__init__(op, self.scene.rheology.t0, u0, g0, velocity_scale=v_ref, fluidity_scale=g_ref)
        self.tan_theta = tan_theta
        theta = math.atan(tan_theta)
        self.sin_theta, self.cos_theta = math.sin(theta), math.cos(theta)

    def _flux_angle(self, flux: float, local_tan: float) -> float:
        """The non-local θ(Q) on the run's grid, or the local one if none is found (noted; :func:`flux_angle`)."""
        return flux_angle(self, flux, local_tan, THETA_SOURCE, "state")

    @property
    def theta_deg(self) -> float:
        """The slope in degrees."""
        return math.degrees(math.atan(self.tan_theta))

    @property
    def creep_velocity(self) -> float:
        """Below it the run counts as arrested (:func:`creep_velocity` of the grid's depth)."""
        return creep_velocity(self.scene, self.grid.depth)

    def closed_form(self, z: np.ndarray | None = None) -> np.ndarray:
        """The local law's closed-form steady profile (the paper's column) at depths ``z`` (default the cell centres)."""
        from heaptransient.theory.steady import velocity_profile

        z = self.grid.centres if z is None else z
        s = self.scene
        return velocity_profile(z, self.steady.tan_theta, s.width, s.material, s.bottom.depth)
