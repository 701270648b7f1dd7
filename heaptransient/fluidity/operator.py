r"""The non-local fluidity column's force F(u, g) and its Jacobian on a fixed CSR pattern.

The state is :math:`y = (u_0 \dots u_{N-1}, g_0 \dots g_{N-1})`: the velocity and the granular
fluidity at the cell centres of a :class:`~heaptransient.column.grid.DepthGrid` (z downward from
the free surface, P = φ cos θ z). The two balances, per unit area of each cell
(:math:`M\dot y = F(y)`, :math:`M = \mathrm{diag}(\phi\Delta z_i,\; t_0\Delta z_i)`):

.. math::

    \phi\,\partial_t u = \phi\sin\theta + \partial_z\tau - \tfrac{2\mu_w P}{W}\,s(u),
    \qquad \tau = \frac{P\,\partial_z u}{\tilde g},\quad \tilde g = \sqrt{g^2 + g_\varepsilon^2}

(the flow rule γ̇ = g μ with μ = |τ|/P: τ = μ P sgn(γ̇) = P γ̇/g; g_ε, ``floor``, keeps
the viscosity P/g̃ finite where g = 0: the static pile then creeps at γ̇ ≈ μ g_ε; g₊ = max(g, 0)
in g̃ and in the quadratic term of S: a negative fluidity, which a Newton iterate may have, is
none, and has no spurious steady root), and

.. math::

    t_0\,\partial_t g = A^2\,\partial_z^2 g + S(g, \mu, P),\qquad
    S = \alpha(\mu)\,g - b\,\mu\,\frac{g_+^2}{\sqrt P},\qquad
    \alpha = \mu - \mu_s \;\text{(linear)},\quad \alpha = \frac{\Delta\mu\,(\mu - \mu_s)}{\mu_2 - \mu} \;\text{(saturating)},

whose homogeneous root is the local law :math:`g_{loc} = \alpha\sqrt P/(b\mu)`: the law and its
source are :class:`heaptransient.theory.fluidity.FluidityLaw`'s (its μ-form,
:meth:`~heaptransient.theory.fluidity.FluidityLaw.friction_source_and_derivatives`; with
γ̇ = μ g the same source as its γ̇-form).

Finite volumes. Faces 0..N (0 the free surface, N the grid bottom, where u = 0). On face k ≥ 1
:math:`\gamma_k = (u_k - u_{k-1})/\delta_k` (δ the centre spacing; on the bottom face
:math:`(0 - u_{N-1})/\delta_N`), g interpolated linearly in z (on the bottom face: 0 for
``bottom="dirichlet"``, :math:`g_{N-1}` for ``"neumann"``) and :math:`\tau_k = P_k\gamma_k/\tilde g_k`;
:math:`\tau_0 = 0`. The cell's stress is τ interpolated linearly to its centre,
:math:`\bar\tau_i = a_i\tau_i + b_i\tau_{i+1}`, and :math:`\mu_i = |\bar\tau_i|/P_i`.
The Laplacian's face gradients :math:`(g_k - g_{k-1})/\delta_k`; at the surface 0 (``"neumann"``)
or :math:`g_0/z_0` (``"dirichlet"``, g = 0 on z = 0); at the bottom 0 or :math:`-g_{N-1}/\delta_N`.
Then

.. math::

    F^u_i = \phi\sin\theta\,\Delta z_i + \tau_{i+1} - \tau_i + (\text{walls, forcing}),\qquad
    F^g_i = A^2\Big(\frac{\partial g}{\partial z}\Big|_{i+1} - \frac{\partial g}{\partial z}\Big|_{i}\Big) + \Delta z_i\,S(g_i, \mu_i, P_i).

The body forces and the walls are the column's effects (:mod:`heaptransient.column.effects`),
written once there and added to the u-rows. J has four tridiagonal blocks (uu, ug, gu, gg);
they are kept in one (4, 3, N) array in the column's LAPACK band layout and scattered into the
CSR values the sparse Newton (:mod:`heaptransient.solvers.sparse_newton`) factorises.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heaptransient.column.assembler import assemble_column, body_first
from heaptransient.column.effects import Effect
from heaptransient.column.grid import DepthGrid
from heaptransient.theory.fluidity import FluidityLaw
from heaptransient.tools.compiled import cached_njit

BOUNDARIES = ("neumann", "dirichlet")
MU_CAP = 1e-6
"""The saturating variant evaluates α at μ ≤ μ2 − MU_CAP·(μ2 − μs): its α(μ) diverges at μ2."""
_UU, _UG, _GU, _GG = range(4)


class FluidityOperator:
    """F(u, g) and J of the fluidity column (module docstring).

    Parameters
    ----------
    grid : the depth grid (a rigid bottom or a static bed at its bottom face)
    phi, tan_theta : packing fraction and slope (P = φ cos θ z)
    law : the :class:`~heaptransient.theory.fluidity.FluidityLaw` (A, μs, μ2, I0, the variant)
    floor : g_ε, the fluidity below which the stress stays finite
    effects : the column's effects on the u-rows (gravity, walls, forcing), not the stress
    surface, bottom : :data:`BOUNDARIES` (g at z = 0 and at the grid bottom)
    forcing_g : an extra source added to F^g (manufactured solutions)
    """

    def __init__(
        self,
        grid: DepthGrid,
        phi: float,
        tan_theta: float,
        law: FluidityLaw,
        floor: float,
        effects: tuple[Effect, ...] = (),
        *,
        surface: str = "neumann",
        bottom: str = "dirichlet",
        forcing_g: np.ndarray | None = None,
    ) -> None:
        if surface not in BOUNDARIES or bottom not in BOUNDARIES:
            raise ValueError(f"surface/bottom = {surface!r}/{bottom!r}: not known; choose from {BOUNDARIES}")
        self.grid, self.cells = grid, grid.cells
        self.phi, self.tan_theta = float(phi), float(tan_theta)
        theta = math.atan(self.tan_theta)
        self.sin, self.cos = math.sin(theta), math.cos(theta)
        self.law, self.a, self.floor = law, float(law.a), float(floor)
        self.surface, self.bottom = surface, bottom
        self.mu_cap = law.mu_2 - MU_CAP * (law.mu_2 - law.mu_s)
        self.effects = tuple(effects)
        self.forcing_g = None if forcing_g is None else np.asarray(forcing_g, dtype=float)
        n, f, c = grid.cells, grid.faces, grid.centres
        self.spacing = grid.spacing  # δ_k of faces 1..N
        pc = self.phi * self.cos
        self.p_face = pc * f[1:]
        self.p_cell = pc * c
        # g on faces 1..N-1: (1 − w) g_{k−1} + w g_k, linear in z
        self.w = (f[1:-1] - c[:-1]) / np.diff(c)
        # the cell's stress from its faces: ā τ_top + b̄ τ_bottom, linear in z
        frac = (c - f[:-1]) / grid.widths
        self.top, self.bot = 1.0 - frac, frac
        self.laplacian = self._laplacian(n, c)
        self._pattern(n)
        self._no_values = np.empty(0)
        self.params = self._params(tan_theta)

    # ------------------------------------------------------------- the pattern
    def _laplacian(self, n: int, c: np.ndarray) -> np.ndarray:
        """A² ∂²g/∂z² integrated over the cells: its (3, N) bands (constant)."""
        lap = np.zeros((3, n))
        inv = self.a**2 / self.spacing[:-1]  # A²/δ_k of the interior faces 1..N-1
        lap[1, :-1] -= inv
        lap[1, 1:] -= inv
        lap[0, 1:] += inv  # ∂F_i/∂g_{i+1}
        lap[2, :-1] += inv  # ∂F_{i+1}/∂g_i
        if self.surface == "dirichlet":
            lap[1, 0] -= self.a**2 / c[0]
        if self.bottom == "dirichlet":
            lap[1, -1] -= self.a**2 / self.spacing[-1]
        return lap

    def _pattern(self, n: int) -> None:
        """The CSR pattern of J (rows u then g) and where each entry sits in the (4, 3, N) blocks."""
        rows, cols, where = [], [], []
        for row_block, col_blocks in ((0, (_UU, _UG)), (1, (_GU, _GG))):
            for i in range(n):
                for block in col_blocks:
                    col_off = 0 if block in (_UU, _GU) else n
                    for j, band, k in ((i - 1, 2, i - 1), (i, 1, i), (i + 1, 0, i + 1)):
                        if 0 <= j < n:
                            rows.append(row_block * n + i)
                            cols.append(col_off + j)
                            where.append((block * 3 + band) * n + k)
        rows_a, cols_a = np.array(rows), np.array(cols)
        order = np.lexsort((cols_a, rows_a))
        self.indices = cols_a[order].astype(np.int32)
        self.indptr = np.searchsorted(rows_a[order], np.arange(2 * n + 1)).astype(np.int32)
        self.where = np.array(where)[order]
        self.nonzeros = self.indices.size
        self.diagonal = np.nonzero(rows_a[order] == cols_a[order])[0]
        # (u_0, g_0, u_1, g_1, …): J is block tridiagonal with 2 × 2 blocks, three diagonals each side
        self.band_order = np.ravel(np.column_stack([np.arange(n), n + np.arange(n)]))
        self.bands = (3, 3)

    def _params(self, tan_theta: float) -> tuple[Any, ...]:
        """The compiled twin's parameters: the column's u-row effects as a compiled column, then the fluidity's."""
        from heaptransient.column.assembler import column_params
        from heaptransient.column.surface import FixedSurface

        column = column_params(
            tuple(e.compiled() for e in body_first(self.effects)), FixedSurface(tan_theta).params(self.grid.widths)
        )
        law = self.law
        variant = 0 if law.variant == "linear" else 1
        return (
            column, self.spacing, self.w, self.p_face, self.p_cell, self.top, self.bot, self.grid.widths,
            np.ascontiguousarray(self.laplacian), self.where, self.floor, law.mu_s, law.mu_2, law.b, variant,
            self.mu_cap, 1 if self.bottom == "neumann" else 0,
            np.zeros(0) if self.forcing_g is None else self.forcing_g,
        )  # fmt: skip

    # ------------------------------------------------------------- the state
    positive = None
    """No unknowns the Newton must keep positive (:func:`~heaptransient.solvers.sparse_newton.positive_step`): unlike
    the section's, the column's solves never needed it, and it cut 30 of 62 Newton steps of the steady heap at
    W* = 57 (62 iterations against 40, 1.8× the time); a negative g there is no fluidity (g₊)."""

    def split(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, g) views of y (flat, or the (2, N) data of the state's field collection)."""
        y = np.ravel(y)
        n = self.cells
        return y[:n], y[n : 2 * n]

    def faces(self, u: np.ndarray, g: np.ndarray) -> dict[str, np.ndarray]:
        """γ, g₊ = max(g, 0), g̃ = √(g₊² + g_ε²) and τ on faces 1..N (a negative g is no fluidity)."""
        gam = np.empty(self.cells)
        gam[:-1] = np.diff(u) / self.spacing[:-1]
        gam[-1] = -u[-1] / self.spacing[-1]
        gf = np.empty(self.cells)
        gf[:-1] = (1.0 - self.w) * g[:-1] + self.w * g[1:]
        gf[-1] = g[-1] if self.bottom == "neumann" else 0.0
        gp = np.maximum(gf, 0.0)
        root = np.sqrt(gp * gp + self.floor**2)
        return {"gamma": gam, "g": gp, "root": root, "tau": self.p_face * gam / root}

    def cell_stress(self, tau: np.ndarray) -> np.ndarray:
        """τ̄ at the cell centres (τ = 0 on the surface face)."""
        above = np.concatenate([[0.0], tau[:-1]])
        return self.top * above + self.bot * tau

    def friction(self, y: np.ndarray) -> np.ndarray:
        """μ = |τ̄|/P at the cell centres."""
        u, g = self.split(y)
        return np.abs(self.cell_stress(self.faces(u, g)["tau"])) / self.p_cell

    # ------------------------------------------------------------- F and J
    def force(self, y: np.ndarray) -> np.ndarray:
        """F(y) (module docstring; the compiled twin, :func:`fluidity_force`)."""
        out = np.empty(2 * self.cells)
        fluidity_force(self.params, np.ascontiguousarray(np.ravel(y), dtype=float), out, self._no_values, False)
        return out

    def force_and_jacobian(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """F(y) and J's values on the CSR pattern (:attr:`indices`, :attr:`indptr`; compiled)."""
        out = np.empty(2 * self.cells)
        values = np.empty(self.nonzeros)
        fluidity_force(self.params, np.ascontiguousarray(np.ravel(y), dtype=float), out, values, True)
        return out, values

    def force_numpy(self, y: np.ndarray) -> np.ndarray:
        """F(y) in numpy (the readable reference of :func:`fluidity_force`)."""
        return self._assemble(y, False)[0]

    def force_and_jacobian_numpy(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`force_and_jacobian` in numpy."""
        out, blocks = self._assemble(y, True)
        assert blocks is not None
        return out, blocks.ravel()[self.where]

    def jacobian_blocks(self, y: np.ndarray) -> np.ndarray:
        """J as its (4, 3, N) tridiagonal blocks uu, ug, gu, gg (LAPACK band layout)."""
        blocks = self._assemble(y, True)[1]
        assert blocks is not None
        return blocks

    def jacobian_matrix(self, data: np.ndarray) -> Any:
        """J as a scipy CSR matrix from its values ``data``."""
        from scipy.sparse import csr_matrix

        n = 2 * self.cells
        return csr_matrix((data, self.indices, self.indptr), shape=(n, n))

    def _assemble(self, y: np.ndarray, with_jac: bool) -> tuple[np.ndarray, np.ndarray | None]:
        n = self.cells
        u, g = self.split(y)
        out = np.zeros(2 * n)
        fu, fg = out[:n], out[n:]
        blocks = np.zeros((4, 3, n)) if with_jac else None
        for effect in body_first(self.effects):  # gravity, walls, forcing: the column's, on the u-rows (its order)
            effect.add(u, 0.0, fu, None if blocks is None else blocks[_UU])
        fc = self.faces(u, g)
        tau = fc["tau"]
        fu += tau
        fu[1:] -= tau[:-1]
        tbar = self.cell_stress(tau)
        s, ds_dg, ds_dmu = friction_source(self.law, g, np.abs(tbar) / self.p_cell, self.p_cell, self.mu_cap)
        widths = self.grid.widths
        fg += widths * s
        lap = self.laplacian
        fg += lap[1] * g
        fg[:-1] += lap[0, 1:] * g[1:]
        fg[1:] += lap[2, :-1] * g[:-1]
        if self.forcing_g is not None:
            fg += self.forcing_g
        if blocks is None:
            return out, None
        self._jacobian(blocks, fc, tbar, widths * ds_dg, widths * ds_dmu)
        return out, blocks

    def _jacobian(
        self, blocks: np.ndarray, fc: dict[str, np.ndarray], tbar: np.ndarray, ds_dg: np.ndarray, ds_dmu: np.ndarray
    ) -> None:
        """The four blocks (LAPACK band layout: [0, k] = J[k−1, k], [1, i] = J[i, i], [2, k] = J[k+1, k])."""
        n = self.cells
        delta, pf, root, gf, gam = self.spacing, self.p_face, fc["root"], fc["g"], fc["gamma"]
        # ∂τ_k/∂(cell above k, cell below k) for u and g; face k+1 in 0-based index k (bottom: k = N−1)
        du_up = -pf / (root * delta)
        du_dn = pf / (root * delta)  # unused on the bottom face (no cell below)
        dtau_dgf = -pf * gam * gf / root**3
        dg_up = np.empty(n)
        dg_up[:-1] = dtau_dgf[:-1] * (1.0 - self.w)
        dg_up[-1] = dtau_dgf[-1] if self.bottom == "neumann" else 0.0
        dg_dn = np.zeros(n)
        dg_dn[:-1] = dtau_dgf[:-1] * self.w
        c = ds_dmu * np.sign(tbar) / self.p_cell
        top, bot = c * self.top, c * self.bot
        for block, up, dn in ((_UU, du_up, du_dn), (_UG, dg_up, dg_dn)):
            b = blocks[block]
            # F^u_i = τ_i(bottom face, index i) − τ_{i−1}(top face, index i−1)
            b[1] += up
            b[1, 1:] -= dn[:-1]
            b[0, 1:] += dn[:-1]  # ∂F_i/∂x_{i+1} via face i
            b[2, :-1] -= up[:-1]  # ∂F_{i+1}/∂x_i via face i (the top face of cell i+1)
            # F^g_i through μ_i = |ā_i τ_{i−1} + b̄_i τ_i|/P_i
            target = blocks[_GU if block == _UU else _GG]
            target[1] += bot * up
            target[1, 1:] += top[1:] * dn[:-1]
            target[0, 1:] += bot[:-1] * dn[:-1]
            target[2, :-1] += top[1:] * up[:-1]
        blocks[_GG] += self.laplacian
        blocks[_GG, 1] += ds_dg


def friction_source(
    law: FluidityLaw, g: np.ndarray, mu: np.ndarray, p: np.ndarray, mu_cap: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(S, ∂S/∂g, ∂S/∂μ) of the cells (numpy form of :func:`cell_source`): the law's, with the saturating α capped.

    α(μ) → ∞ at μ2: a Newton iterate beyond ``mu_cap`` is held there (its ∂/∂μ is then 0).
    """
    capped = np.zeros(np.shape(mu), dtype=bool)
    if law.variant == "saturating":
        capped = mu >= mu_cap
        mu = np.where(capped, mu_cap, mu)
    s, ds_dg, ds_dmu = law.friction_source_and_derivatives(g, mu, p)
    return s, ds_dg, np.where(capped, 0.0, ds_dmu)


@cached_njit
def cell_source(
    g: float, mu: float, p: float, mu_s: float, mu_2: float, b: float, variant: int, mu_cap: float
) -> tuple[float, float, float]:
    r"""(S, ∂S/∂g, ∂S/∂μ) of one cell, :math:`S = \alpha(\mu)\,g - b\mu\,g_+^2/\sqrt P` (compiled form of
    :meth:`~heaptransient.theory.fluidity.FluidityLaw.friction_source_and_derivatives`).

    ``variant`` 0 is linear, 1 saturating; the saturating α is evaluated at μ ≤ ``mu_cap``
    (:data:`MU_CAP`), its ∂/∂μ then 0. The fluidity column's and the section's kernels both call it.
    """
    capped = False
    if variant == 1 and mu >= mu_cap:
        mu, capped = mu_cap, True
    if variant == 0:
        alpha, dalpha = mu - mu_s, 1.0
    else:
        dmu = mu_2 - mu_s
        alpha = dmu * (mu - mu_s) / (mu_2 - mu)
        dalpha = dmu * dmu / ((mu_2 - mu) * (mu_2 - mu))
    gp = max(g, 0.0)
    quad = b * gp / math.sqrt(p)
    return alpha * g - quad * mu * gp, alpha - 2.0 * quad * mu, 0.0 if capped else dalpha * g - quad * gp


@cached_njit
def fluidity_force(p: Any, y: np.ndarray, out: np.ndarray, values: np.ndarray, with_jac: bool) -> None:
    """Compiled twin of :meth:`FluidityOperator.force_numpy` (and with ``with_jac`` the CSR ``values`` of J).

    The same arithmetic in loops: the column's compiled u-row effects (:func:`heaptransient.column.assembler.assemble_column`),
    the face stresses, the cells' μ and the source of both variants, the Laplacian; J's four
    tridiagonal blocks are built as in :meth:`FluidityOperator._jacobian` and gathered onto the pattern.
    """
    (column, spacing, w, p_face, p_cell, top, bot, widths, lap, where, floor, mu_s, mu_2, b, variant, mu_cap,
     neumann_bottom, forcing_g) = p  # fmt: skip
    n = p_cell.size
    u = y[:n]
    g = y[n : 2 * n]
    blocks = np.zeros((4, 3, n)) if with_jac else np.zeros((4, 3, 0))
    fu = out[:n]
    fg = out[n:]
    empty = np.empty(0)
    assemble_column(column, u, 0.0, (fu, blocks[0], empty, empty), with_jac)
    gam = np.empty(n)
    gf = np.empty(n)
    root = np.empty(n)
    tau = np.empty(n)
    for k in range(n):
        if k < n - 1:
            gam[k] = (u[k + 1] - u[k]) / spacing[k]
            gf[k] = (1.0 - w[k]) * g[k] + w[k] * g[k + 1]
        else:
            gam[k] = -u[k] / spacing[k]
            gf[k] = g[k] if neumann_bottom else 0.0
        if gf[k] < 0.0:
            gf[k] = 0.0  # g₊: a negative fluidity is none
        root[k] = math.sqrt(gf[k] * gf[k] + floor * floor)
        tau[k] = p_face[k] * gam[k] / root[k]
    tbar = np.empty(n)
    ds_dg = np.empty(n)
    ds_dmu = np.empty(n)
    for i in range(n):
        fu[i] += tau[i]
        above = 0.0
        if i > 0:
            fu[i] -= tau[i - 1]
            above = tau[i - 1]
        tbar[i] = top[i] * above + bot[i] * tau[i]
        s, dg, dm = cell_source(g[i], abs(tbar[i]) / p_cell[i], p_cell[i], mu_s, mu_2, b, variant, mu_cap)
        fg[i] = widths[i] * s + lap[1, i] * g[i]
        if i < n - 1:
            fg[i] += lap[0, i + 1] * g[i + 1]
        if i > 0:
            fg[i] += lap[2, i - 1] * g[i - 1]
        if forcing_g.size:
            fg[i] += forcing_g[i]
        ds_dg[i] = widths[i] * dg
        ds_dmu[i] = widths[i] * dm
    if not with_jac:
        return
    for k in range(n):
        du_up = -p_face[k] / (root[k] * spacing[k])
        du_dn = p_face[k] / (root[k] * spacing[k])
        dtau_dgf = -p_face[k] * gam[k] * gf[k] / (root[k] * root[k] * root[k])
        if k < n - 1:
            dg_up = dtau_dgf * (1.0 - w[k])
            dg_dn = dtau_dgf * w[k]
        else:
            dg_up = dtau_dgf if neumann_bottom else 0.0
            dg_dn = 0.0
        for block, up, dn in ((0, du_up, du_dn), (1, dg_up, dg_dn)):
            target = 2 if block == 0 else 3
            blocks[block, 1, k] += up
            c_k = ds_dmu[k] * np.sign(tbar[k]) / p_cell[k]
            blocks[target, 1, k] += c_k * bot[k] * up
            if k < n - 1:
                c_next = ds_dmu[k + 1] * np.sign(tbar[k + 1]) / p_cell[k + 1]
                blocks[block, 1, k + 1] -= dn
                blocks[block, 0, k + 1] += dn
                blocks[block, 2, k] -= up
                blocks[target, 1, k + 1] += c_next * top[k + 1] * dn
                blocks[target, 0, k + 1] += c_k * bot[k] * dn
                blocks[target, 2, k] += c_next * top[k + 1] * up
    for band in range(3):
        for i in range(n):
            blocks[3, band, i] += lap[band, i]
    for i in range(n):
        blocks[3, 1, i] += ds_dg[i]
    flat = blocks.ravel()
    for j in range(where.size):
        values[j] = flat[where[j]]
