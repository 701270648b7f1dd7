"""A ``model=section`` scene in the one fixed-surface run: its recorder and event monitor.

:func:`heaptransient.run.simulation.simulate` runs the cross-channel section
(:class:`~heaptransient.section.heap.HeapSectionPDE`, solver ``heap-section``) as it runs a
fixed column — one phase of :mod:`heaptransient.run.driver` with the same stored times, steady
stop, interrupts and status logic (:mod:`heaptransient.run.status`). Only two pieces know
the section: :class:`SectionRecorder` stores the field u(y, z) and diagnoses it
(:mod:`heaptransient.run.section_diagnostics`), and :class:`SectionRunMonitor` measures the
surface acceleration on the centre line and the arrest with the column's creep velocity
(the section's depth grid and regularisation are its column's).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from heaptransient.run import diagnostics as diag
from heaptransient.run import section_diagnostics
from heaptransient.run.events import FixedRunMonitor
from heaptransient.run.recorder import FixedRecorder


class SectionRecorder(FixedRecorder):
    """The recorder of a section: the field u(y, z) on the section's py-pde grid, diagnosed state by state."""

    fields = section_diagnostics.FIELDS

    def __init__(self, eq: Any, interrupts: Any, storage: Any = None) -> None:
        super().__init__(eq, interrupts, storage)
        self.block = 1  # each state's diagnostics need its faces: nothing to gain from blocks

    def field_grid(self, eq: Any) -> Any:
        return eq.field_grid

    def diagnose(self, eq: Any, profiles: list, times: list, measured: list) -> dict[str, Any]:
        return section_diagnostics.diagnose_rows(eq, np.array(profiles), times)


class SectionRunMonitor(FixedRunMonitor):
    """:class:`~heaptransient.run.events.FixedRunMonitor` of a section: the column's creep, the centre line's acceleration."""

    def __init__(self, eq: Any, u_start: np.ndarray, t_start: float = 0.0) -> None:
        super().__init__(eq, u_start, t_start, creep=diag.creep_velocity(eq.column))

    def surface_acceleration(self, u: np.ndarray, t: float) -> float:
        """dV_surf/dt on the centre line: the centre value of the surface values of M⁻¹F(u)."""
        eq: Any = self.eq  # a HeapSectionPDE
        rate = eq.rate(np.ravel(u), t) / eq.mass
        return section_diagnostics.centre_value(eq.grid, eq.surface_velocity(rate))
