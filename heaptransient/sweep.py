"""Sweeps: many runs, one table.

A sweep is a list of scenes (:func:`expand` builds one from a base scene and lists
of override values, as a cartesian product). :func:`run_sweep` runs a function of
one scene on every scene and returns the rows in the order of the scenes:

- by default in parallel over local processes (:class:`concurrent.futures.ProcessPoolExecutor`,
  one worker per core; ``workers=1`` runs in this process);
- on a Dask cluster when given its scheduler address (``"tcp://host:8786"``) or
  a :class:`dask.distributed.Client` (install the ``dask`` extra).

The default function :func:`summary_row` simulates the scene and flattens
``Result.summary()`` into one row of scalars; :func:`write_csv` writes the rows
as one CSV table. A run that raises becomes a row with status ``failed`` and the
error, so one bad scene does not lose the others.

Nothing computed is lost, nothing written is overwritten:

- :class:`SweepTable` is the CSV file of a sweep (``heaptransient sweep --out``).
  It is checked before the first run (writable; an existing file is refused
  unless ``overwrite``), each finished row is appended and flushed as its run
  finishes, and at the end the file is rewritten atomically with the rows in
  scene order. ``resume=True`` keeps the rows already in the file (matched by
  scene label, after checking the header) and runs only the other scenes; the
  final file is the one an uninterrupted sweep writes.
- :class:`RunLog` is the same idea for commands whose per-run results are not a
  CSV row (``heaptransient figures``, ``heaptransient bench``): a JSON-lines
  file in the output directory, one record per finished run.
- Ctrl-C raises :class:`RunsInterrupted` (a ``KeyboardInterrupt``) saying how
  many runs are stored and how to continue.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from heaptransient.config.scene import Scene
from heaptransient.tools.jsonio import dumps
from heaptransient.tools.paths import (
    AppendOnlyFile,
    atomic_write_text,
    check_writable_dir,
    check_writable_file,
    is_empty_dir,
    refuse_existing_dir,
    refuse_existing_file,
)
from heaptransient.tools.tables import csv_text, write_table

from .errors import InputError, RunFileError

SUMMARY_COLUMNS = (
    "scene",
    "status",
    "regime",
    "width",
    "bottom",
    "flux_in",
    "angle_in",
    "theta_deg",
    "tan_theta",
    "v_surf",
    "q",
    "h",
    "v_surf_cf",
    "q_cf",
    "h_cf",
    "err_v_surf",
    "err_q",
    "err_h",
    "err_profile",
    "t_steady",
    "t_arrest",
    "t_accel",
    "t_end",
    "steps",
    "rejected",
    "wall_time_s",
    "error",
)


def expand(base=None, **axes):
    """Scenes for every combination of the override lists: ``expand(width=[19, 57], flux=[1, 31.5])``.

    Values are anything :meth:`Scene.with_overrides` takes (numbers or strings);
    each scene is named ``<base>[key=value,...]``.
    """
    base = base if base is not None else Scene(name="sweep")
    keys = list(axes)
    lists = [v if isinstance(v, (list, tuple)) else [v] for v in axes.values()]
    scenes = []
    for values in itertools.product(*lists):
        overrides = dict(zip(keys, values))
        label = ",".join(f"{k}={v}" for k, v in overrides.items())
        scenes.append(base.with_overrides(name=f"{base.name}[{label}]" if label else base.name, **overrides))
    return scenes


def summary_row(scene):
    """Simulate ``scene`` and return its summary as one flat row (keys :data:`SUMMARY_COLUMNS`)."""
    from heaptransient.run.simulation import simulate

    return flat_summary(simulate(scene).summary(), scene)


def flat_summary(s, scene):
    """One row of scalars from ``Result.summary()``."""
    cf, err = s["closed_form"], s["errors"]
    return {
        "scene": scene.name,
        "status": s["status"],
        "regime": s["regime"],
        "width": scene.width,
        "bottom": scene.bottom.depth,
        # a fed scene is driven by its feed (its drive is unused): report the feed at t = 0
        "flux_in": scene.drive.flux if scene.feed is None else scene.feed.flux,
        "angle_in": scene.drive.angle if scene.feed is None else None,
        "theta_deg": s["theta_deg"],
        "tan_theta": math.tan(math.radians(s["theta_deg"])),
        "v_surf": s["v_surf"],
        "q": s["q"],
        "h": s["h"],
        "v_surf_cf": cf["v_surf"],
        "q_cf": cf["q"],
        "h_cf": cf["yield_depth"] if s["regime"] == "pile" else cf["h"],
        "err_v_surf": err["v_surf"],
        "err_q": err["q"],
        "err_h": err["h"],
        "err_profile": err["profile"],
        "t_steady": s["t_steady"],
        "t_arrest": s["t_arrest"],
        "t_accel": s["t_accel"],
        "t_end": s["t_end"],
        "steps": s["solver"]["steps"],
        "rejected": s["solver"]["rejected"],
        "wall_time_s": s["wall_time_s"],
        "error": None,
    }


def _call(func, scene):
    """``func(scene)``, or a ``failed`` row saying why (runs in the worker)."""
    try:
        return func(scene)
    except Exception as err:  # noqa: BLE001  (reported in the table, not lost)
        return {
            "scene": getattr(scene, "name", str(scene)),
            "status": "failed",
            "error": f"{type(err).__name__}: {err}".splitlines()[0],
        }


def run_sweep(
    scenes: Iterable[Scene],
    func: Callable[[Scene], dict] = summary_row,
    *,
    scheduler: Any = None,
    workers: int | None = None,
    on_row: Callable[[int, dict], None] | None = None,
) -> list[dict]:
    """``[func(scene) for scene in scenes]``, in parallel; see the module docstring.

    Parameters
    ----------
    func : a module-level function of one :class:`Scene` (it is sent to the workers by reference).
    scheduler : Dask scheduler address or ``dask.distributed.Client``; ``None`` for local processes.
    workers : number of local processes (default: the number of cores); 1 runs serially here.
    on_row : called as ``on_row(index, row)`` in this process as each run finishes (in the order
        they finish, ``index`` into ``scenes``), e.g. to store the row at once.

    Returns the rows in the order of ``scenes``. A run stopped by Ctrl-C (py-pde returns it
    with status ``interrupted``) is not a result: it raises ``KeyboardInterrupt`` here, after
    the rows finished before it went to ``on_row``.
    """
    scenes = list(scenes)
    if workers is not None and workers < 1:
        raise InputError(f"workers = {workers}: must be at least 1 (1 runs the scenes one after the other here)")
    rows: list[dict | None] = [None] * len(scenes)

    def deliver(index, row):
        if isinstance(row, dict) and row.get("status") == "interrupted":
            # py-pde's controller swallows Ctrl-C and returns the run so far: stop the sweep instead of
            # storing a half run as if it were finished (and going on to the next scene)
            raise KeyboardInterrupt
        rows[index] = row
        if on_row is not None:
            on_row(index, row)

    if not scenes:
        return []
    if scheduler is not None:
        _run_dask(scenes, func, scheduler, deliver)
        return rows
    workers = min(workers or os.cpu_count() or 1, len(scenes))
    if workers == 1:
        for index, scene in enumerate(scenes):
            deliver(index, _call(func, scene))
        return rows
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # Ctrl-C reaches every process of the terminal: the workers ignore it and this process decides
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_ignore_sigint)
    try:
        futures = {pool.submit(_call, func, scene): index for index, scene in enumerate(scenes)}
        for future in as_completed(futures):  # as they finish, so that each row is stored at once
            deliver(futures[future], future.result())
    except BaseException:
        # Ctrl-C or a failure to store a row: stop now, not after the runs under way and queued
        # (their rows could not be stored any more); the pool has no public way to stop its
        # workers before Python 3.14, hence its private process table
        processes = list((getattr(pool, "_processes", None) or {}).values())  # shutdown forgets them
        pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        raise
    pool.shutdown()
    return rows


def _ignore_sigint() -> None:
    """Initializer of the sweep's worker processes (see :func:`run_sweep`)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_dask(scenes, func, scheduler, deliver):
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        # input errors (one line, exit 2), not run failures: the user asked for a scheduler this set-up cannot reach
        raise InputError(
            '--scheduler: a Dask scheduler needs dask.distributed: pip install "heaptransient[dask]"'
        ) from None
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler, timeout=20) if own else scheduler
    except (OSError, TimeoutError, ValueError) as err:
        raise InputError(
            f"--scheduler {scheduler!r}: cannot connect to the Dask scheduler ({err}); "
            "check the address, or leave --scheduler out for local processes"
        ) from None
    futures = []
    try:
        futures = client.map(_call, [func] * len(scenes), scenes, pure=False)
        index = {future.key: i for i, future in enumerate(futures)}
        for future in as_completed(futures):  # as they finish, so that each row is stored at once
            deliver(index[future.key], future.result())
    except BaseException:
        if futures:
            client.cancel(futures)  # a client the caller owns must not keep computing for nobody
        raise
    finally:
        if own:
            client.close()


