"""Run output: one directory per run, written while the run goes.

:func:`run_to_directory` runs a scene through :func:`~heaptransient.run.simulation.simulate`
and leaves::

    RUN_DIR/
      scene.json        the scene (Scene.to_dict()), written before the run starts
      states.h5         py-pde FileStorage: every stored u at its time t*; the HDF5
                        attributes hold the depths z of the cells, the closed-form
                        profile and the scene
      diagnostics.csv   one row per stored time: t, v_surf, q, h, kinetic_energy, ...
      summary.json      Result.summary() and the scene (status "interrupted" if stopped)
      checkpoint.npz    a stored state with its time and the solver's step state (at most
                        every 0.5 s, and at every stop: :class:`Throttle`; a stop by
                        Ctrl-C / SIGTERM checkpoints the step boundary it ended at)
                        (``heaptransient run --resume RUN_DIR`` continues from it)
      profile.png  timeseries.png  kymograph.png
      animation.mp4     (with animate=True; animation.gif where ffmpeg is unavailable)

Nothing is lost when a run is interrupted: the storage is opened with
``keep_opened=False``, so the HDF5 file is closed and consistent after every
stored state, and the diagnostics row of that state is flushed to the CSV at the
same moment. Ctrl-C or SIGTERM ends the run between two time steps
(:mod:`heaptransient.tools.interrupt`: never inside a write) — py-pde's controller catches
it inside its loop and finalises the storage; simulate() then reports status
``interrupted`` — and this writes
``summary.json`` with that status and the time reached, then raises
:class:`RunInterrupted` (the CLI exits 130).

:func:`load_run` reads a directory back into a :class:`RunData`, the one input of
the plots (:mod:`heaptransient.viz.plotting`) and animations (:mod:`heaptransient.viz.animate`);
:meth:`RunData.from_result` builds the same from an in-memory Result.

Every file is read back through one checking reader per kind (:func:`read_states`
/ :func:`open_states`, :func:`read_diagnostics`, :func:`read_npz` for the
checkpoints, :func:`read_scene_file`, :func:`read_summary`): a missing, empty,
truncated, corrupt or foreign file raises one
:class:`~heaptransient.errors.RunFileError` that names it and says what to do.
"""

from __future__ import annotations

import csv
import dataclasses
import datetime as _dt
import io
import json
import math
import re
import zipfile
import zlib
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from heaptransient.errors import InputError, RunFileError
from heaptransient.run import diagnostics as diag
from heaptransient.tools import interrupt
from heaptransient.tools.jsonio import jsonable, write_json
from heaptransient.tools.paths import check_writable_dir, refuse_existing_dir

if TYPE_CHECKING:
    import h5py

    from heaptransient.config.scene import Scene

STATES = "states.h5"
DIAGNOSTICS = "diagnostics.csv"
SUMMARY = "summary.json"
SCENE = "scene.json"
CHECKPOINT = "checkpoint.npz"


class RunInterrupted(KeyboardInterrupt):
    """A run stopped by Ctrl-C or SIGTERM; ``run_dir`` holds everything stored until then."""

    def __init__(self, run_dir, t_reached):
        super().__init__(f"interrupted at t* = {t_reached:.6g}; partial output kept in {run_dir}")
        self.run_dir = Path(run_dir)
        self.t_reached = t_reached


# ------------------------------------------------------------------ helpers
# jsonable (plain JSON types) and write_json (an atomic JSON file): heaptransient.tools.jsonio


