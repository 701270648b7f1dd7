r"""Crossings of a level, row by row, linear in between: the deepest (:func:`deepest_crossing`) and the first from the top (:func:`first_fall`).

Every flowing or yield depth of the package is one: the deepest face where |τ|/P reaches μs (the
column's yield depth), the deepest centre where u reaches a fraction of V_surf (the section's
flowing depth); the fluidity law's static depth is where μ first falls to μs below the surface
(:func:`first_fall`: in a deep regularised bed μ can climb back above μs — the bed creeping on the
walls' regularised sign hands its weight to the grid's bottom — and the deepest crossing then
follows the grid's bottom).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt


def deepest_crossing(positions: npt.ArrayLike, values: npt.ArrayLike, levels: npt.ArrayLike) -> np.ndarray:
    r"""For each row of ``values`` (n, N) at ``positions`` (N,): the deepest position where it reaches its level.

    With i the last index where :math:`v_i \ge \ell`: :math:`x_i + (v_i - \ell)/(v_i - v_{i+1})\,(x_{i+1} - x_i)`;
    the last position when that is the last index; 0 for a row that never reaches its level.
    ``levels`` is one level or one per row.
    """
    x = np.asarray(positions, dtype=float)
    v = np.atleast_2d(np.asarray(values, dtype=float))
    level = np.broadcast_to(np.asarray(levels, dtype=float), (v.shape[0],))
    above = v >= level[:, None]
    n = x.size
    last = n - 1 - np.argmax(above[:, ::-1], axis=1)  # deepest index at or above the level
    out = np.zeros(v.shape[0])
    rows = np.nonzero(above.any(axis=1))[0]
    at_bottom = rows[last[rows] == n - 1]
    out[at_bottom] = x[-1]
    inner = rows[last[rows] < n - 1]
    i = last[inner]
    v0, v1, t = v[inner, i], v[inner, i + 1], level[inner]
    out[inner] = x[i] + (v0 - t) / (v0 - v1) * (x[i + 1] - x[i])
    return out


def first_fall(positions: npt.ArrayLike, values: npt.ArrayLike, level: float) -> np.ndarray:
    r"""For each row of ``values`` (n, N) at ``positions`` (N,): the first position where it falls below ``level``.

    With i the first index where :math:`v_i < \ell`: :math:`x_{i-1} + (v_{i-1} - \ell)/(v_{i-1} - v_i)\,(x_i - x_{i-1})`;
    0 when i = 0 (below the level from the first position on, as :func:`deepest_crossing`'s rows that
    never reach it); the last position for a row that never falls below.
    """
    x = np.asarray(positions, dtype=float)
    v = np.atleast_2d(np.asarray(values, dtype=float))
    below = v < level
    first = np.argmax(below, axis=1)
    out = np.full(v.shape[0], x[-1])
    rows = np.nonzero(below.any(axis=1))[0]
    out[rows[first[rows] == 0]] = 0.0
    inner = rows[first[rows] > 0]
    i = first[inner]
    v0, v1 = v[inner, i - 1], v[inner, i]
    out[inner] = x[i - 1] + (v0 - level) / (v0 - v1) * (x[i] - x[i - 1])
    return out