def write_csv(rows, path, columns=None):
    """Write ``rows`` (dicts) as one CSV table to a path (atomically) or an open text file; returns the path (or file).

    Columns are :data:`SUMMARY_COLUMNS` (or ``columns``) then any others the rows have; missing
    values are empty (:func:`heaptransient.tools.tables.write_table`).
    """
    rows = list(rows)
    columns = list(columns or SUMMARY_COLUMNS)
    for row in rows:
        columns += [k for k in row if k not in columns]
    return write_table(rows, path, columns)


def read_csv(path):
    """The rows of a table written by :func:`write_csv`, values as strings (empty for None)."""
    with Path(path).open(newline="") as f:
        return list(csv.DictReader(f))


# ------------------------------------------------------- nothing is lost
class RunsInterrupted(KeyboardInterrupt):
    """Ctrl-C during many runs: ``stored`` of the ``total`` runs are kept in ``path``.

    The message says so and how to continue (``--resume``); the command line prints it
    as one line and exits 130.
    """

    def __init__(self, what: str, path: str | Path, stored: int, total: int):
        super().__init__(
            f"{what} interrupted: {stored} of {total} runs are stored in {path}; "
            "to continue, run the same command again with --resume"
        )
        self.path = Path(path)
        self.stored = stored
        self.total = total


