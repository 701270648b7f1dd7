"""Writing a run directory while the run goes: its files, the diagnostics rows, the checkpoints.

The driver (:mod:`heaptransient.rundirs`) makes the directory (:func:`new_run_dir`,
:func:`start_run_dir`), hands the writers below to the run as trackers or callbacks, and
writes the summary at the end (:func:`write_summary`); :func:`truncate_run` cuts the
files of an interrupted run back to its checkpoint before it is resumed.

Nothing is lost when a run is interrupted: the storage closes the HDF5 file after
every stored state (:func:`heaptransient.output.storage.file_storage`), and the
diagnostics row of that state is flushed to the CSV right after it
(:class:`DiagnosticsTable`). Checkpoints are throttled (:class:`Checkpoints`): a
resume cuts the stored states back to its checkpoint and computes them again,
identically, so one a little behind the storage loses nothing.
"""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from heaptransient.errors import RunFileError
from heaptransient.output.checkpoint import write_checkpoint
from heaptransient.output.files import (
    CHECKPOINT,
    DIAGNOSTICS,
    FORMAT_VERSION,
    PICTURE_FILES,
    REMAKE,
    RUN_FILES,
    SCENE,
    STATES,
    STATES_NC,
    SUMMARY,
    read_diagnostics,
    require_file,
)
from heaptransient.output.storage import cut_states, file_storage, read_states, stored_length
from heaptransient.run import diagnostics as diag
from heaptransient.run.trackers import Throttle, tracker_base
from heaptransient.theory.si import si_summary
from heaptransient.tools.jsonio import write_json
from heaptransient.tools.paths import check_writable_dir, refuse_existing_dir
from heaptransient.tools.tables import csv_text


# ------------------------------------------------------------ the directory
def override_label(overrides: Sequence[str]) -> str:
    """``["width=19", "flux=1"]`` -> ``"width=19,flux=1"``, as a sweep labels its scenes, safe in a file name.

    Characters a file name cannot hold become ``_``; a label longer than 80 characters is cut.
    """
    label = ",".join("".join(item.split()) for item in overrides)
    label = "".join("_" if ch in '/\\:*?"<>|[]' or ord(ch) < 32 else ch for ch in label)
    return label[:80]


def default_run_dir(scene: Any, root: str | Path = "runs", label: str = "") -> Path:
    """A new folder ``root/<scene name>[-<label>]-<YYYYmmdd-HHMMSS>`` (suffixed -2, -3 … if taken).

    ``label`` names the overrides the scene was run with (:func:`override_label`).
    """
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    base = Path(root) / "-".join(part for part in (scene.name, label, stamp) if part)
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    return path


def new_run_dir(
    scene: Any, out_dir: str | Path | None, root: str | Path = "runs", *, overwrite: bool = False, label: str = ""
) -> Path:
    """The run directory: ``out_dir``, refused if it holds anything unless ``overwrite``; else a new one under ``root``.

    ``label`` names the overrides in a new directory's name (:func:`default_run_dir`).
    Checked (writable, not in use) before anything is computed; nothing is created
    here. With ``overwrite``, the files of an earlier run in it are removed when the
    run starts (:func:`clear_run_files`), other files are left alone.
    """
    if out_dir is None:
        check_writable_dir(root, what="the run directory root")
        return default_run_dir(scene, root, label)
    return refuse_existing_dir(out_dir, overwrite=overwrite, what="out_dir")


def clear_run_files(run_dir: Path) -> None:
    """Remove an earlier run's files (:data:`RUN_FILES`, :data:`PICTURE_FILES`): a replaced run leaves nothing stale."""
    for name in (*RUN_FILES, *PICTURE_FILES):
        (run_dir / name).unlink(missing_ok=True)


def start_run_dir(run_dir: Path, scene: Any, info: dict[str, Any], fields: Sequence[str]) -> Any:
    """Make ``run_dir`` with ``scene.json`` and the header of ``diagnostics.csv``; returns the storage of ``states.h5``.

    ``info`` is what ``states.h5`` records beside the states
    (:func:`heaptransient.output.storage.storage_info`), ``fields`` the diagnostics of
    the run's kind.
    """
    run_dir.mkdir(parents=True, exist_ok=True)
    clear_run_files(run_dir)
    write_json(run_dir / SCENE, {"format_version": FORMAT_VERSION, **scene.to_dict()})
    storage = file_storage(run_dir / STATES, info)  # closed after every state: a kill loses nothing
    DiagnosticsTable(run_dir / DIAGNOSTICS, fields).start()
    return storage


