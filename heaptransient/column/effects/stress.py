r"""The μ(I) stress: divergence of the regularised shear stress on the cell faces.

.. math::  F_i = \tau_{i+1} - \tau_i, \qquad
           \tau_j = \tau\!\left(\dot\gamma_j, P_j\right),\quad
           \dot\gamma_j = \frac{v_j - v_{j-1}}{\ell^2(\zeta_j - \zeta_{j-1})},\quad
           P_j = \phi\cos\theta\,\ell\,\zeta_j,

on faces j = 1..N, with :math:`\tau_0 = 0` at the free surface (P = 0) and the grid
bottom j = N a rigid no-slip wall (:math:`v_N = 0` on the face, half a cell below
the last centre): the rough bottom of a plane, or the static bed under a pile.
τ is the regularised μ(I) law of :func:`heaptransient.theory.rheology.stress`
(``sqrt``, ``capped``, ``papanastasiou``), whose numpy form this module imports; the
compiled face law :func:`face_stress` is its twin, cell by cell.

Jacobian: with :math:`k_j = \partial_{\dot\gamma}\tau_j/(\ell^2\Delta_j)`,
:math:`\partial\tau_j/\partial v_j = k_j`, :math:`\partial\tau_j/\partial v_{j-1} = -k_j`
(tridiagonal, symmetric negative semi-definite). For a moving surface

.. math::  \frac{\partial\tau_j}{\partial s} = \partial_{\dot\gamma}\tau_j\,\Big(-\frac{2\dot\gamma_j\ell'}{\ell}\Big)
           + \partial_P\tau_j\;\phi\zeta_j\,(-\sin\theta\,\theta'\ell + \cos\theta\,\ell'),

with :math:`\partial_P\tau` of :func:`stress_pressure_derivative` (the compiled twin has it from τ and
∂τ/∂γ̇ at no extra cost: :func:`pressure_times_derivative`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heaptransient.column.effects.base import Bands, Effect, SurfaceState, compiled_form
from heaptransient.theory.rheology import REGULARISATIONS, stress
from heaptransient.tools.compiled import cached_njit

KINDS = {name: code for code, name in enumerate(REGULARISATIONS)}
"""Regularisation names of :func:`heaptransient.theory.rheology.stress` -> codes of the compiled law."""


def stress_pressure_derivative(
    gamma: Any, pressure: Any, mu_s: float, mu_2: float, i0: float, eps: float, kind: str = "sqrt"
) -> np.ndarray:
    r""":math:`\partial\tau/\partial P` at fixed :math:`\dot\gamma` of :func:`heaptransient.theory.rheology.stress`.

    With :math:`\mu = \mu_s + \Delta\mu\,g/(I_0\sqrt P + g)`, :math:`g = |\dot\gamma|`,

    .. math:: \frac{\partial(\mu P)}{\partial P} = \mu - \frac{\Delta\mu\,I_0\,g\sqrt P}{2\,(I_0\sqrt P + g)^2},

    times the regularised sign of each kind (``capped``: :math:`\mu_s\dot\gamma/\varepsilon`
    where the cap holds).
    """
    gamma = np.asarray(gamma, dtype=float)
    g = np.abs(gamma)
    sqrt_p = np.sqrt(pressure)
    den = i0 * sqrt_p + g
    dmu = mu_2 - mu_s
    mu = mu_s + dmu * g / den
    d_mu_p = mu - dmu * i0 * g * sqrt_p / (2.0 * den**2)
    if kind == "sqrt":
        return d_mu_p * gamma / np.sqrt(gamma * gamma + eps * eps)
    if kind == "capped":
        capped = mu * eps > mu_s * g
        return np.where(capped, mu_s * gamma / eps, d_mu_p * np.sign(gamma))
    if kind == "papanastasiou":
        return d_mu_p * np.sign(gamma) * (1.0 - np.exp(-g / eps))
    raise ValueError(f"regularisation = {kind!r} is not known; choose one of {', '.join(REGULARISATIONS)}")


class MuIStress(Effect):
    """Divergence of the regularised μ(I) shear stress (module docstring)."""

    name = "stress"
    dissipative = True

    def __init__(self, grid: Any, phi: float, material: Any, eps: float, kind: str) -> None:
        if kind not in KINDS:
            raise ValueError(f"regularisation = {kind!r} is not known; choose one of {', '.join(REGULARISATIONS)}")
        self.grid_spacing = np.ascontiguousarray(grid.spacing, dtype=float)
        self.grid_faces = np.ascontiguousarray(grid.faces[1:], dtype=float)
        # of the compiled twin: a product instead of a division, and √P from √ℓ·√ζ, on every face
        self.inverse_spacing = 1.0 / self.grid_spacing
        self.sqrt_faces = np.sqrt(self.grid_faces)
        self.phi = float(phi)
        self.params = (material.mu_s, material.mu_2, material.i0, eps, kind)
        self._padded = np.zeros(grid.cells + 1)
        self._faces_at: tuple[SurfaceState | None, np.ndarray, np.ndarray] = (None, self.grid_spacing, self.grid_faces)

    def _faces(self, geo: SurfaceState) -> tuple[np.ndarray, np.ndarray]:
        """(face spacing, face pressure) at ``geo``, kept for the last surface state (a fixed column has one)."""
        cached, spacing, pressure = self._faces_at
        if geo is not cached:
            spacing, pressure = self.face_spacing(geo), self.face_pressure(geo)
            self._faces_at = (geo, spacing, pressure)
        return spacing, pressure

    # the geometry of the faces at a surface state
    def face_spacing(self, geo: SurfaceState | None = None) -> np.ndarray:
        r"""Face spacing in z, :math:`\ell^2\Delta_j` per unit v (faces 1..N)."""
        geo = self.reference if geo is None else geo
        return geo.ell * geo.ell * self.grid_spacing

    def face_pressure(self, geo: SurfaceState | None = None) -> np.ndarray:
        r""":math:`P_j = \phi\cos\theta\,\ell\,\zeta_j` on faces 1..N."""
        geo = self.reference if geo is None else geo
        return self.phi * geo.cos * geo.ell * self.grid_faces

    @property
    def spacing(self) -> np.ndarray:
        """Face spacing of the fixed column."""
        return self.face_spacing()

    @property
    def pressure(self) -> np.ndarray:
        """Face pressure of the fixed column."""
        return self.face_pressure()

    def face_stress(
        self, v: np.ndarray, geo: SurfaceState | None = None, derivative: bool = True
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Shear rate, stress and dτ/dγ̇ (None unless ``derivative``) on faces 1..N; of every row of a (count, N) ``v`` too."""
        geo = self.reference if geo is None else geo
        if np.ndim(v) == 1:
            padded = self._padded
            padded[:-1] = v
            padded[-1] = 0.0  # no-slip bottom
        else:  # the stored states of a run, diagnosed at once
            padded = np.zeros((*np.shape(v)[:-1], np.shape(v)[-1] + 1))
            padded[..., :-1] = v
        spacing, pressure = self._faces(geo)
        gamma = np.diff(padded, axis=-1) / spacing
        tau, dtau = stress(gamma, pressure, *self.params, derivative=derivative)
        return gamma, tau, dtau

    def contribute(
        self, v: np.ndarray, geo: SurfaceState, t: float, rate: np.ndarray, bands: Bands | None = None
    ) -> None:
        """F (rows of a (count, N) ``v`` at once when ``bands`` is None) and its derivatives."""
        gamma, tau, dtau = self.face_stress(v, geo, derivative=bands is not None)
        self.add_divergence(tau, rate)
        if bands is None:
            return
        assert dtau is not None
        tri = bands.tri
        k = dtau / self._faces(geo)[0]  # dτ_j/dv_j = k_j, dτ_j/dv_{j-1} = -k_j
        tri[1] -= k
        tri[1, 1:] -= k[:-1]
        tri[0, 1:] += k[:-1]
        tri[2, :-1] += k[:-1]
        if geo.moving:
            dtau_p = stress_pressure_derivative(gamma, self.face_pressure(geo), *self.params)
            dp_ds = self.phi * self.grid_faces * (-geo.sin * geo.dtheta * geo.ell + geo.cos * geo.dell)
            dtau_s = dtau * (-2.0 * gamma * geo.dell / geo.ell) + dtau_p * dp_ds
            bands.col[:] += dtau_s
            bands.col[1:] -= dtau_s[:-1]

    def face_ratio(self, v: np.ndarray, geo: SurfaceState) -> np.ndarray:
        """|τ|/P on faces 1..N of one state by the compiled law (:func:`face_ratios`; the numpy form's values to round-off)."""
        out = np.empty(v.size)
        face_ratios(self.compiled(), geo.ell, geo.cos, np.ascontiguousarray(v, dtype=float), v.size, out)
        return out

    def face_ratio_rows(self, ys: np.ndarray, ell: np.ndarray, cos: np.ndarray, n: int) -> np.ndarray:
        """:meth:`face_ratio` of every row ``ys[k, :n]`` at (``ell[k]``, ``cos[k]``), in one compiled call (:func:`face_ratio_rows`)."""
        out = np.empty((ys.shape[0], n))
        face_ratio_rows(self.compiled(), ell, cos, np.ascontiguousarray(ys, dtype=float), n, out)
        return out

    @staticmethod
    def add_divergence(tau: np.ndarray, rate: np.ndarray) -> None:
        """rate += F of the face stresses ``tau`` (rows too): :math:`F_i = \\tau_{i+1} - \\tau_i`, :math:`\\tau_0 = 0`.

        :meth:`contribute` adds the force so; the diagnostics of a run's stored states too, with
        the face stresses they need for the yield depth (one stress evaluation for both).
        """
        rate += tau
        rate[..., 1:] -= tau[..., :-1]

    def dissipation(self, u: np.ndarray, t: float = 0.0) -> float:
        r"""Rate of work of the stress, :math:`\sum_j \tau_j\dot\gamma_j(\zeta_j - \zeta_{j-1}) \ge 0` (fixed column)."""
        gamma, tau, _ = self.face_stress(u)
        return float(np.dot(tau * gamma, self.spacing))

    def compiled(self, t: float = 0.0) -> tuple[Any, ...]:
        mu_s, mu_2, i0, eps, kind = self.params
        return (
            TAG,
            self.inverse_spacing,
            self.grid_faces,
            self.sqrt_faces,
            self.phi,
            float(mu_s),
            float(mu_2),
            float(i0),
            float(eps),
            KINDS[kind],
        )