def _check_flags(overwrite: bool, resume: bool) -> None:
    if overwrite and resume:
        raise InputError(
            "--overwrite and --resume exclude each other: --resume continues the stored runs, "
            "--overwrite starts again from nothing; give one of them"
        )


class SweepTable:
    """The CSV file of a sweep, checked before any run and written row by row as the runs finish.

    Parameters
    ----------
    path : the CSV file.
    scenes : the sweep; their names (scene labels) must be distinct.
    overwrite : replace an existing file (it is truncated when :meth:`run` starts).
    resume : keep the rows of an existing file and run only the scenes not in it. The file's
        header must be ``columns`` and each row's scene one of ``scenes``; a row a crash cut
        short is dropped. A missing file is started afresh. Rows of failed runs are results
        (status ``failed``) and are kept too: remove them from the file to run them again.
    columns : the table's columns (a row's other keys are not written).
    what : the option named in messages.

    Raises :class:`~heaptransient.errors.InputError` (one line, before any computing) if the
    file cannot be written, exists without ``overwrite``/``resume`` (the message says when
    ``--resume`` would continue it), or is not a partial table of this sweep.
    """

    def __init__(
        self,
        path: str | Path,
        scenes: Iterable[Scene],
        *,
        overwrite: bool = False,
        resume: bool = False,
        columns: Sequence[str] = SUMMARY_COLUMNS,
        what: str = "--out",
    ):
        _check_flags(overwrite, resume)
        self.path = Path(path)
        self.scenes = list(scenes)
        self.columns = list(columns)
        self.what = what
        labels = [s.name for s in self.scenes]
        twice = sorted({label for label in labels if labels.count(label) > 1})
        if twice:
            # rows are matched to scenes by label: two scenes of one name could not be told apart
            raise InputError(f"the sweep has more than one scene named {twice[0]!r}: give each value of an axis once")
        check_writable_file(self.path, what)
        self.done: dict[str, dict[str, str]] = {}
        """Rows kept from the existing file (``resume``), by scene label, values as strings."""
        if self.path.exists():
            if resume:
                self.done = self._stored_rows()
            else:
                refuse_existing_file(self.path, overwrite=overwrite, what=what, hint=self._hint())
        self.computed = 0
        """Rows computed by :meth:`run` so far."""

    def _stored_rows(self) -> dict[str, dict[str, str]]:
        """The rows in the file, by scene label; InputError unless it is a partial table of this sweep."""
        try:
            text = self.path.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as err:
            raise RunFileError(
                self.path, f"cannot be read as a CSV table ({err}); give another --out, or --overwrite to replace it"
            ) from None
        if not text.endswith("\n"):
            text = text[: text.rfind("\n") + 1]  # a row cut short by a crash: its run is done again
        if not text.strip():
            return {}  # the sweep stopped before its header was written
        try:
            table = list(csv.reader(io.StringIO(text, newline="")))
        except csv.Error as err:
            raise RunFileError(
                self.path, f"is not a CSV table ({err}); give another --out, or --overwrite to replace it"
            ) from None
        header, reader = table[0], table[1:]
        if header != self.columns:
            raise InputError(
                f"{self.what} {self.path}: its columns ({', '.join(header[:4])}, …) are not those of a sweep table, "
                "so --resume cannot continue it; give a new file, or --overwrite to replace it"
            )
        labels = {s.name for s in self.scenes}
        done: dict[str, dict[str, str]] = {}
        for line, cells in enumerate(reader, start=2):
            if len(cells) != len(self.columns):
                raise RunFileError(
                    self.path,
                    f"line {line} has {len(cells)} cells, the header {len(self.columns)}; "
                    "the file is damaged: give a new --out, or --overwrite to replace it",
                )
            row = dict(zip(self.columns, cells))
            label = row["scene"]
            if label not in labels:
                raise InputError(
                    f"{self.what} {self.path}: holds the row of scene {label!r}, which is not in this sweep "
                    "(another sweep's table?); give a new file, or --overwrite to replace it"
                )
            if label in done:
                raise RunFileError(
                    self.path,
                    f"holds scene {label!r} twice (line {line} again); "
                    "remove one, or give --overwrite to replace the file",
                )
            done[label] = row
        return done

    def _hint(self) -> str:
        """What the existing file holds, for the refusal message."""
        try:
            done = self._stored_rows()
        except InputError:
            return ""  # not this sweep's table: nothing to continue
        if len(done) < len(self.scenes):
            return f"it holds {len(done)} of the {len(self.scenes)} rows of this sweep: continue it with --resume"
        return "it holds this sweep's complete table"

    def run(
        self, func: Callable[[Scene], dict] = summary_row, *, scheduler: Any = None, workers: int | None = None
    ) -> list[dict]:
        """Run the scenes not in the file yet, append each row as it finishes; the rows in scene order.

        At the start the file is (re)written atomically with the header and the kept rows;
        at the end with all rows in scene order. Ctrl-C raises :class:`RunsInterrupted`; the
        rows finished until then stay in the file.
        """
        todo = [s for s in self.scenes if s.name not in self.done]
        new: dict[str, dict] = {}
        # the kept rows only: a row a crash cut short must not have the next one appended to it
        with AppendOnlyFile(self.path, csv_text(self.done.values(), self.columns)) as table:

            def store(index, row):
                table.append(csv_text([row], self.columns, header=False))  # on disk before the next run
                new[todo[index].name] = row
                self.computed += 1

            try:
                run_sweep(todo, func, scheduler=scheduler, workers=workers, on_row=store)
            except KeyboardInterrupt:
                raise RunsInterrupted("sweep", self.path, len(self.done) + self.computed, len(self.scenes)) from None
        rows = [new[s.name] if s.name in new else self.done[s.name] for s in self.scenes]
        # deterministic final table: scene order, whatever order the runs finished in
        atomic_write_text(self.path, csv_text(rows, self.columns))
        return rows


