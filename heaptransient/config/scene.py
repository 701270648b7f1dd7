"""Scenes: frozen, validated descriptions of what to simulate.

A :class:`Scene` gathers the material, the channel, the drive, the bottom, the
numerics and the run settings. Each section is a frozen dataclass that checks its
own fields; :class:`Scene` checks what the sections imply together. An invalid
value raises :class:`SceneError`, whose message names the field, the value and
what is valid.

Flat names (``width=19``, ``angle=25``, ``cells=400`` …, see :data:`OVERRIDES`) address
the fields from scenario scripts and the command line through
:meth:`Scene.with_overrides`; an unknown name is an error that lists the valid ones.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import numbers
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, NoReturn, overload

import numpy as np

from heaptransient.errors import InputError
from heaptransient.theory import units
from heaptransient.theory.rheology import REGULARISATIONS
from heaptransient.tools.paths import safe_name

if TYPE_CHECKING:
    import numpy.typing as npt

    from heaptransient.theory.steady import SteadyState


class SceneError(InputError):
    """An invalid scene field: the message names the field, the value and the valid range."""


def _infinite_is_none(value: object) -> object:
    """``inf`` for a length that may be absent (no side walls, no bottom) means the same as None."""
    if isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)) and value == math.inf:
        return None
    return value


def _fail(path: str, value: object, rule: str) -> NoReturn:
    raise SceneError(f"{path} = {value!r} is invalid: {rule}")


@overload
def _number(
    path: str,
    value: object,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_incl: bool = False,
    hi_incl: bool = False,
    optional: Literal[False] = False,
) -> float: ...


@overload
def _number(
    path: str,
    value: object,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_incl: bool = False,
    hi_incl: bool = False,
    optional: bool,
) -> float | None: ...


def _number(
    path: str,
    value: object,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_incl: bool = False,
    hi_incl: bool = False,
    optional: bool = False,
) -> float | None:
    """Validate a real number; returns it as float (or None when optional and absent)."""
    if value is None:
        if optional:
            return None
        _fail(path, value, "a number is required")
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        _fail(path, value, "must be a number")
    value = float(value)
    if not math.isfinite(value):
        _fail(path, value, "must be finite (not NaN or infinite)")
    if lo is not None and (value < lo or (value == lo and not lo_incl)):
        _fail(path, value, f"must be {'≥' if lo_incl else '>'} {lo:g}")
    if hi is not None and (value > hi or (value == hi and not hi_incl)):
        _fail(path, value, f"must be {'≤' if hi_incl else '<'} {hi:g}")
    return value


def _choice(path: str, value: object, choices: tuple[str, ...]) -> None:
    if value not in choices:
        _fail(path, value, f"choose one of {', '.join(map(repr, choices))}")


def _freeze(obj: object, name: str, value: object) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class Material:
    """Grains and walls. Defaults: the paper's glass beads (§2.1, §4.1).

    ``mu_s``, ``mu_2`` and ``i0`` define μ(I); ``mu_w`` is the Coulomb friction of the
    grains on the smooth side walls; ``phi`` the solid fraction; ``d_mm`` the grain
    diameter in mm and ``rho_s`` the grain density in kg/m³ (used only for
    dimensional input and output).
    """

    mu_s: float = math.tan(math.radians(20.9))
    mu_2: float = math.tan(math.radians(32.76))
    i0: float = 0.279
    mu_w: float = math.tan(math.radians(10.4))
    phi: float = 0.6
    d_mm: float = 0.53
    rho_s: float = 2450.0

    def __post_init__(self) -> None:
        _freeze(self, "mu_s", _number("material.mu_s", self.mu_s, lo=0))
        mu_2 = _number("material.mu_2", self.mu_2, lo=0)
        if mu_2 <= self.mu_s:
            _fail("material.mu_2", mu_2, f"must be greater than material.mu_s = {self.mu_s:.6g}")
        _freeze(self, "mu_2", mu_2)
        _freeze(self, "i0", _number("material.i0", self.i0, lo=0))
        _freeze(self, "mu_w", _number("material.mu_w", self.mu_w, lo=0))
        _freeze(self, "phi", _number("material.phi", self.phi, lo=0, hi=1, hi_incl=True))
        _freeze(self, "d_mm", _number("material.d_mm", self.d_mm, lo=0))
        _freeze(self, "rho_s", _number("material.rho_s", self.rho_s, lo=0))

    @classmethod
    def glass_beads(cls) -> Material:
        """The paper's glass beads: d = 0.53 mm, μs = tan 20.9°, μ2 = tan 32.76°, I0 = 0.279, μw = tan 10.4°."""
        return cls()

    @property
    def theta_s_deg(self) -> float:
        """θs = atan μs in degrees: below it a pile does not flow."""
        return math.degrees(math.atan(self.mu_s))

    @property
    def theta_2_deg(self) -> float:
        """θ2 = atan μ2 in degrees: above it the surface layer accelerates."""
        return math.degrees(math.atan(self.mu_2))


WALLS = ("coulomb", "noslip")
"""Side-wall conditions: Coulomb sliding (smooth glass, the paper's) or no slip (rough walls; the section only)."""