@cached_njit
def face_law(
    gamma: float, p: float, mu_s: float, mu_2: float, i0: float, eps: float, kind: int, with_jac: bool
) -> tuple[float, float, float]:
    r"""τ(γ̇, P), and with ``with_jac`` (else 0) ∂τ/∂γ̇ and its rate part, on one face: :func:`face_law_at` at √P."""
    return face_law_at(gamma, p, math.sqrt(p), mu_s, mu_2, i0, eps, kind, with_jac)


@cached_njit(inline=True)
def face_law_at(
    gamma: float, p: float, sqrt_p: float, mu_s: float, mu_2: float, i0: float, eps: float, kind: int, with_jac: bool
) -> tuple[float, float, float]:
    r"""τ(γ̇, P), and with ``with_jac`` (else 0) ∂τ/∂γ̇ and its rate part, on one face of pressure P = ``sqrt_p``².

    The compiled :func:`heaptransient.theory.rheology.stress`. Every kind writes
    :math:`\tau = f(|\dot\gamma|, P)\,S(\dot\gamma)` with :math:`f = \mu(I)P` and a
    regularised sign S that does not depend on P (``capped``: where the cap holds,
    :math:`\tau = \mu_s P\dot\gamma/\varepsilon`). The *rate part* is the derivative
    at a fixed S, :math:`\partial_{|\dot\gamma|}f\;|S|` (``sqrt``:
    :math:`P\partial_{|\dot\gamma|}\mu\,|\dot\gamma|/\sqrt{\dot\gamma^2+\varepsilon^2}`;
    ``capped``: :math:`P\partial_{|\dot\gamma|}\mu`, 0 where the cap holds;
    ``papanastasiou``: :math:`P\partial_{|\dot\gamma|}\mu\,(1 - e^{-|\dot\gamma|/\varepsilon})`):
    the term of ∂τ/∂γ̇ without S′. It gives the pressure derivative for free
    (:func:`pressure_times_derivative`).

    √P comes in (a fixed column's faces have it once for a run), and each quotient is a
    product with one reciprocal, :math:`1/(I_0\sqrt P + |\dot\gamma|)` and
    :math:`1/\sqrt{\dot\gamma^2+\varepsilon^2}`: two divisions a face instead of five, half the
    time of a column's assembly (the values differ from the numpy form's by round-off).
    """
    g_abs = abs(gamma)
    den = i0 * sqrt_p + g_abs
    if den > 0:
        inv_den = 1.0 / den
        frac = g_abs * inv_den
    else:  # P = 0 and γ̇ = 0: μ → μ2, no rate dependence
        inv_den, frac = 0.0, 1.0
    mu = mu_s + (mu_2 - mu_s) * frac
    mp = mu * p
    sign = 1.0 if gamma > 0 else (-1.0 if gamma < 0 else 0.0)
    p_dmu = 0.0
    if with_jac:
        p_dmu = (mu_2 - mu_s) * i0 * sqrt_p * p * (inv_den * inv_den)
    dtau = 0.0
    rate = 0.0
    if kind == 0:
        inv_root = 1.0 / math.sqrt(gamma * gamma + eps * eps)
        tau = mp * (gamma * inv_root)
        if with_jac:
            rate = p_dmu * (g_abs * inv_root)
            dtau = rate + mp * (eps * eps) * (inv_root * inv_root * inv_root)
    elif kind == 1:
        eta_max = mu_s * p / eps
        if mu * eps > mu_s * g_abs:
            tau, dtau = eta_max * gamma, eta_max
        else:
            tau, dtau, rate = mp * sign, p_dmu, p_dmu
    else:
        decay = math.exp(-g_abs / eps)
        tau = mp * sign * (1.0 - decay)
        if with_jac:
            rate = p_dmu * (1.0 - decay)
            dtau = rate + mp * decay / eps
    return tau, dtau, rate