def write_summary(
    run_dir: Path, summary: Mapping[str, Any], scene: Any, *, t_reached: float | None = None
) -> dict[str, Any]:
    """``summary.json``: a run's ``summary`` with its directory, files, scene, format and SI values; ``t_reached`` if it was stopped.

    ``si`` holds the dimensional values in SI for the scene's grain size
    (:func:`heaptransient.theory.si.si_summary`). Returns what it wrote.
    """
    out = {"format_version": FORMAT_VERSION, **summary}
    out["run_dir"] = str(run_dir)
    out["files"] = {
        "states": STATES,
        "states_netcdf": STATES_NC,
        "diagnostics": DIAGNOSTICS,
        "scene": SCENE,
        "checkpoint": CHECKPOINT,
    }
    out["scene_fields"] = scene.to_dict()
    if t_reached is not None:
        out["t_reached"] = t_reached
        out["states_stored"] = stored_length(run_dir / STATES)
    out["si"] = si_summary(out, scene.material)
    write_json(run_dir / SUMMARY, out)
    return out


def write_stopped_summary(run_dir: Path, scene: Any, t_reached: float) -> None:
    """The ``summary.json`` of a run stopped outside py-pde's loop (a second Ctrl-C), when it has no Result."""
    out = {
        "format_version": FORMAT_VERSION,
        "scene": scene.name,
        "status": "interrupted",
        "t_reached": t_reached,
        "states_stored": stored_length(run_dir / STATES),
        "scene_fields": scene.to_dict(),
    }
    out["si"] = si_summary(out, scene.material)
    write_json(run_dir / SUMMARY, out)


# ---------------------------------------------------------- the diagnostics
class DiagnosticsTable:
    """``diagnostics.csv``: a header ``t, *fields``, then one row per stored time, each flushed as it is written.

    The rows go through the one CSV writer (:mod:`heaptransient.tools.tables`), the values as
    Python writes floats (they read back exactly); a field a row lacks is
    NaN. ``last_time`` is the time of the last row written (the summary of a stopped
    run reports it).
    """

    def __init__(self, path: Path, fields: Sequence[str], *, last_time: float = 0.0) -> None:
        self.path, self.fields = Path(path), tuple(fields)
        self.last_time = last_time
        self._columns = ("t", *self.fields)
        self._stream: Any = None

    def _row(self, t: float, values: Mapping[str, float]) -> dict[str, float]:
        # floats as Python writes them (str = repr: they read back exactly), NumPy scalars included
        return {"t": float(t), **{k: float(values.get(k, math.nan)) for k in self.fields}}

    def start(self, rows: Sequence[tuple[float, Mapping[str, float]]] = ()) -> None:
        """Write the file afresh: the header and ``rows`` (``(t, values)`` pairs)."""
        with self.path.open("w", newline="") as fh:
            fh.write(csv_text((self._row(t, values) for t, values in rows), self._columns))

    def write(self, t: float, values: Mapping[str, float]) -> None:
        """Append the row of time ``t`` and flush it."""
        if self._stream is None:
            self._stream = self.path.open("a", newline="")
        self._stream.write(csv_text([self._row(t, values)], self._columns, header=False))
        self._stream.flush()
        self.last_time = float(t)

    def close(self) -> None:
        if self._stream is not None:
            self._stream.close()
            self._stream = None


class CsvDiagnostics(tracker_base()):  # type: ignore[misc]  # py-pde's TrackerBase, imported when this is defined
    """A py-pde tracker: the row of :func:`heaptransient.run.diagnostics.diagnose` of each stored state of a fixed run."""

    def __init__(
        self,
        eq: Any,
        table: DiagnosticsTable,
        interrupts: Any,
        diagnose: Callable[[Any, Any, float], dict[str, float]] | None = None,
    ) -> None:
        super().__init__(interrupts=interrupts)
        self.eq, self.table = eq, table
        self.diagnose = diag.diagnose if diagnose is None else diagnose
        """The row of a state: the column's (a section's: :func:`heaptransient.run.section_diagnostics.diagnose`)."""

    def handle(self, field: Any, t: float) -> None:
        self.table.write(t, self.diagnose(self.eq, field.data, t))

    def finalize(self, info: Any = None) -> None:
        super().finalize(info)
        self.table.close()


# ---------------------------------------------------------- the checkpoints
class Checkpoints:
    """``checkpoint.npz`` of a run of ``kind``, throttled (:class:`~heaptransient.run.trackers.Throttle`).

    :meth:`offer` takes the snapshot of a stored time (or of the step boundary a stop
    ended at); it is written at most every 0.5 s of wall time, and at :meth:`flush`
    (whoever stops a run flushes). ``latest`` is the time of the latest snapshot offered.
    """

    def __init__(self, path: Path, kind: str) -> None:
        self.path, self.kind = Path(path), kind
        self.throttle = Throttle(self._write)
        self.latest = 0.0

    def offer(self, snapshot: dict[str, Any]) -> None:
        self.latest = max(self.latest, float(snapshot["t"]))
        self.throttle.offer(snapshot)

    def flush(self) -> None:
        self.throttle.flush()

    def _write(self, snapshot: dict[str, Any]) -> None:
        write_checkpoint(self.path, self.kind, snapshot)


