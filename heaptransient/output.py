"""Run output: one directory per run, written while the run goes.

:func:`run_to_directory` runs a scene through :func:`~heaptransient.simulation.simulate`
and leaves::

    RUN_DIR/
      scene.json        the scene (Scene.to_dict()), written before the run starts
      states.h5         py-pde FileStorage: every stored u at its time t*; the HDF5
                        attributes hold the depths z of the cells, the closed-form
                        profile and the scene
      diagnostics.csv   one row per stored time: t, v_surf, q, h, kinetic_energy, ...
      summary.json      Result.summary() and the scene (status "interrupted" if stopped)
      checkpoint.npz    a stored state with its time and the solver's step state (at most
                        every 0.5 s, and at every stop: :class:`Throttle`)
                        (``heaptransient run --resume RUN_DIR`` continues from it)
      profile.png  timeseries.png  kymograph.png
      animation.mp4     (with animate=True; animation.gif where ffmpeg is unavailable)

Nothing is lost when a run is interrupted: the storage is opened with
``keep_opened=False``, so the HDF5 file is closed and consistent after every
stored state, and the diagnostics row of that state is flushed to the CSV at the
same moment. Ctrl-C or SIGTERM ends the run between two time steps
(:mod:`heaptransient.interrupt`: never inside a write) — py-pde's controller catches
it inside its loop and finalises the storage; simulate() then reports status
``interrupted`` — and this writes
``summary.json`` with that status and the time reached, then raises
:class:`RunInterrupted` (the CLI exits 130).

:func:`load_run` reads a directory back into a :class:`RunData`, the one input of
the plots (:mod:`heaptransient.plotting`) and animations (:mod:`heaptransient.animate`);
:meth:`RunData.from_result` builds the same from an in-memory Result.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import diagnostics as diag
from . import interrupt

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
def jsonable(obj):
    """Plain JSON types: numpy scalars unwrapped, non-finite floats as None / "inf"."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    return obj


def _write_json(path, obj):
    tmp = Path(path).with_suffix(".json.tmp")
    tmp.write_text(json.dumps(jsonable(obj), indent=2) + "\n")
    tmp.replace(path)  # atomic: a reader never sees half a file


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
    import pde

    import h5py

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
def _tracker_base():
    from pde.trackers.base import TrackerBase

    return TrackerBase


class CsvDiagnostics(_tracker_base()):
    """Writes :func:`heaptransient.diagnostics.diagnose` of each stored state as a CSV row, flushed at once."""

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