@cached_njit
def face_stress(
    gamma: float, p: float, mu_s: float, mu_2: float, i0: float, eps: float, kind: int, with_jac: bool
) -> tuple[float, float]:
    """τ(γ̇, P) and (with ``with_jac``, else 0) ∂τ/∂γ̇ on one face: :func:`heaptransient.theory.rheology.stress`, compiled."""
    tau, dtau, _ = face_law(gamma, p, mu_s, mu_2, i0, eps, kind, with_jac)
    return tau, dtau


@cached_njit
def pressure_times_derivative(gamma: float, tau: float, rate: float) -> float:
    r""":math:`P\,\partial\tau/\partial P` at fixed γ̇ from τ and the rate part of :func:`face_law`.

    μ depends on γ̇ and P only through :math:`I = |\dot\gamma|/\sqrt P`, so
    :math:`f = \mu(I)P` is homogeneous, :math:`f(\lambda g, \lambda^2P) = \lambda^2 f`, and
    Euler's relation :math:`g\,\partial_g f + 2P\,\partial_P f = 2f` gives, with S
    independent of P,

    .. math::  P\,\frac{\partial\tau}{\partial P} = P\,\partial_P f\,S
               = \tau - \frac{\dot\gamma}{2}\,\partial_{|\dot\gamma|}f\,|S|
               = \tau - \frac{\dot\gamma}{2}\,(\text{rate part}).

    (With the whole ∂τ/∂γ̇ in place of the rate part it would hold for the exact law
    only: S′ ≠ 0 for ``sqrt`` and ``papanastasiou``, and where the cap holds τ is
    linear in P, :math:`P\partial_P\tau = \tau`, which the zero rate part gives.)
    The same as :func:`stress_pressure_derivative` times P (tests/column/test_effects.py),
    without its second square root and divisions.
    """
    return tau - 0.5 * gamma * rate