@dataclass(frozen=True)
class Channel:
    """Channel between two side walls; ``width`` is W* = W/d, ``None`` for no side walls.

    ``wall`` is the side walls' condition (:data:`WALLS`): ``"coulomb"`` (sliding friction
    μw P, the column's and the section's) or ``"noslip"`` (u = 0 on the walls; the
    cross-channel section only).
    """

    width: float | None = 57.0
    wall: str = "coulomb"

    def __post_init__(self) -> None:
        # the continuum model needs at least a grain across; beyond 1e7 grains use width=None
        # (or inf: walls infinitely far apart are no walls)
        width = _infinite_is_none(self.width)
        _freeze(self, "width", _number("channel.width", width, lo=1, hi=1e7, lo_incl=True, hi_incl=True, optional=True))
        _choice("channel.wall", self.wall, WALLS)

    @classmethod
    def from_cm(cls, width_cm: float, material: Material) -> Channel:
        """Channel of width ``width_cm`` centimetres for grains of ``material.d_mm``."""
        _number("channel.width_cm", width_cm, lo=0)
        return cls(units.width_from_cm(width_cm, material.d_mm))


@dataclass(frozen=True)
class Drive:
    """What drives the flow: a fixed surface angle in degrees, or a flux Q* per unit width.

    With ``flux`` the surface angle is the one at which the steady flow carries Q*
    (the paper's control parameter, eq. scaling). Exactly one of them is set.
    """

    angle: float | None = None
    flux: float | None = 31.5

    def __post_init__(self) -> None:
        angle = _number("drive.angle", self.angle, lo=0, hi=90, optional=True)
        q = _number("drive.flux", self.flux, lo=0, optional=True)
        if (angle is None) == (q is None):
            _fail("drive", (angle, q), "set exactly one of drive.angle (degrees) and drive.flux (Q*)")
        _freeze(self, "angle", angle)
        _freeze(self, "flux", q)


@dataclass(frozen=True)
class Bottom:
    """A rigid, rough, no-slip bottom at depth ``depth`` = z_b/d below the surface; ``None`` for a semi-infinite pile."""

    depth: float | None = None

    def __post_init__(self) -> None:
        # an infinitely deep bottom is no bottom: a semi-infinite pile
        _freeze(self, "depth", _number("bottom.depth", _infinite_is_none(self.depth), lo=0, optional=True))


LAWS = ("local", "nonlocal")
"""The stress laws: the paper's local μ(I), or the non-local granular fluidity model (:mod:`heaptransient.fluidity`)."""
FLUIDITY_VARIANTS = ("linear", "saturating")
"""The fluidity law's local limit: μ = μs + b I (Kamrin & Koval's, default) or the paper's saturating μ(I)."""
FLUIDITY_BOUNDARIES = ("neumann", "dirichlet")
"""Conditions on the fluidity g at the free surface and at a rigid bottom: ∂g/∂z = 0 or g = 0."""


@dataclass(frozen=True)
class Rheology:
    """The stress law (docs/nonlocal.md).

    law
        ``"local"`` (default: the paper's μ(I), regularised as ``numerics`` says) or ``"nonlocal"``
        (the granular fluidity model: γ̇ = g μ with
        t0 ∂g/∂t = A² ∂²g/∂z² − (μs − μ) g − b μ g²/√P; :mod:`heaptransient.fluidity`).
    a
        the non-local amplitude A (in grain diameters; 0.48 for glass beads, Kamrin & Koval 2012).
    t0
        the fluidity's time scale, in √(d/g): how fast a layer starts or stops, not where
        (steady states do not depend on it).
    variant
        the law's local limit: ``"linear"`` (μ = μs + b I, b = (μ2 − μs)/I0; the published model)
        or ``"saturating"`` (g_loc consistent with the paper's μ(I)).
    surface, bottom
        the fluidity's condition at the free surface and at a rigid bottom: ``"neumann"`` (∂g/∂z = 0)
        or ``"dirichlet"`` (g = 0). A pile's grid bottom, in the static bed, always has g = 0.
    wall
        the fluidity's condition at the side walls of the cross-channel section (``model=section``):
        ``"neumann"`` (default: no flux of fluidity into the wall) or ``"dirichlet"`` (g = 0 on the wall).
    seed
        a run from rest starts with g = the local law's fluidity of the static stress ratio plus
        ``seed`` (in √(g/d)): g = 0 is a fixed point of the model, a layer never starts from it.
    floor
        g_ε: the viscosity P/√(g² + g_ε²) stays finite where g = 0 (the static bed then creeps at
        γ̇ ≈ μ g_ε); far below any creep the runs resolve.
    """

    law: str = "local"
    a: float = 0.48
    t0: float = 1.0
    variant: str = "linear"
    surface: str = "neumann"
    bottom: str = "dirichlet"
    wall: str = "neumann"
    seed: float = 1e-3
    floor: float = 1e-12

    def __post_init__(self) -> None:
        _choice("rheology.law", self.law, LAWS)
        _freeze(self, "a", _number("rheology.a", self.a, lo=0, lo_incl=True))
        _freeze(self, "t0", _number("rheology.t0", self.t0, lo=0))
        _choice("rheology.variant", self.variant, FLUIDITY_VARIANTS)
        _choice("rheology.surface", self.surface, FLUIDITY_BOUNDARIES)
        _choice("rheology.bottom", self.bottom, FLUIDITY_BOUNDARIES)
        _choice("rheology.wall", self.wall, FLUIDITY_BOUNDARIES)
        _freeze(self, "seed", _number("rheology.seed", self.seed, lo=0))
        _freeze(self, "floor", _number("rheology.floor", self.floor, lo=0))

    @property
    def nonlocal_law(self) -> bool:
        """True for the non-local fluidity law."""
        return self.law == "nonlocal"


