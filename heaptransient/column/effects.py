r"""The physical effects of the momentum balance, each a small term of the semi-discrete equation.

The finite-volume form of :math:`\phi\,\partial_t u = \phi\sin\theta + \partial_z\tau - (2\mu_w P/W)\,\mathrm{sgn}(u)`
on the cells of a :class:`~heaptransient.column.grid.DepthGrid` is

.. math::  \phi\,\Delta z_i\,\dot u_i = F_i(u) = \sum_{\text{effects } e} F^e_i(u),

with :math:`F` a force per unit area on cell i. An effect adds its share of
:math:`F` and, if it depends on u, of the tridiagonal Jacobian
:math:`\partial F/\partial u`, stored in LAPACK band layout ``jac[0]`` (super),
``jac[1]`` (diagonal), ``jac[2]`` (sub-diagonal). The model assembles the tuple of
the effects a scene asks for once; an effect a scene leaves off is not in the tuple
and costs nothing.
"""

from __future__ import annotations

import numpy as np

from heaptransient.theory.rheology import stress, wall_sign


class Effect:
    """One term of F. Subclasses implement :meth:`add`."""

    name = "effect"
    depends_on_u = True

    def add(self, u, t, rate, jac=None):
        """Add this effect's force to ``rate`` and, when given, its derivative to ``jac``."""
        raise NotImplementedError

    def power(self, u, t):
        r"""Power of this force on the column, :math:`\sum_i u_i F^e_i`."""
        rate = np.zeros_like(u)
        self.add(u, t, rate)
        return float(np.dot(u, rate))


class Gravity(Effect):
    r"""Weight of the grains along the slope: :math:`F_i = \phi\sin\theta\,\Delta z_i`."""

    name = "gravity"
    depends_on_u = False

    def __init__(self, grid, phi, sin_theta):
        self.force = phi * sin_theta * grid.widths

    def add(self, u, t, rate, jac=None):
        rate += self.force


class MuIStress(Effect):
    r"""Divergence of the μ(I) shear stress, :math:`F_i = \tau_{i+1} - \tau_i`.

    The stress lives on the faces: :math:`\tau_0 = 0` at the free surface (where
    P = 0), and on face j = 1..N it is the regularised μ(I) stress of
    :func:`heaptransient.theory.rheology.stress` with :math:`P_j = \phi\cos\theta\,z_j` and
    :math:`\dot\gamma_j = (u_j - u_{j-1})/(\zeta_j - \zeta_{j-1})`. The grid bottom
    j = N is a rigid no-slip wall (:math:`u_N = 0` on the face, half a cell below the
    last centre): the rough bottom of a plane, or the static bed under a pile.
    """

    name = "stress"

    def __init__(self, grid, phi, cos_theta, material, eps, kind):
        self.spacing = grid.spacing
        self.pressure = phi * cos_theta * grid.faces[1:]
        self.params = (material.mu_s, material.mu_2, material.i0, eps, kind)
        self._padded = np.zeros(grid.cells + 1)

    def face_stress(self, u):
        """Shear rate, stress and dτ/dγ̇ on faces 1..N."""
        du = self._padded
        du[:-1] = u
        du[-1] = 0.0  # no-slip bottom
        gamma = np.diff(du) / self.spacing
        tau, dtau = stress(gamma, self.pressure, *self.params)
        return gamma, tau, dtau

    def add(self, u, t, rate, jac=None):
        _, tau, dtau = self.face_stress(u)
        rate += tau
        rate[1:] -= tau[:-1]
        if jac is not None:
            k = dtau / self.spacing  # dτ_j/du_j = k_j, dτ_j/du_{j-1} = -k_j
            jac[1] -= k
            jac[1, 1:] -= k[:-1]
            jac[0, 1:] += k[:-1]
            jac[2, :-1] += k[:-1]

    def dissipation(self, u):
        r"""Rate of work of the stress, :math:`\sum_j \tau_j\dot\gamma_j(\zeta_j - \zeta_{j-1}) \ge 0`."""
        gamma, tau, _ = self.face_stress(u)
        return float(np.dot(tau * gamma, self.spacing))


class WallFriction(Effect):
    r"""Coulomb friction on the two side walls, a sink treated implicitly.

    :math:`F_i = -(2\mu_w/W)\,s(u_i)\int_{z_i}^{z_{i+1}} P\,dz`, with
    :math:`\int P\,dz = \phi\cos\theta\,(z_{i+1}^2 - z_i^2)/2` exact and the
    regularised sign :math:`s(u) = u/\sqrt{u^2 + u_\varepsilon^2}`.
    """

    name = "wall friction"

    def __init__(self, grid, phi, cos_theta, mu_w, width, eps_u):
        faces = grid.faces
        self.coefficient = 2.0 * mu_w / width * phi * cos_theta * 0.5 * (faces[1:] ** 2 - faces[:-1] ** 2)
        self.eps_u = eps_u

    def add(self, u, t, rate, jac=None):
        sign, dsign = wall_sign(u, self.eps_u)
        rate -= self.coefficient * sign
        if jac is not None:
            jac[1] -= self.coefficient * dsign


class Forcing(Effect):
    """An explicit time-dependent body force per cell, ``force(t)`` (manufactured solutions)."""

    name = "forcing"
    depends_on_u = False

    def __init__(self, force):
        self.force = force

    def add(self, u, t, rate, jac=None):
        rate += self.force(t)
