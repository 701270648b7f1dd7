"""Run a scene in time: :func:`simulate` returns a :class:`~heaptransient.run.result.Result`.

A fixed-drive scene is one phase of the one driver loop (:mod:`heaptransient.run.driver`)
on a column with a fixed surface (:class:`~heaptransient.column.model.HeapFlowPDE`): the
state is a :class:`pde.ScalarField`, the solver ``heap-implicit`` (or ``heap-exact``), and
trackers in simulation time store the states, collect their diagnostics
(:class:`~heaptransient.run.recorder.FixedRecorder`) and stop the run once it is
steady (:class:`~heaptransient.run.steady_stop.SteadyStop`); the arrest and the
acceleration are located inside the steps by
:class:`~heaptransient.run.events.FixedRunMonitor`. A scene with a feed runs the phases of
:mod:`heaptransient.run.fed_simulation` in the same loop. Afterwards
:mod:`heaptransient.run.status` decides the status and keeps only its own times.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from heaptransient.column.model import HeapFlowPDE
from heaptransient.fluidity.heap import HeapFluidityPDE
from heaptransient.fluidity.section_heap import HeapSectionFluidityPDE
from heaptransient.run import events, status
from heaptransient.run.driver import Phase, drive, first_dt, solver_options
from heaptransient.run.fluidity_result import FluidityResult
from heaptransient.run.fluidity_simulation import FluidityRecorder, FluidityRunMonitor
from heaptransient.run.landings import StoredTimes
from heaptransient.run.recorder import FixedRecorder
from heaptransient.run.result import FedResult, Result
from heaptransient.run.section_fluidity_result import SectionFluidityResult
from heaptransient.run.section_fluidity_simulation import SectionFluidityRecorder, SectionFluidityRunMonitor
from heaptransient.run.section_result import SectionResult
from heaptransient.run.section_simulation import SectionRecorder, SectionRunMonitor
from heaptransient.run.steady_stop import SteadyStop
from heaptransient.section.heap import HeapSectionPDE

if TYPE_CHECKING:
    from pde.storage.base import StorageBase

    from heaptransient.column.grid import DepthGrid
    from heaptransient.column.model import FedColumnPDE
    from heaptransient.config.scene import Scene
    from heaptransient.run.driver import Outcome
    from heaptransient.theory.feed import FeedSchedule

__all__ = ["FedResult", "Result", "simulate"]


def simulate(
    scene: Scene,
    *,
    storage: StorageBase | None = None,
    trackers: Iterable[Any] = (),  # py-pde trackers (those built on tracker_base() have no static type)
    resume: tuple[dict[str, Any], Sequence[Any]] | None = None,
    on_record: Callable[[float, dict[str, float]], None] | None = None,
    checkpoint: Callable[[dict[str, Any]], None] | None = None,
    progress: bool = False,
    prepared: tuple[FeedSchedule, FedColumnPDE, DepthGrid] | None = None,
    eq: HeapFlowPDE | HeapSectionPDE | HeapFluidityPDE | HeapSectionFluidityPDE | None = None,
    state: Any = None,
    t_start: float = 0.0,
    solver_state: dict[str, Any] | None = None,
    history: Sequence[Any] | None = None,
    max_memory: float | None = None,
) -> Result:
    """Run ``scene``, fixed or fed, from its initial condition (or a snapshot) to steady state or ``run.t_end``.

    Parameters
    ----------
    storage : pde storage, optional
        where the stored profiles go (default: a :class:`pde.MemoryStorage`).
    trackers : extra py-pde trackers of the velocity field (e.g. CSV rows, checkpoints, a progress bar).
    resume : ``(snapshot, history)`` to go on from: the snapshot of a stored time (a fixed
        run's ``{"t", "u", "solver_state"}``, a non-local run's with its fluidity ``"g"``; a fed
        run's state vector, solver state, phase, events, monitor state and counters, :func:`heaptransient.run.fed_simulation.simulate_fed`)
        and ``(times, diagnostics, profiles)`` stored up to it. The resumed run takes
        exactly the steps the uninterrupted one takes.
    on_record, checkpoint, progress, prepared : a fed run's callbacks of every stored time,
        its progress bar and its prepared phases (:func:`~heaptransient.run.fed_simulation.simulate_fed`);
        a fixed run takes its CSV rows, checkpoints and bar as ``trackers``.
    eq, state, t_start, solver_state, history : a prebuilt :class:`HeapFlowPDE` of a fixed
        scene, and the pieces of ``resume`` one by one (``state`` at ``t_start`` with the
        ``eq.solver_state`` recorded with it; ``history`` as in ``resume``).
    max_memory : bytes the run may use instead of the machine's available memory.

    Unless ``eq`` or ``prepared`` is given (a caller that built it checked), a run whose
    memory estimate exceeds the available memory (or ``max_memory``) raises
    :class:`~heaptransient.errors.InputError` before anything is allocated
    (:func:`heaptransient.run.resources.check_fits`; the states are held in memory
    unless a ``storage`` is given). A stop requested through
    :func:`heaptransient.tools.interrupt.graceful` ends the run at a step boundary:
    status ``interrupted`` (a fixed run's ``stopped_at`` that boundary).
    """
    if eq is None and prepared is None:
        from heaptransient.run.resources import check_fits

        # microseconds; spares a scene of 10^9 cells the OOM killer (the results are the same)
        check_fits(scene, None, max_memory=max_memory, states_in_memory=storage is None)
    if scene.feed is not None:
        from heaptransient.run.fed_simulation import simulate_fed

        if eq is not None or state is not None or t_start or solver_state is not None or history is not None:
            raise ValueError("a fed scene (feed=…) is resumed from a snapshot (resume=…), not from a prebuilt column")
        return simulate_fed(
            scene,
            storage=storage,
            trackers=trackers,
            on_record=on_record,
            prepared=prepared,
            checkpoint=checkpoint,
            resume=None if resume is None else {**resume[0], "history": resume[1]},
            progress=progress,
        )
    if on_record is not None or checkpoint is not None or progress or prepared is not None:
        raise ValueError("a fixed scene takes its CSV rows, checkpoints and progress bar as trackers")
    monitor_state = None
    if eq is None:
        eq = _column_of(scene)
    if resume is not None:
        snapshot, history = resume
        if getattr(eq, "nonlocal_law", False):  # its snapshot holds the pair (u, g)
            state = eq.make_state(snapshot["u"], snapshot["g"])
        else:
            state = eq.make_state(snapshot["u"])
        t_start, solver_state = snapshot["t"], snapshot["solver_state"]
        monitor_state = snapshot.get("monitor")
    import pde

    state = state if state is not None else eq.make_state()
    storage = storage if storage is not None else pde.MemoryStorage()
    # the last time the interrupted run stored (without its history: t_start itself, as it always was)
    last_stored = float(history[0][-1]) if history is not None and len(history[0]) else t_start
    plan = _FixedPlan(eq, state, t_start, storage, trackers, solver_state, last_stored)
    if monitor_state is not None:
        plan.monitor.restore(monitor_state)
    (outcome,), wall = drive(plan)
    final, solver_info = outcome.final, outcome.info
    times, series = plan.recorder.arrays()
    z = eq.grid.depth.centres if isinstance(eq, (HeapSectionPDE, HeapSectionFluidityPDE)) else eq.grid.centres
    if t_start <= 0 and not len(storage):
        u = final.data[None, ...]
    else:
        values = final.data.size  # a section's states are (N_y, N_z) fields, a non-local run's (u, g) pairs
        u = _stored_profiles(storage, values, t_start, None if history is None else history[2], last_stored)
        u = u.reshape(-1, *final.data.shape)
    g = None
    if getattr(eq, "nonlocal_law", False):
        u, g = u[:, 0], u[:, 1]
    if history is not None:
        h_times, h_series, _ = history
        times = np.concatenate([h_times, times])
        series = {k: np.concatenate([np.asarray(h_series[k]), v]) for k, v in series.items()}
    if getattr(eq, "nonlocal_law", False):
        nonlocal_kind = SectionFluidityResult if isinstance(eq, HeapSectionFluidityPDE) else FluidityResult
        result: Result = nonlocal_kind(
            scene, eq, times, z, u, series, "unfinished", storage, solver_info, wall_time=wall, g=g
        )
    else:
        kind = SectionResult if isinstance(eq, HeapSectionPDE) else Result
        result = kind(scene, eq, times, z, u, series, "unfinished", storage, solver_info, wall_time=wall)
    status.decide(result, plan.stop, plan.monitor, t_start, interrupted=outcome.interrupted)
    if outcome.interrupted:
        t_stop = (getattr(eq, "solver_state", None) or {}).get("t", float(times[-1]) if len(times) else t_start)
        result.stopped_at = (float(t_stop), final)  # the solver left the state of that step boundary in final
        result.notes.append(f"interrupted by the user at t* = {t_stop:.6g}")
    return result


def _column_of(scene: Scene) -> HeapFlowPDE | HeapSectionPDE | HeapFluidityPDE | HeapSectionFluidityPDE:
    """The fixed-surface column a scene runs: the local column or section, or the non-local fluidity column or section."""
    if scene.rheology.nonlocal_law:
        return HeapSectionFluidityPDE(scene) if scene.numerics.model == "section" else HeapFluidityPDE(scene)
    if scene.numerics.model == "section":
        return HeapSectionPDE(scene)
    return HeapFlowPDE(scene)


class _FixedPlan:
    """The one phase of a fixed-drive run: stored states, their diagnostics, the caller's trackers, the steady stop."""

    def __init__(
        self,
        eq: HeapFlowPDE | HeapSectionPDE | HeapFluidityPDE | HeapSectionFluidityPDE,
        state: Any,
        t_start: float,
        storage: StorageBase,
        trackers: Iterable[Any],
        solver_state: dict[str, Any] | None,
        last_stored: float = -math.inf,
    ) -> None:
        from pde.trackers.interrupts import FixedInterrupts

        run = eq.scene.run
        times = run.store_times(t_start)
        if t_start > 0:  # ``last_stored``: the last time the interrupted run stored
            times = run.times_still_to_store(t_start, last_stored)

        # the recorder and the steady stop: py-pde calls them at t_start, the solver at the later stored times
        at_start = StoredTimes.at_start(times, t_start)

        def interrupts() -> FixedInterrupts:  # one stateful interrupt object per tracker
            return FixedInterrupts(at_start)

        if isinstance(eq, HeapSectionFluidityPDE):
            self.recorder: FixedRecorder = SectionFluidityRecorder(eq, interrupts(), storage)
            self.monitor: events.FixedRunMonitor = SectionFluidityRunMonitor(eq, state.data, t_start)
        elif isinstance(eq, HeapFluidityPDE):
            self.recorder = FluidityRecorder(eq, interrupts(), storage)
            self.monitor = FluidityRunMonitor(eq, state.data, t_start)
        elif isinstance(eq, HeapSectionPDE):
            self.recorder = SectionRecorder(eq, interrupts(), storage)
            self.monitor = SectionRunMonitor(eq, state.data, t_start)
        else:
            self.recorder = FixedRecorder(eq, interrupts(), storage)
            self.monitor = events.FixedRunMonitor(eq, state.data, t_start)
        self.stop = SteadyStop(eq, run.steady_tol, interrupts())
        self.phase = Phase(
            eq,
            state,
            t_start,
            run.t_end,
            first_dt(1e-4, t_start, times),
            [self.recorder, *trackers, self.stop],
            self.monitor,
            resume_state=solver_state,
            options={
                **solver_options(eq, eq.scene.numerics),
                "landings": StoredTimes(times, t_start, [self.recorder, self.stop]),
            },
            first_step=1e-4,
        )

    def first(self) -> Phase:
        return self.phase

    def after(self, outcome: Outcome) -> Phase | None:
        return None


def _stored_profiles(
    storage: Any, cells: int, t_start: float, history_u: Any = None, last_stored: float = -math.inf
) -> np.ndarray:
    """The profiles ``history_u`` followed by the states stored since ``t_start``, as one (count, cells) array.

    A storage appended to after a resume holds the states of the interrupted run too
    (up to ``last_stored``, which may be before ``t_start``); they are skipped
    (``history_u`` holds them). The array is filled row by row:
    an array built from a list of the states held every state twice, 4 GB more
    at the end of a run of 10^6 cells with 250 stored states (the values are the same).
    """
    count = len(storage)
    stored_t = np.asarray(storage.times[:count], dtype=float)
    rows = np.nonzero((stored_t >= t_start) & (stored_t > last_stored))[0] if t_start > 0 else np.arange(count)
    head = np.empty((0, cells)) if history_u is None else np.asarray(history_u).reshape(-1, cells)
    out = np.empty((head.shape[0] + rows.size, cells))
    out[: head.shape[0]] = head
    data = getattr(storage, "data", None)  # the stored arrays (a list, or an HDF5 dataset): no field per state
    for j, i in enumerate(rows, start=head.shape[0]):
        out[j] = np.ravel(storage[int(i)].data if data is None else data[int(i)])  # a section's are 2-D
    return out