MODELS = ("column", "section")
"""The models a scene can run: the paper's column, or the cross-channel section."""
DEFAULT_CELLS_Y = 24
"""The section's default cells across the channel (12 on the half channel)."""
MIN_CELLS_Y = 8
"""The fewest cells across the channel: four on each half, the wall cell at most W/16 wide (graded)."""
WALL_GRADING = 0.5
"""The section's y-grading towards the walls (:class:`heaptransient.section.grid.SectionGrid`): wall cells half a uniform one."""
WALL_LAYER_CELLS = 2.0
"""A wall layer must hold this many wall cells: the wall cell at most h/2 wide (h the closed-form flowing depth)."""


def wall_layer_cells_y(width: float, h: float) -> int:
    """Cells across the whole channel whose graded wall cell is at most h/:data:`WALL_LAYER_CELLS` wide: the
    smallest even count, at least :data:`MIN_CELLS_Y` (the rule of the section's scene check)."""
    need = math.ceil(width * (1.0 - WALL_GRADING) * WALL_LAYER_CELLS / h)
    return max(need + need % 2, MIN_CELLS_Y)


@dataclass(frozen=True)
class Numerics:
    """How to discretise and integrate.

    cells
        number of finite-volume cells in depth.
    regularisation
        the μ(I) stress near γ̇ = 0: one of :data:`heaptransient.theory.rheology.REGULARISATIONS`,
        or ``"exact"``: the yield threshold and the wall friction treated exactly
        (:mod:`heaptransient.column.exact_step`; backward Euler, ``eps`` then only seeds each step).
    eps
        its shear-rate scale γ̇ε (in √(g/d)); the steady error it causes is ≈ 50 eps in q.
    wall_eps
        velocity scale of the regularised wall-friction sign, in √(gd); ``None`` = ``eps``.
    method
        time integrator: ``"trbdf2"`` (2nd order, L-stable) or ``"euler"`` (backward Euler, 1st order).
    rtol, atol
        local error tolerances of the adaptive step (atol in units of the steady surface velocity).
    depth_factor
        on a pile, the grid reaches this many times the yield depth h (must be > 1).
    depth
        on a pile, the grid depth D itself (overrides ``depth_factor``); needed when
        the scene has no flowing layer to size the grid from (below θs, from rest).
    grid
        ``"graded"`` (default: cells cluster at the surface, where γ̇ ~ √z, and at a rigid
        grid bottom, where a layer set moving forms a boundary layer; see
        :mod:`heaptransient.column.grid`), ``"quadratic"`` (z = D ξ², graded at the surface
        only) or ``"uniform"``.
    model
        ``"column"`` (default: the paper's 1-D column, uniform across the channel) or
        ``"section"`` (the cross-channel section u(y, z, t) between the side walls,
        :mod:`heaptransient.section`; ``cells`` in depth, ``cells_y`` across).
    cells_y
        the section's cells across the whole channel (graded towards the walls); ``half``
        keeps the wall half, ``cells_y/2`` cells, so ``cells_y`` must then be even.
        ``None``: :data:`DEFAULT_CELLS_Y`.
    half
        the section on the half channel 0 ≤ y ≤ W/2 with a symmetry plane at W/2 (the
        flow between two equal walls is symmetric): half the cells, the same solution.
    """

    cells: int = 200
    regularisation: str = "sqrt"
    eps: float = 1e-7
    wall_eps: float | None = None
    method: str = "trbdf2"
    rtol: float = 1e-4
    atol: float = 1e-6
    depth_factor: float = 1.25
    depth: float | None = None
    grid: str = "graded"
    model: str = "column"
    cells_y: int | None = None
    half: bool = True

    def __post_init__(self) -> None:
        if isinstance(self.cells, (bool, np.bool_)) or not isinstance(self.cells, numbers.Integral) or self.cells < 4:
            _fail("numerics.cells", self.cells, "must be an integer ≥ 4")
        _freeze(self, "cells", int(self.cells))
        _choice("numerics.regularisation", self.regularisation, (*REGULARISATIONS, "exact"))
        _freeze(self, "eps", _number("numerics.eps", self.eps, lo=0))
        _freeze(self, "wall_eps", _number("numerics.wall_eps", self.wall_eps, lo=0, optional=True))
        _choice("numerics.method", self.method, ("trbdf2", "euler"))
        _freeze(self, "rtol", _number("numerics.rtol", self.rtol, lo=0, hi=1))
        _freeze(self, "atol", _number("numerics.atol", self.atol, lo=0, hi=1))
        _freeze(self, "depth_factor", _number("numerics.depth_factor", self.depth_factor, lo=1))
        _freeze(self, "depth", _number("numerics.depth", self.depth, lo=0, optional=True))
        _choice("numerics.grid", self.grid, ("graded", "quadratic", "uniform"))
        _choice("numerics.model", self.model, MODELS)
        if self.cells_y is not None:
            n = self.cells_y
            if isinstance(n, (bool, np.bool_)) or not isinstance(n, numbers.Integral) or n < MIN_CELLS_Y:
                _fail("numerics.cells_y", n, f"must be an integer ≥ {MIN_CELLS_Y} (cells across the channel)")
            _freeze(self, "cells_y", int(n))
        if not isinstance(self.half, (bool, np.bool_)):
            _fail("numerics.half", self.half, "must be true or false")
        _freeze(self, "half", bool(self.half))
        if self.half and self.cells_y is not None and self.cells_y % 2:
            _fail(
                "numerics.cells_y",
                self.cells_y,
                "must be even with half=true (the half channel holds cells_y/2 cells); or set half=false",
            )

    @property
    def section_cells_y(self) -> int:
        """Cells across the section's grid: ``cells_y`` (default :data:`DEFAULT_CELLS_Y`), halved when ``half``."""
        n = DEFAULT_CELLS_Y if self.cells_y is None else self.cells_y
        return n // 2 if self.half else n

    @property
    def wall_velocity_scale(self) -> float:
        """uε of the regularised wall-friction sign: ``wall_eps``, or ``eps`` when unset."""
        return self.wall_eps if self.wall_eps is not None else self.eps

    def creep_velocity(self, depth: float) -> float:
        """Velocity of the creeping static bed of a regularised run on a grid ``depth`` deep: 10 (γ̇ε D + uε).

        Below it a flow is indistinguishable from creep (arrested); no tolerance can ask for less.
        """
        return 10.0 * (self.eps * depth + self.wall_velocity_scale)


