r"""Advection of the bed through a surface-following grid (a moving surface only), upwind.

The material is fixed in the absolute frame; the grid follows the free surface, so
the grains cross it at :math:`\beta(\zeta)\,\dot s`: :math:`\beta = X` on a heap (the bed
moves down at :math:`w = X\dot\sigma`, X the distance from the lip) and
:math:`\beta = 1 - \zeta` on an incline (a grain at fixed height above the bottom;
the mesh-motion term and the surface motion combine into it). In ALE form the force is

.. math::  F_i = -\phi\,\dot s\,(\beta_{i+1}U_{i+1} - \beta_i U_i),

with upwind face values U: for :math:`\dot s \ge 0` :math:`U_j = u_{j-1}`
(:math:`U_0 = u_0` at the surface: deposited grains come at the surface velocity),
for :math:`\dot s < 0` :math:`U_j = u_j` (:math:`U_N = 0`: the static bed enters from
below). The discrete geometric conservation law holds exactly (β is linear in ζ: a
uniform u stays uniform under mesh motion). Derivatives: :math:`\partial F/\partial\dot s`
is the bracket (:attr:`Bands.adv`, the dense rank-one part of the Jacobian through
:math:`\dot s = \kappa(Q_{in} - q)`), the tridiagonal part is upwind, and through u = v/ℓ
:math:`\partial F_i/\partial s = -F_i\,\ell'/\ell`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from heaptransient.column.effects.base import Bands, Effect, SurfaceState, compiled_form
from heaptransient.tools.compiled import cached_njit


class Advection(Effect):
    r"""Bed advection :math:`-\phi\dot s\,\partial_\zeta(\beta u)` (module docstring); ``beta`` on the N + 1 faces."""

    name = "advection"

    def __init__(self, beta: np.ndarray, phi: float) -> None:
        self.beta = np.ascontiguousarray(beta, dtype=float)
        self.phi = float(phi)

    def contribute(
        self, v: np.ndarray, geo: SurfaceState, t: float, rate: np.ndarray, bands: Bands | None = None
    ) -> None:
        u = v / geo.ell
        beta, s_dot, n = self.beta, geo.s_dot, v.size
        face = np.empty(n + 1)  # β_j U_j
        if s_dot >= 0.0:
            face[0] = beta[0] * u[0]
            face[1:] = beta[1:] * u
        else:
            face[:-1] = beta[:-1] * u
            face[-1] = 0.0
        advect = -self.phi * (face[1:] - face[:-1])  # ∂F/∂ṡ
        rate += s_dot * advect
        if bands is None:
            return
        tri = bands.tri
        c = self.phi * s_dot / geo.ell
        if s_dot >= 0.0:
            tri[1] -= c * beta[1:]
            tri[1, 0] += c * beta[0]
            tri[2, :-1] += c * beta[1:-1]
        else:
            tri[1] += c * beta[:-1]
            tri[0, 1:] -= c * beta[1:-1]
        bands.adv[:] += advect
        bands.col[:] -= s_dot * advect * geo.dell / geo.ell

    def compiled(self, t: float = 0.0) -> tuple[Any, np.ndarray, float]:
        return (TAG, self.beta, self.phi)


@cached_njit
def add_advection(p: Any, geo: Any, moving: bool, y: np.ndarray, n: int, dest: Any, with_jac: bool) -> None:
    """Compiled twin of :meth:`Advection.contribute`."""
    out, jac, a, c = dest
    ell, dell, sin, cos, dtheta, s_dot = geo
    _, beta, phi = p
    up = s_dot >= 0.0
    cj = phi * s_dot / ell
    inv_ell = 1.0 / ell  # products per cell instead of divisions (exact for ℓ = 1, a heap)
    shrink = s_dot * (dell * inv_ell)  # ∂F_i/∂s = -F_i ℓ'/ℓ
    for i in range(n):
        u = y[i] * inv_ell
        if up:
            top = beta[0] * u if i == 0 else beta[i] * (y[i - 1] * inv_ell)
            bottom = beta[i + 1] * u
        else:
            top = beta[i] * u
            bottom = beta[i + 1] * (y[i + 1] * inv_ell) if i + 1 < n else 0.0
        advect = -phi * (bottom - top)
        out[i] += s_dot * advect
        if with_jac:
            if up:
                jac[1, i] -= cj * beta[i + 1]
                if i == 0:
                    jac[1, 0] += cj * beta[0]
                if i + 1 < n:
                    jac[2, i] += cj * beta[i + 1]
            else:
                jac[1, i] += cj * beta[i]
                if i > 0:
                    jac[0, i] -= cj * beta[i]
            a[i] += advect
            c[i] -= shrink * advect


TAG = compiled_form(add_advection)
