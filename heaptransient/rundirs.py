"""Run a scene into its run directory, then draw its plots; resume an interrupted one.

The driver of ``heaptransient run`` (and of ``heaptransient run --resume``), for a
fixed surface and a fed one alike: :func:`run_to_directory` runs a scene through
:mod:`heaptransient.run` with the writers of :mod:`heaptransient.output.writer` as its
trackers, and leaves the directory of :mod:`heaptransient.output.files`
(``scene.json``, ``states.h5``, ``diagnostics.csv``, ``summary.json``,
``checkpoint.npz``, ``states.nc`` (:mod:`heaptransient.output.netcdf`, written when the
run ends or stops), the plots of :mod:`heaptransient.viz.plotting` and, with
``animate=True``, the animation of :mod:`heaptransient.viz.animate`);
:func:`resume_run` continues an interrupted one from its checkpoint, and it ends as the
uninterrupted run would have, bit for bit.

Nothing is lost when a run is interrupted. Ctrl-C or SIGTERM ends the run between two
time steps (:mod:`heaptransient.tools.interrupt`: never inside a write) — py-pde's
controller catches it inside its loop and finalises the storage; the run then reports
status ``interrupted`` and the step boundary it stopped at, which is checkpointed when
it lies after the last stored state (on a fine grid the stored times can be hours
apart) — and this writes ``summary.json`` with that status and the time reached, then
raises :class:`RunInterrupted` (the CLI exits 130).

What differs between the kinds of run lives in :class:`_FixedColumn` (and its
:class:`_SectionColumn`, :class:`_FluidityColumn`, :class:`_SectionFluidityColumn`) and :class:`_FedColumn`: how the
column is built, what ``states.h5`` records, the diagnostics columns, and how the run is called (trackers for :func:`simulate`,
callbacks of a fed :func:`~heaptransient.run.simulation.simulate`) and resumed.
Everything else — the directory, the order of the writes, a stop, the summary, the
plots — is written once, in :func:`_execute`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from heaptransient.errors import InputError, RunFileError
from heaptransient.output.checkpoint import read_checkpoint
from heaptransient.output.files import (
    CHECKPOINT,
    DIAGNOSTICS,
    REMAKE,
    SCENE,
    STATES,
    SUMMARY,
    check_run_dir,
    read_scene_file,
    read_summary,
    require_file,
)
from heaptransient.output.rundata import RunData, load_run
from heaptransient.output.storage import file_storage, storage_info
from heaptransient.output.writer import (
    Checkpoints,
    DiagnosticsTable,
    new_run_dir,
    start_run_dir,
    truncate_run,
    write_stopped_summary,
    write_summary,
)
from heaptransient.tools import interrupt

_Resume = tuple[dict[str, Any], Any]
"""What a resumed run starts from: the checkpoint's snapshot, and the times, diagnostics and states kept before it."""