@dataclass(frozen=True)
class Run:
    """Run settings, in simulation time (units of √(d/g)).

    t_end
        final time; the run stops earlier once it is steady.
    t_store
        interval between stored states; ``None`` stores t = 0 and then 250 times
        spaced geometrically from 0.1 to t_end (relaxation is fast early, slow late).
    steady_tol
        steady when the residual of the steady equation, relative to the weight
        φ sin θ of the flowing layer, falls below this.
    initial
        ``"rest"`` (u = 0) or ``"steady"`` (the closed-form profile) or a number: that
        multiple of the closed-form profile.
    initial_angle
        start instead from the closed-form steady profile at this surface angle
        (degrees), times ``initial`` when that is a number: a spin-down or spin-up.
    """

    t_end: float = 20000.0
    t_store: float | None = None
    steady_tol: float = 1e-7
    initial: str | float = "rest"
    initial_angle: float | None = None

    def __post_init__(self) -> None:
        _freeze(self, "t_end", _number("run.t_end", self.t_end, lo=0))
        _freeze(self, "t_store", _number("run.t_store", self.t_store, lo=0, optional=True))
        _freeze(self, "steady_tol", _number("run.steady_tol", self.steady_tol, lo=0, hi=1))
        if isinstance(self.initial, str):
            _choice("run.initial", self.initial, ("rest", "steady"))
        elif self.initial is None:
            _fail("run.initial", None, "choose 'rest', 'steady' or a factor ≥ 0 of the steady profile")
        else:
            _freeze(self, "initial", _number("run.initial", self.initial, lo=0, lo_incl=True))
        _freeze(self, "initial_angle", _number("run.initial_angle", self.initial_angle, lo=0, hi=90, optional=True))

    def store_times(self, t_start: float = 0.0) -> npt.NDArray[np.float64]:
        """Simulation times at which states are stored and diagnosed, after ``t_start``."""
        import numpy as np

        if self.t_store is not None:
            times = np.arange(0.0, self.t_end + 0.5 * self.t_store, self.t_store)
        else:
            times = np.concatenate([[0.0], np.geomspace(min(0.1, self.t_end), self.t_end, 250)])
        times = times[times >= t_start]
        return np.unique(np.append(times, self.t_end))

    def times_still_to_store(self, t0: float, last_stored: float) -> npt.NDArray[np.float64]:
        """The stored times a run resumed at ``t0`` has still to store; ``last_stored`` is the last it stored.

        Those after t0, and t0 itself when it is a stored time the run had not stored yet:
        a stop can end a run on that very step boundary, before its trackers see it.
        """
        times = self.store_times(t0)
        return times[(times > t0) | ((times == t0) & (last_stored < t0))]


FEED_KINDS = ("constant", "step", "ramp", "table")


def _table(path: str, value: Any) -> tuple[float, ...] | None:
    """A tuple of floats from a sequence or a comma-separated string (command line)."""
    if value is None:
        return None
    if isinstance(value, str):
        try:
            value = [float(x) for x in value.replace(";", ",").split(",") if x.strip()]
        except ValueError:
            _fail(path, value, "must be comma-separated numbers, e.g. 0,1000,5000")
    if isinstance(value, numbers.Real):
        value = [value]
    try:
        items = [_number(path, x, lo=0, lo_incl=True) for x in value]
    except TypeError:
        _fail(path, value, "must be a sequence of numbers")
    if not items:
        _fail(path, value, "must hold at least one number")
    return tuple(items)


