r"""Coulomb friction on the two smooth side walls, a sink treated implicitly.

.. math::  F_i = -\frac{2\mu_w}{W}\,\ell^2\int_{\zeta_i}^{\zeta_{i+1}}\phi\cos\theta\,\zeta\,d\zeta\;\; s(u_i)
               = -C_i\cos\theta\,\ell^2\,s(u_i),\qquad u_i = v_i/\ell,

with the pressure integral exact, :math:`C_i = (2\mu_w/W)\,\phi\,(\zeta_{i+1}^2 - \zeta_i^2)/2`,
and the regularised sign :math:`s(u) = u/\sqrt{u^2 + u_\varepsilon^2}`
(:func:`heaptransient.theory.rheology.wall_sign`). Jacobian: diagonal,
:math:`\partial F_i/\partial v_i = -C_i\cos\theta\,\ell\,s'(u_i)`, and for a moving surface

.. math::  \frac{\partial F_i}{\partial s} = -C_i\big[(-\sin\theta\,\theta'\ell^2 + 2\cos\theta\,\ell\ell')\,s(u_i)
           - \cos\theta\,\ell'\,v_i\,s'(u_i)\big].
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heaptransient.column.effects.base import Bands, Effect, SurfaceState, compiled_form
from heaptransient.theory.rheology import wall_sign
from heaptransient.tools.compiled import cached_njit


def pressure_squares(faces: np.ndarray) -> np.ndarray:
    r""":math:`\zeta_{i+1}^2 - \zeta_i^2` of each cell between ``faces``: its depth integral of the hydrostatic
    pressure is :math:`\tfrac12\phi\cos\theta` times it, so the Coulomb force μw P on one wall of the cell is
    :math:`\tfrac12\mu_w\phi\cos\theta\,(\zeta_{i+1}^2 - \zeta_i^2)` per unit length (the column spreads two walls
    over the width W; the cross-channel section applies it at its wall cells)."""
    return np.ascontiguousarray(faces[1:] ** 2 - faces[:-1] ** 2, dtype=float)


class WallFriction(Effect):
    r"""Coulomb friction on the side walls (module docstring); ``eps_u`` = :math:`u_\varepsilon`."""

    name = "wall friction"
    dissipative = True

    def __init__(self, grid: Any, phi: float, mu_w: float, width: float, eps_u: float) -> None:
        faces = grid.faces
        self.squares = pressure_squares(faces)
        self.prefactor = 2.0 * mu_w / width * phi  # 2μw/W φ
        self.eps_u = float(eps_u)
        self._coefficient_at: tuple[SurfaceState | None, np.ndarray] = (None, self.squares)

    def _coefficient(self, geo: SurfaceState) -> np.ndarray:
        """:meth:`coefficient_at`, kept for the last surface state (a fixed column has one)."""
        cached, coef = self._coefficient_at
        if geo is not cached:
            coef = self.coefficient_at(geo)
            self._coefficient_at = (geo, coef)
        return coef

    def coefficient_at(self, geo: SurfaceState | None = None) -> np.ndarray:
        r""":math:`C_i\cos\theta` per cell (times ℓ² and s(u) it is the friction force)."""
        geo = self.reference if geo is None else geo
        return self.prefactor * geo.cos * 0.5 * self.squares

    @property
    def coefficient(self) -> np.ndarray:
        """:meth:`coefficient_at` of the fixed column: the force is ``coefficient·s(u)``."""
        return self.coefficient_at()

    def contribute(
        self, v: np.ndarray, geo: SurfaceState, t: float, rate: np.ndarray, bands: Bands | None = None
    ) -> None:
        ell = geo.ell
        coef = self._coefficient(geo)
        # on a fixed surface ℓ = 1.0 and its factors are exact: the same numbers as without them
        sign, dsign = wall_sign(v / ell, self.eps_u, derivative=bands is not None)
        rate -= coef * ell * ell * sign
        if bands is None:
            return
        assert dsign is not None
        bands.tri[1] -= coef * ell * dsign
        if geo.moving:
            c0 = self.prefactor * 0.5 * self.squares
            bands.col[:] -= c0 * (
                (-geo.sin * geo.dtheta * ell * ell + 2.0 * geo.cos * ell * geo.dell) * sign
                - geo.cos * geo.dell * v * dsign
            )

    def compiled(self, t: float = 0.0) -> tuple[Any, np.ndarray, float, float]:
        if not self.eps_u > 0:
            raise ValueError(f"numerics.wall_eps = {self.eps_u!r} is invalid here: the compiled column needs it > 0")
        return (TAG, self.squares, float(self.prefactor), self.eps_u)


@cached_njit
def add_walls(p: Any, geo: Any, moving: bool, y: np.ndarray, n: int, dest: Any, with_jac: bool) -> None:
    """Compiled twin of :meth:`WallFriction.contribute`."""
    out, jac, a, c = dest
    ell, dell, sin, cos, dtheta, _ = geo
    _, squares, prefactor, eps_u = p
    k = prefactor * cos * 0.5
    ell2 = ell * ell
    inv_ell = 1.0 / ell  # a product per cell instead of a division (exact for ℓ = 1)
    # ∂F_i/∂s = -C_i [angle·s(u_i) - stretch·v_i s'(u_i)]; a heap does not stretch (ℓ' = 0: no s' needed)
    angle = -sin * dtheta * ell2 + 2.0 * cos * ell * dell
    stretch = cos * dell
    half = prefactor * 0.5
    eps2 = eps_u * eps_u
    for i in range(n):
        v = y[i] * inv_ell
        inv_root = 1.0 / math.sqrt(v * v + eps2)  # one division a cell
        sign = v * inv_root
        coef = k * squares[i] * ell2
        out[i] -= coef * sign
        if with_jac:
            slope = eps2 * (inv_root * inv_root * inv_root)  # s'(u)
            jac[1, i] -= coef * slope * inv_ell
            if moving:
                d = angle * sign
                if stretch != 0.0:
                    d -= stretch * y[i] * slope
                c[i] -= half * squares[i] * d


TAG = compiled_form(add_walls)
