r"""The depth grid: finite volumes in z on a mapped coordinate ξ ∈ [0, 1].

py-pde grids are uniform, so the field lives on a :class:`pde.CartesianGrid` in
ξ and the depth is the mapping :math:`z = D\,m(\xi)`:

``"quadratic"``
    :math:`m(\xi) = \xi^2`. Cells shrink linearly towards the free surface, where
    the steady shear rate goes like :math:`\sqrt z`: the profile
    :math:`u \approx u_0 - c z^{3/2} = u_0 - c' \xi^3` is smooth in ξ.
``"uniform"``
    :math:`m(\xi) = \xi`.

Cell i spans the faces :math:`z_i, z_{i+1}` (surface :math:`z_0 = 0`, grid bottom
:math:`z_N = D`) and holds the velocity of its centre :math:`\zeta_i = D\,m(\xi_{i+1/2})`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

MAPPINGS = {
    "quadratic": lambda xi: xi * xi,
    "uniform": lambda xi: xi,
}


@dataclass(frozen=True, eq=False)
class DepthGrid:
    """Face and centre depths of a finite-volume grid of ``cells`` cells reaching ``depth``."""

    depth: float
    cells: int
    mapping: str = "quadratic"

    def __post_init__(self):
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
    def field_grid(self):
        """The py-pde grid on which fields live (ξ ∈ [0, 1], one cell per depth cell; built once)."""
        from pde import CartesianGrid

        return CartesianGrid([[0.0, 1.0]], [self.cells])

    def pde_grid(self):
        """:attr:`field_grid`."""
        return self.field_grid

    def field(self, values, label="u"):
        """A :class:`pde.ScalarField` holding a copy of the cell values ``values``."""
        from pde import ScalarField

        return ScalarField(self.field_grid, np.array(values, dtype=float), label=label)

    def integrate(self, values):
        r"""Midpoint-rule integral :math:`\sum_i v_i\,\Delta z_i` (second order)."""
        return float(np.dot(values, self.widths))

    def surface_value(self, u):
        """Value at z = 0, extrapolated linearly in z from the two shallowest centres."""
        z0, z1 = self.centres[0], self.centres[1]
        return float(u[0] + (u[0] - u[1]) * z0 / (z1 - z0))
