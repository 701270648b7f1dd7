r"""Values of a section quantity across the channel: on the centre line y = W/2 and at the wall y = 0.

Given one value per y-column (V_surf(y_j), h(y_j), …; or a whole profile per y-column, an array
(N_y, …)):

- :func:`centre_value`: a quantity even about the centre line is :math:`a + b\,s^2` (s = y − W/2)
  to :math:`O(s^4)`; through the two y-columns nearest the line on the wall side it gives the value
  there to :math:`O(\Delta y^4)` relative to the curvature (a y-column centred on the line gives its
  own value);
- :func:`wall_value`: extrapolated linearly in y from the two wall columns (the column's rule at the
  surface).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt


def _out(value: np.ndarray) -> float | np.ndarray:
    return float(value) if np.ndim(value) == 0 else value


def centre_value(grid: Any, values: npt.ArrayLike) -> Any:
    r"""The value on the centre line y = W/2 of a quantity even about it (module docstring).

    ``values`` has one entry (or one row) per y-column of ``grid``; returns a float, or an array of
    the trailing shape.
    """
    v = np.asarray(values, dtype=float)
    s = np.abs(grid.y_centres - 0.5 * grid.width)
    on_line = np.nonzero(s <= 1e-12 * grid.width)[0]
    if on_line.size:
        return _out(v[on_line[0]])
    half = np.nonzero(grid.y_centres < 0.5 * grid.width)[0]  # the wall half: the nearest two there
    j1, j2 = half[-1], half[-2] if half.size > 1 else half[-1]
    if j1 == j2:
        return _out(v[j1])
    s1, s2 = s[j1], s[j2]
    b = (v[j1] - v[j2]) / (s1 * s1 - s2 * s2)
    return _out(v[j1] - b * s1 * s1)


def wall_value(grid: Any, values: npt.ArrayLike) -> Any:
    """The value at the wall y = 0, extrapolated linearly in y from the two wall columns (a float, or an array per row)."""
    v = np.asarray(values, dtype=float)
    if v.shape[0] < 2:
        return _out(v[0])
    y0, y1 = grid.y_centres[0], grid.y_centres[1]
    return _out(v[0] + (v[0] - v[1]) * y0 / (y1 - y0))