class _Writers(NamedTuple):
    """What a run writes to while it goes: ``states.h5``, ``diagnostics.csv``, ``checkpoint.npz``."""

    storage: Any  # the py-pde storage of heaptransient.output.storage.file_storage
    table: DiagnosticsTable
    checkpoints: Checkpoints


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by Ctrl-C or SIGTERM; ``run_dir`` holds everything stored until then."""

    def __init__(self, run_dir: str | Path, t_reached: float) -> None:
        super().__init__(
            f"interrupted at t* = {t_reached:.6g}; partial output kept in {run_dir} "
            f"(continue: heaptransient run --resume {run_dir}; its plots: heaptransient plot {run_dir})"
        )
        self.run_dir = Path(run_dir)
        self.t_reached = t_reached


def run_to_directory(
    scene: Any,
    out_dir: str | Path | None = None,
    *,
    progress: bool = False,
    plots: bool = True,
    animate: bool = False,
    root: str | Path = "runs",
    max_memory: float | None = None,
    on_stop: Callable[[int], None] | None = None,
    overwrite: bool = False,
    label: str = "",
) -> tuple[Any, Path]:
    """Run ``scene`` (fixed or fed) and write its directory (module docstring); returns ``(result, run_dir)``.

    ``out_dir`` defaults to a new ``root/<scene>[-<label>]-<timestamp>`` (``label``: the
    overrides, :func:`heaptransient.output.writer.override_label`); a non-empty ``out_dir``
    is refused (:class:`~heaptransient.errors.OutputExistsError`) unless ``overwrite``.
    First, before anything is allocated or written,
    :func:`heaptransient.run.resources.check_fits` raises
    :class:`~heaptransient.errors.InputError` if the run would not fit the available
    memory (``max_memory``, in bytes, overrides it) or the free disk at the run
    directory; then a scene that cannot be run is refused before any file is made.
    ``on_stop(signum)`` is called at once on the first Ctrl-C or SIGTERM, from the setup
    on (:func:`heaptransient.tools.interrupt.graceful`): the run then stops at its next
    step boundary, checkpointed there, and raises :class:`RunInterrupted` after writing
    the partial summary; :func:`resume_run` continues it.
    """
    from heaptransient.run.resources import check_fits

    run_dir = new_run_dir(scene, out_dir, root, overwrite=overwrite, label=label)
    # building the column allocates a dozen arrays per cell: 10^9 cells were killed by the OOM killer there
    check_fits(scene, run_dir, max_memory=max_memory, plots=plots, animate=animate)
    with interrupt.graceful(on_stop):  # setting up 10^6 cells takes seconds: a stop then ends the run at its first step
        column = _column(scene)  # fails on a bad scene before any file is made
        storage = start_run_dir(run_dir, scene, column.info, column.fields)
        return _execute(column, run_dir, storage, progress=progress, plots=plots, animate=animate, on_stop=on_stop)


def resume_run(
    run_dir: str | Path,
    *,
    progress: bool = False,
    plots: bool = True,
    animate: bool = False,
    on_stop: Callable[[int], None] | None = None,
) -> tuple[Any, Path]:
    """Continue the interrupted run (fixed or fed) in ``run_dir`` from its checkpoint; returns ``(result, run_dir)``.

    The states and diagnostics after the checkpoint (an interrupt may fall between
    writes) are dropped, the run restarts from the checkpoint's state with its step
    state (and, for a fed run, its phase, events and counters), and it goes on writing
    into the same files: it ends as the uninterrupted run would have.

    Every file is read and checked before anything is changed: a directory that is
    not an interrupted run raises :class:`~heaptransient.errors.InputError`; a missing,
    truncated, corrupt, foreign or newer ``scene.json``, ``checkpoint.npz``,
    ``states.h5``, ``diagnostics.csv`` or ``summary.json`` — or files of different
    runs — one :class:`~heaptransient.errors.RunFileError` naming the file. The files
    of every run-file format this heaptransient reads are resumed (an older run's too).
    """
    run_dir = check_resumable(run_dir)
    scene = read_scene_file(run_dir / SCENE)
    try:
        column = _column(scene)
    except InputError as err:  # a scene.json that passed Scene.from_dict but cannot be run
        raise RunFileError(run_dir / SCENE, f"holds a scene that cannot be run: {err}") from None
    snapshot = read_checkpoint(run_dir / CHECKPOINT, column.kind)
    column.check_checkpoint(snapshot, run_dir / CHECKPOINT)
    # every file is checked before truncate_run changes any
    history = truncate_run(run_dir, snapshot["t"], column.fields, cells=column.cells)
    storage = file_storage(run_dir / STATES, column.info, append=True)
    return _execute(
        column,
        run_dir,
        storage,
        progress=progress,
        plots=plots,
        animate=animate,
        on_stop=on_stop,
        resume=(snapshot, history),
    )


def check_resumable(run_dir: str | Path) -> Path:
    """``run_dir`` as a Path if it holds an interrupted run with its checkpoint; raises otherwise.

    A path that is no directory, or a directory without heaptransient's files, or
    one that lacks ``scene.json``, ``states.h5`` or ``checkpoint.npz``, raises
    :class:`~heaptransient.errors.RunFileError` (naming the directory or the missing
    file); a run that ended (its ``summary.json`` says so) raises
    :class:`~heaptransient.errors.InputError` ("nothing to resume"). Only the
    presence of the files and the summary's status are checked here; their contents
    are checked by the readers :func:`resume_run` calls.
    """
    run_dir = check_run_dir(run_dir, "an interrupted heaptransient run directory")
    if (run_dir / SUMMARY).is_file():
        status = read_summary(run_dir / SUMMARY).get("status")
        if status != "interrupted":
            raise InputError(f"--resume {run_dir}: the run ended with status {status!r}; nothing to resume")
    why = {
        SCENE: "a run writes it before it starts, so this is not an interrupted heaptransient run directory",
        STATES: "the run stopped before it stored its first state: nothing to resume; run the scene again",
        CHECKPOINT: "the run stopped before its first checkpoint: nothing to resume; run the scene again",
    }
    for name, reason in why.items():
        require_file(run_dir / name, reason)
    return run_dir


def _execute(
    column: _FixedColumn | _FedColumn,
    run_dir: Path,
    storage: Any,
    *,
    progress: bool,
    plots: bool,
    animate: bool,
    on_stop: Callable[[int], None] | None,
    resume: _Resume | None = None,
) -> tuple[Any, Path]:
    """Run with the CSV rows and the checkpoints written at every stored time; then the summary, plots, animation.

    ``on_stop(signum)`` acknowledges the first Ctrl-C / SIGTERM. A second one raises a
    ``KeyboardInterrupt`` outside py-pde's loop: the files are closed as they are and
    the summary says where the run got to.
    """
    t0 = 0.0 if resume is None else float(resume[0]["t"])
    table = DiagnosticsTable(run_dir / DIAGNOSTICS, column.fields, last_time=t0)
    checkpoints = Checkpoints(run_dir / CHECKPOINT, column.kind)
    try:
        with interrupt.graceful(on_stop):  # Ctrl-C / SIGTERM stop the run between two steps
            result, t_reached = column.simulate(_Writers(storage, table, checkpoints), progress=progress, resume=resume)
    except KeyboardInterrupt:  # outside py-pde's loop (its controller catches the ones inside)
        checkpoints.flush()
        try:
            storage.end_writing()
        finally:
            storage.close()
        write_stopped_summary(run_dir, column.scene, table.last_time)
        _write_netcdf(run_dir)
        raise RunInterrupted(run_dir, table.last_time) from None
    finally:
        table.close()  # every row is flushed as it is written: closing loses nothing
    storage.close()
    stopped = result.status == "interrupted"
    summary = write_summary(run_dir, result.summary(), result.scene, t_reached=t_reached if stopped else None)
    data = _write_netcdf(run_dir, None if stopped else (result, summary, column.info["z_faces"]))
    if stopped:
        raise RunInterrupted(run_dir, t_reached)
    if plots and data is not None:
        from heaptransient.viz.plotting import plot_run

        plot_run(data, run_dir)
    if animate:
        from heaptransient.viz.animate import animate_run

        animate_run(run_dir)
    return result, run_dir


def _write_netcdf(run_dir: Path, finished: tuple[Any, dict[str, Any], Any] | None = None) -> RunData | None:
    """Write ``states.nc`` (:mod:`heaptransient.output.netcdf`) of a finished run, or else from the run's files.

    ``finished`` is the ``(result, written summary, faces of the stored cells)`` of a run
    that ended. Returns the :class:`RunData` written. A stopped run (no ``result``) may not hold a
    state and its row yet (a stop during the setup): then there is no ``states.nc``
    and this returns None.
    """
    from heaptransient.output.netcdf import write_states_nc

    if finished is not None:
        result, summary, z_faces = finished
        data = RunData.from_result(result)
        data.summary, data.z_faces = summary, np.asarray(z_faces)
    else:
        try:
            data = load_run(run_dir)
        except RunFileError:
            return None
    write_states_nc(run_dir, data)
    return data


def _column(scene: Any) -> _FixedColumn | _FedColumn:
    """The column of ``scene``, built (and so checked): fed if it has a feed, non-local (column or section), a section, or else fixed."""
    if scene.feed is not None:
        return _FedColumn(scene)
    if scene.rheology.nonlocal_law:  # the scene refuses a non-local law with a feed
        return _SectionFluidityColumn(scene) if scene.numerics.model == "section" else _FluidityColumn(scene)
    return _SectionColumn(scene) if scene.numerics.model == "section" else _FixedColumn(scene)


class _FixedColumn:
    """A surface that does not move: :class:`~heaptransient.column.model.HeapFlowPDE`, run by :func:`simulate`."""

    kind = "fixed"

    def __init__(self, scene: Any) -> None:
        from heaptransient.column.model import HeapFlowPDE
        from heaptransient.run.diagnostics import FIELDS

        self.scene, self.eq = scene, HeapFlowPDE(scene)
        self.fields: tuple[str, ...] = FIELDS
        self.cells = self.eq.grid.centres.size
        self.diagnose: Any = None  # the column's rows (heaptransient.run.diagnostics.diagnose)
        self.info = storage_info(scene, self.eq.grid.centres, self.eq.grid.faces, self.eq.steady)

    def check_checkpoint(self, snapshot: dict[str, Any], path: Path) -> None:
        """RunFileError unless the checkpoint's profile has the scene's cells."""
        u0 = snapshot["u"]
        if u0.shape != (self.cells,):
            raise RunFileError(
                path,
                f"holds a profile of {u0.size} cells where the scene in {SCENE} has "
                f"{self.cells}: the files are of different runs; {REMAKE}",
            )

    def simulate(self, out: _Writers, *, progress: bool, resume: _Resume | None) -> tuple[Any, float]:
        """(result, time reached): the run with the CSV, checkpoint (and progress) trackers at the stored times."""
        from pde.trackers.interrupts import FixedInterrupts

        from heaptransient.output.writer import CheckpointTracker, CsvDiagnostics, fixed_snapshot
        from heaptransient.run.simulation import simulate
        from heaptransient.run.trackers import ProgressBar

        eq = self.eq
        times = self.scene.run.store_times()
        if resume is not None:
            t0, stored = resume[0]["t"], resume[1][0]
            times = self.scene.run.times_still_to_store(t0, float(stored[-1]) if len(stored) else -math.inf)
        trackers = [
            CsvDiagnostics(eq, out.table, FixedInterrupts(times), self.diagnose),
            CheckpointTracker(eq, out.checkpoints, FixedInterrupts(times)),
        ]
        bar = ProgressBar(eq, FixedInterrupts(times)) if progress else None
        try:
            result = simulate(
                self.scene, storage=out.storage, trackers=[*trackers, *([bar] if bar else [])], eq=eq, resume=resume
            )
        except KeyboardInterrupt:
            if bar is not None:
                bar.close()
            raise
        t_reached = out.table.last_time
        if result.stopped_at is not None and result.stopped_at[0] > t_reached:
            t_reached, final = result.stopped_at
            # the solver's step state of that boundary is in eq.solver_state
            out.checkpoints.offer(fixed_snapshot(eq, final.data, t_reached))
            out.checkpoints.flush()
        return result, t_reached


class _SectionColumn(_FixedColumn):
    """The cross-channel section (:class:`~heaptransient.section.heap.HeapSectionPDE`), run as a fixed surface.

    ``states.h5`` holds the fields u(y, z) (N_y, N_z) with their depths and across-channel
    positions (``y``, ``y_faces``) beside the column's attributes, ``states.nc`` u(t, y, z), its
    plots ``section.png`` and ``timeseries.png``; the checkpoint u(y, z) flat; the animation (``animate``)
    the cross-section filling from rest (:func:`heaptransient.viz.animate.animate_section`).
    """

    def __init__(self, scene: Any) -> None:
        from heaptransient.run.section_diagnostics import FIELDS, diagnose
        from heaptransient.section.heap import HeapSectionPDE

        eq = HeapSectionPDE(scene)
        self.scene, self.eq = scene, eq  # type: ignore[assignment]  # the section, run as a fixed surface
        self.diagnose = diagnose
        grid = eq.grid
        self.fields = FIELDS
        self.cells = grid.cells
        depth = grid.depth
        info = storage_info(scene, depth.centres, depth.faces, self.eq.steady)
        self.info = {**info, "y": grid.y_centres.tolist(), "y_faces": grid.y_faces.tolist(), "model": "section"}


class _FluidityColumn(_FixedColumn):
    """The non-local fluidity column (:class:`~heaptransient.fluidity.heap.HeapFluidityPDE`), run as a fixed surface.

    ``states.h5`` holds the pairs (u(z), g(z)) (py-pde's FieldCollection: ``data`` of shape
    (count, 2, N)) with the attribute ``fields = ["u", "g"]`` and ``rheology = "nonlocal"``
    beside the column's (``closed_form_u``: the local law's); ``states.nc`` u(t, z) and g(t, z);
    ``diagnostics.csv`` the column's fields and the non-local ones
    (:data:`heaptransient.run.fluidity_diagnostics.FIELDS`); the checkpoint the profiles ``u``
    and ``g``; the plots the column's, ``profile.png`` with log-velocity and fluidity panels.
    """

    def __init__(self, scene: Any) -> None:
        from heaptransient.fluidity.heap import HeapFluidityPDE
        from heaptransient.output.storage import PAIR_FIELDS
        from heaptransient.run.fluidity_diagnostics import FIELDS, diagnose

        eq = HeapFluidityPDE(scene)
        self.scene, self.eq = scene, eq  # type: ignore[assignment]  # the fluidity column, run as a fixed surface
        self.diagnose = diagnose
        self.fields = FIELDS
        self.cells = eq.cells  # the values of a stored state: u and g on every cell
        info = storage_info(scene, eq.grid.centres, eq.grid.faces, eq.steady)
        self.info = {**info, "fields": list(PAIR_FIELDS), "rheology": "nonlocal"}

    def check_checkpoint(self, snapshot: dict[str, Any], path: Path) -> None:
        """RunFileError unless the checkpoint holds the profiles u and g of the scene's cells."""
        n = self.eq.grid.cells
        u, g = snapshot["u"], snapshot.get("g")
        if u.shape != (n,) or g is None:
            held = f"a profile u of {u.size} values" + ("" if g is not None else " and no fluidity g")
            raise RunFileError(
                path,
                f"holds {held} where the non-local scene in {SCENE} has the profiles u and g of "
                f"{n} cells: the files are of different runs; {REMAKE}",
            )