@dataclass(frozen=True)
class Feed:
    """A flux Q_in(t) fed into a channel segment: the free surface moves (docs/model.md, "Feeding the heap").

    A scene with a feed is driven by it: its ``drive`` is not used, the surface
    angle is part of the solution. Fluxes are Q* (per unit width, in d √(gd)),
    times in √(d/g), lengths in grain diameters.

    flux
        Q_in at t = 0 (for ``table``: set to the table's first value).
    kind
        ``constant``; ``step`` to ``flux_to`` at ``time``; ``ramp`` from ``flux`` at
        ``time`` linearly to ``flux_to`` at ``time + duration``; ``table`` of
        ``times``/``values`` (linear interpolation, constant outside). ``None``:
        inferred (a table if ``times`` is given, else a ramp if ``duration`` > 0 and
        ``flux_to`` is given, else a step if ``flux_to`` is given, else constant).
    length
        L, the length of the fed segment: the stored volume per unit width is
        L²/2 · tan θ on a heap, L·H on an incline.
    position
        X, the column's distance from the lip (heap) or from the downstream end of
        the pile (incline); ``None`` = L/2.
    incline
        θ_b in degrees: a rough incline without end plate, the surface parallel to the
        bottom while the whole layer flows (``bottom.depth`` is then the initial depth
        H(0)); ``None`` = a heap with an end plate (the experiment).
    """

    flux: float = 31.5
    kind: str | None = None
    flux_to: float | None = None
    time: float = 0.0
    duration: float = 0.0
    times: tuple | str | None = None
    values: tuple | str | None = None
    length: float = 2000.0
    position: float | None = None
    incline: float | None = None

    def __post_init__(self) -> None:
        times, values = _table("feed.times", self.times), _table("feed.values", self.values)
        _freeze(self, "times", times)
        _freeze(self, "values", values)
        kind = self.kind
        if kind is None:
            kind = (
                "table"
                if times is not None
                else "ramp"
                if self.flux_to is not None and self.duration
                else "step"
                if self.flux_to is not None
                else "constant"
            )
        _choice("feed.kind", kind, FEED_KINDS)
        _freeze(self, "kind", kind)
        if kind == "table":
            if times is None or values is None or len(times) != len(values):
                _fail("feed.times", times, "a table feed needs feed.times and feed.values of the same length")
            if any(b <= a for a, b in zip(times, times[1:])):
                _fail("feed.times", times, "must increase strictly")
            _freeze(self, "flux", values[0])
        elif times is not None or values is not None:
            _fail("feed.times", times, f"only a table feed has times and values (feed.kind = {kind!r})")
        _freeze(self, "flux", _number("feed.flux", self.flux, lo=0, lo_incl=True))
        flux_to = _number("feed.flux_to", self.flux_to, lo=0, lo_incl=True, optional=True)
        if kind in ("step", "ramp") and flux_to is None:
            _fail("feed.flux_to", None, f"a {kind} feed needs the flux it goes to (feed_to=Q*)")
        if kind in ("constant", "table") and flux_to is not None:
            _fail("feed.flux_to", flux_to, f"only a step or a ramp goes to a flux (feed.kind = {kind!r})")
        _freeze(self, "flux_to", flux_to)
        _freeze(self, "time", _number("feed.time", self.time, lo=0, lo_incl=True))
        duration = _number("feed.duration", self.duration, lo=0, lo_incl=True)
        if kind == "ramp" and duration == 0:
            _fail("feed.duration", duration, "a ramp needs a duration > 0 (feed_duration=…); use a step for a jump")
        if kind != "ramp" and duration != 0:
            _fail("feed.duration", duration, f"only a ramp has a duration (feed.kind = {kind!r})")
        _freeze(self, "duration", duration)
        length = _number("feed.length", self.length, lo=0)
        _freeze(self, "length", length)
        _freeze(self, "position", _number("feed.position", self.position, lo=0, hi=length, hi_incl=True, optional=True))
        _freeze(self, "incline", _number("feed.incline", self.incline, lo=0, hi=90, optional=True))

    @property
    def column_position(self) -> float:
        """X: the column's distance from the lip (L/2 unless set)."""
        return 0.5 * self.length if self.position is None else self.position


# flat override name -> (section, field)
OVERRIDES = {
    "mu_s": ("material", "mu_s"),
    "mu_2": ("material", "mu_2"),
    "i0": ("material", "i0"),
    "mu_w": ("material", "mu_w"),
    "phi": ("material", "phi"),
    "d_mm": ("material", "d_mm"),
    "rho_s": ("material", "rho_s"),
    "width": ("channel", "width"),
    "wall": ("channel", "wall"),
    "angle": ("drive", "angle"),
    "flux": ("drive", "flux"),
    "bottom": ("bottom", "depth"),
    "cells": ("numerics", "cells"),
    "regularisation": ("numerics", "regularisation"),
    "eps": ("numerics", "eps"),
    "wall_eps": ("numerics", "wall_eps"),
    "method": ("numerics", "method"),
    "rtol": ("numerics", "rtol"),
    "atol": ("numerics", "atol"),
    "depth_factor": ("numerics", "depth_factor"),
    "grid_depth": ("numerics", "depth"),
    "grid": ("numerics", "grid"),
    "model": ("numerics", "model"),
    "cells_y": ("numerics", "cells_y"),
    "half": ("numerics", "half"),
    "t_end": ("run", "t_end"),
    "t_store": ("run", "t_store"),
    "steady_tol": ("run", "steady_tol"),
    "initial": ("run", "initial"),
    "initial_angle": ("run", "initial_angle"),
    "rheology": ("rheology", "law"),
    "nonlocal_a": ("rheology", "a"),
    "t0": ("rheology", "t0"),
    "fluidity_variant": ("rheology", "variant"),
    "fluidity_surface": ("rheology", "surface"),
    "fluidity_bottom": ("rheology", "bottom"),
    "fluidity_wall": ("rheology", "wall"),
    "fluidity_seed": ("rheology", "seed"),
    "fluidity_floor": ("rheology", "floor"),
}
"""Names accepted by :meth:`Scene.with_overrides` and on the command line."""