def default_run_dir(scene, root="runs"):
    """A new folder ``root/<scene name>-<YYYYmmdd-HHMMSS>`` (suffixed -2, -3 … if taken)."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path(root) / f"{scene.name}-{stamp}"
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    return path


def file_storage(path, info, *, append=False):
    """A py-pde FileStorage that closes the file after every state.

    ``keep_opened=False`` keeps the HDF5 file consistent between writes (an
    interrupted or killed run leaves a readable file). py-pde 0.59's
    ``end_writing`` then finds the file closed and fails, so it is reopened first.
    A file left by an earlier run is removed: py-pde would otherwise take its
    stored length over and write after it.
    """
    import h5py
    import pde

    class FlushedFileStorage(pde.FileStorage):
        _length = None  # states in the file, kept while it is closed between appends

        def _open(self, mode="reading", info=None):
            # py-pde re-reads (and JSON-decodes) every attribute on each reopen: half the
            # cost of an append. Between our own appends nothing else changes the file.
            if mode == "appending" and self._file is None and self._length is not None and self._is_writing:
                self._file = h5py.File(self.filename, mode="a")
                self._times, self._data = self._file["times"], self._file["data"]
                self._data_length = self._length
                if info:
                    self.info.update(info)
                return
            super()._open(mode, info)

        def close(self):
            if self._data_length is not None:
                self._length = self._data_length
            super().close()

        def end_writing(self):
            if self._is_writing and self._file is None:
                self._open("appending")
            super().end_writing()
            self._length = None

    path = Path(path)
    if append:  # resume: write after the states already there
        return FlushedFileStorage(path, info=info, write_mode="append", keep_opened=False)
    if path.exists():
        path.unlink()
    return FlushedFileStorage(path, info=info, write_mode="truncate_once", keep_opened=False)


# ----------------------------------------------------------------- trackers
# ProgressBar and Throttle live in heaptransient.run.trackers (fed runs use them too); imported here as before
from heaptransient.run.trackers import ProgressBar, Throttle  # noqa: E402,F401
from heaptransient.run.trackers import tracker_base as _tracker_base  # noqa: E402


class CsvDiagnostics(_tracker_base()):
    """Writes :func:`heaptransient.run.diagnostics.diagnose` of each stored state as a CSV row, flushed at once."""

    def __init__(self, eq, path, interrupts, *, append=False, last_time=0.0):
        super().__init__(interrupts=interrupts)
        self.eq, self.path = eq, Path(path)
        self._file = None
        self._writer = None
        self.append = append
        self.last_time = last_time

    def initialize(self, field, info=None):
        self._file = self.path.open("a" if self.append else "w", newline="")
        self._writer = csv.writer(self._file)
        if not self.append:
            self._writer.writerow(["t", *diag.FIELDS])
        return super().initialize(field, info)

    def handle(self, field, t):
        values = diag.diagnose(self.eq, field.data, t)
        self._writer.writerow([repr(float(t)), *(repr(float(values[k])) for k in diag.FIELDS)])
        self._file.flush()
        self.last_time = float(t)

    def finalize(self, info=None):
        super().finalize(info)
        self.close()

    def close(self):
        if self._file is not None:
            self._file.close()
            self._file = None


class Checkpoint(_tracker_base()):
    """Writes ``checkpoint.npz``, throttled (:class:`Throttle`): a stored state, its time and the solver's step state.

    Written to a temporary file and renamed, so a kill at any moment leaves the
    previous or the new checkpoint, never half of one. ``--resume`` restarts from it
    with the step size (and, in the exact mode, the previous increment) of the
    interrupted run, so the continued run takes exactly the steps it would have taken.
    """

    def __init__(self, eq, path, interrupts):
        super().__init__(interrupts=interrupts)
        self.eq, self.path = eq, Path(path)
        self.throttle = Throttle(self._write)

    def handle(self, field, t):
        state = getattr(self.eq, "solver_state", None) or {}
        du = state.get("du")
        self.throttle.offer(
            {
                "t": float(t),
                "u": field.data.copy(),
                "dt_next": float(state.get("dt_next", math.nan)),
                "du": np.array([]) if du is None else np.array(du),
                "dt_prev": float(state.get("dt_prev") or math.nan),
            }
        )

    def _write(self, arrays):
        save_npz_atomically(self.path, **arrays)

    def finalize(self, info=None):
        super().finalize(info)
        self.close()

    def close(self):
        self.throttle.flush()


_CHECKPOINT_LAYOUT = {"t": "scalar", "u": "vector", "dt_next": "scalar", "du": "vector", "dt_prev": "scalar?"}


def read_checkpoint(path: str | Path) -> tuple[float, np.ndarray, dict | None]:
    """(t, u, solver_state) from the ``checkpoint.npz`` of a plain run (:class:`Checkpoint`).

    The file is read by :func:`read_npz` (never unpickled) and checked: a finite time,
    a finite profile u, and the previous increment ``du`` either empty or of u's size
    with its step ``dt_prev``. Anything else raises one :class:`RunFileError`.
    ``solver_state`` is None for a checkpoint stored before the first step.
    """
    path = Path(path)
    ck = read_npz(path, _CHECKPOINT_LAYOUT)
    t, u = float(ck["t"]), ck["u"]
    if not math.isfinite(t) or t < 0:
        raise RunFileError(path, f"its time t = {t!r} is not a finite time ≥ 0: {_NOT_OURS} checkpoint; {REMAKE}")
    if u.size == 0 or not np.all(np.isfinite(u)):
        raise RunFileError(path, f"its profile u is empty or not finite: {_NOT_OURS} checkpoint; {REMAKE}")
    state = {"t": t, "dt_next": float(ck["dt_next"])}
    if ck["du"].size:
        if ck["du"].size != u.size or "dt_prev" not in ck:
            raise RunFileError(
                path,
                f"its increment du ({ck['du'].size} values, for {u.size} cells) or its step "
                f"dt_prev does not fit its profile: {_NOT_OURS} checkpoint; {REMAKE}",
            )
        state.update(du=ck["du"], dt_prev=float(ck["dt_prev"]))
    if not math.isfinite(state["dt_next"]):
        state = None  # stored before the first step
    return t, u, state


# what the messages about damaged run files say; the fix is the same for every file
REMAKE = "delete the run directory and run the scene again"
_NOT_OURS = "it is damaged, or not a heaptransient"
_NPZ_KINDS = {"scalar": "a number", "vector": "a 1-D array of numbers", "text": "a text"}


def read_npz(path: str | Path, layout: Mapping[str, str], what: str = "checkpoint") -> dict[str, np.ndarray]:
    """The arrays of a ``.npz`` file heaptransient wrote, checked against ``layout``; never unpickled.

    ``layout`` maps each array's name to its kind: ``"scalar"`` (a 0-d real number),
    ``"vector"`` (a 1-D real array), ``"text"`` (a 0-d string); a trailing ``"?"`` marks
    an array that may be absent; ``what`` names the file in messages ("checkpoint").
    Arrays not in the layout are ignored. A file that
    is missing, empty, truncated, corrupt, not an ``.npz``, holds object (pickled)
    arrays or misses a required array raises one :class:`RunFileError` naming it —
    with ``allow_pickle=False`` always, and never numpy's advice to load the file
    unsafely (a checkpoint never holds Python objects, so there is nothing to trust).
    """
    path = Path(path)
    _require_file(path, "a run writes it at its first stored time")
    if path.stat().st_size == 0:
        raise RunFileError(path, f"is empty (0 bytes): the file was cut short; {REMAKE}")
    try:
        archive = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, zlib.error):
        # numpy's own message would suggest allow_pickle=True: never pass it on
        raise RunFileError(
            path,
            f"is not a NumPy .npz archive: it is truncated or corrupt, or another kind of file renamed .npz; {REMAKE}",
        ) from None
    if not isinstance(archive, np.lib.npyio.NpzFile):
        raise RunFileError(path, f"is a single NumPy array (.npy), not an .npz archive: {_NOT_OURS} {what}; {REMAKE}")
    arrays = {}
    with archive:
        for name in archive.files:
            if name not in layout:
                continue
            try:
                value = archive[name]
            except ValueError as err:
                if "bject" in str(err):
                    raise RunFileError(
                        path,
                        f"array {name!r} holds Python objects (pickled data), which heaptransient "
                        f"never writes and will not load: {_NOT_OURS} {what}; {REMAKE}",
                    ) from None
                raise RunFileError(
                    path, f"array {name!r} cannot be read: the archive is truncated or corrupt; {REMAKE}"
                ) from None
            except (OSError, EOFError, zipfile.BadZipFile, zlib.error):
                raise RunFileError(
                    path, f"array {name!r} cannot be read: the archive is truncated or corrupt; {REMAKE}"
                ) from None
            arrays[name] = np.array(value) if isinstance(value, np.ndarray) else value
    for spec_name, spec in layout.items():
        kind, optional = spec.rstrip("?"), spec.endswith("?")
        if spec_name not in arrays:
            if optional:
                continue
            raise RunFileError(path, f"has no array {spec_name!r}: {_NOT_OURS} {what}; {REMAKE}")
        value = arrays[spec_name]
        fits = isinstance(value, np.ndarray) and (
            (kind == "scalar" and value.ndim == 0 and value.dtype.kind in "iuf")
            or (kind == "vector" and value.ndim == 1 and value.dtype.kind in "iuf")
            or (kind == "text" and value.ndim == 0 and value.dtype.kind == "U")
        )
        if not fits:
            found = (
                f"a {value.dtype} array of shape {value.shape}"
                if isinstance(value, np.ndarray)
                else "raw bytes, not a NumPy array"
            )
            raise RunFileError(
                path,
                f"array {spec_name!r} is {found} where {_NPZ_KINDS[kind]} was expected: {_NOT_OURS} {what}; {REMAKE}",
            )
    return arrays


# --------------------------------------------------------------------- run
def storage_info(eq):
    """What the HDF5 attributes record besides the states: the depths, the closed form, the scene."""
    steady = eq.steady
    has_cf = steady.regime in ("pile", "plane")
    return jsonable(
        {
            "z": eq.grid.centres,
            "z_faces": eq.grid.faces,
            "closed_form_u": eq.closed_form() if has_cf else None,
            "closed_form": {
                "regime": steady.regime,
                "v_surf": steady.v_surf,
                "q": steady.q,
                "h": steady.h,
                "yield_depth": steady.yield_depth,
                "theta_deg": steady.theta_deg,
                "accel_depth": steady.accel_depth,
            },
            "scene": eq.scene.to_dict(),
        }
    )


PICTURE_FILES = ("profile.png", "timeseries.png", "kymograph.png", "animation.mp4", "animation.gif")
"""The plots and animation a run may add to its directory (beside :data:`RUN_FILES`)."""


def new_run_dir(scene, out_dir, root: str | Path = "runs", *, overwrite: bool = False) -> Path:
    """The run directory: ``out_dir``, refused if it holds anything unless ``overwrite``; else a new one under ``root``.

    Checked (writable, not in use) before anything is computed; nothing is created
    here. With ``overwrite``, the files of an earlier run in it are removed when the
    run starts (:func:`clear_run_files`), other files are left alone.
    """
    if out_dir is None:
        check_writable_dir(root, what="the run directory root")
        return default_run_dir(scene, root)
    return refuse_existing_dir(out_dir, overwrite=overwrite, what="out_dir")


def clear_run_files(run_dir: Path) -> None:
    """Remove an earlier run's files (:data:`RUN_FILES`, :data:`PICTURE_FILES`): a replaced run leaves nothing stale."""
    for name in (*RUN_FILES, *PICTURE_FILES):
        (run_dir / name).unlink(missing_ok=True)