class ProgressBar(_tracker_base()):
    """A tqdm bar (on stderr) of the way to steady state, updated in simulation time.

    Progress is the larger of t/t_end and the fraction of the way, in
    log(residual), from the first residual down to ``run.steady_tol``.
    """

    def __init__(self, eq, interrupts, *, residual=None, close_on_finalize=True):
        super().__init__(interrupts=interrupts)
        self.eq = eq
        self.residual = residual if residual is not None else eq.residual  # residual(u, t)
        self.close_on_finalize = close_on_finalize  # False: one bar over several solves (a fed run's phases)
        self.bar = None
        self._r0 = None

    def initialize(self, field, info=None):
        from tqdm.auto import tqdm

        if self.bar is not None:
            return super().initialize(field, info)
        self.bar = tqdm(total=1000, desc=self.eq.scene.name, unit="‰", leave=True,
                        bar_format="{desc}: {percentage:3.0f}%|{bar}| {postfix} [{elapsed}]")
        return super().initialize(field, info)

    def handle(self, field, t):
        run = self.eq.scene.run
        res = self.residual(field.data, t)
        frac = t / run.t_end if run.t_end > 0 else 1.0
        if math.isfinite(res) and res > 0:
            if self._r0 is None:
                self._r0 = max(res, 10 * run.steady_tol)
            span = math.log(self._r0 / run.steady_tol)
            frac = max(frac, math.log(self._r0 / max(res, run.steady_tol)) / span)
        self.bar.n = int(1000 * min(frac, 1.0))
        self.bar.set_postfix_str(f"t*={t:.4g} residual={res:.2e}", refresh=False)
        self.bar.refresh()

    def finalize(self, info=None):
        super().finalize(info)
        if self.close_on_finalize:
            self.close()

    def close(self):
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class Throttle:
    """Writes the latest offered item at most every ``interval`` seconds of wall time; :meth:`flush` writes the rest.

    Checkpoints are throttled: a resume cuts the stored states back to its
    checkpoint and computes them again, identically, so a checkpoint a little
    behind the storage loses nothing — while writing (and renaming) one at each of
    the ≈ 200 stored times of a short run cost more than the run's stepping.
    Whoever stops a run flushes, so a stop by Ctrl-C or SIGTERM leaves the
    checkpoint of the last stored state; after a SIGKILL it is at most
    ``interval`` behind.
    """

    def __init__(self, write, interval=0.5):
        self.write, self.interval = write, interval
        self.pending, self._last = None, None

    def offer(self, item):
        self.pending = item
        now = time.monotonic()
        if self._last is None or now - self._last >= self.interval:
            self.flush()

    def flush(self):
        if self.pending is not None:
            item, self.pending = self.pending, None
            self.write(item)
            self._last = time.monotonic()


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
        self.throttle.offer({"t": float(t), "u": field.data.copy(), "dt_next": float(state.get("dt_next", math.nan)),
                             "du": np.array([]) if du is None else np.array(du),
                             "dt_prev": float(state.get("dt_prev") or math.nan)})

    def _write(self, arrays):
        save_npz_atomically(self.path, **arrays)

    def finalize(self, info=None):
        super().finalize(info)
        self.close()

    def close(self):
        self.throttle.flush()


def read_checkpoint(path):
    """(t, u, solver_state) from a ``checkpoint.npz``."""
    with np.load(path) as ck:
        t, u = float(ck["t"]), np.array(ck["u"])
        state = {"t": t, "dt_next": float(ck["dt_next"])}
        if ck["du"].size:
            state.update(du=np.array(ck["du"]), dt_prev=float(ck["dt_prev"]))
    if not math.isfinite(state["dt_next"]):
        state = None  # stored before the first step
    return t, u, state


# --------------------------------------------------------------------- run
def storage_info(eq):
    """What the HDF5 attributes record besides the states: the depths, the closed form, the scene."""
    steady = eq.steady
    has_cf = steady.regime in ("pile", "plane")
    return jsonable({
        "z": eq.grid.centres,
        "z_faces": eq.grid.faces,
        "closed_form_u": eq.closed_form() if has_cf else None,
        "closed_form": {"regime": steady.regime, "v_surf": steady.v_surf, "q": steady.q,
                        "h": steady.h, "yield_depth": steady.yield_depth, "theta_deg": steady.theta_deg,
                        "accel_depth": steady.accel_depth},
        "scene": eq.scene.to_dict(),
    })


def run_to_directory(scene, out_dir=None, *, progress=False, plots=True, animate=False, root="runs"):
    """Run ``scene`` and write its directory (see the module docstring); returns ``(result, run_dir)``.

    ``out_dir`` defaults to :func:`default_run_dir`. Raises :class:`RunInterrupted`
    after writing the partial summary when stopped by Ctrl-C or SIGTERM.
    """
    from pde.trackers.interrupts import FixedInterrupts

    from .model import HeapFlowPDE

    eq = HeapFlowPDE(scene)  # fails on a bad scene before any file is made
    run_dir = Path(out_dir) if out_dir is not None else default_run_dir(scene, root)
    run_dir.mkdir(parents=True, exist_ok=True)
    _write_json(run_dir / SCENE, scene.to_dict())
    for stale in (SUMMARY, CHECKPOINT, "animation.mp4", "animation.gif"):
        (run_dir / stale).unlink(missing_ok=True)
    storage = file_storage(run_dir / STATES, storage_info(eq))
    times = scene.run.store_times()
    csv_tracker = CsvDiagnostics(eq, run_dir / DIAGNOSTICS, FixedInterrupts(times))
    return _execute(scene, eq, run_dir, storage, csv_tracker, times, progress=progress, plots=plots,
                    animate=animate)