def fixed_snapshot(eq: Any, u: np.ndarray, t: float) -> dict[str, Any]:
    """The checkpoint snapshot of a fixed run at time ``t``: the profile (a section's field flat) and the solver's step state.

    ``u`` is the state's data: a profile, a section's field u(y, z), or a non-local run's pair
    (u, g) (``eq.nonlocal_law``), kept as the profiles ``u`` and ``g``. The step state is what
    the solver left in ``eq.solver_state`` (none before the first step): the next step and, in
    the exact-yield mode, the previous increment.
    """
    state = getattr(eq, "solver_state", None) or {}
    solver: dict[str, Any] | None = None
    if "dt_next" in state:
        solver = {"t": float(t), "dt_next": float(state["dt_next"])}
        du = state.get("du")
        if du is not None and np.size(du):
            solver.update(du=np.array(du), dt_prev=float(state["dt_prev"]))
        if state.get("rejection") is not None:  # a stop between two attempts of the step from t
            t_rejected, count = state["rejection"]
            solver["rejection"] = [float(t_rejected), int(count)]
    if getattr(eq, "nonlocal_law", False):
        velocity, fluidity = eq.split(u)
        snapshot = {"t": float(t), "u": velocity.copy(), "g": fluidity.copy(), "solver_state": solver}
    else:
        snapshot = {"t": float(t), "u": np.ravel(u).copy(), "solver_state": solver}  # a section's u(y, z) flat
    monitor = getattr(eq, "monitor", None)
    if solver is not None and monitor is not None and hasattr(monitor, "state"):
        snapshot["monitor"] = monitor.state()  # the event monitor's memory of the solver's last step
    return snapshot


class CheckpointTracker(tracker_base()):  # type: ignore[misc]  # py-pde's TrackerBase, imported when this is defined
    """A py-pde tracker: offers the :func:`fixed_snapshot` of each stored state of a fixed run to ``checkpoints``."""

    def __init__(self, eq: Any, checkpoints: Checkpoints, interrupts: Any) -> None:
        super().__init__(interrupts=interrupts)
        self.eq, self.checkpoints = eq, checkpoints

    def handle(self, field: Any, t: float) -> None:
        self.checkpoints.offer(fixed_snapshot(self.eq, field.data, t))

    def finalize(self, info: Any = None) -> None:
        super().finalize(info)
        self.checkpoints.flush()


# ------------------------------------------------------------------ resume
def truncate_run(
    run_dir: str | Path, t0: float, fields: tuple[str, ...] | list[str], *, cells: int | None = None
) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
    """Cut ``states.h5`` and ``diagnostics.csv`` back to the times ≤ t0 (the checkpoint's); returns them.

    An interrupt may fall between the writes of a state, its diagnostics row and the
    checkpoint: what lies past the checkpoint is dropped (the resumed run writes it
    again). Returns ``(times, {field: values}, u)`` of the states kept, and removes
    the partial summary and ``states.nc``.

    Both files are read and checked before either is changed: each must be intact
    (:func:`~heaptransient.output.storage.read_states`, :func:`read_diagnostics` with
    ``fields``), hold states of ``cells`` cells (when given), have t0 among its
    stored times (or after the last of them: a stopped run's checkpoint is at its
    last step) and the same times up to it — a state is always written before its
    row, and both before the checkpoint. Otherwise one
    :class:`~heaptransient.errors.RunFileError` names the file at fault and nothing
    is changed.
    """
    run_dir = Path(run_dir)
    states_path, diag_path = run_dir / STATES, run_dir / DIAGNOSTICS
    states = read_states(states_path)
    stored = int(np.prod(states.u.shape[1:]))  # a section's states are (N_y, N_z) fields
    if cells is not None and stored != cells:
        raise RunFileError(
            states_path,
            f"holds states of {stored} cells where the scene in {SCENE} has "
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
    require_file(diag_path, "a run writes it before its first state, so this is no complete run directory")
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
    cut_states(states_path, keep)
    table = DiagnosticsTable(diag_path, fields)
    table.start([(t, {k: prev[k][i] for k in fields}) for i, t in enumerate(prev_times)])  # without rows past t0
    (run_dir / SUMMARY).unlink(missing_ok=True)
    (run_dir / STATES_NC).unlink(missing_ok=True)  # stale: the resumed run writes it again when it ends
    return prev_times, prev, states.u[:keep]