def run_to_directory(
    scene,
    out_dir=None,
    *,
    progress=False,
    plots=True,
    animate=False,
    root="runs",
    max_memory: float | None = None,
    on_stop: Callable[[int], None] | None = None,
    overwrite: bool = False,
):
    """Run ``scene`` and write its directory (see the module docstring); returns ``(result, run_dir)``.

    ``out_dir`` defaults to :func:`default_run_dir`; a non-empty ``out_dir`` is refused
    (:class:`~heaptransient.errors.OutputExistsError`) unless ``overwrite``. First, before anything is
    allocated or written, :func:`heaptransient.run.resources.check_fits` raises
    :class:`~heaptransient.errors.InputError` if the run would not fit the
    available memory (``max_memory``, in bytes, overrides it) or the free disk at
    the run directory. ``on_stop(signum)`` is called at once on the first Ctrl-C
    or SIGTERM, from the setup on (:func:`heaptransient.tools.interrupt.graceful`): the
    run then stops at its next step boundary, checkpointed there, and raises
    :class:`RunInterrupted` after writing the partial summary.
    """
    from pde.trackers.interrupts import FixedInterrupts

    from heaptransient.column.model import HeapFlowPDE
    from heaptransient.run.resources import check_fits

    run_dir = new_run_dir(scene, out_dir, root, overwrite=overwrite)
    # HeapFlowPDE already allocates a dozen arrays per cell: 10^9 cells were killed by the OOM killer there
    check_fits(scene, run_dir, max_memory=max_memory, plots=plots, animate=animate)
    with interrupt.graceful(on_stop):  # setting up 10^6 cells takes seconds: a stop then ends the run at its first step
        eq = HeapFlowPDE(scene)  # fails on a bad scene before any file is made
        run_dir.mkdir(parents=True, exist_ok=True)
        clear_run_files(run_dir)
        write_json(run_dir / SCENE, scene.to_dict())
        storage = file_storage(run_dir / STATES, storage_info(eq))
        times = scene.run.store_times()
        csv_tracker = CsvDiagnostics(eq, run_dir / DIAGNOSTICS, FixedInterrupts(times))
        return _execute(
            scene,
            eq,
            run_dir,
            storage,
            csv_tracker,
            times,
            progress=progress,
            plots=plots,
            animate=animate,
            on_stop=on_stop,
        )


