"""A ``model=section rheology=nonlocal`` scene in the one fixed-surface run: its recorder and event monitor.

:func:`heaptransient.run.simulation.simulate` runs the non-local section
(:class:`~heaptransient.fluidity.section_heap.HeapSectionFluidityPDE`, solver ``heap-fluidity``) as
it runs the fluidity column and the local section — one phase of :mod:`heaptransient.run.driver`,
the same stored times, steady stop and status logic. The two pieces combine those runs':
:class:`SectionFluidityRecorder` stores the pair (u, g) on the section's py-pde grid as the
fluidity column's recorder does (a :class:`pde.FieldCollection`), diagnosed by
:mod:`heaptransient.run.section_fluidity_diagnostics`; :class:`SectionFluidityRunMonitor` is the
fluidity column's monitor (the arrest by the flow the fluidity allows, its threshold's note) with
the section's surface acceleration, on the centre line.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from heaptransient.run import section_fluidity_diagnostics
from heaptransient.run.fluidity_simulation import FluidityRecorder, FluidityRunMonitor
from heaptransient.section.across import centre_value


class SectionFluidityRecorder(FluidityRecorder):
    """The recorder of a non-local section: the fields (u, g) on the section's grid, diagnosed state by state."""

    fields = section_fluidity_diagnostics.FIELDS

    def diagnose(self, eq: Any, profiles: list, times: list, measured: list) -> dict[str, Any]:
        return section_fluidity_diagnostics.diagnose_rows(eq, np.array(profiles))


class SectionFluidityRunMonitor(FluidityRunMonitor):
    """:class:`~heaptransient.run.fluidity_simulation.FluidityRunMonitor` whose surface value is the centre line's."""

    def surface_value(self, values: np.ndarray) -> float:
        """The centre line's value at z = 0 of cell values u(y, z) (the section's rule, as :class:`SectionRunMonitor`)."""
        grid = self.eq.grid
        return float(centre_value(grid, grid.surface_values(np.reshape(values, grid.shape))))
