r"""The non-local fluidity law in the cross-channel section: F(u, g) and its exact sparse Jacobian.

The state is :math:`y = (u, g)`, each the N_y·N_z cell values of a
:class:`~heaptransient.section.grid.SectionGrid` (j slowest, ``k = j·N_z + i``, as the section),
with :math:`M\dot y = F(y)`, :math:`M = \mathrm{diag}(\phi\,\Delta y_j\Delta z_i,\; t_0\,\Delta y_j\Delta z_i)`.
In the column's units (P = φ cos θ z, d = 1):

.. math::

    \phi\,\partial_t u = \phi\sin\theta + \nabla\cdot\boldsymbol\tau,\qquad
    \boldsymbol\tau = \frac{P}{\tilde g}\nabla u,\quad \tilde g = \sqrt{g_+^2 + g_\varepsilon^2},

the flow rule γ̇ = μ g with the stress τ = μ P along the shear (the stress vector is linear in ∇u
at fixed g), g₊ = max(g, 0) and the floor g_ε as the fluidity column's
(:mod:`heaptransient.fluidity.operator`), and

.. math::

    t_0\,\partial_t g = A^2\nabla^2 g + S(g, \mu, P),\qquad \mu = |\bar{\boldsymbol\tau}|/P,

with S the column's source (:meth:`~heaptransient.theory.fluidity.FluidityLaw.friction_source_and_derivatives`,
both variants; compiled: :func:`heaptransient.fluidity.operator.cell_source`).

**Finite volumes.** Cell (j, i) holds

.. math::

    F^u_{ji} = \phi\sin\theta\,\Delta y_j\Delta z_i + \Delta y_j(\sigma_{j,i+1/2} - \sigma_{j,i-1/2})
               + \Delta z_i(\sigma_{j+1/2,i} - \sigma_{j-1/2,i}) + F^w_{ji},

    F^g_{ji} = A^2\big[\Delta y_j(\partial_z g|_{j,i+1/2} - \partial_z g|_{j,i-1/2})
               + \Delta z_i(\partial_y g|_{j+1/2,i} - \partial_y g|_{j-1/2,i})\big] + \Delta y_j\Delta z_i\,S(g_{ji}, \mu_{ji}, P_{ji}).

A face flux is :math:`\sigma_f = P_f\,n_f/\tilde g_f`, n the normal difference quotient
:math:`(u_+ - u_-)/\delta_f` (δ the distance between the centres, :mod:`heaptransient.section.stencil`)
and :math:`g_f` interpolated linearly across the face: no tangential gradient, a 5-point
stencil. z-faces carry :math:`P = \phi\cos\theta\,z_f`, y-faces the pressure of their row's
centre. The free surface carries no flux of u; the grid bottom is no-slip (u = 0 on it,
:math:`n = -u/\delta`) with g there per ``bottom`` (:math:`g_{N-1}` for ``"neumann"``, 0 for
``"dirichlet"``, the column's). Side walls: **Coulomb**, the section's wall force on the wall cell,
:math:`F^w = -C_i\,s(u)`, :math:`C_i = \mu_w\phi\cos\theta\,(z_{i+1}^2 - z_i^2)/2`
(:func:`heaptransient.section.operator.coulomb_wall`, the section's own code), and no flux of u
through the wall face; or **no slip**, u = 0 on the wall face, the flux :math:`P\,n/\tilde g` with
g at the wall face per ``wall_g`` (the wall cell's g, or 0). The symmetry plane carries no flux
of u or g.

**The stress ratio.** :math:`\bar\tau = (\bar\tau_y, \bar\tau_z)` at a centre, each interpolated
linearly from the cell's two faces as the column does in z (:math:`\bar\tau_z = a_i\sigma_{i-1/2} + b_i\sigma_{i+1/2}`,
σ = 0 on the surface face): at a Coulomb wall face the wall's stress :math:`\mp F^w/\Delta z_i`
(= μw P̄ s(u), P̄ the cell's mean pressure; sign: the stress the wall exerts, −F^w/Δz on the face y = 0),
at the symmetry plane 0. :math:`\mu = |\bar\tau|/P_{ji}` (``hypot``: exactly |τ̄_z| when τ̄_y = 0).

**The Laplacian** is the 5-point finite-volume one on the graded grid: face gradients
:math:`(g_+ - g_-)/\delta_f` on inner faces; at the surface and the bottom 0 (``"neumann"``) or
g = 0 on the face (``"dirichlet"``: :math:`\mp g/\delta` with δ the centre's distance to the face,
the column's); at the walls (either kind) 0 for ``wall_g="neumann"`` (no flux of fluidity into
the wall) or g = 0 on the wall face for ``"dirichlet"``; 0 at the symmetry plane. Constant: one
sparse matrix, built once.

**Exact limit.** A y-uniform state with μw = 0 (Coulomb walls that carry no stress, or the
symmetry plane) and ``wall_g="neumann"`` has n = 0 and ∂_y g = 0 on every y-face, τ̄_y = 0, so
every cell row is :math:`\Delta y_j` × the fluidity column's row on the same z-grid
(:class:`~heaptransient.fluidity.operator.FluidityOperator`), u-rows and g-rows, F and J, to round-off.

**Jacobian.** With :math:`\partial\sigma/\partial n = P/\tilde g` and
:math:`\partial\sigma/\partial g_f = -P\,n\,g_+/\tilde g^3`, each face couples its two cells' u and
g into their u-rows (±face length) and, through μ, into their g-rows:
:math:`\partial F^g_c/\partial x = \Delta y\Delta z\,[\partial_g S\,\delta_{x, g_c} + \partial_\mu S\,
(\bar\tau_c\cdot\partial\bar\tau_c/\partial x)/(|\bar\tau_c| P_c)]` (0 where τ̄ = 0). Every block
(uu, ug, gu, gg) is a 5-point stencil; J is kept as CSR values on a fixed pattern (rows u then g,
columns sorted) for :mod:`heaptransient.solvers.sparse_newton` (SuperLU: its fill-reducing
ordering of AᵀA + A makes the block layout of the unknowns irrelevant to the fill). The numpy
form (:meth:`SectionFluidityOperator.force_numpy`, :meth:`~SectionFluidityOperator.force_and_jacobian_numpy`)
builds J from coordinates independently of the compiled twin's slots (:func:`section_fluidity_force`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heaptransient.column.effects.walls import pressure_squares
from heaptransient.fluidity.operator import BOUNDARIES, MU_CAP, cell_source, friction_source
from heaptransient.section.grid import SectionGrid
from heaptransient.section.operator import coulomb_wall, coulomb_wall_force
from heaptransient.section.stencil import COULOMB, NOSLIP, SYMMETRY, Stencil, side_codes
from heaptransient.theory.fluidity import FluidityLaw
from heaptransient.tools.compiled import cached_njit

_Y, _Z = 0, 1
"""The axis of a face (its τ̄ component)."""


class SectionFluidityOperator:
    """F(u, g) and J of the fluidity law on a section (module docstring); numpy form and compiled twin.

    Parameters
    ----------
    grid : the (y, z) grid (its ``wall`` and ``symmetric`` set the side faces)
    phi, tan_theta : packing fraction and slope (P = φ cos θ z)
    law : the :class:`~heaptransient.theory.fluidity.FluidityLaw`
    floor : g_ε
    mu_w : the Coulomb walls' friction
    wall_eps : uε of the Coulomb walls' regularised sign
    surface, bottom, wall_g : :data:`~heaptransient.fluidity.operator.BOUNDARIES`: g at z = 0, at the grid
        bottom and at the side walls
    drive : include gravity
    forcing_u, forcing_g : extra sources added to F^u and F^g (flat, N_y·N_z each; manufactured solutions)
    """

    def __init__(
        self,
        grid: SectionGrid,
        phi: float,
        tan_theta: float,
        law: FluidityLaw,
        floor: float,
        mu_w: float,
        wall_eps: float = 1e-7,
        *,
        surface: str = "neumann",
        bottom: str = "dirichlet",
        wall_g: str = "neumann",
        drive: bool = True,
        forcing_u: np.ndarray | None = None,
        forcing_g: np.ndarray | None = None,
    ) -> None:
        for name, value in (("surface", surface), ("bottom", bottom), ("wall_g", wall_g)):
            if value not in BOUNDARIES:
                raise ValueError(f"{name} = {value!r} is not known; choose from {BOUNDARIES}")
        if grid.wall == "coulomb" and not wall_eps > 0:
            raise ValueError(f"wall_eps = {wall_eps!r} is invalid: the Coulomb walls' regularised sign needs > 0")
        self.grid, self.law = grid, law
        self.cells = grid.cells
        self.phi, self.tan_theta = float(phi), float(tan_theta)
        theta = math.atan(self.tan_theta)
        self.sin, self.cos = math.sin(theta), math.cos(theta)
        self.floor, self.mu_w, self.wall_eps = float(floor), float(mu_w), float(wall_eps)
        self.surface, self.bottom, self.wall_g, self.drive = surface, bottom, wall_g, drive
        self.mu_cap = law.mu_2 - MU_CAP * (law.mu_2 - law.mu_s)
        self.sides = side_codes(grid)
        n = grid.cells
        self.forcing_u = np.zeros(n) if forcing_u is None else np.asarray(forcing_u, dtype=float).ravel()
        self.forcing_g = np.zeros(n) if forcing_g is None else np.asarray(forcing_g, dtype=float).ravel()
        depth = grid.depth
        self.areas = grid.areas.ravel()
        self.p_cell = np.tile(self.phi * self.cos * depth.centres, grid.cells_y)
        self.gravity = (self.phi * self.sin if drive else 0.0) * self.areas
        self.wall_coefficient = self.mu_w * self.phi * self.cos * 0.5 * pressure_squares(depth.faces)
        """C_i: the Coulomb force per unit sign on a wall cell of each depth cell (the section's)."""
        self._faces()
        self._walls()
        self._laplacian()
        self._pattern()
        self.params = self._params()

    def with_wall_eps(self, wall_eps: float) -> SectionFluidityOperator:
        """The same operator with another uε of the Coulomb walls' sign (the steady state's continuation)."""
        return SectionFluidityOperator(
            self.grid, self.phi, self.tan_theta, self.law, self.floor, self.mu_w, wall_eps,
            surface=self.surface, bottom=self.bottom, wall_g=self.wall_g, drive=self.drive,
            forcing_u=self.forcing_u, forcing_g=self.forcing_g,
        )  # fmt: skip

    # ------------------------------------------------------------- geometry
    def _faces(self) -> None:
        """The faces that carry a flux of u: the two cells (−1: none), the axis, length, δ, P and the weights.

        ``g_lo``/``g_hi``: g_f = g_lo g_lo-cell + g_hi g_hi-cell; ``t_lo``/``t_hi``: the face's weight in
        the τ̄ of the cell above/left of it (its bottom/right face) and of the cell below/right.
        """
        grid, st, depth = self.grid, Stencil.of(self.grid), self.grid.depth
        ny, nz = grid.shape
        zc, zf, yc, yf = depth.centres, depth.faces, grid.y_centres, grid.y_faces
        frac_z = (zc - zf[:-1]) / depth.widths
        frac_y = (yc - yf[:-1]) / grid.y_widths
        w_z = (zf[1:-1] - zc[:-1]) / np.diff(zc)
        w_y = (yf[1:-1] - yc[:-1]) / np.diff(yc)
        pc = self.phi * self.cos
        neumann_bottom = 1.0 if self.bottom == "neumann" else 0.0
        neumann_wall = 1.0 if self.wall_g == "neumann" else 0.0
        rows: list[tuple[int, int, int, float, float, float, float, float, float, float]] = []
        for j in range(ny):
            for i in range(nz):  # the z-face below cell (j, i): inner, or the no-slip bottom
                k = j * nz + i
                if i + 1 < nz:
                    rows.append((k, k + 1, _Z, grid.y_widths[j], depth.spacing[i], pc * zf[i + 1],
                                 1.0 - w_z[i], w_z[i], frac_z[i], 1.0 - frac_z[i + 1]))  # fmt: skip
                else:
                    rows.append((k, -1, _Z, grid.y_widths[j], depth.spacing[i], pc * zf[i + 1],
                                 neumann_bottom, 0.0, frac_z[i], 0.0))  # fmt: skip
        for i in range(nz):
            for f in range(ny + 1):  # the y-faces of row i: inner, or a no-slip wall
                lo, hi = f - 1, f
                side = self.sides[0] if f == 0 else (self.sides[1] if f == ny else -1)
                if side in (COULOMB, SYMMETRY):
                    continue
                p, length, dist = pc * zc[i], depth.widths[i], st.y_distance[f]
                if side == NOSLIP and f == 0:
                    rows.append((-1, hi * nz + i, _Y, length, dist, p, 0.0, neumann_wall, 0.0, 1.0 - frac_y[0]))
                elif side == NOSLIP:
                    rows.append((lo * nz + i, -1, _Y, length, dist, p, neumann_wall, 0.0, frac_y[-1], 0.0))
                else:
                    rows.append((lo * nz + i, hi * nz + i, _Y, length, dist, p,
                                 1.0 - w_y[lo], w_y[lo], frac_y[lo], 1.0 - frac_y[hi]))  # fmt: skip
        cols = list(zip(*rows, strict=True))
        self.face_lo = np.array(cols[0], dtype=np.int64)
        self.face_hi = np.array(cols[1], dtype=np.int64)
        self.face_axis = np.array(cols[2], dtype=np.int64)
        (self.face_length, self.face_distance, self.face_pressure, self.face_g_lo, self.face_g_hi,
         self.face_t_lo, self.face_t_hi) = (np.array(c, dtype=float) for c in cols[3:])  # fmt: skip

    def _walls(self) -> None:
        """The Coulomb wall cells: the cell, C_i, the factor of the wall's stress (∓1/Δz_i) and its τ̄_y weight."""
        grid, depth = self.grid, self.grid.depth
        ny, nz = grid.shape
        frac_y = (grid.y_centres - grid.y_faces[:-1]) / grid.y_widths
        cell: list[int] = []
        coef: list[float] = []
        stress: list[float] = []
        weight: list[float] = []
        for side, j, sign, w in ((self.sides[0], 0, -1.0, 1.0 - frac_y[0]), (self.sides[1], ny - 1, 1.0, frac_y[-1])):
            if side != COULOMB:
                continue
            cell.extend(j * nz + np.arange(nz))
            coef.extend(self.wall_coefficient)
            stress.extend(sign / depth.widths)
            weight.extend(np.full(nz, w))
        self.wall_cell = np.array(cell, dtype=np.int64)
        self.wall_coef, self.wall_stress, self.wall_weight = (np.array(a, dtype=float) for a in (coef, stress, weight))

    def _laplacian(self) -> None:
        """A² ∇²g integrated over the cells: a constant sparse matrix (module docstring)."""
        from scipy.sparse import coo_matrix

        grid, depth, a2 = self.grid, self.grid.depth, self.law.a**2
        ny, nz = grid.shape
        rows: list[np.ndarray] = []
        cols: list[np.ndarray] = []
        vals: list[np.ndarray] = []

        def couple(k: np.ndarray, m: np.ndarray, c: np.ndarray) -> None:  # c (g_m − g_k) into row k and back
            rows.extend([k, k, m, m])
            cols.extend([k, m, m, k])
            vals.extend([-c, c, -c, c])

        def drain(k: np.ndarray, c: np.ndarray) -> None:  # g = 0 on the face: −c g_k into row k
            rows.append(k)
            cols.append(k)
            vals.append(-c)

        cells = np.arange(grid.cells).reshape(ny, nz)
        dy = np.repeat(grid.y_widths, nz).reshape(ny, nz)
        couple(cells[:, :-1].ravel(), cells[:, 1:].ravel(), (a2 * dy[:, :-1] / depth.spacing[:-1]).ravel())
        if self.surface == "dirichlet":
            drain(cells[:, 0], a2 * grid.y_widths / depth.centres[0])
        if self.bottom == "dirichlet":
            drain(cells[:, -1], a2 * grid.y_widths / depth.spacing[-1])
        yc, yf = grid.y_centres, grid.y_faces
        dz = np.broadcast_to(depth.widths, (ny - 1, nz))
        couple(cells[:-1].ravel(), cells[1:].ravel(), (a2 * dz / np.diff(yc)[:, None]).ravel())
        if self.wall_g == "dirichlet":
            for side, j, face in ((self.sides[0], 0, 0), (self.sides[1], ny - 1, ny)):
                if side != SYMMETRY:
                    drain(cells[j], a2 * depth.widths / abs(yf[face] - yc[j]))
        n = grid.cells
        lap = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()
        lap.sort_indices()  # tocsr summed the duplicates
        self.laplacian = lap

    def _pattern(self) -> None:
        """The CSR pattern of J (rows u then g; in each, u and g of the cell and its 4 neighbours) and the slots.

        :attr:`face_slots` (faces, 4, 4): the slot of (row, column) for rows and columns (u_lo, u_hi, g_lo, g_hi)
        of each flux face (−1 where a cell is absent); :attr:`wall_slots` (walls, 2): (u, u) and (g, u) of each
        Coulomb wall cell; :attr:`lap_slots` those of the Laplacian's entries (g, g).
        """
        grid = self.grid
        ny, nz = grid.shape
        n = grid.cells
        jj, ii = np.divmod(np.arange(n), nz)
        rows, cols = [], []
        for dj, di in ((-1, 0), (0, -1), (0, 0), (0, 1), (1, 0)):
            ok = (jj + dj >= 0) & (jj + dj < ny) & (ii + di >= 0) & (ii + di < nz)
            k = np.nonzero(ok)[0]
            for rb in (0, 1):
                for cb in (0, 1):
                    rows.append(rb * n + k)
                    cols.append(cb * n + k + dj * nz + di)
        row, col = np.concatenate(rows), np.concatenate(cols)
        order = np.lexsort((col, row))
        row, col = row[order], col[order]
        self.indices = col.astype(np.int64)
        self.indptr = np.searchsorted(row, np.arange(2 * n + 1)).astype(np.int64)
        self.nonzeros = int(col.size)
        self._keys = row * (2 * n) + col
        self.diagonal = self.slot(np.arange(2 * n), np.arange(2 * n))
        lo, hi = self.face_lo, self.face_hi
        who = np.stack([lo, hi, n + lo, n + hi], axis=1)  # rows and columns u_lo, u_hi, g_lo, g_hi
        present = np.stack([lo, hi, lo, hi], axis=1) >= 0
        r, c = np.broadcast_arrays(who[:, :, None], who[:, None, :])
        both = present[:, :, None] & present[:, None, :]
        self.face_slots = np.full(r.shape, -1, dtype=np.int64)
        self.face_slots[both] = self.slot(r[both], c[both])
        k = self.wall_cell
        self.wall_slots = np.stack([self.slot(k, k), self.slot(n + k, k)], axis=1).reshape(-1, 2)
        lap = self.laplacian
        lap_rows = np.repeat(np.arange(n), np.diff(lap.indptr))
        self.lap_slots = self.slot(n + lap_rows, n + lap.indices)

    def slot(self, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        """The CSR slots of the entries (row, col) of J (all in the pattern)."""
        key = np.asarray(row, dtype=np.int64) * (2 * self.cells) + np.asarray(col, dtype=np.int64)
        at = np.searchsorted(self._keys, key)
        if np.any(at >= self._keys.size) or np.any(self._keys[np.minimum(at, self._keys.size - 1)] != key):
            raise ValueError("an entry outside the pattern of the section's fluidity Jacobian")
        return at

    def _params(self) -> tuple[Any, ...]:
        law, lap, c = self.law, self.laplacian, np.ascontiguousarray
        return (
            self.cells, self.face_lo, self.face_hi, self.face_axis, self.face_length, self.face_distance,
            self.face_pressure, self.face_g_lo, self.face_g_hi, self.face_t_lo, self.face_t_hi,
            self.gravity, self.areas, self.p_cell, self.floor, law.mu_s, law.mu_2, law.b,
            0 if law.variant == "linear" else 1, self.mu_cap,
            self.wall_cell, self.wall_coef, self.wall_stress, self.wall_weight, self.wall_eps,
            c(lap.indptr.astype(np.int64)), c(lap.indices.astype(np.int64)), c(lap.data), self.lap_slots,
            c(self.face_slots), c(self.wall_slots), c(self.diagonal[self.cells :]), self.forcing_u, self.forcing_g,
        )  # fmt: skip

    # ------------------------------------------------------------- the state
    @property
    def positive(self) -> slice:
        """The unknowns that are positive in every solution, g (the Newton keeps them so: :func:`~heaptransient.solvers.sparse_newton.positive_step`)."""
        return slice(self.cells, 2 * self.cells)

    def split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, g) views of y (flat, or the (2, N_y, N_z) data of the state's field collection)."""
        y = np.ravel(y)
        n = self.cells
        return y[:n], y[n : 2 * n]

    def face_fluxes(self, u: np.ndarray, g: np.ndarray) -> dict[str, np.ndarray]:
        """n, g₊, g̃ and σ = P n/g̃ on the flux faces (:attr:`face_lo`, :attr:`face_hi`; numpy form)."""
        u_pad, g_pad = np.append(u, 0.0), np.append(g, 0.0)  # index −1: no cell, u = 0 beyond the face
        n = (u_pad[self.face_hi] - u_pad[self.face_lo]) / self.face_distance
        gf = self.face_g_lo * g_pad[self.face_lo] + self.face_g_hi * g_pad[self.face_hi]
        gp = np.maximum(gf, 0.0)
        root = np.sqrt(gp * gp + self.floor**2)
        return {"n": n, "g": gp, "root": root, "sigma": self.face_pressure * n / root}

    def wall_forces(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(F^w, ∂F^w/∂u) on the Coulomb wall cells (:attr:`wall_cell`): the section's wall force."""
        return coulomb_wall_force(u[self.wall_cell], self.wall_coef, self.wall_eps)

    def cell_stress(self, u: np.ndarray, sigma: np.ndarray) -> np.ndarray:
        """τ̄ = (τ̄_y, τ̄_z) at the cell centres, shape (2, N): faces' stresses interpolated, the walls' included."""
        n = self.cells
        t = np.zeros((2, n + 1))  # the last column: the absent cell of a boundary face
        np.add.at(t, (self.face_axis, self.face_lo), self.face_t_lo * sigma)
        np.add.at(t, (self.face_axis, self.face_hi), self.face_t_hi * sigma)
        force, _ = self.wall_forces(u)
        np.add.at(t[_Y], self.wall_cell, self.wall_weight * (self.wall_stress * force))
        return t[:, :n]

    def friction(self, y: np.ndarray) -> np.ndarray:
        """μ = |τ̄|/P at the cell centres, flat."""
        u, g = self.split(y)
        t = self.cell_stress(u, self.face_fluxes(u, g)["sigma"])
        return np.asarray(np.hypot(t[0], t[1]) / self.p_cell)

    def shear_rates(self, y: np.ndarray) -> np.ndarray:
        """n = ∂u/∂z on the z-faces 1..N_z below every cell, shape (N_y, N_z) (the last: the grid bottom)."""
        u, g = self.split(y)
        n = self.face_fluxes(u, g)["n"]
        return n[self.face_axis == _Z].reshape(self.grid.shape)

    # ------------------------------------------------------------- F and J
    def force(self, y: np.ndarray) -> np.ndarray:
        """F(y) (module docstring; compiled, :func:`section_fluidity_force`)."""
        out = np.empty(2 * self.cells)
        section_fluidity_force(self.params, np.ascontiguousarray(np.ravel(y), dtype=float), out, _NO_VALUES, False)
        return out

    def force_and_jacobian(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """F(y) and J's values on the CSR pattern (:attr:`indices`, :attr:`indptr`; compiled)."""
        out = np.empty(2 * self.cells)
        values = np.empty(self.nonzeros)
        section_fluidity_force(self.params, np.ascontiguousarray(np.ravel(y), dtype=float), out, values, True)
        return out, values

    def force_numpy(self, y: np.ndarray) -> np.ndarray:
        """F(y) in numpy (the readable reference of :func:`section_fluidity_force`)."""
        return self._assemble(y, False)[0]

    def force_and_jacobian_numpy(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`force_and_jacobian` in numpy (J from coordinates, not from the compiled twin's slots)."""
        out, values = self._assemble(y, True)
        assert values is not None
        return out, values

    def jacobian_matrix(self, data: np.ndarray) -> Any:
        """J as a scipy CSR matrix from its values ``data``."""
        from scipy.sparse import csr_matrix

        n = 2 * self.cells
        return csr_matrix((data, self.indices, self.indptr), shape=(n, n))

    def _assemble(self, y: np.ndarray, with_jac: bool) -> tuple[np.ndarray, np.ndarray | None]:
        n = self.cells
        u, g = self.split(np.asarray(y, dtype=float))
        fc = self.face_fluxes(u, g)
        sigma, lo, hi, length = fc["sigma"], self.face_lo, self.face_hi, self.face_length
        fu = np.zeros(n + 1)
        fu[:n] = self.gravity + self.forcing_u
        np.add.at(fu, lo, length * sigma)
        np.add.at(fu, hi, -length * sigma)
        force, slope = self.wall_forces(u)
        np.add.at(fu, self.wall_cell, force)
        tbar = self.cell_stress(u, sigma)
        mag = np.hypot(tbar[0], tbar[1])
        s, ds_dg, ds_dmu = friction_source(self.law, g, mag / self.p_cell, self.p_cell, self.mu_cap)
        fg = self.areas * s + self.laplacian @ g + self.forcing_g
        out = np.concatenate([fu[:n], fg])
        if not with_jac:
            return out, None
        return out, self._jacobian(fc, tbar, mag, ds_dg, ds_dmu, slope)

    def _jacobian(
        self,
        fc: dict[str, np.ndarray],
        tbar: np.ndarray,
        mag: np.ndarray,
        ds_dg: np.ndarray,
        ds_dmu: np.ndarray,
        wall_slope: np.ndarray,
    ) -> np.ndarray:
        """J's values from its entries in coordinates (module docstring), summed onto the pattern."""
        from scipy.sparse import coo_matrix

        n = self.cells
        lo, hi, axis = self.face_lo, self.face_hi, self.face_axis
        p, root, gp, nn = self.face_pressure, fc["root"], fc["g"], fc["n"]
        # ∂μ_c/∂τ̄_c-component × ∂S/∂μ × the cell's area: the g-row's factor on each component of τ̄
        with np.errstate(invalid="ignore", divide="ignore"):
            direction = np.where(mag > 0, tbar / np.where(mag > 0, mag, 1.0), 0.0)
        into_g = np.zeros((2, n + 1))
        into_g[:, :n] = self.areas * ds_dmu * direction / self.p_cell
        d_sigma = {  # ∂σ_f/∂(u_lo, u_hi, g_lo, g_hi)
            "u_lo": -p / (root * self.face_distance),
            "u_hi": p / (root * self.face_distance),
            "g_lo": self.face_g_lo * (-p * nn * gp / root**3),
            "g_hi": self.face_g_hi * (-p * nn * gp / root**3),
        }
        column_of = {"u_lo": lo, "u_hi": hi, "g_lo": n + lo, "g_hi": n + hi}
        cell_of = {"u_lo": lo, "u_hi": hi, "g_lo": lo, "g_hi": hi}
        row_factor = {  # ∂F_row/∂σ_f
            "u_lo": self.face_length,
            "u_hi": -self.face_length,
            "g_lo": into_g[axis, lo] * self.face_t_lo,
            "g_hi": into_g[axis, hi] * self.face_t_hi,
        }
        rows, cols, vals = [], [], []
        for r in row_factor:
            for c in d_sigma:
                ok = (cell_of[r] >= 0) & (cell_of[c] >= 0)
                rows.append(column_of[r][ok])  # the row of F^u_lo is the column of u_lo, and so on
                cols.append(column_of[c][ok])
                vals.append((row_factor[r] * d_sigma[c])[ok])
        k = self.wall_cell
        rows += [k, n + k]
        cols += [k, k]
        vals += [wall_slope, into_g[_Y, k] * self.wall_weight * (self.wall_stress * wall_slope)]
        cells = np.arange(n)
        lap = self.laplacian.tocoo()
        rows += [n + cells, n + lap.row]
        cols += [n + cells, n + lap.col]
        vals += [self.areas * ds_dg, lap.data]
        jac = coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(2 * n, 2 * n))
        csr = jac.tocsr()
        csr.sum_duplicates()
        pattern_rows = np.repeat(np.arange(2 * n), np.diff(self.indptr))
        return np.asarray(csr[pattern_rows, self.indices]).ravel()

    # ------------------------------------------------------------- budget
    def power(self, y: np.ndarray) -> dict[str, float]:
        r"""The steady energy budget's terms at y: gravity power, bulk and wall dissipation (numpy form).

        Gravity :math:`\sum\phi\sin\theta\,u\,\Delta y\Delta z`; bulk :math:`\sum_f L_f\,\sigma_f\,(u_+ - u_-)`
        (face length × σ × the jump, the discrete :math:`\iint\boldsymbol\tau\cdot\nabla u = \iint P|\nabla u|^2/\tilde g`,
        the no-slip walls' and the bottom's faces included); wall :math:`\sum C_i\,u\,s(u)` on the Coulomb walls.
        Summation by parts: gravity − bulk − wall = Σ u F^u (forcing aside), zero at a steady state.
        """
        u, g = self.split(np.asarray(y, dtype=float))
        fc = self.face_fluxes(u, g)
        u_pad = np.append(u, 0.0)
        jump = u_pad[self.face_hi] - u_pad[self.face_lo]
        force, _ = self.wall_forces(u)
        return {
            "gravity": float(np.dot(self.gravity, u)),
            "bulk": float(np.sum(self.face_length * fc["sigma"] * jump)),
            "wall": -float(np.dot(u[self.wall_cell], force)),
        }


_NO_VALUES = np.empty(0)


@cached_njit
def section_fluidity_force(p: Any, y: np.ndarray, out: np.ndarray, values: np.ndarray, with_jac: bool) -> None:
    """Compiled twin of :meth:`SectionFluidityOperator.force_numpy`; with ``with_jac`` J's CSR ``values``.

    The same arithmetic in loops over the flux faces, the Coulomb wall cells (the section's
    :func:`~heaptransient.section.operator.coulomb_wall`), the cells (the column's
    :func:`~heaptransient.fluidity.operator.cell_source`) and the Laplacian's entries; J's entries go
    to the slots precomputed on the pattern (``face_slots``, ``wall_slots``, ``lap_slots``, the g diagonal).
    """
    (n, lo, hi, axis, length, dist, pf, glo, ghi, tlo, thi, gravity, areas, p_cell, floor, mu_s, mu_2, b, variant,
     mu_cap, wall_cell, wall_coef, wall_stress, wall_weight, eps_u, lap_ptr, lap_idx, lap_val, lap_slots,
     face_slots, wall_slots, diag_g, forcing_u, forcing_g) = p  # fmt: skip
    u = y[:n]
    g = y[n : 2 * n]
    fu = out[:n]
    fg = out[n:]
    for k in range(n):
        fu[k] = gravity[k] + forcing_u[k]
    tb = np.zeros((2, n))
    nf = lo.size
    d_u = np.empty(nf)
    d_g = np.empty(nf)
    for f in range(nf):
        a, c = lo[f], hi[f]
        u_lo = u[a] if a >= 0 else 0.0
        u_hi = u[c] if c >= 0 else 0.0
        nn = (u_hi - u_lo) / dist[f]
        gf = (glo[f] * g[a] if a >= 0 else 0.0) + (ghi[f] * g[c] if c >= 0 else 0.0)
        gp = max(gf, 0.0)
        root = math.sqrt(gp * gp + floor * floor)
        sigma = pf[f] * nn / root
        if a >= 0:
            fu[a] += length[f] * sigma
            tb[axis[f], a] += tlo[f] * sigma
        if c >= 0:
            fu[c] -= length[f] * sigma
            tb[axis[f], c] += thi[f] * sigma
        d_u[f] = pf[f] / (root * dist[f])
        d_g[f] = -pf[f] * nn * gp / (root * root * root)
    nw = wall_cell.size
    w_slope = np.empty(nw)
    for w in range(nw):
        k = wall_cell[w]
        force, slope = coulomb_wall(u[k], wall_coef[w], eps_u)
        fu[k] += force
        tb[0, k] += wall_weight[w] * (wall_stress[w] * force)
        w_slope[w] = slope
    into = np.zeros((2, n))
    ds_dg = np.empty(n)
    for k in range(n):
        mag = math.hypot(tb[0, k], tb[1, k])
        s, dg, dm = cell_source(g[k], mag / p_cell[k], p_cell[k], mu_s, mu_2, b, variant, mu_cap)
        acc = 0.0
        for e in range(lap_ptr[k], lap_ptr[k + 1]):
            acc += lap_val[e] * g[lap_idx[e]]
        fg[k] = areas[k] * s + acc + forcing_g[k]
        ds_dg[k] = areas[k] * dg
        if mag > 0:
            into[0, k] = areas[k] * dm * (tb[0, k] / mag) / p_cell[k]
            into[1, k] = areas[k] * dm * (tb[1, k] / mag) / p_cell[k]
    if not with_jac:
        return
    values[:] = 0.0
    deriv = np.empty(4)
    factor = np.empty(4)
    for f in range(nf):
        a, c = lo[f], hi[f]
        deriv[0], deriv[1] = -d_u[f], d_u[f]
        deriv[2], deriv[3] = glo[f] * d_g[f], ghi[f] * d_g[f]
        factor[0], factor[1] = length[f], -length[f]
        factor[2] = into[axis[f], a] * tlo[f] if a >= 0 else 0.0
        factor[3] = into[axis[f], c] * thi[f] if c >= 0 else 0.0
        for r in range(4):
            for q in range(4):
                slot = face_slots[f, r, q]
                if slot >= 0:
                    values[slot] += factor[r] * deriv[q]
    for w in range(nw):
        k = wall_cell[w]
        values[wall_slots[w, 0]] += w_slope[w]
        values[wall_slots[w, 1]] += into[0, k] * wall_weight[w] * (wall_stress[w] * w_slope[w])
    for k in range(n):
        values[diag_g[k]] += ds_dg[k]
    for e in range(lap_slots.size):
        values[lap_slots[e]] += lap_val[e]
