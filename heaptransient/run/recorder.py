"""The one recorder of a run: at every stored time the state's profile (into the storage) and its diagnostics.

:class:`Recorder` is a py-pde tracker of the phases of a run
(:mod:`heaptransient.run.driver`). For each stored state it keeps the time, writes
the profile to the storage (the state first, its diagnostics after: a kill between
the two never leaves a row whose state is missing), and diagnoses the states in
blocks of :attr:`Recorder.block` rows, all rows at once; ``on_record(t, values)``
then sees each row. What a profile and a diagnostics row are depends on the column:

* a fixed surface (:class:`FixedRecorder`): the profile is the state on its own
  grid, diagnosed by :func:`heaptransient.run.diagnostics.diagnose_rows` in blocks of
  ≈ 64 k values (a few microseconds per stored time instead of the ≈ 0.1 ms of
  diagnosing each alone; the same values). Profiles are read back from the storage.
* a section (:class:`heaptransient.run.section_simulation.SectionRecorder`): the profile is
  the field u(y, z) on its own py-pde grid, diagnosed state by state
  (:func:`heaptransient.run.section_diagnostics.diagnose_rows`).
* a non-local column or section (:class:`heaptransient.run.fluidity_simulation.FluidityRecorder`,
  :class:`heaptransient.run.section_fluidity_simulation.SectionFluidityRecorder`): the profile
  is the pair (u, g) as a :class:`pde.FieldCollection`, diagnosed state by state.
* a moving surface (:class:`heaptransient.run.fed_simulation.FedRecorder`): the
  profile is u on the run's fixed output depths (zero below the bottom of a thinner
  layer); each state is diagnosed as it comes when CSV rows or checkpoints need its
  values then (``block = 1``), else in blocks (each state alone, on its own column).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from pde.trackers.base import TrackerBase

from heaptransient.run.diagnostics import FIELDS, diagnose_rows


class Recorder(TrackerBase):
    """Times, profiles (to ``storage``) and diagnostics of the stored states (module docstring).

    Subclasses say what a profile is (:meth:`profile`), what is measured of a state
    when it is stored (:meth:`measure`) and how a block of states is diagnosed
    (:meth:`diagnose`).
    """

    fields: tuple[str, ...] = FIELDS
    """The diagnostics of every row."""

    def __init__(
        self,
        interrupts: Any,
        storage: Any = None,
        *,
        on_record: Callable[..., None] | None = None,
        block: int = 1,
        keep_profiles: bool = True,
        storage_per_phase: bool = False,
    ) -> None:
        super().__init__(interrupts=interrupts)
        self.storage, self.on_record = storage, on_record
        self.block, self.keep_profiles = max(1, block), keep_profiles
        self.storage_per_phase = storage_per_phase
        """True: the storage is opened when a phase starts (with py-pde's info) and closed when it ends."""
        self.eq: Any = None
        self.times: list[float] = []
        self.profiles: list[np.ndarray] = []
        self.data: dict[str, list[float]] = {name: [] for name in self.fields}
        self.last_u: np.ndarray | None = None
        self._pending: list[tuple[float, np.ndarray, Any, dict[str, Any]]] = []
        self._field: Any = None

    # ------------------------------------------------------------ hooks
    def profile(self, eq: Any, u: np.ndarray) -> np.ndarray:
        """The stored profile of the field values u, the recorder's copy (here: u itself, on the column's grid)."""
        return u

    def measure(self, eq: Any, u: np.ndarray, t: float) -> Any:
        """What must be measured of the state when it is stored (here: nothing)."""
        return None

    def diagnose(self, eq: Any, profiles: list, times: list, measured: list) -> dict[str, Any]:
        """The diagnostics :attr:`fields` of a block of stored states (sequences, one value a row)."""
        raise NotImplementedError

    # ------------------------------------------------------ py-pde tracker
    def initialize(self, field: Any, info: dict[str, Any] | None = None) -> float:
        t_first = super().initialize(field, info)
        if self.storage_per_phase and self.storage is not None:
            self.storage.start_writing(field, info)  # as py-pde's StorageTracker
            self._field = field.copy()
        return t_first

    def handle(self, field: Any, t: float) -> None:
        self.record(self.eq, field.data, t)

    def finalize(self, info: dict[str, Any] | None = None) -> None:
        super().finalize(info)
        if self.storage_per_phase:
            self.close()

    # ----------------------------------------------------------- records
    def record(self, eq: Any, u: np.ndarray, t: float, **flags: Any) -> None:
        """Store the state u of ``eq`` at time t (once per time); ``flags`` go to ``on_record``."""
        if self.times and t <= self.times[-1]:
            return
        state = np.array(u)  # the recorder's own copy (the solver's field moves on)
        profile = self.profile(eq, state)
        self.times.append(float(t))
        self.last_u = state
        if self.keep_profiles:
            self.profiles.append(profile)
        self._pending.append((float(t), profile, self.measure(eq, state, t), flags))
        rows = self._flush(eq) if len(self._pending) >= self.block else []
        self._store(eq, profile, t)  # the state first, then its diagnostics row
        self._report(rows)

    def grid(self, eq: Any) -> Any:
        """The :class:`~heaptransient.column.grid.DepthGrid` of the stored profiles (the column's)."""
        return eq.grid

    def field_grid(self, eq: Any) -> Any:
        """The py-pde grid of the stored profiles (the column's: its depth grid's)."""
        return self.grid(eq).pde_grid()

    def make_field(self, eq: Any, profile: np.ndarray) -> Any:
        """The py-pde field a stored profile is written as (here: a :class:`pde.ScalarField` u)."""
        from pde import ScalarField

        return ScalarField(self.field_grid(eq), profile, label="u")

    def _store(self, eq: Any, profile: np.ndarray, t: float) -> None:
        if self.storage is None:
            return
        if self._field is None:
            self._field = self.make_field(eq, profile)
            self.storage.start_writing(self._field)
        self._field.data[...] = profile
        self.storage.append(self._field, float(t))

    def _flush(self, eq: Any) -> list[tuple[float, dict[str, float], dict[str, Any]]]:
        """Diagnose the pending states; their rows ``(t, values, flags)``."""
        pending, self._pending = self._pending, []
        if not pending:
            return []
        times = [p[0] for p in pending]
        values = self.diagnose(eq, [p[1] for p in pending], times, [p[2] for p in pending])
        columns = {key: np.asarray(values[key], dtype=float).tolist() for key in self.fields}
        for key, column in columns.items():
            self.data[key].extend(column)
        if self.on_record is None:
            return []
        return [(t, {k: c[i] for k, c in columns.items()}, p[3]) for i, (t, p) in enumerate(zip(times, pending))]

    def _report(self, rows: list[tuple[float, dict[str, float], dict[str, Any]]]) -> None:
        if self.on_record is not None:
            for t, values, flags in rows:
                self.on_record(t, values, **flags)

    def close(self) -> None:
        """End writing the storage (once it was opened)."""
        if self._field is not None and self.storage is not None:
            self.storage.end_writing()
        self._field = None

    def arrays(self) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """(times, diagnostics) of every stored state, as arrays."""
        self._report(self._flush(self.eq))
        return np.array(self.times), {k: np.array(v) for k, v in self.data.items()}


class FixedRecorder(Recorder):
    """The recorder of a fixed surface: states on the column's grid, diagnosed in blocks (module docstring)."""

    def __init__(self, eq: Any, interrupts: Any, storage: Any = None, block_values: int = 1 << 16) -> None:
        super().__init__(
            interrupts, storage, block=block_values // eq.grid.cells, keep_profiles=False, storage_per_phase=True
        )
        self.eq = eq

    def measure(self, eq: Any, u: np.ndarray, t: float) -> Any:
        """In the exact mode the residual of the step just taken (``eq.residual``), else nothing."""
        return eq.residual(u, t) if eq.exact else None

    def diagnose(self, eq: Any, profiles: list, times: list, measured: list) -> dict[str, Any]:
        return diagnose_rows(eq, np.array(profiles), times, measured if eq.exact else None)