@cached_njit(inline=True)
def face_at(
    y: np.ndarray, n: int, i: int, inv_ell2: float, inverse_spacing: np.ndarray, pc: float, sqrt_pc: float,
    faces: np.ndarray, sqrt_faces: np.ndarray,
) -> tuple[float, float, float, float]:  # fmt: skip
    r"""(γ̇_j, P_j, √P_j, 1/(ℓ²Δ_j)) on the face below cell i, :math:`\dot\gamma_j = (v_{i+1} - v_i)/(\ell^2\Delta_j)`
    (no slip below the last cell), :math:`P_j = \phi\cos\theta\,\ell\,\zeta_j` (``pc`` = φ cos θ ℓ)."""
    below = y[i + 1] if i + 1 < n else 0.0
    per_spacing = inv_ell2 * inverse_spacing[i]
    return (below - y[i]) * per_spacing, pc * faces[i], sqrt_pc * sqrt_faces[i], per_spacing


@cached_njit
def face_ratios(p: Any, ell: float, cos: float, y: np.ndarray, n: int, out: np.ndarray) -> None:
    """|τ_j|/P_j on faces 1..N of the velocities ``y[:n]`` at the surface state (ℓ, cos θ), into ``out``.

    The faces and the law of :func:`add_stress`, τ alone: the yield depth and the bottom's stress
    ratio of a moving surface at every stored state and step (≈ 1 µs on 100 cells; the numpy
    :meth:`MuIStress.face_stress` ≈ 40 µs).
    """
    _, inverse_spacing, faces, sqrt_faces, phi, mu_s, mu_2, i0, eps, kind = p
    pc = phi * cos * ell
    sqrt_pc = math.sqrt(pc)
    inv_ell2 = 1.0 / (ell * ell)
    for i in range(n):
        gamma, pressure, sqrt_p, _ = face_at(y, n, i, inv_ell2, inverse_spacing, pc, sqrt_pc, faces, sqrt_faces)
        tau, _, _ = face_law_at(gamma, pressure, sqrt_p, mu_s, mu_2, i0, eps, kind, False)
        out[i] = abs(tau) / pressure


