r"""Gravity: the weight of the grains along the slope.

.. math::  F_i = \phi\sin\theta\,\ell\,\Delta\zeta_i, \qquad
           \frac{\partial F_i}{\partial s} = \phi\,\Delta\zeta_i\,(\cos\theta\,\theta'\ell + \sin\theta\,\ell'),

independent of v (a body force). On a fixed surface (ℓ = 1) it is :math:`\phi\sin\theta\,\Delta z_i`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from heaptransient.column.effects.base import Bands, Effect, SurfaceState, compiled_form
from heaptransient.tools.compiled import cached_njit


class Gravity(Effect):
    r"""Weight along the slope, :math:`F_i = \phi\sin\theta\,\ell\,\Delta\zeta_i` (module docstring)."""

    name = "gravity"
    depends_on_u = False

    def __init__(self, grid: Any, phi: float) -> None:
        self.widths = np.ascontiguousarray(grid.widths, dtype=float)
        self.phi = float(phi)
        self._weight_at: tuple[SurfaceState | None, np.ndarray] = (None, self.widths)

    def contribute(
        self, v: np.ndarray, geo: SurfaceState, t: float, rate: np.ndarray, bands: Bands | None = None
    ) -> None:
        cached, weight = self._weight_at
        if geo is not cached:  # kept for the last surface state (a fixed column has one)
            weight = self.phi * geo.sin * geo.ell * self.widths
            self._weight_at = (geo, weight)
        rate += weight
        if bands is not None and geo.moving:
            bands.col[:] += self.phi * self.widths * (geo.cos * geo.dtheta * geo.ell + geo.sin * geo.dell)

    def compiled(self, t: float = 0.0) -> tuple[Any, np.ndarray, float]:
        return (TAG, self.widths, self.phi)


@cached_njit
def add_gravity(p: Any, geo: Any, moving: bool, y: np.ndarray, n: int, dest: Any, with_jac: bool) -> None:
    """Compiled twin of :meth:`Gravity.contribute`."""
    out, jac, a, c = dest
    ell, dell, sin, cos, dtheta, _ = geo
    _, widths, phi = p
    g = phi * sin * ell
    for i in range(n):
        out[i] += g * widths[i]
    if with_jac and moving:
        d = cos * dtheta * ell + sin * dell
        for i in range(n):
            c[i] += phi * widths[i] * d


TAG = compiled_form(add_gravity)
