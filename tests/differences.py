"""The Jacobian by central differences: the independent truth every operator's exact Jacobian is tested against."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def central_jacobian(force: Callable[[np.ndarray], np.ndarray], y: np.ndarray, rel: float = 1e-6) -> np.ndarray:
    """∂F/∂y at ``y``, column k = (F(y + h e_k) − F(y − h e_k)) / 2h with h = ``rel`` · max(1, |y_k|)."""
    y = np.asarray(y, dtype=float)
    columns = []
    for k in range(y.size):
        h = rel * max(1.0, abs(y[k]))
        e = np.zeros_like(y)
        e[k] = h
        columns.append((force(y + e) - force(y - e)) / (2 * h))
    return np.stack(columns, axis=1)