class RunLog:
    """Per-run results of a long command, one JSON line each, appended and flushed as the runs finish.

    The file (``DIR/progress.jsonl``) starts with a header line: which command wrote it
    and the settings its results depend on. Every other line is ``{"key": ..., "value": ...}``.
    :meth:`prepare` checks the output directory before any computing; :meth:`append` stores
    one result and returns it as a later :meth:`prepare` with ``resume`` will read it (so a
    continued command computes with exactly what an uninterrupted one had); :meth:`finish`
    removes the file once the command's own outputs are written.
    """

    NAME = "progress.jsonl"

    def __init__(self, path: Path, header: dict, records: dict[str, Any]):
        self.path = path
        self.header = header
        self.records = records
        """The stored results, by key (those of an earlier, interrupted call with ``resume``)."""
        self._fh = None

    @classmethod
    def prepare(
        cls,
        out_dir: str | Path,
        header: dict,
        *,
        overwrite: bool = False,
        resume: bool = False,
        command: str,
        what: str = "--out",
        is_run: Callable[[str], bool] = lambda key: True,
    ) -> RunLog:
        """Check ``out_dir`` and read the stored results; nothing is written yet.

        Without ``overwrite`` or ``resume`` a non-empty ``out_dir`` is refused (the message
        points to ``--resume`` when it holds an interrupted ``command``, counting the records
        whose key ``is_run``). With ``resume`` the stored results are read: the header must
        equal ``header``; an ``out_dir`` that holds files but no run log is refused (nothing
        to continue; its files would be replaced).
        """
        _check_flags(overwrite, resume)
        out = check_writable_dir(out_dir, what)
        path = out / cls.NAME
        header = json.loads(dumps(header, strict=False))  # as it reads back
        header = {"command": command, **header}
        if not resume:
            hint = ""
            if path.is_file():
                try:
                    n = sum(map(is_run, cls._read(path, header, what)[1]))
                    hint = (
                        f"it holds {n} finished run{'' if n == 1 else 's'} of an interrupted {command}: "
                        "continue them with --resume"
                    )
                except InputError:
                    hint = f"it holds an interrupted {command} with other settings"
            refuse_existing_dir(out, overwrite=overwrite, what=what, hint=hint)
            return cls(path, header, {})
        if path.is_file():
            _, records = cls._read(path, header, what)
            return cls(path, header, records)
        if out.is_dir() and not is_empty_dir(out):
            raise InputError(
                f"{what} {out}: holds no interrupted {command} to continue (no {cls.NAME}); "
                "give a new directory, or --overwrite to replace its files"
            )
        return cls(path, header, {})

    @staticmethod
    def _read(path: Path, header: dict, what: str) -> tuple[dict, dict[str, Any]]:
        try:
            lines = path.read_text(encoding="utf-8").split("\n")
        except (OSError, UnicodeDecodeError) as err:
            raise RunFileError(path, f"cannot be read ({err}); give --overwrite to start again") from None
        complete = lines[:-1]  # text after the last newline is a line a crash cut short: dropped
        if not complete:
            return header, {}
        records: dict[str, Any] = {}
        try:
            stored = json.loads(complete[0])
            for line in complete[1:]:
                record = json.loads(line)
                records[record["key"]] = record["value"]
        except (ValueError, KeyError, TypeError):
            raise RunFileError(
                path, "is damaged (not one JSON record a line); give --overwrite to start again"
            ) from None
        if stored != header:
            differ = sorted(k for k in set(stored) | set(header) if stored.get(k) != header.get(k))
            raise InputError(
                f"{what} {path.parent}: its {path.name} was written with other settings ({', '.join(differ)}: "
                f"{', '.join(f'{stored.get(k)!r} not {header.get(k)!r}' for k in differ)}), so --resume cannot "
                "continue it; give a new directory, or --overwrite to start again"
            )
        return stored, records

    def open(self) -> None:
        """Create the directory and (re)write the file with the header and the stored results."""
        # rewritten, not appended to: a line a crash cut short must not have the next record glued to it
        lines = [dumps(self.header, strict=False)] + [self._line(k, v) for k, v in self.records.items()]
        self._fh = AppendOnlyFile(self.path, "".join(line + "\n" for line in lines))

    @staticmethod
    def _line(key: str, value: Any) -> str:
        return dumps({"key": key, "value": value}, strict=False)  # NaN and inf as JSON5 tokens: they read back

    def append(self, key: str, value: Any) -> Any:
        """Store ``value`` under ``key`` (on disk before this returns); returns it as read back from the file."""
        if self._fh is None:
            self.open()
        line = self._line(key, value)
        self._fh.append(line + "\n")
        stored = json.loads(line)["value"]
        self.records[key] = stored
        return stored

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def finish(self) -> None:
        """The command's outputs are written: the run log is not needed any more."""
        self.close()
        self.path.unlink(missing_ok=True)