class _SectionFluidityColumn(_FluidityColumn):
    """The non-local section (:class:`~heaptransient.fluidity.section_heap.HeapSectionFluidityPDE`), run as a fixed surface.

    ``states.h5`` holds the pairs (u(y, z), g(y, z)) (``data`` of shape (count, 2, N_y, N_z)) with the
    attributes of both: the section's (``y``, ``y_faces``, ``model = "section"``) and the fluidity's
    (``fields = ["u", "g"]``, ``rheology = "nonlocal"``); ``states.nc`` u(t, y, z) and g(t, y, z);
    ``diagnostics.csv`` :data:`heaptransient.run.section_fluidity_diagnostics.FIELDS`; the checkpoint
    the fields u and g flat; the plots the section's, with the fluidity's heat map.
    """

    def __init__(self, scene: Any) -> None:
        from heaptransient.fluidity.section_heap import HeapSectionFluidityPDE
        from heaptransient.output.storage import PAIR_FIELDS
        from heaptransient.run.section_fluidity_diagnostics import FIELDS, diagnose

        eq = HeapSectionFluidityPDE(scene)
        self.scene, self.eq = scene, eq  # type: ignore[assignment]  # the non-local section, run as a fixed surface
        self.diagnose = diagnose
        self.fields = FIELDS
        self.cells = eq.cells  # u and g on every cell
        grid, depth = eq.grid, eq.grid.depth
        info = storage_info(scene, depth.centres, depth.faces, eq.steady)
        self.info = {
            **info,
            "y": grid.y_centres.tolist(),
            "y_faces": grid.y_faces.tolist(),
            "model": "section",
            "fields": list(PAIR_FIELDS),
            "rheology": "nonlocal",
        }