def resume_run(run_dir, *, progress=False, plots=True, animate=False):
    """Continue an interrupted run in ``run_dir`` from its last checkpoint; returns ``(result, run_dir)``.

    The states and diagnostics after the checkpoint (an interrupt may fall between
    writes) are dropped, the solver restarts with the checkpoint's step state, and
    the run goes on writing into the same files: it ends as the uninterrupted run
    would have.
    """
    from pde.trackers.interrupts import FixedInterrupts

    from .model import HeapFlowPDE
    from .scene import Scene

    run_dir = Path(run_dir)
    check_resumable(run_dir)
    if json.loads((run_dir / SCENE).read_text()).get("feed"):
        from .fed_output import resume_fed_run

        return resume_fed_run(run_dir, progress=progress, plots=plots, animate=animate)
    scene = Scene.from_dict(json.loads((run_dir / SCENE).read_text()))
    t0, u0, solver_state = read_checkpoint(run_dir / CHECKPOINT)
    eq = HeapFlowPDE(scene)
    history = truncate_run(run_dir, t0, diag.FIELDS)
    storage = file_storage(run_dir / STATES, storage_info(eq), append=True)
    times = scene.run.store_times(t0)
    times = times[times > t0]
    csv_tracker = CsvDiagnostics(eq, run_dir / DIAGNOSTICS, FixedInterrupts(times), append=True, last_time=t0)
    return _execute(scene, eq, run_dir, storage, csv_tracker, times, progress=progress, plots=plots,
                    animate=animate, state=eq.make_state(u0), t_start=t0, solver_state=solver_state,
                    history=history)


def check_resumable(run_dir):
    """Raise unless ``run_dir`` holds an interrupted run with its checkpoint."""
    for name in (SCENE, STATES, CHECKPOINT):
        if not (run_dir / name).is_file():
            raise FileNotFoundError(f"--resume {run_dir}: no {name}; not an interrupted heaptransient run directory")
    if (run_dir / SUMMARY).is_file():
        status = json.loads((run_dir / SUMMARY).read_text()).get("status")
        if status != "interrupted":
            raise ValueError(f"--resume {run_dir}: the run ended with status {status!r}; nothing to resume")


def truncate_run(run_dir, t0, fields):
    """Cut ``states.h5`` and ``diagnostics.csv`` back to the times ≤ t0 (the checkpoint's); returns them.

    An interrupt may fall between the writes of a state, its diagnostics row and the
    checkpoint: what lies past the checkpoint is dropped (the resumed run writes it
    again). Returns ``(times, {field: values}, u)`` of the states kept, and removes
    the partial summary.
    """
    import h5py

    with h5py.File(run_dir / STATES, "a") as f:
        keep = int(np.searchsorted(f["times"][:], t0, side="right"))
        for name in ("times", "data"):
            f[name].resize(keep, axis=0)
        # py-pde reads a stored length back on every reopen and would overwrite the last state again and again
        if "data_length" in f.attrs:
            del f.attrs["data_length"]
        prev_u = np.array(f["data"][:keep])
    rows = read_diagnostics(run_dir / DIAGNOSTICS)
    mask = rows["t"] <= t0 if rows else np.array([], dtype=bool)
    prev_times = rows["t"][mask] if rows else np.array([])
    prev = {k: rows[k][mask] for k in fields} if rows else {k: np.array([]) for k in fields}
    with (run_dir / DIAGNOSTICS).open("w", newline="") as fh:  # rewrite without rows past t0
        writer = csv.writer(fh)
        writer.writerow(["t", *fields])
        for i, t in enumerate(prev_times):
            writer.writerow([repr(float(t)), *(repr(float(prev[k][i])) for k in fields)])
    (run_dir / SUMMARY).unlink(missing_ok=True)
    n = min(len(prev_times), prev_u.shape[0])
    return prev_times[:n], {k: v[:n] for k, v in prev.items()}, prev_u[:n]


