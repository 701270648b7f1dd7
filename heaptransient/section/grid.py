r"""The cross-channel grid: finite volumes in (y, z), y across the channel, z down from the free surface.

z is the column's depth grid (:class:`heaptransient.column.grid.DepthGrid`, graded at the
surface and at a rigid bottom) — the width-independent limit is the column on the same
z-grid. y spans the channel 0 ≤ y ≤ W, or the half 0 ≤ y ≤ W/2 with a symmetry plane at
y = W/2 (``symmetric``); its faces are :math:`y = W\,m_y(\eta)` on a uniform η, with

.. math:: m_y(\eta) = \eta - \frac{a}{2\pi}\sin(2\pi\eta),\qquad 0 \le a < 1,

uniform for a = 0 and graded towards both walls for a > 0 (:math:`m_y'(0) = 1 - a`, the
wall cells :math:`1 - a` times a uniform cell; smooth, so the scheme stays second order).
The half grid of ``cells_y`` cells is exactly the wall half of the full grid of
``2·cells_y`` cells.

Cell (j, i) spans :math:`[y_j, y_{j+1}]\times[z_i, z_{i+1}]`; unknowns are ordered with j
slowest, ``k = j·N_z + i`` (the layout of a (N_y, N_z) array).

Side walls (``wall``): ``"coulomb"`` (smooth walls, sliding friction μw P) or
``"noslip"`` (u = 0 on the wall face, half a cell from the first centre).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as computed
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from heaptransient.column.grid import DepthGrid
from heaptransient.errors import InputError

if TYPE_CHECKING:
    from pde import CartesianGrid, ScalarField

WALLS = ("coulomb", "noslip")
"""The side-wall conditions."""


@dataclass(frozen=True, eq=False)
class SectionGrid:
    """The (y, z) grid: ``depth`` (a :class:`DepthGrid`), ``width`` W and ``cells_y`` cells across.

    ``grading`` is a of the module docstring; ``symmetric`` keeps the half 0 ≤ y ≤ W/2.
    """

    depth: DepthGrid
    width: float
    cells_y: int
    wall: str = "coulomb"
    symmetric: bool = False
    grading: float = 0.0
    y_faces: np.ndarray = computed(init=False, repr=False)
    """Faces in y, 0..N_y (0 at the wall; W, or W/2 with the symmetry plane)."""
    y_centres: np.ndarray = computed(init=False, repr=False)
    """Cell centres in y (the images of the η midpoints)."""
    y_widths: np.ndarray = computed(init=False, repr=False)
    """Cell widths Δy_j."""

    def __post_init__(self) -> None:
        if self.width is None or not (self.width > 0 and math.isfinite(self.width)):
            raise InputError(
                f"width = {self.width!r} is invalid: the section needs a finite channel width > 0 (width=57)"
            )
        if not isinstance(self.cells_y, int) or self.cells_y < 1:
            raise InputError(
                f"cells_y = {self.cells_y!r} is invalid: give a whole number ≥ 1 of cells across the channel"
            )
        if self.wall not in WALLS:
            raise InputError(f"wall = {self.wall!r} is not known; choose one of {', '.join(WALLS)}")
        if not 0.0 <= self.grading < 1.0:
            raise InputError(f"grading = {self.grading!r} is invalid: the wall grading must lie in [0, 1)")
        end = 0.5 if self.symmetric else 1.0
        eta = np.linspace(0.0, end, self.cells_y + 1)
        eta_c = 0.5 * (eta[1:] + eta[:-1])
        faces = self.width * self._map(eta)
        faces[-1] = self.width * end  # exact far face
        set_ = object.__setattr__
        set_(self, "y_faces", faces)
        set_(self, "y_centres", self.width * self._map(eta_c))
        set_(self, "y_widths", np.diff(faces))

    def _map(self, eta: np.ndarray) -> np.ndarray:
        a = self.grading
        return eta - a / (2.0 * math.pi) * np.sin(2.0 * math.pi * eta)

    # ------------------------------------------------------------ sizes
    @property
    def cells_z(self) -> int:
        """Cells in depth."""
        return self.depth.cells

    @property
    def cells(self) -> int:
        """All cells, N_y·N_z."""
        return self.cells_y * self.depth.cells

    @property
    def shape(self) -> tuple[int, int]:
        """(N_y, N_z): the layout of a field."""
        return (self.cells_y, self.depth.cells)

    @property
    def span(self) -> float:
        """The width the grid covers: W, or W/2 with the symmetry plane."""
        return float(self.y_faces[-1])

    @property
    def areas(self) -> np.ndarray:
        """Cell areas Δy_j Δz_i, shape (N_y, N_z)."""
        return np.outer(self.y_widths, self.depth.widths)

    def walls(self) -> tuple[bool, bool]:
        """Whether the face y = 0 and the far face are walls (the far face is the symmetry plane when ``symmetric``)."""
        return True, not self.symmetric

    # ---------------------------------------------------------- py-pde
    @cached_property
    def field_grid(self) -> CartesianGrid:
        """The py-pde grid of the fields: (η_y, ξ) uniform, one cell per section cell (built once)."""
        from pde import CartesianGrid

        return CartesianGrid([(0.0, 1.0), (0.0, 1.0)], [self.cells_y, self.depth.cells])

    def field(self, values: npt.ArrayLike, label: str = "u") -> ScalarField:
        """A :class:`pde.ScalarField` holding a copy of ``values`` (shape (N_y, N_z) or flat)."""
        from pde import ScalarField

        data = np.array(values, dtype=float).reshape(self.shape)
        return ScalarField(self.field_grid, data, label=label)

    # ------------------------------------------------------ integrals
    def width_average(self, values: npt.ArrayLike) -> np.ndarray:
        r"""Average across the span, :math:`\sum_j v_{ji}\Delta y_j / \sum_j\Delta y_j`, per depth cell."""
        v = np.asarray(values, dtype=float).reshape(self.shape)
        return np.asarray(np.sum(v * self.y_widths[:, None], axis=0) / self.span)

    def flux(self, values: npt.ArrayLike) -> float:
        r"""Width-averaged flux :math:`q = \frac{1}{W}\iint u\,dy\,dz` (midpoint rule; the span when symmetric)."""
        return float(self.depth.integrate(self.width_average(values)))

    def surface_values(self, values: npt.ArrayLike) -> np.ndarray:
        """u at z = 0 across the channel, extrapolated as :meth:`DepthGrid.surface_value` in every column j."""
        v = np.asarray(values, dtype=float).reshape(self.shape)
        return np.asarray(self.depth.surface_value(v))