class _FedColumn:
    """A fed surface (surface and outflux as unknowns): the phases of :mod:`heaptransient.column.fed_setup`, run by ``simulate``."""

    kind = "fed"

    def __init__(self, scene: Any) -> None:
        from heaptransient.run.fed_simulation import FIELDS, prepare

        self.scene = scene
        self.prepared = prepare(scene)
        _, eq, out_grid = self.prepared
        self.fields = FIELDS
        self.cells = out_grid.cells
        # states.h5 holds u on fixed depths (zero below the bottom of a thinner layer)
        self.info = storage_info(scene, out_grid.centres, out_grid.faces, eq.target)

    def check_checkpoint(self, snapshot: dict[str, Any], path: Path) -> None:
        """RunFileError unless the checkpoint's state vectors y = (u, surface, outflux) have the scene's size."""
        _, eq, _ = self.prepared
        size = eq.cells + np.asarray(eq.extra).size  # in every phase
        arrays = [snapshot["y"], snapshot["plane_y"]]
        if snapshot["solver_state"] is not None:
            arrays += [snapshot["solver_state"]["y"], snapshot["solver_state"]["f"]]
        if any(a is not None and a.size != size for a in arrays):
            raise RunFileError(
                path,
                f"holds states of another size than the {size} values of the scene "
                f"in {SCENE}: the files are of different runs; {REMAKE}",
            )

    def simulate(self, out: _Writers, *, progress: bool, resume: _Resume | None) -> tuple[Any, float]:
        """(result, time reached): the run with the CSV rows and the checkpoints as its callbacks."""
        from heaptransient.run.simulation import simulate

        result = simulate(
            self.scene,
            storage=out.storage,
            on_record=out.table.write,
            prepared=self.prepared,
            progress=progress,
            resume=resume,
            checkpoint=out.checkpoints.offer,  # a fed run checkpoints the step boundary a stop ends at
        )
        out.checkpoints.flush()
        t_reached = float(result.times[-1]) if len(result.times) else 0.0
        if result.status == "interrupted":
            t_reached = max(t_reached, out.checkpoints.latest)
        return result, t_reached