FEED_OVERRIDES = {
    "feed": "flux",
    "feed_kind": "kind",
    "feed_to": "flux_to",
    "feed_time": "time",
    "feed_duration": "duration",
    "feed_times": "times",
    "feed_values": "values",
    "length": "length",
    "position": "position",
    "incline": "incline",
}
"""Flat names of the :class:`Feed` fields. ``feed=Q`` gives a scene a feed (``feed=none`` removes it);
the others change the feed and need one (``feed_times`` and ``feed_values`` together make a table)."""

DIMENSIONAL = {
    "width_cm": "channel width in cm (sets width = W/d)",
    "flux_m2s": "flux per unit width in m²/s (sets flux = Q*)",
    "mass_flow": "mass flow in kg/s through the channel (sets flux via Q = ṁ/(W ρs φ))",
}
"""Dimensional inputs, converted with the scene's grain diameter and density."""


@dataclass(frozen=True)
class Scene:
    """Everything a run needs. Build one with keywords, or change one with :meth:`with_overrides`."""

    material: Material = field(default_factory=Material)
    channel: Channel = field(default_factory=Channel)
    drive: Drive = field(default_factory=Drive)
    bottom: Bottom = field(default_factory=Bottom)
    numerics: Numerics = field(default_factory=Numerics)
    run: Run = field(default_factory=Run)
    name: str = "scene"
    feed: Feed | None = None
    rheology: Rheology = field(default_factory=Rheology)

    def __post_init__(self) -> None:
        try:
            safe_name(self.name, "name")  # run directories are named after the scene
        except InputError as err:
            raise SceneError(str(err)) from None
        for part, cls in (
            ("material", Material),
            ("channel", Channel),
            ("drive", Drive),
            ("bottom", Bottom),
            ("numerics", Numerics),
            ("run", Run),
            ("rheology", Rheology),
        ):
            if not isinstance(getattr(self, part), cls):
                _fail(part, getattr(self, part), f"must be a heaptransient.{cls.__name__}")
        if self.feed is not None:
            self._check_feed()
        if self.rheology.nonlocal_law:
            self._check_nonlocal()
        if self.numerics.model == "section":
            self._check_section()
        elif self.channel.wall != "coulomb" and self.feed is not None:
            _fail(
                "channel.wall",
                self.channel.wall,
                "a fed heap has Coulomb walls only: no-slip walls need the cross-channel section, whose surface is "
                "fixed (no feed); set wall=coulomb, or drop the feed (feed=none) and set model=section",
            )
        elif self.channel.wall != "coulomb":
            _fail("channel.wall", self.channel.wall, "no-slip walls need the cross-channel section: set model=section")
        if self.channel.width is None and self.bottom.depth is None:
            _fail(
                "bottom.depth",
                None,
                "a channel without side walls (width=None) has no steady state on a "
                "semi-infinite pile; give a rigid bottom depth (e.g. bottom=20)",
            )

    def _check_nonlocal(self) -> None:
        """What the non-local fluidity column (rheology.law = 'nonlocal') supports, each refusal naming its field."""
        if self.feed is not None:
            _fail(
                "feed", self.feed.flux, "the non-local fluidity column has a fixed surface: remove the feed (feed=none)"
            )
        if self.numerics.regularisation == "exact":
            _fail(
                "numerics.regularisation",
                "exact",
                "the non-local fluidity law has no yield threshold to treat exactly: use the default (regularisation=sqrt)",
            )
        if self.run.initial_angle is not None:
            _fail("run.initial_angle", self.run.initial_angle, "the non-local column starts from rest: remove it")
        if self.run.initial != "rest":
            _fail("run.initial", self.run.initial, "the non-local column starts from rest (initial=rest)")

    def _check_section(self) -> None:
        """What the cross-channel section (numerics.model = 'section') supports, each refusal naming its field."""
        if self.feed is not None:
            _fail("feed", self.feed.flux, "the cross-channel section has a fixed surface: remove the feed (feed=none)")
        if self.channel.width is None:
            _fail("channel.width", None, "the cross-channel section lies between side walls: give width=… (e.g. 57)")
        if self.numerics.regularisation == "exact":
            _fail(
                "numerics.regularisation",
                "exact",
                "the exact-yield step is the column's (a tridiagonal energy); the section needs a "
                f"regularised stress: choose one of {', '.join(map(repr, REGULARISATIONS))}",
            )
        h = self._closed_form_depth()
        span = self.channel.width * (0.5 if self.numerics.half else 1.0)
        wall_cell = span * (1.0 - WALL_GRADING) / self.numerics.section_cells_y
        if h is not None and wall_cell > h / WALL_LAYER_CELLS:
            _fail(
                "numerics.cells_y",
                self.numerics.cells_y or DEFAULT_CELLS_Y,
                f"the grid is too coarse to hold the wall layer: wall cells {wall_cell:.3g} d wide where the "
                f"flowing layer is h = {h:.3g} d deep; give cells_y ≥ {wall_layer_cells_y(self.channel.width, h)}",
            )

    def _closed_form_depth(self) -> float | None:
        """The closed form's flowing depth h (the wall layer's scale), None where it has none."""
        try:
            h = self.steady().h
        except InputError:
            return None  # the drive's own error is raised where the run needs it
        return float(h) if h is not None and math.isfinite(h) and h > 0 else None

    def _check_feed(self) -> None:
        if not isinstance(self.feed, Feed):
            _fail("feed", self.feed, "must be a heaptransient.Feed or None")
        if self.numerics.regularisation == "exact":
            _fail(
                "numerics.regularisation",
                "exact",
                "exact yield is not supported on a moving surface (a fed "
                f"scene) yet; choose one of {', '.join(map(repr, REGULARISATIONS))} (e.g. regularisation=sqrt)",
            )
        if self.feed.incline is None and self.channel.width is None:
            _fail(
                "channel.width",
                None,
                "a fed heap needs side walls: without them a pile has no steady state "
                "(give width=…, or feed.incline for a rough incline)",
            )
        if self.feed.incline is None and self.bottom.depth is not None:
            _fail(
                "bottom.depth",
                self.bottom.depth,
                "a fed heap rests on its own static bed, its surface moves: "
                "set bottom=none (or give feed.incline: on an incline bottom.depth is the initial depth H(0))",
            )

    # ------------------------------------------------------------ derived
    @property
    def width(self) -> float | None:
        return self.channel.width

    def steady(self) -> SteadyState:
        """The paper's closed-form steady state for this scene (:class:`heaptransient.theory.steady.SteadyState`)."""
        from heaptransient.theory.steady import steady_state

        if self.feed is not None:  # the feed's final value sets it (heaptransient.theory.fed_steady)
            from heaptransient.theory.fed_steady import fed_steady_state

            return fed_steady_state(self)
        if self.drive.angle is not None:
            return steady_state(
                self.material, self.width, tan_theta=math.tan(math.radians(self.drive.angle)), bottom=self.bottom.depth
            )
        return steady_state(self.material, self.width, q=self.drive.flux, bottom=self.bottom.depth)

    @property
    def tan_theta(self) -> float:
        """tan θ of the surface: the drive's angle, or the angle whose steady flux is the drive's flux."""
        return self.steady().tan_theta

    # ---------------------------------------------------------- overrides
    def with_overrides(self, **overrides: Any) -> Scene:
        """A copy with fields changed by flat name (:data:`OVERRIDES`, :data:`DIMENSIONAL`).

        Values may be strings (from a command line): numbers are parsed, ``none`` is None.
        Setting ``angle`` clears ``flux`` and the other way round.
        """
        sections = {
            name: getattr(self, name)
            for name in ("material", "channel", "drive", "bottom", "numerics", "run", "rheology")
        }
        changes: dict[str, dict[str, Any]] = {name: {} for name in sections}
        name = overrides.pop("name", self.name)
        dimensional, feed_changes = {}, {}
        for key, raw in overrides.items():
            if key in DIMENSIONAL:
                dimensional[key] = _parse(key, raw, float)
                continue
            if key in FEED_OVERRIDES:
                fname = FEED_OVERRIDES[key]
                feed_changes[fname] = _parse(key, raw, {f.name: f.type for f in dataclasses.fields(Feed)}[fname])
                continue
            if key not in OVERRIDES:
                valid = sorted([*OVERRIDES, *DIMENSIONAL, *FEED_OVERRIDES])
                close = difflib.get_close_matches(key, valid, n=1)
                hint = f" Did you mean {close[0]!r}?" if close else ""
                raise SceneError(f"unknown scene field {key!r}.{hint} Valid names: {', '.join(valid)}")
            section, fname = OVERRIDES[key]
            kind = {f.name: f.type for f in dataclasses.fields(sections[section])}[fname]
            changes[section][fname] = _parse(key, raw, kind)
        material = dataclasses.replace(sections["material"], **changes["material"])
        for dim, plain in (
            ("width_cm", ("channel", "width")),
            ("flux_m2s", ("drive", "flux")),
            ("mass_flow", ("drive", "flux")),
        ):
            if dim in dimensional and plain[1] in changes[plain[0]]:
                raise SceneError(f"{dim} and {plain[1]} both set the {plain[0]} {plain[1]}: give only one")
        if "flux_m2s" in dimensional and "mass_flow" in dimensional:
            raise SceneError("flux_m2s and mass_flow both set the flux: give only one")
        if "width_cm" in dimensional:
            changes["channel"]["width"] = units.width_from_cm(
                _number("width_cm", dimensional["width_cm"], lo=0), material.d_mm
            )
        if "flux_m2s" in dimensional:
            changes["drive"]["flux"] = units.flux_from_si(
                _number("flux_m2s", dimensional["flux_m2s"], lo=0), material.d_mm
            )
        if "mass_flow" in dimensional:
            width = changes["channel"].get("width", sections["channel"].width)
            width = _number("channel.width", width, lo=0, optional=True)
            if width is None:
                raise SceneError("mass_flow needs a channel width (set width or width_cm)")
            width_cm = width * material.d_mm / 10.0
            changes["drive"]["flux"] = units.flux_from_mass_flow(
                _number("mass_flow", dimensional["mass_flow"], lo=0),
                width_cm,
                material.d_mm,
                material.rho_s,
                material.phi,
            )
        drive = changes["drive"]
        if "angle" in drive and "flux" not in drive:
            drive["flux"] = None
        if "flux" in drive and "angle" not in drive:
            drive["angle"] = None
        built = {"material": material}
        for section in ("channel", "drive", "bottom", "numerics", "run", "rheology"):
            built[section] = dataclasses.replace(sections[section], **changes[section])
        feed = _changed_feed(self.feed, feed_changes)
        if feed is not None:
            drive_keys = [k for k in ("angle", "flux", "flux_m2s", "mass_flow") if k in overrides]
            if drive_keys:
                raise SceneError(
                    f"{', '.join(drive_keys)} set the drive, which a fed scene does not use: "
                    "change the feed (feed=Q*, feed_to=…), or remove it with feed=none"
                )
        return Scene(name=name, feed=feed, **built)

    def to_dict(self) -> dict[str, Any]:
        """Nested plain dict of all fields (JSON-ready)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Scene:
        """The inverse of :meth:`to_dict` (e.g. a run directory's scene.json); unknown keys are errors.

        A ``format_version`` key (the run-file format of a scene.json, checked by
        :func:`heaptransient.output.files.read_scene_file`) is not part of the scene and is ignored.
        """
        sections = {
            "material": Material,
            "channel": Channel,
            "drive": Drive,
            "bottom": Bottom,
            "numerics": Numerics,
            "run": Run,
            "rheology": Rheology,
        }
        unknown = set(data) - set(sections) - {"name", "feed", "format_version"}
        if unknown:
            raise SceneError(f"unknown scene section(s) {sorted(unknown)}; valid: {sorted(sections)} and 'name'")
        built = {}
        for name, kind in sections.items():
            fields = {f.name for f in dataclasses.fields(kind)}
            part = dict(data.get(name, {}))
            extra = set(part) - fields
            if extra:
                raise SceneError(f"unknown field(s) {sorted(extra)} in {name}; valid: {sorted(fields)}")
            built[name] = kind(**part)
        feed = data.get("feed")
        if feed is not None:
            extra = set(feed) - {f.name for f in dataclasses.fields(Feed)}
            if extra:
                raise SceneError(f"unknown field(s) {sorted(extra)} in feed")
            feed = Feed(**feed)
        return cls(name=data.get("name", "scene"), feed=feed, **built)


def override_targets(key: str) -> set[tuple[str, str]]:
    """The ``(section, field)`` pairs a flat override name sets (``angle`` and ``flux`` both set the drive)."""
    if key in ("angle", "flux", "flux_m2s", "mass_flow"):
        return {("drive", "angle"), ("drive", "flux")}
    if key == "width_cm":
        return {("channel", "width")}
    if key in FEED_OVERRIDES:
        return {("feed", FEED_OVERRIDES[key])}
    if key in OVERRIDES:
        return {OVERRIDES[key]}
    return {("name", "name")} if key == "name" else set()


def _flat_fields(scene: Scene) -> dict[tuple[str, str], object]:
    """``{(section, field): value}`` of a scene; a scene without a feed has ``("feed", "flux") = None``."""
    d = scene.to_dict()
    feed = d.pop("feed") or {"flux": None}
    row = {("name", "name"): d.pop("name")}
    for section, values in [*d.items(), ("feed", feed)]:
        row.update({(section, fname): value for fname, value in values.items()})
    return row


def varied_fields(scenes: Iterable[Scene]) -> set[tuple[str, str]]:
    """The ``(section, field)`` pairs whose values differ among ``scenes`` (a scenario's SCENES)."""
    rows = [_flat_fields(scene) for scene in scenes]
    keys = set().union(*rows) if rows else set()
    return {k for k in keys if len({repr(row.get(k)) for row in rows}) > 1}


def _changed_feed(feed: Feed | None, changes: dict[str, Any]) -> Feed | None:
    """The feed after flat-name ``changes`` (FEED_OVERRIDES): ``flux=None`` removes it."""
    if not changes:
        return feed
    if "flux" in changes and changes["flux"] is None:
        if len(changes) > 1:
            raise SceneError("feed=none removes the feed: give no other feed fields with it")
        return None
    if feed is None:
        if "flux" not in changes and not ("times" in changes and "values" in changes):
            names = ", ".join(k for k, v in FEED_OVERRIDES.items() if v in changes)
            raise SceneError(
                f"{names}: {'these change' if len(changes) > 1 else 'this changes'} a feed and the scene "
                "has none: set feed=Q* too (e.g. feed=31.5), "
                "or feed_times=… feed_values=… for a table"
            )
        return Feed(**changes)
    changes.setdefault("kind", None)  # re-inferred from the new fields
    return dataclasses.replace(feed, **changes)


def _parse(key: str, raw: object, kind: object) -> Any:
    """Turn a command-line string into the field's type; other values pass through."""
    if not isinstance(raw, str):
        return raw
    text = raw.strip()
    if str(kind) == "bool":
        words = {
            "true": True,
            "yes": True,
            "on": True,
            "1": True,
            "false": False,
            "no": False,
            "off": False,
            "0": False,
        }
        if text.lower() not in words:
            raise SceneError(f"{key} = {raw!r} is invalid: must be true or false")
        return words[text.lower()]
    if text.lower() in ("none", "null", "off"):
        return None
    if "str" in str(kind) and not any(t in str(kind) for t in ("float", "int")):
        return text
    try:
        number = float(text)
    except ValueError:
        if "str" in str(kind):
            return text
        raise SceneError(f"{key} = {raw!r} is invalid: must be a number") from None
    if "int" in str(kind) and "float" not in str(kind):
        if not number.is_integer():
            raise SceneError(f"{key} = {raw!r} is invalid: must be an integer")
        return int(number)
    return number