@cached_njit
def face_ratio_rows(p: Any, ell: np.ndarray, cos: np.ndarray, ys: np.ndarray, n: int, out: np.ndarray) -> None:
    """:func:`face_ratios` of every row ``ys[k]`` at (``ell[k]``, ``cos[k]``) into ``out[k]``: the stored states of a
    block in one call (a call from Python costs more than the ratios of 100 faces)."""
    for k in range(ys.shape[0]):
        face_ratios(p, ell[k], cos[k], ys[k], n, out[k])


@cached_njit
def add_stress(p: Any, geo: Any, moving: bool, y: np.ndarray, n: int, dest: Any, with_jac: bool) -> None:
    r"""Compiled twin of :meth:`MuIStress.contribute`, face by face from the surface down.

    It *sets* the tridiagonal bands (the assembler does not clear them): every column
    has a stress, and it is the first effect that depends on v (the body forces add none).

    For a moving surface, :math:`P_j = \phi\cos\theta\,\ell\,\zeta_j` makes
    :math:`\partial_s P_j/P_j = -\tan\theta\,\theta' + \ell'/\ell` the same on every face,
    so the pressure term of :math:`\partial\tau_j/\partial s` (module docstring) is
    :math:`(P\partial_P\tau)_j` (:func:`pressure_times_derivative`) times that one ratio.
    """
    out, jac, a, c = dest
    ell, dell, sin, cos, dtheta, _ = geo
    _, inverse_spacing, faces, sqrt_faces, phi, mu_s, mu_2, i0, eps, kind = p
    pc = phi * cos * ell
    sqrt_pc = math.sqrt(pc)
    inv_ell2 = 1.0 / (ell * ell)  # exactly 1 on a fixed surface
    ratio, stretch = 0.0, 0.0
    if moving:
        ratio = phi * (-sin * dtheta * ell + cos * dell) / pc  # ∂_s P_j / P_j
        stretch = -2.0 * dell / ell  # ∂_s γ̇_j / γ̇_j
    tau_above = 0.0
    k_above = 0.0
    ds_above = 0.0
    for i in range(n):
        gamma, pressure, sqrt_p, per_spacing = face_at(
            y, n, i, inv_ell2, inverse_spacing, pc, sqrt_pc, faces, sqrt_faces
        )
        tau, dtau, rate = face_law_at(gamma, pressure, sqrt_p, mu_s, mu_2, i0, eps, kind, with_jac)
        out[i] = out[i] + tau - tau_above
        if with_jac:
            k = dtau * per_spacing  # dτ_j/dv_j = -k, dτ_j/dv_{j+1} = k (face below cell j)
            # the stress, on in every column and the first effect that depends on v, sets the bands
            jac[1, i] = -k - k_above
            jac[0, i] = k_above  # ∂F_{i-1}/∂v_i, LAPACK super-diagonal (column i)
            jac[2, i] = k if i + 1 < n else 0.0  # ∂F_{i+1}/∂v_i, sub-diagonal (column i)
            k_above = k
            if moving:
                ds = dtau * (gamma * stretch) + pressure_times_derivative(gamma, tau, rate) * ratio
                c[i] += ds - ds_above
                ds_above = ds
        tau_above = tau


TAG = compiled_form(add_stress)
