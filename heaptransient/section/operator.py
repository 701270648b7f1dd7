r"""The section's force F(u) and its exact sparse Jacobian: numpy form and compiled twin.

In the column's units (P = φ cos θ z, I = |∇u|/√P) the momentum balance of the flow
u(y, z, t) along the slope is

.. math::  \phi\,\partial_t u = \phi\sin\theta + \partial_y(\eta\,\partial_y u) + \partial_z(\eta\,\partial_z u),
           \qquad \eta = \frac{\tau(|\nabla u|, P)}{|\nabla u|},

with τ(γ̇, P) the column's regularised scalar law (the compiled
:func:`heaptransient.column.effects.stress.face_stress`, its numpy form
:func:`heaptransient.theory.rheology.stress`; the same ``kind`` codes), so that
:math:`\eta|\nabla u| = \mu(I)P` away from the regularisation. Finite volumes on
:class:`~heaptransient.section.grid.SectionGrid`: cell (j, i) holds

.. math::  F_{ji} = \phi\sin\theta\,\Delta y_j\Delta z_i + \Delta y_j(\sigma_{j,i+1/2} - \sigma_{j,i-1/2})
           + \Delta z_i(\sigma_{j+1/2,i} - \sigma_{j-1/2,i}),

with the face flux :math:`\sigma_f = \eta(g_f, P_f)\,n_f`, n the normal difference quotient
across the face, t the tangential gradient (the mean of the cell gradients either side,
:mod:`heaptransient.section.stencil`) and :math:`g = \sqrt{n^2 + t^2}`. z-faces carry
:math:`P = \phi\cos\theta\,z_f`, y-faces the pressure of their row's centre. The free surface
carries no flux (P = 0); the grid bottom is no-slip (n = −u/(half cell), t = 0) — the column's
stress exactly: a y-uniform u has t = 0 on every z-face, so :math:`\sigma = \tau(n)` and
:math:`F_{ji} = \Delta y_j F^{\rm column}_i`. Side walls: no slip (u = 0 on the wall face,
t = 0 there), or Coulomb friction, the wall force on the wall cell

.. math::  F^w_{ji} = -\mu_w\,\phi\cos\theta\,\frac{z_{i+1}^2 - z_i^2}{2}\,s(u_{ji}),\qquad
           s(u) = \frac{u}{\sqrt{u^2 + u_\varepsilon^2}}

(the pressure integrated exactly over the cell, the column's regularised sign
:func:`heaptransient.theory.rheology.wall_sign`): with both walls sliding uniformly, the
width average is the column's :math:`-2\mu_w P/W\,s(u)` exactly. The symmetry plane carries
no flux.

**Jacobian.** With :math:`\tau' = \partial_{\dot\gamma}\tau` and :math:`c = (\tau' - \eta)/g^2`
(:math:`\partial\eta/\partial g = (\tau' - \eta)/g`),

.. math::  \frac{\partial\sigma}{\partial n} = \eta + c\,n^2,\qquad \frac{\partial\sigma}{\partial t} = c\,n\,t,

both bounded as g → 0 (:math:`n^2/g^2, |nt|/g^2 \le 1`), and at g = 0 exactly
:math:`\eta = \mu_s P/\dot\gamma_\varepsilon` (the limit of every regularisation), c n² = c n t = 0.
n is linear in the two cells across the face, t in their 3 neighbours along it each: the
Jacobian has the 3×3 block pattern of :func:`heaptransient.section.stencil.pattern`. It is
not symmetric (t reaches the neighbours one-sidedly); its symmetric part is negative
semi-definite where μ′(I) > 0 (each face's 2×2 flux Jacobian in (n, t) is positive
definite: eigenvalues η and τ′).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heaptransient.column.effects.stress import KINDS, face_stress
from heaptransient.column.effects.walls import pressure_squares
from heaptransient.section.grid import SectionGrid
from heaptransient.section.stencil import COULOMB, NOSLIP, Stencil, pattern, side_codes
from heaptransient.theory.rheology import stress, wall_sign
from heaptransient.tools.compiled import cached_njit


class SectionOperator:
    """F(u) of the section (module docstring) on ``grid`` at slope ``tan_theta``; numpy form and compiled twin.

    ``material`` gives μs, μ2, I0, μw (``mu_w`` overrides it); ``eps`` is the stress
    regularisation γ̇ε of ``kind``, ``wall_eps`` uε of the Coulomb wall sign; ``drive`` False
    leaves out gravity (a free spin-down).
    """

    def __init__(
        self,
        grid: SectionGrid,
        phi: float,
        material: Any,
        tan_theta: float,
        eps: float,
        kind: str = "sqrt",
        wall_eps: float | None = None,
        mu_w: float | None = None,
        drive: bool = True,
    ) -> None:
        if kind not in KINDS:
            raise ValueError(f"regularisation = {kind!r} is not known; choose one of {', '.join(KINDS)}")
        if not eps > 0:
            raise ValueError(f"eps = {eps!r} is invalid: the section's regularised stress needs eps > 0")
        self.grid, self.stencil = grid, Stencil.of(grid)
        self.phi, self.kind = float(phi), kind
        theta = math.atan(tan_theta)
        self.sin, self.cos = math.sin(theta), math.cos(theta)
        self.mu_s, self.mu_2, self.i0 = float(material.mu_s), float(material.mu_2), float(material.i0)
        self.mu_w = float(material.mu_w if mu_w is None else mu_w)
        self.eps = float(eps)
        self.wall_eps = float(eps if wall_eps is None else wall_eps)
        if grid.wall == "coulomb" and not self.wall_eps > 0:
            raise ValueError(f"wall_eps = {self.wall_eps!r} is invalid: the Coulomb walls' regularised sign needs > 0")
        self.drive = drive
        depth = grid.depth
        self.sides = side_codes(grid)
        self.wall_coefficient = self.mu_w * self.phi * self.cos * 0.5 * pressure_squares(depth.faces)
        """Coulomb force per unit sign on a wall cell of each depth cell."""
        self.indptr, self.indices, self.pos, self.diagonal = pattern(grid.cells_y, grid.cells_z)
        self.params = self._params()

    def _params(self) -> tuple[Any, ...]:
        g, st, depth = self.grid, self.stencil, self.grid.depth
        c = np.ascontiguousarray
        return (
            g.cells_y, g.cells_z, self.sides[0], self.sides[1],
            c(st.y_distance), c(st.dy[0]), c(st.dy[1]), c(st.dy[2]),
            c(st.z_distance), c(st.dz[0]), c(st.dz[1]), c(st.dz[2]),
            c(depth.faces), c(depth.centres), c(depth.widths), c(g.y_widths), c(self.wall_coefficient),
            self.phi * self.sin if self.drive else 0.0, self.phi * self.cos,
            self.mu_s, self.mu_2, self.i0, self.eps, KINDS[self.kind], self.wall_eps, self.pos,
        )  # fmt: skip

    @property
    def nonzeros(self) -> int:
        """Entries of the Jacobian's pattern."""
        return int(self.indices.size)

    # ------------------------------------------------------------ compiled
    def force(self, u: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """F(u) (flat, N_y·N_z values), compiled."""
        out = np.empty(self.grid.cells) if out is None else out
        section_force(self.params, np.ascontiguousarray(u, dtype=float).ravel(), out, _NO_JACOBIAN, False)
        return out

    def force_and_jacobian(
        self, u: np.ndarray, out: np.ndarray | None = None, data: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """(F(u), the Jacobian's values on the CSR pattern :attr:`indptr`, :attr:`indices`), compiled."""
        out = np.empty(self.grid.cells) if out is None else out
        data = np.empty(self.nonzeros) if data is None else data
        section_force(self.params, np.ascontiguousarray(u, dtype=float).ravel(), out, data, True)
        return out, data

    def jacobian_matrix(self, data: np.ndarray) -> Any:
        """The Jacobian as a :class:`scipy.sparse.csr_matrix` of the values ``data``."""
        from scipy.sparse import csr_matrix

        n = self.grid.cells
        return csr_matrix((data, self.indices, self.indptr), shape=(n, n))

    # ------------------------------------------------------------ numpy form
    def faces(self, u: np.ndarray) -> dict[str, tuple[np.ndarray, ...]]:
        """(n, t, P) on the interior and bottom z-faces (shape (N_y, N_z)) and the y-faces with a difference.

        ``"z"``: faces 1..N_z of every column; ``"y"``: faces 0..N_y of every row, n = t = 0 where
        the face carries no difference (Coulomb wall, symmetry plane); with the face areas.
        """
        g, st = self.grid, self.stencil
        ny, nz = g.shape
        v = np.asarray(u, dtype=float).reshape(ny, nz)
        padded_y = np.zeros((ny + 2, nz))
        padded_y[1:-1] = v
        dy = st.dy[0][:, None] * padded_y[:-2] + st.dy[1][:, None] * v + st.dy[2][:, None] * padded_y[2:]
        padded_z = np.zeros((ny, nz + 2))
        padded_z[:, 1:-1] = v
        dz = st.dz[0] * padded_z[:, :-2] + st.dz[1] * v + st.dz[2] * padded_z[:, 2:]
        # z-faces 1..N_z below each cell: the last is the no-slip bottom (u = 0 beyond, t = 0 on it)
        n_z = (padded_z[:, 2:] - v) / st.z_distance
        t_z = np.zeros((ny, nz))
        t_z[:, :-1] = 0.5 * (dy[:, :-1] + dy[:, 1:])
        p_z = self.phi * self.cos * np.broadcast_to(g.depth.faces[1:], (ny, nz))
        # y-faces 0..N_y: u = 0 beyond a no-slip wall; no difference across a Coulomb wall or the symmetry plane
        with np.errstate(divide="ignore"):
            a_y = np.where(np.isfinite(st.y_distance), 1.0 / st.y_distance, 0.0)
        n_y = a_y[:, None] * (padded_y[1:] - padded_y[:-1])
        t_y = np.zeros((ny + 1, nz))
        t_y[1:-1] = 0.5 * (dz[:-1] + dz[1:])
        p_y = self.phi * self.cos * np.broadcast_to(g.depth.centres, (ny + 1, nz))
        return {
            "z": (n_z, t_z, p_z, np.broadcast_to(g.y_widths[:, None], (ny, nz))),
            "y": (n_y, t_y, p_y, np.broadcast_to(g.depth.widths, (ny + 1, nz))),
        }

    def face_fluxes(self, n: np.ndarray, t: np.ndarray, p: np.ndarray) -> np.ndarray:
        r""":math:`\sigma = \tau(g, P)\,n/g`, :math:`g = \sqrt{n^2 + t^2}` (numpy form; :math:`\mu_sP/\varepsilon\cdot n` at g = 0)."""
        g = np.hypot(n, t)
        tau, _ = stress(g, p, self.mu_s, self.mu_2, self.i0, self.eps, self.kind, derivative=False)
        safe = np.where(g > 0, g, 1.0)
        return np.where(g > 0, tau / safe * n, 0.0)

    def wall_forces(self, u: np.ndarray) -> np.ndarray:
        """The Coulomb force on every cell (zero off the wall cells and for no-slip walls), shape (N_y, N_z)."""
        v = np.asarray(u, dtype=float).reshape(self.grid.shape)
        out = np.zeros_like(v)
        for side, j in zip(self.sides, (0, -1), strict=True):
            if side == COULOMB:
                out[j] += coulomb_wall_force(v[j], self.wall_coefficient, self.wall_eps)[0]
        return out

    def force_numpy(self, u: np.ndarray) -> np.ndarray:
        """F(u) (flat), the readable form of the compiled :func:`section_force`."""
        g = self.grid
        faces = self.faces(u)
        n_z, t_z, p_z, w_z = faces["z"]
        s_z = w_z * self.face_fluxes(n_z, t_z, p_z)
        n_y, t_y, p_y, w_y = faces["y"]
        s_y = w_y * self.face_fluxes(n_y, t_y, p_y)
        out = self.phi * self.sin * g.areas if self.drive else np.zeros(g.shape)
        out = out + s_z
        out[:, 1:] -= s_z[:, :-1]
        out += s_y[1:] - s_y[:-1]
        return (out + self.wall_forces(u)).ravel()

    def power(self, u: np.ndarray) -> dict[str, float]:
        r"""The steady energy budget's terms at u: gravity power, bulk and wall dissipation (numpy form).

        Gravity :math:`\sum\phi\sin\theta\,u\,\Delta y\Delta z`; bulk :math:`\sum_f A_f\,\sigma_f n_f\,/a_f`
        (face length × spacing × σ n, the discrete :math:`\iint\eta|\nabla u|^2`, no-slip wall
        layers included); wall :math:`\sum C_i\,u\,s(u)` on the Coulomb walls. Summation by
        parts: gravity − bulk − wall = Σ u F(u), zero at a steady state.
        """
        v = np.asarray(u, dtype=float).reshape(self.grid.shape)
        st, faces = self.stencil, self.faces(u)
        n_z, t_z, p_z, w_z = faces["z"]
        bulk = float(np.sum(w_z * self.face_fluxes(n_z, t_z, p_z) * n_z * st.z_distance))
        n_y, t_y, p_y, w_y = faces["y"]
        finite = np.isfinite(st.y_distance)
        s_y = (w_y * self.face_fluxes(n_y, t_y, p_y) * n_y)[finite]
        bulk += float(np.sum(s_y * st.y_distance[finite][:, None]))
        wall = -float(np.sum(v * self.wall_forces(u)))
        gravity = float(np.sum(self.phi * self.sin * self.grid.areas * v)) if self.drive else 0.0
        return {"gravity": gravity, "bulk": bulk, "wall": wall}

    def face_ratio(self, u: np.ndarray) -> np.ndarray:
        """|τ|/P = τ(g, P)/P on the z-faces 1..N_z of every column, shape (N_y, N_z) (the yield test |τ| = μs P)."""
        n_z, t_z, p_z, _ = self.faces(u)["z"]
        tau, _ = stress(np.hypot(n_z, t_z), p_z, self.mu_s, self.mu_2, self.i0, self.eps, self.kind, derivative=False)
        return np.asarray(np.abs(tau) / p_z)


def coulomb_wall_force(u: np.ndarray, coefficient: np.ndarray, eps_u: float) -> tuple[np.ndarray, np.ndarray]:
    r"""(F^w, ∂F^w/∂u) of the cells of one Coulomb wall column: :math:`-C_i\,s(u_i)`, s the regularised sign.

    ``coefficient`` is :math:`C_i = \mu_w\phi\cos\theta\,(z_{i+1}^2 - z_i^2)/2` (module docstring; numpy form
    of the compiled :func:`coulomb_wall`).
    """
    sign, slope = wall_sign(u, eps_u)
    assert slope is not None
    return -(coefficient * sign), -(coefficient * slope)


_NO_JACOBIAN = np.empty(0)


@cached_njit
def coulomb_wall(u: float, coefficient: float, eps_u: float) -> tuple[float, float]:
    """(F^w, ∂F^w/∂u) of one Coulomb wall cell: −C s(u), s = u/√(u² + uε²) (module docstring; compiled)."""
    root = math.sqrt(u * u + eps_u * eps_u)
    return -(coefficient * (u / root)), -coefficient * eps_u * eps_u / (root * root * root)


@cached_njit
def face_flux(
    n: float, t: float, p: float, mu_s: float, mu_2: float, i0: float, eps: float, kind: int, with_jac: bool
) -> tuple[float, float, float]:
    """(σ, ∂σ/∂n, ∂σ/∂t) of one face (module docstring), from the column's compiled :func:`face_stress`."""
    g2 = n * n + t * t
    if not g2 > 0:  # the limit g → 0 of every regularisation (g² also underflows here)
        return 0.0, mu_s * p / eps, 0.0
    g = math.sqrt(g2)
    tau, dtau = face_stress(g, p, mu_s, mu_2, i0, eps, kind, with_jac)
    eta = tau / g
    if not with_jac:
        return eta * n, 0.0, 0.0
    c = (dtau - eta) / g2
    return eta * n, eta + c * n * n, c * n * t


@cached_njit
def _put(data: np.ndarray, pos: np.ndarray, nz: int, jr: int, ir: int, jc: int, ic: int, value: float) -> None:
    """data[(row (jr, ir), column (jc, ic))] += value."""
    data[pos[jr * nz + ir, jc - jr + 1, ic - ir + 1]] += value


@cached_njit
def _put_tangential(
    data: np.ndarray, pos: np.ndarray, nz: int, ny: int, jr: int, ir: int, j: int, i: int, along_y: bool,
    cm: float, c0: float, cp: float, value: float,
) -> None:  # fmt: skip
    """Row (jr, ir) += value × ∂(cell gradient at (j, i))/∂u: the three cells along y (``along_y``) or z."""
    if along_y:
        if j > 0:
            _put(data, pos, nz, jr, ir, j - 1, i, value * cm)
        _put(data, pos, nz, jr, ir, j, i, value * c0)
        if j + 1 < ny:
            _put(data, pos, nz, jr, ir, j + 1, i, value * cp)
    else:
        if i > 0:
            _put(data, pos, nz, jr, ir, j, i - 1, value * cm)
        _put(data, pos, nz, jr, ir, j, i, value * c0)
        if i + 1 < nz:
            _put(data, pos, nz, jr, ir, j, i + 1, value * cp)


@cached_njit
def section_force(p: Any, u: np.ndarray, out: np.ndarray, data: np.ndarray, with_jac: bool) -> None:
    """Compiled twin of :meth:`SectionOperator.force_numpy`; with ``with_jac`` the exact Jacobian into ``data`` (CSR)."""
    (ny, nz, left, right, ydist, ym, y0, yp, zdist, zm, z0, zp,
     zfaces, zcentres, zwidths, ywidths, wallc, gravity, pc, mu_s, mu_2, i0, eps, kind, eps_u, pos) = p  # fmt: skip
    if with_jac:
        data[:] = 0.0
    # cell gradients along y and z
    dy = np.empty(ny * nz)
    dz = np.empty(ny * nz)
    for j in range(ny):
        for i in range(nz):
            k = j * nz + i
            s = y0[j] * u[k]
            if j > 0:
                s += ym[j] * u[k - nz]
            if j + 1 < ny:
                s += yp[j] * u[k + nz]
            dy[k] = s
            s = z0[i] * u[k]
            if i > 0:
                s += zm[i] * u[k - 1]
            if i + 1 < nz:
                s += zp[i] * u[k + 1]
            dz[k] = s
            out[k] = gravity * ywidths[j] * zwidths[i]
    # z-faces below every cell (the last: the no-slip bottom)
    for j in range(ny):
        w = ywidths[j]
        for i in range(nz):
            k = j * nz + i
            bottom = i + 1 == nz
            below = 0.0 if bottom else u[k + 1]
            n = (below - u[k]) / zdist[i]
            t = 0.0 if bottom else 0.5 * (dy[k] + dy[k + 1])
            sigma, dn, dt = face_flux(n, t, pc * zfaces[i + 1], mu_s, mu_2, i0, eps, kind, with_jac)
            out[k] += w * sigma
            if not bottom:
                out[k + 1] -= w * sigma
            if with_jac:
                a = w * dn / zdist[i]
                h = 0.5 * w * dt
                for r, sgn in ((i, 1.0), (i + 1, -1.0)):
                    if r == nz:
                        continue
                    _put(data, pos, nz, j, r, j, i, -sgn * a)
                    if not bottom:
                        _put(data, pos, nz, j, r, j, i + 1, sgn * a)
                        _put_tangential(data, pos, nz, ny, j, r, j, i, True, ym[j], y0[j], yp[j], sgn * h)
                        _put_tangential(data, pos, nz, ny, j, r, j, i + 1, True, ym[j], y0[j], yp[j], sgn * h)
    # y-faces 0..N_y of every row
    for i in range(nz):
        w = zwidths[i]
        pressure = pc * zcentres[i]
        for f in range(ny + 1):
            lo, hi = f - 1, f  # the cells either side (−1 and ny: outside)
            side = left if f == 0 else (right if f == ny else -1)
            if side == COULOMB:
                j = 0 if f == 0 else ny - 1
                k = j * nz + i
                force, slope = coulomb_wall(u[k], wallc[i], eps_u)
                out[k] += force
                if with_jac:
                    _put(data, pos, nz, j, i, j, i, slope)
                continue
            if side >= 0 and side != NOSLIP:  # the symmetry plane
                continue
            u_lo = u[lo * nz + i] if lo >= 0 else 0.0
            u_hi = u[hi * nz + i] if hi < ny else 0.0
            n = (u_hi - u_lo) / ydist[f]
            interior = side < 0
            t = 0.5 * (dz[lo * nz + i] + dz[hi * nz + i]) if interior else 0.0
            sigma, dn, dt = face_flux(n, t, pressure, mu_s, mu_2, i0, eps, kind, with_jac)
            if lo >= 0:
                out[lo * nz + i] += w * sigma
            if hi < ny:
                out[hi * nz + i] -= w * sigma
            if with_jac:
                a = w * dn / ydist[f]
                h = 0.5 * w * dt
                for r, sgn in ((lo, 1.0), (hi, -1.0)):
                    if r < 0 or r >= ny:
                        continue
                    if lo >= 0:
                        _put(data, pos, nz, r, i, lo, i, -sgn * a)
                    if hi < ny:
                        _put(data, pos, nz, r, i, hi, i, sgn * a)
                    if interior:
                        _put_tangential(data, pos, nz, ny, r, i, lo, i, False, zm[i], z0[i], zp[i], sgn * h)
                        _put_tangential(data, pos, nz, ny, r, i, hi, i, False, zm[i], z0[i], zp[i], sgn * h)
