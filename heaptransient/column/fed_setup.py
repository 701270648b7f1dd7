r"""Building the phases of a fed run: initial state, grids, and the switch from plane to pile.

:func:`build_pde` makes the first phase of a fed scene (:class:`~heaptransient.column.model.FedColumnPDE`):

- a heap starts at ``run.initial_angle`` (default: the angle at which the pile
  carries :math:`Q_{in}(0)`, :math:`\theta_2` above :math:`Q_{max}`), with the closed-form
  profile of that angle (``run.initial`` = ``"rest"`` without an initial angle: at rest);
  its grid reaches ``depth_factor`` times the deepest yield depth the run meets;
- an incline starts with the layer depth ``bottom.depth`` (default: the plane depth
  carrying :math:`\min(Q_{in}(0), 0.9\,Q_b)`) and the plane profile of
  ``run.initial_angle`` (default θ_b) on it, on a grid stretched with H.

:func:`pile_from_plane` continues a plane that nucleated a static layer as the pile
on the incline, on the fixed :func:`output_grid`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from heaptransient.column.grid import DepthGrid
from heaptransient.column.model import FedColumnPDE
from heaptransient.column.surface import HeapGeometry, InclineGeometry
from heaptransient.theory import steady as st
from heaptransient.theory.fed_steady import fed_steady_state, plane_depth, threshold_flux
from heaptransient.theory.feed import FeedSchedule

if TYPE_CHECKING:
    from collections.abc import Iterable

    from heaptransient.config.scene import Feed, Run, Scene
    from heaptransient.theory.protocols import Material


def _tan(deg: float) -> float:
    return math.tan(math.radians(deg))


def _feed_of(scene: Scene) -> Feed:
    """The feed of a fed scene; ValueError for a scene without one."""
    if scene.feed is None:
        raise ValueError("a fed run needs a scene with a feed (feed=Q*)")
    return scene.feed


def _incline_deg(scene: Scene) -> float:
    """θ_b (degrees) of the incline under a fed scene: the incline's phases only."""
    incline = _feed_of(scene).incline
    assert incline is not None, "a phase on an incline needs feed.incline"
    return incline


def _pile_angle(q: float, width: float | None, material: Material) -> float:
    """tan θ of the pile carrying q, capped at μ2 (above Q_max)."""
    if q <= 0:
        return material.mu_s
    if width is not None and q >= st.max_flux(width, material):  # no side walls: no Q_max
        return material.mu_2
    return st.angle_from_flux(q, width, material)


def _initial_factor(run: Run) -> float:
    return float(run.initial) if not isinstance(run.initial, str) else 1.0


def initial_tan_theta(scene: Scene, schedule: FeedSchedule) -> float:
    """tan θ(0) of a heap: ``run.initial_angle``, else the angle at which the pile carries Q_in(0)."""
    if scene.run.initial_angle is not None:
        return _tan(scene.run.initial_angle)
    q0 = schedule.value(0.0)
    if not q0 > 0:
        raise ValueError("run.initial_angle is needed: the feed starts at Q_in(0) = 0, which sets no initial angle")
    return _pile_angle(q0, scene.width, scene.material)


def initial_depth(scene: Scene, schedule: FeedSchedule) -> float:
    """H(0) on an incline: ``bottom.depth``, else the plane depth carrying min(Q_in(0), 0.9 Q_b)."""
    if scene.bottom.depth is not None:
        return scene.bottom.depth
    m, tan_b = scene.material, _tan(_incline_deg(scene))
    q_b = threshold_flux(tan_b, scene.width, m)
    q0 = min(schedule.value(0.0), 0.9 * q_b)
    if not (q0 > 0 and math.isfinite(q0)):
        raise ValueError(
            "bottom.depth is needed: give the initial layer depth H(0) on the incline (bottom=…); "
            f"the feed Q_in(0) = {schedule.value(0.0):g} and Q(θ_b, W) = {q_b:g} set none"
        )
    return plane_depth(q0, tan_b, scene.width, m)


def _yield_depth(tan: float, width: float | None, material: Material) -> float:
    return st.flowing_depth(tan, width, material.mu_s, material.mu_w) if width is not None else 0.0


