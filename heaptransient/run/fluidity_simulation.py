"""A ``rheology=nonlocal`` scene in the one fixed-surface run: its recorder and event monitor.

:func:`heaptransient.run.simulation.simulate` runs the fluidity column
(:class:`~heaptransient.fluidity.heap.HeapFluidityPDE`, solver ``heap-fluidity``) as it runs a
fixed column — one phase of :mod:`heaptransient.run.driver` with the same stored times, steady
stop, interrupts and status logic (:mod:`heaptransient.run.status`). Two pieces know the
fluidity: :class:`FluidityRecorder` stores the pair of fields (u, g) and diagnoses it
(:mod:`heaptransient.run.fluidity_diagnostics`), and :class:`FluidityRunMonitor` watches the
velocities (not the fluidity) for the arrest and the surface acceleration.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from heaptransient.run import fluidity_diagnostics
from heaptransient.run.events import FixedRunMonitor
from heaptransient.run.recorder import FixedRecorder


class FluidityRecorder(FixedRecorder):
    """The recorder of a fluidity column: the fields (u, g) as a py-pde collection, diagnosed state by state."""

    fields = fluidity_diagnostics.FIELDS

    def __init__(self, eq: Any, interrupts: Any, storage: Any = None) -> None:
        super().__init__(eq, interrupts, storage)
        self.block = 1

    def make_field(self, eq: Any, profile: np.ndarray) -> Any:
        state = eq.make_state()
        state.data[...] = profile
        return state

    def measure(self, eq: Any, u: np.ndarray, t: float) -> Any:
        return None

    def diagnose(self, eq: Any, profiles: list, times: list, measured: list) -> dict[str, Any]:
        return fluidity_diagnostics.diagnose_rows(eq, np.array(profiles))


class FluidityRunMonitor(FixedRunMonitor):
    """:class:`~heaptransient.run.events.FixedRunMonitor` on the velocities of the state y = (u, g)."""

    def __init__(self, eq: Any, y_start: np.ndarray, t_start: float = 0.0) -> None:
        self._y = np.ravel(y_start)
        n = eq.grid.cells
        super().__init__(eq, self._y[:n], t_start, creep=eq.creep_velocity)

    def __call__(self, y0: np.ndarray, t0: float, y1: np.ndarray, t1: float) -> str | None:
        n = self.eq.grid.cells
        self._y = np.ravel(y1)
        return super().__call__(np.ravel(y0)[:n], t0, self._y[:n], t1)

    def surface_acceleration(self, u: np.ndarray, t: float) -> float:
        """dV_surf/dt of the state last seen: the surface value of M⁻¹F's velocity rows."""
        eq: Any = self.eq
        n = eq.grid.cells
        rate = eq.rate(self._y, t)[:n] / eq.mass[:n]
        return float(eq.grid.surface_value(rate))
