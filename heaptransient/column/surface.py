r"""The free surface of a column, as a strategy: fixed, pivoting about a lip (heap), or stretching (incline).

A column lives on a grid in a reference coordinate ζ, with the physical depth below
the free surface :math:`z = \ell(s)\,\zeta`. The surface decides what the unknown s
is, the slope :math:`\theta(s)`, the stretch :math:`\ell(s)`, the speed β at which
material crosses the grid per unit :math:`\dot s`, the stored volume, and the
balance :math:`\dot s = \kappa\,(Q_{in}(t) - q)`:

:class:`FixedSurface`
    no unknown: θ fixed, ℓ = 1 (a fixed-drive heap or plane);
:class:`HeapGeometry` (the experiment's end plate; also the pile that grows on an incline)
    :math:`s = \sigma = \tan(\theta - \theta_{base})`, ℓ = 1 (the grid is in z): the surface
    pivots about the lip, the stored volume per unit width is :math:`m_0 + L^2\sigma/2`
    (:math:`\kappa = 2/L^2`), and the column a distance X from the lip sees the static
    bed move down at :math:`w = X\dot\sigma` (β = X);
:class:`InclineGeometry` (a rough bottom at :math:`\theta_b`, no end plate)
    :math:`s = H`, the depth above the bottom, ℓ = H: the surface stays parallel to
    the bottom, the stored volume is :math:`L H` (:math:`\kappa = 1/L`), the grid
    stretches with H (β = 1 − ζ).

With the outflux :math:`A = \int q\,dt` as a further unknown, mass per unit width is
conserved exactly: :math:`d(m_0 + s/\kappa + A)/dt = Q_{in}`. The compiled twin of
the geometry is :func:`surface_state` on :class:`SurfaceParams`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from heaptransient.column.effects.base import SurfaceState
from heaptransient.tools.compiled import cached_njit

SurfaceParams = tuple[int, float, float, float, float, np.ndarray]
"""Compiled geometry (kind, θ_base, sin θ, cos θ, κ, weights): ``kind`` 0 fixed, 1 heap, 2 incline;
``weights`` the flux weights Δζ (empty when fixed)."""

FIXED, HEAP, INCLINE = 0, 1, 2


@dataclass(frozen=True)
class FixedSurface:
    """A surface that does not move: slope θ (``tan_theta``), no extra unknowns."""

    tan_theta: float
    kind = "fixed"
    extra = 0

    @property
    def theta(self) -> float:
        return math.atan(self.tan_theta)

    def state(self) -> SurfaceState:
        theta = self.theta
        return SurfaceState(1.0, 0.0, math.sin(theta), math.cos(theta), 0.0, 0.0, False)

    def params(self, weights: np.ndarray) -> SurfaceParams:
        geo = self.state()
        return (FIXED, self.theta, geo.sin, geo.cos, 0.0, np.empty(0))


class _Moving:
    """What the two moving surfaces share: the state at s and ṡ, the compiled parameters."""

    kind = ""
    code = FIXED
    extra = 2

    @property
    def kappa(self) -> float:
        raise NotImplementedError

    def angle(self, s: float) -> tuple[float, float]:
        raise NotImplementedError

    def scale(self, s: float) -> tuple[float, float]:
        raise NotImplementedError

    def state(self, s: float, s_dot: float = 0.0) -> SurfaceState:
        """The geometry an effect sees at surface state s moving at ṡ."""
        theta, dtheta = self.angle(s)
        ell, dell = self.scale(s)
        return SurfaceState(ell, dell, math.sin(theta), math.cos(theta), dtheta, s_dot, True)

    def params(self, weights: np.ndarray) -> SurfaceParams:
        return (self.code, self._theta_base, 0.0, 1.0, self.kappa, np.ascontiguousarray(weights))

    @property
    def _theta_base(self) -> float:
        raise NotImplementedError


@dataclass(frozen=True)
class HeapGeometry(_Moving):
    r"""Surface pivoting about a lip: :math:`s = \tan(\theta - \theta_{base})`, column at X, segment length L.

    ``base_mass`` and ``base_height`` are the stored volume and the surface height
    at the column when :math:`\sigma = 0` (zero for the end-plate heap; the plane
    layer :math:`L H_n`, :math:`H_n` for the pile grown on an incline).
    """

    length: float
    position: float
    theta_base: float = 0.0  # radians
    base_mass: float = 0.0
    base_height: float = 0.0
    kind = "heap"
    code = HEAP

    @property
    def kappa(self) -> float:
        return 2.0 / self.length**2

    @property
    def _theta_base(self) -> float:
        return self.theta_base

    def angle(self, s: float) -> tuple[float, float]:
        """θ and dθ/ds."""
        return self.theta_base + math.atan(s), 1.0 / (1.0 + s * s)

    def scale(self, s: float) -> tuple[float, float]:
        """ℓ and dℓ/ds (the grid is in z)."""
        return 1.0, 0.0

    def beta(self, zeta_faces: np.ndarray) -> np.ndarray:
        """Material speed through the faces per unit ṡ: the bed moves down at w = X σ̇."""
        return np.full_like(zeta_faces, self.position)

    def stored_mass(self, s: float) -> float:
        return self.base_mass + s / self.kappa

    def surface_height(self, s: float) -> float:
        """Height of the free surface above the bottom (or the lip level) at the column."""
        return self.base_height + self.position * s


@dataclass(frozen=True)
class InclineGeometry(_Moving):
    r"""Rough incline at :math:`\theta_b` without end plate: :math:`s = H`, :math:`z = H\zeta`, segment length L."""

    length: float
    theta_b: float  # radians
    kind = "incline"
    code = INCLINE

    @property
    def kappa(self) -> float:
        return 1.0 / self.length

    @property
    def _theta_base(self) -> float:
        return self.theta_b

    def angle(self, s: float) -> tuple[float, float]:
        return self.theta_b, 0.0

    def scale(self, s: float) -> tuple[float, float]:
        return s, 1.0

    def beta(self, zeta_faces: np.ndarray) -> np.ndarray:
        """A grain at fixed height above the bottom crosses the stretching grid at (1 − ζ) Ḣ/H."""
        return 1.0 - zeta_faces

    def stored_mass(self, s: float) -> float:
        return self.length * s

    def surface_height(self, s: float) -> float:
        return s


@cached_njit
def flux_of(p: Any, y: np.ndarray) -> float:
    """q = Σ w_i v_i of the state y (0 for a fixed surface, whose parameters carry no weights)."""
    weights = p[5]
    q = 0.0
    for i in range(weights.size):
        q += weights[i] * y[i]
    return q


@cached_njit
def surface_state(
    p: Any, y: np.ndarray, n: int, q_in: float, q: float
) -> tuple[float, float, float, float, float, float]:
    """(ℓ, dℓ/ds, sin θ, cos θ, dθ/ds, ṡ) of the state y (N cell values, then s and A when moving) whose flux is q
    (:func:`flux_of`, summed once by the caller, which needs it too): the compiled geometry."""
    kind, theta_base, sin0, cos0, kappa, weights = p
    if kind == FIXED:
        return 1.0, 0.0, sin0, cos0, 0.0, 0.0
    s = y[n]
    s_dot = kappa * (q_in - q)
    if kind == HEAP:
        theta = theta_base + math.atan(s)
        return 1.0, 0.0, math.sin(theta), math.cos(theta), 1.0 / (1.0 + s * s), s_dot
    return s, 1.0, math.sin(theta_base), math.cos(theta_base), 0.0, s_dot