def _execute(scene, eq, run_dir, storage, csv_tracker, times, *, progress, plots, animate, **resume):
    """Run with the file trackers, then write the summary, plots and animation."""
    from pde.trackers.interrupts import FixedInterrupts

    from .simulation import simulate

    trackers = [csv_tracker, Checkpoint(eq, run_dir / CHECKPOINT, FixedInterrupts(times))]
    if progress:
        trackers.append(ProgressBar(eq, FixedInterrupts(times)))
    try:
        with interrupt.graceful():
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
    return finish_run(result, run_dir, RunData.from_result, t_reached=csv_tracker.last_time, plots=plots,
                      animate=animate)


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
    _write_json(run_dir / SUMMARY, summary)
    if result.status == "interrupted":
        raise RunInterrupted(run_dir, t_reached)
    if plots:
        from .plotting import plot_run

        plot_run(run_data(result), run_dir)
    if animate:
        from .animate import animate_run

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
    _write_json(run_dir / SUMMARY, {
        "scene": scene.name, "status": "interrupted", "t_reached": t,
        "states_stored": _stored_length(run_dir / STATES), "scene_fields": scene.to_dict(),
    })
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
            name=result.scene.name, times=np.asarray(result.times), z=np.asarray(result.z),
            u=np.asarray(result.u), diagnostics={k: np.asarray(v) for k, v in result.diagnostics.items()},
            closed_form_u=None if info["closed_form_u"] is None else np.asarray(info["closed_form_u"]),
            closed_form=info["closed_form"], summary=jsonable(result.summary()), scene=info["scene"],
        )


def load_run(run_dir):
    """Read a run directory (complete or interrupted) into a :class:`RunData`."""
    import pde

    run_dir = Path(run_dir)
    path = run_dir / STATES
    if not path.is_file():
        raise FileNotFoundError(f"run directory {run_dir} has no {STATES}: not a heaptransient run directory")
    storage = pde.FileStorage(path, write_mode="readonly")
    try:
        n = len(storage)
        if n == 0:
            raise ValueError(f"{path} holds no stored states yet")
        times = np.array(storage.times[:n])
        u = np.array(storage.data[:n])
        info = dict(storage.info)
    finally:
        storage.close()
    diagnostics = read_diagnostics(run_dir / DIAGNOSTICS)
    # keep the states and the rows that both files hold (an interrupt may fall between the two writes)
    m = min(n, len(diagnostics.get("t", [])))
    if m:
        times, u = times[:m], u[:m]
        diagnostics = {k: v[:m] for k, v in diagnostics.items()}
    diagnostics.pop("t", None)
    summary = json.loads((run_dir / SUMMARY).read_text()) if (run_dir / SUMMARY).is_file() else {}
    cf_u = info.get("closed_form_u")
    return RunData(
        name=info.get("scene", {}).get("name", run_dir.name), times=times, z=np.asarray(info["z"]), u=u,
        diagnostics=diagnostics, closed_form_u=None if cf_u is None else np.asarray(cf_u),
        closed_form=info.get("closed_form", {}), summary=summary, scene=info.get("scene", {}),
    )


def read_diagnostics(path):
    """The diagnostics CSV as a dict of float arrays keyed by column (empty if absent)."""
    path = Path(path)
    if not path.is_file():
        return {}
    with path.open(newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return {}
    header, body = rows[0], [r for r in rows[1:] if len(r) == len(rows[0])]
    data = np.array(body, dtype=float).reshape(len(body), len(header))
    return {name: data[:, i] for i, name in enumerate(header)}
