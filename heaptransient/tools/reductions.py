"""Reductions of one array that the step loop asks for at every step, compiled.

numpy's forms (``np.dot(v * v, w)``, ``max(np.max(u), -np.min(u))``) cost a few microseconds
of Python a call, which at one call a step is a tenth of a small run's stepping; these cost
≈ 0.4 µs. They have no column code in them (no numba cache of theirs needs refreshing when an
effect changes).
"""

from __future__ import annotations

import numpy as np

from heaptransient.tools.compiled import cached_njit


@cached_njit
def weighted_squares(values: np.ndarray, weights: np.ndarray) -> float:
    r""":math:`\sum_i w_i v_i^2` over the first ``weights.size`` values (the steady residual of a step)."""
    total = 0.0
    for i in range(weights.size):
        total += weights[i] * (values[i] * values[i])
    return total


@cached_njit
def peak(u: np.ndarray) -> float:
    r""":math:`\max_i |u_i|` of an array of any shape (the arrest monitor's flow speed)."""
    return max(np.max(u), -np.min(u))