def resume_run(
    run_dir: str | Path,
    *,
    progress: bool = False,
    plots: bool = True,
    animate: bool = False,
    on_stop: Callable[[int], None] | None = None,
) -> tuple[Any, Path]:
    """Continue an interrupted run in ``run_dir`` from its last checkpoint; returns ``(result, run_dir)``.

    The states and diagnostics after the checkpoint (an interrupt may fall between
    writes) are dropped, the solver restarts with the checkpoint's step state, and
    the run goes on writing into the same files: it ends as the uninterrupted run
    would have.

    Every file is read and checked before anything is changed: a directory that
    is not an interrupted run raises :class:`~heaptransient.errors.InputError`; a
    missing, truncated, corrupt or foreign ``scene.json``, ``checkpoint.npz``,
    ``states.h5``, ``diagnostics.csv`` or ``summary.json`` — or files of different
    runs — one :class:`~heaptransient.errors.RunFileError` naming the file.
    """
    from pde.trackers.interrupts import FixedInterrupts

    from heaptransient.column.model import HeapFlowPDE

    run_dir = Path(run_dir)
    check_resumable(run_dir)
    scene = read_scene_file(run_dir / SCENE)
    if scene.feed is not None:
        from heaptransient.output.fed_rundir import resume_fed_run

        return resume_fed_run(run_dir, progress=progress, plots=plots, animate=animate, on_stop=on_stop)
    t0, u0, solver_state = read_checkpoint(run_dir / CHECKPOINT)
    try:
        eq = HeapFlowPDE(scene)
    except InputError as err:  # a scene.json that passed Scene.from_dict but cannot be run
        raise RunFileError(run_dir / SCENE, f"holds a scene that cannot be run: {err}") from None
    cells = eq.grid.centres.size
    if u0.shape != (cells,):
        raise RunFileError(
            run_dir / CHECKPOINT,
            f"holds a profile of {u0.size} cells where the scene in {SCENE} has "
            f"{cells}: the files are of different runs; {REMAKE}",
        )
    # every file is checked before truncate_run changes any
    history = truncate_run(run_dir, t0, diag.FIELDS, cells=cells)
    storage = file_storage(run_dir / STATES, storage_info(eq), append=True)
    times = scene.run.store_times(t0)
    times = times[times > t0]
    csv_tracker = CsvDiagnostics(eq, run_dir / DIAGNOSTICS, FixedInterrupts(times), append=True, last_time=t0)
    return _execute(
        scene,
        eq,
        run_dir,
        storage,
        csv_tracker,
        times,
        progress=progress,
        plots=plots,
        animate=animate,
        state=eq.make_state(u0),
        t_start=t0,
        solver_state=solver_state,
        history=history,
        on_stop=on_stop,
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
        _require_file(run_dir / name, reason)
    return run_dir


def truncate_run(
    run_dir: str | Path, t0: float, fields: tuple[str, ...] | list[str], *, cells: int | None = None
) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Cut ``states.h5`` and ``diagnostics.csv`` back to the times ≤ t0 (the checkpoint's); returns them.

    An interrupt may fall between the writes of a state, its diagnostics row and the
    checkpoint: what lies past the checkpoint is dropped (the resumed run writes it
    again). Returns ``(times, {field: values}, u)`` of the states kept, and removes
    the partial summary.

    Both files are read and checked before either is changed: each must be intact
    (:func:`read_states`, :func:`read_diagnostics` with ``fields``), hold states of
    ``cells`` cells (when given), have t0 among its stored times (or after the last
    of them: a stopped run's checkpoint is at its last step) and the same times
    up to it — a state is always written before its row, and both before the
    checkpoint. Otherwise one :class:`~heaptransient.errors.RunFileError` names the
    file at fault and nothing is changed.
    """
    run_dir = Path(run_dir)
    states_path, diag_path = run_dir / STATES, run_dir / DIAGNOSTICS
    states = read_states(states_path)
    if cells is not None and states.u.shape[1] != cells:
        raise RunFileError(
            states_path,
            f"holds states of {states.u.shape[1]} cells where the scene in {SCENE} has "
            f"{cells}: the files are of different runs; {REMAKE}",
        )
    keep = int(np.searchsorted(states.times, t0, side="right"))
    # a run stopped by Ctrl-C / SIGTERM checkpoints the step boundary it ended at, after its last stored state
    if keep == 0 or (states.times[keep - 1] != t0 and keep < len(states.times)):
        last = f"{states.times[-1]:.6g}" if len(states.times) else "none"
        raise RunFileError(
            run_dir / CHECKPOINT,
            f"its time t* = {t0:.6g} is not one of the {len(states.times)} "
            f"stored times of {STATES} (the last is {last}): the files are of "
            f"different runs, or {STATES} lost states; {REMAKE}",
        )
    _require_file(diag_path, "a run writes it before its first state, so this is no complete run directory")
    rows = read_diagnostics(diag_path, required=fields)
    mask = rows["t"] <= t0
    prev_times = rows["t"][mask]
    if prev_times.size != keep:
        raise RunFileError(
            diag_path,
            f"holds {prev_times.size} rows up to the checkpoint's t* = {t0:.6g} where "
            f"{STATES} holds {keep} states: it is truncated or damaged; {REMAKE}",
        )
    if not np.array_equal(prev_times, states.times[:keep]):
        raise RunFileError(
            diag_path,
            f"its times up to the checkpoint's t* = {t0:.6g} are not those of the states in "
            f"{STATES}: the files are of different runs, or damaged; {REMAKE}",
        )
    prev = {k: rows[k][mask] for k in fields}
    with open_states(states_path, "a") as stored:
        f = stored.file
        for name in ("times", "data"):
            f[name].resize(keep, axis=0)
        # py-pde reads a stored length back on every reopen and would overwrite the last state again and again
        if "data_length" in f.attrs:
            del f.attrs["data_length"]
    prev_u = states.u[:keep]
    with diag_path.open("w", newline="") as fh:  # rewrite without rows past t0
        writer = csv.writer(fh)
        writer.writerow(["t", *fields])
        for i, t in enumerate(prev_times):
            writer.writerow([repr(float(t)), *(repr(float(prev[k][i])) for k in fields)])
    (run_dir / SUMMARY).unlink(missing_ok=True)
    return prev_times, prev, prev_u


def _execute(
    scene,
    eq,
    run_dir,
    storage,
    csv_tracker,
    times,
    *,
    progress,
    plots,
    animate,
    on_stop: Callable[[int], None] | None = None,
    **resume,
):
    """Run with the file trackers, then write the summary, plots and animation.

    ``on_stop(signum)`` acknowledges the first Ctrl-C / SIGTERM. A stop ends the run
    at a step boundary; when that lies after the last stored state, the checkpoint
    is rewritten at it, so that ``--resume`` loses none of the steps taken (on a
    fine grid the stored times can be hours apart).
    """
    from pde.trackers.interrupts import FixedInterrupts

    from heaptransient.run.simulation import simulate

    checkpoint = Checkpoint(eq, run_dir / CHECKPOINT, FixedInterrupts(times))
    trackers = [csv_tracker, checkpoint]
    if progress:
        trackers.append(ProgressBar(eq, FixedInterrupts(times)))
    try:
        with interrupt.graceful(on_stop):
            result = simulate(scene, storage=storage, trackers=trackers, eq=eq, **resume)
    except KeyboardInterrupt:  # outside py-pde's loop (its controller catches the ones inside)
        for tracker in trackers:
            tracker.close()
        try:
            storage.end_writing()
        finally:
            storage.close()
        raise interrupted_outside_loop(run_dir, scene, csv_tracker.last_time) from None
    result.storage.close()
    # py-pde caught an interrupt inside its loop and finalised the storage
    t_reached = csv_tracker.last_time
    if result.stopped_at is not None and result.stopped_at[0] > t_reached:
        t_reached, final = result.stopped_at
        checkpoint.handle(final, t_reached)  # the solver's step state of that boundary is in eq.solver_state
        checkpoint.close()
    return finish_run(result, run_dir, RunData.from_result, t_reached=t_reached, plots=plots, animate=animate)


def finish_run(result, run_dir, run_data, *, t_reached, plots, animate):
    """Write ``summary.json`` of a finished or interrupted run, then its plots and animation.

    ``run_data(result)`` is its :class:`RunData` (for the plots); an interrupted run
    gets ``t_reached`` and the count of stored states in its summary and raises
    :class:`RunInterrupted`. Returns ``(result, run_dir)``.
    """
    summary = result.summary()
    summary["run_dir"] = str(run_dir)
    summary["files"] = {"states": STATES, "diagnostics": DIAGNOSTICS, "scene": SCENE, "checkpoint": CHECKPOINT}
    summary["scene_fields"] = result.scene.to_dict()
    if result.status == "interrupted":
        summary["t_reached"] = t_reached
        summary["states_stored"] = _stored_length(run_dir / STATES)
    write_json(run_dir / SUMMARY, summary)
    if result.status == "interrupted":
        raise RunInterrupted(run_dir, t_reached)
    if plots:
        from heaptransient.viz.plotting import plot_run

        plot_run(run_data(result), run_dir)
    if animate:
        from heaptransient.viz.animate import animate_run

        animate_run(run_dir)
    return result, run_dir


def save_npz_atomically(path, **arrays):
    """``np.savez`` to a temporary file, then a rename: a kill leaves the old file or the new, never half of one."""
    path = Path(path)
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez(tmp, **arrays)
    tmp.replace(path)


def interrupted_outside_loop(run_dir, scene, t):
    """Write the summary of a run stopped outside py-pde's loop (a second Ctrl-C); the error to raise."""
    write_json(
        run_dir / SUMMARY,
        {
            "scene": scene.name,
            "status": "interrupted",
            "t_reached": t,
            "states_stored": _stored_length(run_dir / STATES),
            "scene_fields": scene.to_dict(),
        },
    )
    return RunInterrupted(run_dir, t)


def _stored_length(path):
    try:
        import h5py

        with h5py.File(path, "r") as f:
            return int(f["times"].shape[0])
    except (OSError, KeyError):
        return 0


# -------------------------------------------------------------- reading back
@dataclass
class RunData:
    """A stored run as plain arrays: what plots and animations need."""

    name: str
    times: np.ndarray
    z: np.ndarray
    u: np.ndarray  # (len(times), len(z))
    diagnostics: dict
    closed_form_u: np.ndarray | None
    closed_form: dict
    summary: dict = field(default_factory=dict)
    scene: dict = field(default_factory=dict)

    @property
    def status(self):
        return self.summary.get("status", "unfinished")

    def status_at(self, t):
        """The regime shown at time t: the final status from the time it was reached, else relaxing."""
        s = self.summary
        for status, key in (("steady", "t_steady"), ("arrested", "t_arrest"), ("accelerating", "t_accel")):
            when = s.get(key)
            if s.get("status") == status and when is not None and t >= when:
                return status
        return "interrupted" if s.get("status") == "interrupted" and t >= self.times[-1] else "relaxing"

    @classmethod
    def from_result(cls, result):
        info = storage_info(result.pde)
        return cls(
            name=result.scene.name,
            times=np.asarray(result.times),
            z=np.asarray(result.z),
            u=np.asarray(result.u),
            diagnostics={k: np.asarray(v) for k, v in result.diagnostics.items()},
            closed_form_u=None if info["closed_form_u"] is None else np.asarray(info["closed_form_u"]),
            closed_form=info["closed_form"],
            summary=jsonable(result.summary()),
            scene=info["scene"],
        )


_PLOTTED = ("v_surf", "q", "h")  # the diagnostics the plots and animations draw (plain and fed runs have them)


def load_run(run_dir: str | Path) -> RunData:
    """Read a run directory (complete or interrupted) into a :class:`RunData`.

    Reads ``states.h5`` (:func:`read_states`), ``diagnostics.csv``
    (:func:`read_diagnostics`) and, if present, ``summary.json`` (:func:`read_summary`),
    and checks that they agree: a state is written before its row, so the table
    holds a row for every state but perhaps the last (a kill between the two
    writes), at the same times. A path that is no run directory, a missing,
    truncated, corrupt or foreign file, or files of different runs raise one
    :class:`~heaptransient.errors.RunFileError` naming the file; a storage that is
    intact but empty (a run stopped before its first state) says it holds no
    stored states yet.
    """
    run_dir = check_run_dir(run_dir, "a heaptransient run directory")
    states_path, diag_path = run_dir / STATES, run_dir / DIAGNOSTICS
    states = read_states(states_path)
    n = len(states.times)
    if n == 0:
        raise RunFileError(
            states_path,
            "holds no stored states yet: the run stopped before it stored its first state; run the scene again",
        )
    _require_file(diag_path, "a run writes it before its first state, so this is no complete run directory")
    diagnostics = read_diagnostics(diag_path, required=_PLOTTED)
    rows = len(diagnostics["t"])
    if rows > n:
        raise RunFileError(
            states_path,
            f"holds {n} states for the {rows} rows of {DIAGNOSTICS}: it lost states, or "
            f"the files are of different runs; {REMAKE}",
        )
    if rows < n - 1:
        raise RunFileError(
            diag_path, f"holds {rows} rows for the {n} states of {STATES}: it is truncated or damaged; {REMAKE}"
        )
    if rows == 0:  # intact: killed between the first state and its row
        raise RunFileError(
            diag_path, "holds no rows yet: the run stopped before it wrote its first; run the scene again"
        )
    if not np.array_equal(diagnostics["t"], states.times[:rows]):
        raise RunFileError(
            diag_path,
            f"its times are not those of the states in {STATES}: the files are of different runs, or damaged; {REMAKE}",
        )
    # keep the states and the rows that both files hold (an interrupt may fall between the two writes)
    times, u = states.times[:rows], states.u[:rows]
    diagnostics.pop("t")
    summary = read_summary(run_dir / SUMMARY) if (run_dir / SUMMARY).is_file() else {}
    info = states.info
    cf_u = info.get("closed_form_u")
    return RunData(
        name=info.get("scene", {}).get("name", run_dir.name),
        times=times,
        z=np.asarray(info["z"]),
        u=u,
        diagnostics=diagnostics,
        closed_form_u=None if cf_u is None else np.asarray(cf_u),
        closed_form=info.get("closed_form", {}),
        summary=summary,
        scene=info.get("scene", {}),
    )


def read_diagnostics(path: str | Path, required: tuple[str, ...] | list[str] = ()) -> dict[str, np.ndarray]:
    """The diagnostics CSV as a dict of float arrays keyed by column (empty if the file is absent).

    Each row is written whole and flushed, so a last line without its line end is
    a write cut short (a kill, a full disk) and is dropped. Anything else that is
    not the table heaptransient writes raises one
    :class:`~heaptransient.errors.RunFileError` naming the file: an empty file, one
    that is not UTF-8 text, a first line that is not a header starting with ``t``,
    a header without the ``required`` columns, a row with another number of fields
    or a value that is not a number, times that are not finite and increasing.
    """
    path = Path(path)
    if not path.is_file():
        return {}
    text = _read_text(path, "diagnostics table", REMAKE)
    complete = text[: text.rfind("\n") + 1]
    try:
        rows = list(csv.reader(io.StringIO(complete, newline="")))
    except csv.Error as err:
        raise RunFileError(path, f"is not a CSV table ({err}): {_NOT_OURS} diagnostics table; {REMAKE}") from None
    if not rows or not rows[0]:
        raise RunFileError(path, f"has no header line: the file was cut short; {REMAKE}")
    header = rows[0]
    if header[0] != "t" or not all(header) or len(set(header)) != len(header):
        raise RunFileError(
            path,
            f"its first line {','.join(header)[:60]!r} is not the header of a diagnostics table "
            f"(t,v_surf,q,…): {_NOT_OURS} diagnostics table; {REMAKE}",
        )
    missing = [name for name in required if name not in header]
    if missing:
        raise RunFileError(path, f"has no column {', '.join(missing)}: {_NOT_OURS} diagnostics table; {REMAKE}")
    body = []
    for line, row in enumerate(rows[1:], start=2):
        if not row:
            continue  # a blank line
        if len(row) != len(header):
            raise RunFileError(
                path,
                f"line {line} has {len(row)} fields where the header has {len(header)}: the file is damaged; {REMAKE}",
            )
        body.append(row)
    try:
        data = np.array(body, dtype=float).reshape(len(body), len(header))
    except ValueError:
        line, value = next(((k, v) for k, row in enumerate(body, start=2) for v in row if not _is_float(v)), (0, "?"))
        raise RunFileError(
            path, f"line {line}: {value[:40]!r} is not a number: the file is damaged; {REMAKE}"
        ) from None
    t = data[:, 0]
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise RunFileError(path, f"its times t are not finite and increasing: the file is damaged; {REMAKE}")
    return {name: data[:, i] for i, name in enumerate(header)}


# ------------------------------------------------------- validated readers
# Every file a command reads goes through one reader per kind: read_states /
# open_states (states.h5), read_diagnostics (diagnostics.csv), read_npz (the
# checkpoints: read_checkpoint, heaptransient.output.fed_checkpoint.read), read_scene_file
# (scene.json) and read_summary (summary.json). Each raises one RunFileError that
# starts with the file's path and says what is wrong and how to fix it — never a
# traceback from h5py, numpy or json, never an invitation to unpickle.

RUN_FILES = (SCENE, STATES, DIAGNOSTICS, SUMMARY, CHECKPOINT)
"""The files of a run directory (besides the plots and animation)."""

_SUMMARY_FIX = (
    f"if the run was interrupted, delete {SUMMARY} and resume it (heaptransient run --resume RUN_DIR); else {REMAKE}"
)
_SCENE_FIX = f"restore it (the scene is also in {SUMMARY} as scene_fields), or {REMAKE}"


def check_run_dir(run_dir: str | Path, what: str = "a heaptransient run directory") -> Path:
    """``run_dir`` as a Path if it is a directory holding at least one of :data:`RUN_FILES`.

    Otherwise one :class:`~heaptransient.errors.RunFileError` says that there is no
    such directory, or that it is not ``what``.
    """
    run_dir = Path(run_dir)
    if not run_dir.exists():
        raise RunFileError(run_dir, f"no such directory; give {what}")
    if not run_dir.is_dir():
        raise RunFileError(run_dir, f"is not a directory; give {what}")
    if not any((run_dir / name).exists() for name in RUN_FILES):
        raise RunFileError(
            run_dir, f"holds none of the files a run writes ({', '.join(RUN_FILES)}): this is not {what}"
        )
    return run_dir


def _require_file(path: Path, why: str) -> None:
    """RunFileError unless ``path`` is a file: "missing: ``why``" (what the absence means)."""
    if path.is_file():
        return
    if path.exists():
        raise RunFileError(path, f"is not a regular file; {REMAKE}")
    raise RunFileError(path, f"missing: {why}")


def _read_text(path: Path, what: str, fix: str) -> str:
    """The UTF-8 text of ``path`` (a ``what``); RunFileError, ending with ``fix``, if it is missing, empty or not text."""
    try:
        raw = path.read_bytes()
    except OSError as err:
        raise RunFileError(path, f"cannot be read ({err.strerror or err})") from None
    if not raw:
        raise RunFileError(path, f"is empty (0 bytes): the file was cut short; {fix}")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        text = "\0"
    if "\0" in text:
        raise RunFileError(path, f"is not text (binary data): {_NOT_OURS} {what}; {fix}")
    return text


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _is_number(value: Any) -> bool:
    """A JSON number (bool is not one)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


_JSON_KINDS = {dict: "object", list: "array", str: "string", bool: "boolean", int: "number", float: "number"}


def _json_kind(value: Any) -> str:
    return "null" if value is None else _JSON_KINDS.get(type(value), type(value).__name__)


def read_json_object(path: str | Path, what: str, fix: str = REMAKE) -> dict:
    """The JSON object in ``path`` (a ``what``, e.g. "scene"); one RunFileError naming the file otherwise.

    Missing, empty, not UTF-8 text, not JSON (e.g. truncated), or JSON that is not
    an object: each message says so and ends with ``fix``.
    """
    path = Path(path)
    text = _read_text(path, what, fix)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        raise RunFileError(
            path,
            f"is not valid JSON ({err.msg}: line {err.lineno}, column {err.colno}): it is truncated or corrupt; {fix}",
        ) from None
    except RecursionError:
        raise RunFileError(path, f"is not valid JSON (nested too deeply): it is corrupt; {fix}") from None
    if not isinstance(data, dict):
        raise RunFileError(
            path,
            f"holds a JSON {_json_kind(data)} where the object of a {what} was expected: {_NOT_OURS} {what}; {fix}",
        )
    return data


def read_scene_file(path: str | Path) -> Scene:
    """The :class:`~heaptransient.config.scene.Scene` of a run's ``scene.json``.

    The file must hold a JSON object whose sections (material, channel, drive,
    bottom, numerics, run) are objects, ``feed`` an object or null, ``name`` a
    string, and which :meth:`Scene.from_dict` accepts; otherwise one
    :class:`~heaptransient.errors.RunFileError` names the file — wrapping the
    :class:`~heaptransient.config.scene.SceneError` of an invalid field.
    """
    from heaptransient.config.scene import Scene

    path = Path(path)
    _require_file(path, "a run writes it before it starts, so this is no complete heaptransient run directory")
    data = read_json_object(path, "scene", _SCENE_FIX)
    known = {f.name for f in dataclasses.fields(Scene)}  # unknown names: Scene.from_dict lists the valid ones
    for key, value in data.items():
        ok = {"name": isinstance(value, str), "feed": value is None or isinstance(value, dict)}.get(
            key, isinstance(value, dict)
        )
        if key in known and not ok:
            want = {"name": "a string", "feed": "an object or null"}.get(key, "an object (a section of fields)")
            raise RunFileError(
                path,
                f"is not a valid scene: {key!r} is a JSON {_json_kind(value)}, where {want} was expected; {_SCENE_FIX}",
            )
    try:
        return Scene.from_dict(data)
    except (InputError, TypeError) as err:  # SceneError is an InputError; TypeError: a field of the wrong kind
        raise RunFileError(path, f"is not a valid scene: {err}; {_SCENE_FIX}") from None


def read_summary(path: str | Path) -> dict:
    """The ``summary.json`` of a run: a JSON object whose ``status`` is a string and whose times are numbers.

    Otherwise one :class:`~heaptransient.errors.RunFileError` names the file.
    """
    path = Path(path)
    _require_file(path, "a run writes it when it ends or is interrupted")
    summary = read_json_object(path, "run summary", _SUMMARY_FIX)
    if "status" in summary and not isinstance(summary["status"], str):
        raise RunFileError(
            path,
            f"its status is a JSON {_json_kind(summary['status'])}, not a string: {_NOT_OURS} "
            f"run summary; {_SUMMARY_FIX}",
        )
    for key in ("t_steady", "t_arrest", "t_accel", "t_reached"):
        if summary.get(key) is not None and not _is_number(summary[key]):
            raise RunFileError(
                path,
                f"its {key} is a JSON {_json_kind(summary[key])}, not a number: {_NOT_OURS} "
                f"run summary; {_SUMMARY_FIX}",
            )
    return summary


class OpenStates(NamedTuple):
    """A checked, open ``states.h5`` (:func:`open_states`)."""

    file: h5py.File
    info: dict  # the attributes, JSON-decoded as py-pde does
    times: np.ndarray  # the stored times, finite and increasing
    length: int  # the number of stored states (py-pde's ``len(storage)``)


class StoredStates(NamedTuple):
    """The states of a ``states.h5`` read into memory (:func:`read_states`)."""

    times: np.ndarray
    u: np.ndarray  # (len(times), cells)
    info: dict


@contextmanager
def open_states(path: str | Path, mode: str = "r") -> Iterator[OpenStates]:
    """Open a run's ``states.h5`` with h5py (``mode`` "r", or "a" to change it) after checking it.

    It must be an HDF5 file holding py-pde's datasets ``times`` (1-D, float) and
    ``data`` (2-D, float: a profile per stored time), attributes that are JSON
    text, among them the depths ``z`` of the cells (and ``closed_form_u``, if not
    null, of as many), and finite increasing times. A missing, empty, truncated,
    corrupt or foreign file raises one :class:`~heaptransient.errors.RunFileError`
    naming it, as does an h5py read or write error while it is open. An intact
    file without states (a run stopped before its first) is valid: ``length`` 0.
    """
    import h5py

    path = Path(path)
    _require_file(path, "the run stopped before it stored its first state, or the file was removed")
    size = path.stat().st_size
    if size == 0:
        raise RunFileError(path, f"is empty (0 bytes), not an HDF5 file: the file was cut short; {REMAKE}")
    try:
        f = h5py.File(path, mode)
    except OSError as err:
        raise RunFileError(path, _hdf5_problem(str(err), size)) from None
    try:
        try:
            info, times = _check_states(path, f)
        except RunFileError:
            raise
        except (OSError, KeyError, RuntimeError, ValueError, TypeError) as err:  # h5py reading damaged metadata
            raise RunFileError(path, f"cannot be read ({err}): the HDF5 file is damaged; {REMAKE}") from None
        try:
            yield OpenStates(f, info, times, len(times))
        except OSError as err:  # h5py: a damaged data block, or a write that failed
            raise RunFileError(path, f"cannot be read or written ({err}): the HDF5 file is damaged; {REMAKE}") from None
    finally:
        f.close()


def read_states(path: str | Path) -> StoredStates:
    """The stored times, profiles and attributes of a run's ``states.h5``, checked by :func:`open_states`."""
    with open_states(path) as stored:
        u = np.array(stored.file["data"][: stored.length])
    return StoredStates(stored.times, u, stored.info)


def _hdf5_problem(error: str, size: int) -> str:
    """What h5py's error on opening a file means, for the user."""
    if "truncated file" in error:
        stored = re.search(r"stored_eof = (\d+)", error)
        of = f" of the {stored.group(1)} its header records" if stored else ""
        return f"is truncated ({size} bytes{of}): the file was cut short, or the copy is incomplete; {REMAKE}"
    if "signature" in error:
        return f"is not an HDF5 file (no HDF5 signature): it is corrupt, or another kind of file renamed .h5; {REMAKE}"
    return f"cannot be opened as HDF5 ({error}); if another program has it open, close that, else {REMAKE}"


def _check_states(path: Path, f: h5py.File) -> tuple[dict, np.ndarray]:
    """(attributes, stored times) of an open ``states.h5``; RunFileError if it is not heaptransient's."""
    import h5py

    foreign = f"{_NOT_OURS} states.h5; {REMAKE}"
    times, data = f.get("times"), f.get("data")
    if not isinstance(times, h5py.Dataset) or not isinstance(data, h5py.Dataset):
        raise RunFileError(path, f"is an HDF5 file without the datasets 'times' and 'data' of stored states: {foreign}")
    if times.ndim != 1 or data.ndim != 2 or times.dtype.kind != "f" or data.dtype.kind != "f" or data.shape[1] == 0:
        raise RunFileError(
            path,
            f"holds 'times' {times.shape} of {times.dtype} and 'data' {data.shape} of "
            f"{data.dtype}, not float profiles at float times: {foreign}",
        )
    info = {}
    for key, value in f.attrs.items():  # py-pde stores every attribute as JSON text
        try:
            info[key] = json.loads(value)
        except (TypeError, ValueError, RecursionError):
            raise RunFileError(path, f"its attribute {key!r} is not JSON text: {foreign}") from None
    cells = data.shape[1]

    def numbers(value: Any) -> bool:
        return isinstance(value, list) and len(value) == cells and all(_is_number(v) for v in value)

    if not numbers(info.get("z")):
        raise RunFileError(path, f"its attribute 'z' is not the {cells} depths of its cells: {foreign}")
    if info.get("closed_form_u") is not None and not numbers(info["closed_form_u"]):
        raise RunFileError(path, f"its attribute 'closed_form_u' is not a profile of {cells} cells: {foreign}")
    for key in ("closed_form", "scene"):
        if key in info and not isinstance(info[key], dict):
            raise RunFileError(
                path, f"its attribute {key!r} is a JSON {_json_kind(info[key])}, not an object: {foreign}"
            )
    if not isinstance(info.get("scene", {}).get("name", ""), str):
        raise RunFileError(path, f"the scene name in its attributes is not a string: {foreign}")
    # the plots and animations compute with these (jsonable writes ±inf as "inf" / "-inf")
    for key, value in info.get("closed_form", {}).items():
        if key != "regime" and not (value is None or _is_number(value) or value in ("inf", "-inf")):
            raise RunFileError(
                path, f"its closed form's {key!r} is a JSON {_json_kind(value)}, not a number: {foreign}"
            )
    length = min(times.shape[0], data.shape[0])
    if "data_length" in info:  # py-pde's count of the states written
        if not isinstance(info["data_length"], int) or isinstance(info["data_length"], bool) or info["data_length"] < 0:
            raise RunFileError(path, f"its attribute 'data_length' is not a count of states: {foreign}")
        length = min(length, info["data_length"])
    t = np.array(times[:length])
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise RunFileError(path, f"its stored times are not finite and increasing: the file is damaged; {REMAKE}")
    return info, t
