r"""The depth grid: finite volumes in z on a mapped coordinate ξ ∈ [0, 1].

py-pde grids are uniform, so the field lives on a :class:`pde.CartesianGrid` in
ξ and the depth is the mapping :math:`z = D\,m(\xi)`:

``"quadratic"``
    :math:`m(\xi) = \xi^2`. Cells shrink linearly towards the free surface, where
    the steady shear rate goes like :math:`\sqrt z`: the profile
    :math:`u \approx u_0 - c z^{3/2} = u_0 - c' \xi^3` is smooth in ξ.
``"two-ended"``
    :math:`m(\xi) = \xi^2 + \tfrac32\,\xi^3(1-\xi)`: the same as ``"quadratic"`` at the
    surface (:math:`m = \xi^2 + O(\xi^3)`), and graded at the grid bottom too,
    :math:`m'(1) = \tfrac12` (bottom cells a quarter of the quadratic grid's, half a
    uniform cell; :math:`m' > 0` on (0, 1]). For a rigid bottom: a layer set moving
    from rest forms a basal boundary layer of thickness :math:`\sim\sqrt{\nu t}`
    (≈ 1 d at t* = 0.1 on a 20 d layer), thinner than the quadratic grid's bottom
    cells (0.2 d at 200 cells); the steady profile is smooth there, so the grading
    costs no steady accuracy (it gains some: the largest cell is 1.56 D/N instead of 2 D/N).
``"uniform"``
    :math:`m(\xi) = \xi`.

The scene's choice ``"graded"`` (the default) grades every boundary that carries a
boundary layer: the surface always, the grid bottom when it is a rigid bottom
(``"two-ended"``); a pile's grid bottom lies in the static bed, where nothing
happens, so there it is ``"quadratic"`` (:func:`resolve_mapping`).

Cell i spans the faces :math:`z_i, z_{i+1}` (surface :math:`z_0 = 0`, grid bottom
:math:`z_N = D`) and holds the velocity of its centre :math:`\zeta_i = D\,m(\xi_{i+1/2})`.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field as computed
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from pde import CartesianGrid, ScalarField

MAPPINGS = {
    "quadratic": lambda xi: xi * xi,
    "two-ended": lambda xi: xi * xi + 1.5 * xi**3 * (1.0 - xi),
    "uniform": lambda xi: xi,
}
"""The mappings m(ξ) by name; ``"graded"`` is resolved to one of them by :func:`resolve_mapping`."""

GRID_CHOICES = ("graded", "quadratic", "uniform")
"""What ``numerics.grid`` may be."""


def resolve_mapping(choice: str, rigid_bottom: bool) -> str:
    """The mapping of :data:`MAPPINGS` that the grid choice ``choice`` means for a grid whose bottom is rigid or not."""
    if choice == "graded":
        return "two-ended" if rigid_bottom else "quadratic"
    if choice not in MAPPINGS:
        raise ValueError(f"grid mapping {choice!r} is not known; choose one of {', '.join(GRID_CHOICES)}")
    return choice


@dataclass(frozen=True, eq=False)
class DepthGrid:
    """Face and centre depths of a finite-volume grid of ``cells`` cells reaching ``depth``.

    ``mapping`` is a name of :data:`MAPPINGS` or ``"graded"``, which becomes
    ``"two-ended"`` when ``rigid_bottom`` (the grid bottom is a rigid bottom, not a
    static bed) and ``"quadratic"`` otherwise; :attr:`mapping` holds the resolved name.
    """

    depth: float
    cells: int
    mapping: str = "quadratic"
    rigid_bottom: bool = False
    # computed in __post_init__ from the four above
    faces: np.ndarray = computed(init=False, repr=False)
    """Depths of the faces 0..N (0 at the surface, ``depth`` at the bottom)."""
    centres: np.ndarray = computed(init=False, repr=False)
    """Depths of the cell centres."""
    widths: np.ndarray = computed(init=False, repr=False)
    """Cell widths Δz_i."""
    spacing: np.ndarray = computed(init=False, repr=False)
    """Distances between the centres either side of faces 1..N (the last: centre to bottom face)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "mapping", resolve_mapping(self.mapping, self.rigid_bottom))
        xi = np.linspace(0.0, 1.0, self.cells + 1)
        xi_c = 0.5 * (xi[1:] + xi[:-1])
        m = MAPPINGS[self.mapping]
        faces = self.depth * m(xi)
        faces[-1] = self.depth  # exact bottom
        centres = self.depth * m(xi_c)
        set_ = object.__setattr__
        set_(self, "faces", faces)
        set_(self, "centres", centres)
        set_(self, "widths", np.diff(faces))
        # distances between the centres either side of each face 1..N; the last is the
        # half cell between the deepest centre and the no-slip bottom face.
        set_(self, "spacing", np.append(np.diff(centres), faces[-1] - centres[-1]))

    @cached_property
    def field_grid(self) -> CartesianGrid:
        """The py-pde grid on which fields live (ξ ∈ [0, 1], one cell per depth cell; built once)."""
        from pde import CartesianGrid

        return CartesianGrid([(0.0, 1.0)], [self.cells])

    def pde_grid(self) -> CartesianGrid:
        """:attr:`field_grid`."""
        return self.field_grid

    def field(self, values: npt.ArrayLike, label: str = "u") -> ScalarField:
        """A :class:`pde.ScalarField` holding a copy of the cell values ``values``."""
        from pde import ScalarField

        return ScalarField(self.field_grid, np.array(values, dtype=float), label=label)

    def integrate(self, values: npt.ArrayLike) -> float | np.ndarray:
        r"""Midpoint-rule integral :math:`\sum_i v_i\,\Delta z_i` (second order); one per row of a (count, cells) array."""
        # a sum along the rows, not a matrix product: BLAS sums a row differently in a (1, N) and a
        # (K, N) product, and a run's in-memory diagnostics must equal those written row by row
        out = np.sum(np.multiply(values, self.widths), axis=-1)
        return float(out) if np.ndim(out) == 0 else out

    def surface_value(self, u: npt.ArrayLike) -> float | np.ndarray:
        """Value at z = 0, extrapolated linearly in z from the two shallowest centres; one per row of a (count, cells) array."""
        z0, z1 = self.centres[0], self.centres[1]
        u = np.asarray(u)
        out = u[..., 0] + (u[..., 0] - u[..., 1]) * z0 / (z1 - z0)
        return float(out) if np.ndim(out) == 0 else out
