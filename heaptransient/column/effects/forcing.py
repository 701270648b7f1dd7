r"""An explicit body force f(t) per cell (manufactured solutions): :math:`F_i = f_i(t)`, independent of v and s."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from heaptransient.column.effects.base import Bands, Effect, SurfaceState, compiled_form
from heaptransient.tools.compiled import cached_njit


class Forcing(Effect):
    """An explicit time-dependent body force per cell, ``force(t)`` (an array of N values, or a scalar)."""

    name = "forcing"
    depends_on_u = False
    explicit_time = True

    def __init__(self, force: Callable[[float], np.ndarray | float]) -> None:
        self.force_of_t = force

    def contribute(
        self, v: np.ndarray, geo: SurfaceState, t: float, rate: np.ndarray, bands: Bands | None = None
    ) -> None:
        rate += self.force_of_t(t)

    def compiled(self, t: float = 0.0) -> tuple[Any, np.ndarray]:
        """The values at t (the compiled twin adds them: f(t) is known before the implicit solve)."""
        n = self.cells
        return (TAG, np.ascontiguousarray(np.broadcast_to(np.asarray(self.force_of_t(t), dtype=float), (n,))))


@cached_njit
def add_forcing(p: Any, geo: Any, moving: bool, y: np.ndarray, n: int, dest: Any, with_jac: bool) -> None:
    """Compiled twin of :meth:`Forcing.contribute`."""
    out, jac, a, c = dest
    for i in range(n):
        out[i] += p[1][i]


TAG = compiled_form(add_forcing)
