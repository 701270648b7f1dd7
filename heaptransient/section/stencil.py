r"""The geometry of the section's finite volumes: cell gradients, face spacings and the Jacobian's pattern.

**Face differences.** Across each face the normal derivative is a difference quotient
:math:`a_f\,(u_+ - u_-)`, :math:`a_f` = 1/(distance between the two centres), with u = 0
beyond a no-slip wall or the grid bottom (half a cell away), and no value at a Coulomb
wall (the wall stress is given, not a gradient). At the symmetry plane and at the free
surface the derivative is a known 0 (the surface: the steady shear rate
:math:`\dot\gamma = I\sqrt P \to 0` as P → 0). Each value sits at the midpoint of the two
points it differences.

**Cell gradients.** The derivative along y at a cell centre interpolates linearly between
the values of its two y-faces,

.. math:: D_y u_j = w^-_j\,a_j(u_j - u_{j-1}) + w^+_j\,a_{j+1}(u_{j+1} - u_j),\qquad
          w^-_j = \frac{y^+_j - y_j}{y^+_j - y^-_j},\; w^+_j = 1 - w^-_j,

(:math:`y^\pm_j` where the values sit; one-sided, weight 1, beside a Coulomb wall, where
a face has no value), i.e. :math:`D_y u_j = c^-_j u_{j-1} + c^0_j u_j + c^+_j u_{j+1}`;
the same in z. Second order on smooth grids; the tangential gradient on a face is the
mean of the cell gradients either side.

**Pattern.** A face flux depends on the two cells across it and, through the tangential
gradient, on their neighbours along the face: the Jacobian couples each cell with its 3×3
block of neighbours. :func:`pattern` builds that CSR structure once; ``pos[k, dj+1, di+1]``
is the slot of the entry (k, k + dj·N_z + di).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from heaptransient.section.grid import SectionGrid

COULOMB, NOSLIP, SYMMETRY = 0, 1, 2
"""Codes of the side faces of the grid (the first wall, the far face)."""


def side_codes(grid: SectionGrid) -> tuple[int, int]:
    """(code of the face y = 0, code of the far face) of :data:`COULOMB`, :data:`NOSLIP`, :data:`SYMMETRY`."""
    wall = COULOMB if grid.wall == "coulomb" else NOSLIP
    return wall, SYMMETRY if grid.symmetric else wall


def cell_gradient(
    centres: np.ndarray, face_values: np.ndarray, face_coefficient: np.ndarray, has_value: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(c⁻, c⁰, c⁺) of the cell gradient (module docstring) from where each face's value sits.

    ``face_values`` are the positions of the face values (faces 0..N), ``face_coefficient`` the
    :math:`a_f` (0 where the value is a known zero) and ``has_value`` False at a Coulomb wall.
    """
    lo, hi = face_values[:-1], face_values[1:]
    has_lo, has_hi = has_value[:-1], has_value[1:]
    w_lo = np.where(has_lo & has_hi, (hi - centres) / np.where(hi > lo, hi - lo, 1.0), has_lo.astype(float))
    w_hi = np.where(has_lo & has_hi, 1.0 - w_lo, has_hi.astype(float))
    a_lo, a_hi = face_coefficient[:-1], face_coefficient[1:]
    return -w_lo * a_lo, w_lo * a_lo - w_hi * a_hi, w_hi * a_hi


@dataclass(frozen=True, eq=False)
class Stencil:
    """The coefficients of the section's differences on ``grid`` (module docstring)."""

    y_distance: np.ndarray
    """1/a_f on the y-faces 0..N_y (inf where the face has no difference: Coulomb wall, symmetry plane)."""
    z_distance: np.ndarray
    """1/a_f on the z-faces 1..N_z (the column's ``DepthGrid.spacing``)."""
    dy: tuple[np.ndarray, np.ndarray, np.ndarray]
    """(c⁻, c⁰, c⁺) of D_y per y-cell."""
    dz: tuple[np.ndarray, np.ndarray, np.ndarray]
    """(c⁻, c⁰, c⁺) of D_z per z-cell."""

    @classmethod
    def of(cls, grid: SectionGrid) -> Stencil:
        left, right = side_codes(grid)
        yc, yf = grid.y_centres, grid.y_faces
        ny = grid.cells_y
        dist = np.full(ny + 1, np.inf)
        dist[1:-1] = np.diff(yc)
        at = np.empty(ny + 1)
        at[1:-1] = 0.5 * (yc[1:] + yc[:-1])
        has = np.ones(ny + 1, dtype=bool)
        for face, centre, code in ((0, yc[0], left), (ny, yc[-1], right)):
            wall = yf[face]
            if code == NOSLIP:
                dist[face], at[face] = abs(wall - centre), 0.5 * (wall + centre)
            elif code == SYMMETRY:
                at[face] = wall  # u_y = 0 there: a known value, coefficient 0
            else:
                has[face] = False
                at[face] = wall
        a_y = np.where(np.isfinite(dist), 1.0 / dist, 0.0)
        depth = grid.depth
        zc, zf = depth.centres, depth.faces
        a_z = np.concatenate([[0.0], 1.0 / depth.spacing])  # the surface: u_z = 0, a known value
        at_z = np.concatenate([[0.0], 0.5 * (zc[1:] + zc[:-1]), [0.5 * (zc[-1] + zf[-1])]])
        dz = cell_gradient(zc, at_z, a_z, np.ones(depth.cells + 1, dtype=bool))
        return cls(dist, np.asarray(depth.spacing, dtype=float), cell_gradient(yc, at, a_y, has), dz)


def pattern(ny: int, nz: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """CSR structure of the 3×3-block Jacobian: (indptr, indices, pos, diagonal slots).

    ``pos`` has shape (N_y·N_z, 3, 3) (−1 outside the grid); the diagonal slots are ``pos[:, 1, 1]``.
    """
    n = ny * nz
    jj, ii = np.divmod(np.arange(n), nz)
    rows, cols, codes = [], [], []
    for dj in (-1, 0, 1):
        for di in (-1, 0, 1):
            ok = (jj + dj >= 0) & (jj + dj < ny) & (ii + di >= 0) & (ii + di < nz)
            k = np.nonzero(ok)[0]
            rows.append(k)
            cols.append(k + dj * nz + di)
            codes.append(np.full(k.size, (dj + 1) * 3 + (di + 1)))
    row, col, code = np.concatenate(rows), np.concatenate(cols), np.concatenate(codes)
    order = np.lexsort((col, row))  # by row, then column: the offsets' order within a row
    row, col, code = row[order], col[order], code[order]
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.add.at(indptr, row + 1, 1)
    indptr = np.cumsum(indptr)
    slots = np.full((n, 9), -1, dtype=np.int64)
    slots[row, code] = np.arange(row.size)
    pos = slots.reshape(n, 3, 3)
    return indptr, col.astype(np.int64), pos, np.ascontiguousarray(pos[:, 1, 1])