def heap_grid_depth(scene: Scene, schedule: FeedSchedule, tan_values: Iterable[float]) -> float:
    """Depth of a pile's grid: ``numerics.depth``, or ``depth_factor`` times the deepest yield depth the run meets."""
    m, num = scene.material, scene.numerics
    tans = list(tan_values) + [_pile_angle(schedule.maximum(), scene.width, m)]
    need = max(_yield_depth(t, scene.width, m) for t in tans)
    if num.depth is not None:
        if num.depth <= need:
            raise ValueError(
                f"numerics.depth = {num.depth:g} is invalid: the flowing layer reaches h = {need:.6g}; "
                f"the grid must reach below it (e.g. grid_depth={1.25 * need:.4g})"
            )
        return num.depth
    if not need > 0:
        raise ValueError("numerics.depth is needed: the run has no flowing layer to size the grid from (grid_depth=…)")
    return num.depth_factor * need


def build_pde(scene: Scene, schedule: FeedSchedule | None = None) -> FedColumnPDE:
    """The first-phase :class:`FedColumnPDE` of ``scene`` (a heap, or the plane flow on an incline)."""
    from heaptransient.theory.steady import velocity_profile

    feed = _feed_of(scene)
    schedule = schedule or FeedSchedule.from_feed(feed)
    m, num, run = scene.material, scene.numerics, scene.run
    target = fed_steady_state(scene)
    if feed.incline is None:
        tan0 = initial_tan_theta(scene, schedule)
        grid = DepthGrid(heap_grid_depth(scene, schedule, [tan0]), num.cells, num.grid)
        u0 = np.zeros(num.cells)
        if run.initial_angle is not None or run.initial != "rest":
            u0 = _initial_factor(run) * velocity_profile(grid.centres, tan0, scene.width, m)
        geometry: HeapGeometry | InclineGeometry = HeapGeometry(feed.length, feed.column_position)
        return FedColumnPDE(scene, geometry, grid, schedule, u0, tan0, 0.0, target)
    h0 = initial_depth(scene, schedule)
    grid = DepthGrid(1.0, num.cells, num.grid, rigid_bottom=True)  # the incline under the plane flow
    u0 = np.zeros(num.cells)
    if run.initial_angle is not None or run.initial != "rest":
        tan_init = _tan(run.initial_angle) if run.initial_angle is not None else _tan(feed.incline)
        u0 = _initial_factor(run) * velocity_profile(h0 * grid.centres, tan_init, scene.width, m, h0)
    geometry = InclineGeometry(feed.length, math.radians(feed.incline))
    return FedColumnPDE(scene, geometry, grid, schedule, u0, h0, 0.0, target)


def output_grid(scene: Scene, schedule: FeedSchedule, first: FedColumnPDE) -> DepthGrid:
    """Fixed depths on which every stored profile is given (the pile phase's grid on an incline)."""
    if first.geometry.kind == "heap":
        return first.grid
    m, num, tan_b = scene.material, scene.numerics, _tan(_incline_deg(scene))
    h0 = first.surface
    q_max = schedule.maximum()
    deepest = [h0]
    q_b = threshold_flux(tan_b, scene.width, m)
    if q_max < q_b and q_max > 0:
        deepest.append(plane_depth(q_max, tan_b, scene.width, m))
    else:
        deepest += [
            _yield_depth(tan_b, scene.width, m),
            _yield_depth(_pile_angle(q_max, scene.width, m), scene.width, m),
        ]
    depth = num.depth if num.depth is not None and num.depth > max(deepest) else num.depth_factor * max(deepest)
    return DepthGrid(depth, num.cells, num.grid)


def pile_from_plane(plane: FedColumnPDE, y: np.ndarray, out_grid: DepthGrid) -> FedColumnPDE:
    """The pile phase on the incline, continuing the plane state ``y`` (σ = 0, same outflux)."""
    scene = plane.scene
    feed = _feed_of(scene)
    u, (h_n, outflux) = plane.unpack(y)
    z_plane = h_n * plane.grid.centres
    u2 = np.interp(out_grid.centres, np.r_[z_plane, h_n], np.r_[u, 0.0], right=0.0)
    geometry = HeapGeometry(
        feed.length,
        feed.column_position,
        theta_base=math.radians(_incline_deg(scene)),
        base_mass=feed.length * h_n,
        base_height=h_n,
    )
    return FedColumnPDE(scene, geometry, out_grid, plane.schedule, u2, 0.0, outflux, plane.target)


def prepare(scene: Scene) -> tuple[FeedSchedule, FedColumnPDE, DepthGrid]:
    """``(schedule, first-phase PDE, output grid)`` of a fed scene; fails on a bad scene before any run."""
    schedule = FeedSchedule.from_feed(_feed_of(scene))
    eq = build_pde(scene, schedule)
    return schedule, eq, output_grid(scene, schedule, eq)
