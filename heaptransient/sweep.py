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

A tidy table (:func:`sweep`, ``heaptransient sweep``): one row per run, each swept key
its own column holding the scene's value of it (``width``, ``flux``, ``cells``, … so that
``pandas.DataFrame.pivot`` works; ``width`` and ``bottom`` are the summary's columns of
those names, a swept ``t_end`` is ``t_end_axis`` since ``t_end`` is when the run ended),
then :data:`SUMMARY_COLUMNS` and :data:`EXTRA_COLUMNS` (the summary's values, in the
paper's units) and their SI twins (:func:`heaptransient.theory.si.si_summary`, the
unit in the name: ``h_m``, ``v_surf_m_per_s``, ``v_surf_cf_m_per_s``). A failed run's
row has its swept keys and scene columns too, its results empty.

On request the final profiles are one xarray Dataset along the swept axes
(:func:`profiles_dataset`). Grids differ with width (the column's depth follows the
yield depth), so the profiles are kept exactly as computed on a ragged ``cell``
dimension: ``u(*axes, cell)`` with a per-run depth coordinate ``z(*axes, cell)``, padded
with NaN where a run has fewer cells (a sweep over ``cells``, a failed run). No
interpolation: ``ds.u.sel(width=57, flux=31.5).plot(y="z")`` draws the run's own
profile. Beside them every numeric column of the table is a variable along the axes.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple, cast

from heaptransient.config.scene import FEED_OVERRIDES, OVERRIDES, Scene
from heaptransient.theory.si import KINDS, SUMMARY_KINDS, Scales, si_summary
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
"""The columns a sweep's table had before it was tidy (all kept, in this order, after the swept keys)."""

EXTRA_COLUMNS = (
    "kinetic_energy",
    "residual",
    "accel_depth",
    "surface_acceleration",
    "newton_iterations",
)
"""The summary's other scalars (``Result.summary()``), after :data:`SUMMARY_COLUMNS`."""

SI_COLUMNS = (
    "grain_diameter_m",
    "gravity_m_per_s2",
    "grain_density_kg_per_m3",
    "width_m",
    "bottom_m",
    "v_surf_m_per_s",
    "q_m2_per_s",
    "h_m",
    "v_surf_cf_m_per_s",
    "q_cf_m2_per_s",
    "h_cf_m",
    "mass_flow_kg_per_s",
    "kinetic_energy_J_per_m2",
    "accel_depth_m",
    "surface_acceleration_m_per_s2",
    "t_steady_s",
    "t_arrest_s",
    "t_accel_s",
    "t_end_s",
)
"""The SI twins of the summary's values (:func:`heaptransient.theory.si.si_summary`), last in a table."""

SECTION_COLUMNS = ("model", "wall", "v_wall", "h_wall", "h_yield", "h_yield_wall", "wall_share")
"""A section sweep's columns (``model=section``), after :data:`EXTRA_COLUMNS`: the wall values, the yield surface."""

SECTION_SI_COLUMNS = ("v_wall_m_per_s", "h_wall_m")
"""Their SI twins, after :data:`SI_COLUMNS`."""

NONLOCAL_COLUMNS = ("surface_shear_rate", "creep_length", "max_fluidity")
"""A non-local sweep's columns (``rheology=nonlocal``, column or section), after the section's: what only that law has."""

NONLOCAL_SI_COLUMNS = ("surface_shear_rate_per_s", "creep_length_m", "max_fluidity_per_s")
"""Their SI twins, last."""

_CF_SI = {"v_surf_cf_m_per_s": "v_surf_m_per_s", "q_cf_m2_per_s": "q_m2_per_s"}  # closed_form's SI keys


def expand(base: Scene | None = None, **axes: Any) -> list[Scene]:
    """Scenes for every combination of the override lists: ``expand(width=[19, 57], flux=[1, 31.5])``.

    Values are anything :meth:`Scene.with_overrides` takes (numbers or strings);
    each scene is named ``<base>[key=value,...]``.
    """
    base = base if base is not None else Scene(name="sweep")
    scenes = []
    for overrides in points(axes):
        label = ",".join(f"{k}={v}" for k, v in overrides.items())
        scenes.append(base.with_overrides(name=f"{base.name}[{label}]" if label else base.name, **overrides))
    return scenes


def points(axes: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The overrides of each scene of :func:`expand`, in its order (the last key varies fastest)."""
    keys = list(axes)
    lists = [v if isinstance(v, (list, tuple)) else [v] for v in axes.values()]
    return [dict(zip(keys, values)) for values in itertools.product(*lists)]


def axis_column(key: str) -> str:
    """The table column of the swept ``key``: the key itself, but ``t_end_axis`` (``t_end`` is when the run ended)."""
    return f"{key}_axis" if key in _RESULT_NAMES else key


_RESULT_NAMES = {"t_end"}  # override keys that name a result column of another meaning


def axis_value(scene: Scene, key: str, given: Any) -> Any:
    """The value of the swept ``key`` in ``scene`` (as the scene holds it: ``"19"`` -> 19.0), ``given`` as a number for a dimensional key."""
    if key in OVERRIDES:
        section, name = OVERRIDES[key]
        value = getattr(getattr(scene, section), name)
    elif key in FEED_OVERRIDES:
        value = None if scene.feed is None else getattr(scene.feed, FEED_OVERRIDES[key])
    else:  # DIMENSIONAL: width_cm, flux_m2s, mass_flow (the scene holds the converted value)
        value = None if str(given).strip().lower() in ("none", "null", "off") else float(given)
    if isinstance(value, (list, tuple)):
        value = ",".join(map(str, value))  # a table of the feed: one cell
    return value


def table_columns(keys: Sequence[str] = (), section: bool = False, nonlocal_law: bool = False) -> list[str]:
    """The columns of a sweep's table over ``keys``: ``scene``, the swept keys, the summary, its SI twins.

    ``section``: a sweep with a ``model=section`` scene has :data:`SECTION_COLUMNS` and :data:`SECTION_SI_COLUMNS` too;
    ``nonlocal_law``: one with a ``rheology=nonlocal`` scene :data:`NONLOCAL_COLUMNS` and :data:`NONLOCAL_SI_COLUMNS`.
    """
    axes = [axis_column(k) for k in keys if axis_column(k) not in SUMMARY_COLUMNS]
    more = [c for c in SECTION_COLUMNS if c not in axes] if section else []  # a swept model or wall: its axis column
    more += list(NONLOCAL_COLUMNS) if nonlocal_law else []
    more_si = (*(SECTION_SI_COLUMNS if section else ()), *(NONLOCAL_SI_COLUMNS if nonlocal_law else ()))
    return ["scene", *axes, *SUMMARY_COLUMNS[1:], *EXTRA_COLUMNS, *more, *SI_COLUMNS, *more_si]


def scene_columns(scene: Scene) -> dict[str, Any]:
    """The table columns that come from the scene alone (a failed run's row has them too)."""
    return {
        "scene": scene.name,
        "width": scene.channel.width,
        "bottom": scene.bottom.depth,
        # a fed scene is driven by its feed (its drive is unused): report the feed at t = 0
        "flux_in": scene.drive.flux if scene.feed is None else scene.feed.flux,
        "angle_in": scene.drive.angle if scene.feed is None else None,
    }


def tidy_row(scene: Scene, overrides: Mapping[str, Any], row: Mapping[str, Any]) -> dict[str, Any]:
    """``row`` with the swept keys of ``overrides`` (:func:`axis_value`) and the scene's columns, for every row."""
    axes = {axis_column(k): axis_value(scene, k, v) for k, v in overrides.items()}
    return {**scene_columns(scene), **axes, **row}


def summary_row(scene: Scene) -> dict[str, Any]:
    """Simulate ``scene`` and return its summary as one flat row (:func:`flat_summary`)."""
    from heaptransient.run.simulation import simulate

    return flat_summary(simulate(scene).summary(), scene)


def profile_row(scene: Scene) -> dict[str, Any]:
    """:func:`summary_row` plus the final profile: ``z`` (cell centres) and ``u`` (u* at ``t_end``), as lists."""
    from heaptransient.run.simulation import simulate

    result = simulate(scene)
    row = flat_summary(result.summary(), scene)
    row["z"], row["u"] = [float(v) for v in result.z], [float(v) for v in result.u[-1]]
    return row


def flat_summary(s: Mapping[str, Any], scene: Scene) -> dict[str, Any]:
    """One row of scalars from ``Result.summary()`` ``s``: the values of :data:`SUMMARY_COLUMNS`, :data:`EXTRA_COLUMNS` and :data:`SI_COLUMNS`.

    A section's (``s["model"] == "section"``) also :data:`SECTION_COLUMNS` and :data:`SECTION_SI_COLUMNS`;
    its ``h_cf`` is the closed form's depth by the section's velocity criterion (``closed_form.h_velocity``,
    what its ``h`` and ``err_h`` compare with) and it has no ``err_profile``. A non-local run's
    (``s["rheology"]["law"] == "nonlocal"``) also :data:`NONLOCAL_COLUMNS` and :data:`NONLOCAL_SI_COLUMNS`.
    """
    cf, err = s["closed_form"], s["errors"]
    pile = s["regime"] == "pile"
    section = s.get("model") == "section"
    row = {
        **scene_columns(scene),
        "status": s["status"],
        "regime": s["regime"],
        "theta_deg": s["theta_deg"],
        "tan_theta": math.tan(math.radians(s["theta_deg"])),
        "v_surf": s["v_surf"],
        "q": s["q"],
        "h": s["h"],
        "v_surf_cf": cf["v_surf"],
        "q_cf": cf["q"],
        "h_cf": cf["h_velocity"] if section else cf["yield_depth"] if pile else cf["h"],
        "err_v_surf": err["v_surf"],
        "err_q": err["q"],
        "err_h": err["h"],
        "err_profile": err.get("profile"),
        "t_steady": s["t_steady"],
        "t_arrest": s["t_arrest"],
        "t_accel": s["t_accel"],
        "t_end": s["t_end"],
        "steps": s["solver"]["steps"],
        "rejected": s["solver"]["rejected"],
        "wall_time_s": s["wall_time_s"],
        "error": None,
        **{key: s.get(key) for key in EXTRA_COLUMNS if key != "newton_iterations"},
        "newton_iterations": s["solver"].get("newton_iterations"),
    }
    si = si_summary(s, scene.material)
    si_cf = si.get("closed_form", {})
    if section:
        row |= {key: s["energy"][key] if key == "wall_share" else s.get(key) for key in SECTION_COLUMNS}
    nonlocal_law = (s.get("rheology") or {}).get("law") == "nonlocal"
    if nonlocal_law:
        row |= {key: s.get(key) for key in NONLOCAL_COLUMNS}
    for key in SI_COLUMNS + (SECTION_SI_COLUMNS if section else ()) + (NONLOCAL_SI_COLUMNS if nonlocal_law else ()):
        if key == "h_cf_m":
            row[key] = si_cf.get("h_velocity_m" if section else "yield_depth_m" if pile else "h_m")
        elif key in _CF_SI:
            row[key] = si_cf.get(_CF_SI[key])
        else:
            row[key] = si.get(key)
    return row


def _call(func: Callable[[Scene], dict], scene: Scene) -> dict:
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
    delivered = cast("list[dict]", rows)  # what is returned: every index is delivered first (or this raises)

    def deliver(index: int, row: dict) -> None:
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
        return delivered
    workers = min(workers or os.cpu_count() or 1, len(scenes))
    if workers == 1:
        for index, scene in enumerate(scenes):
            deliver(index, _call(func, scene))
        return delivered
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
    return delivered


def _ignore_sigint() -> None:
    """Initializer of the sweep's worker processes (see :func:`run_sweep`)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_dask(
    scenes: list[Scene], func: Callable[[Scene], dict], scheduler: Any, deliver: Callable[[int, dict], None]
) -> None:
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
    futures: list[Any] = []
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


def write_csv(rows: Iterable[Mapping[str, Any]], path: Any, columns: Sequence[str] | None = None) -> Any:
    """Write ``rows`` (dicts) as one CSV table to a path (atomically) or an open text file; returns the path (or file).

    Columns are :data:`SUMMARY_COLUMNS` (or ``columns``) then any others the rows have; missing
    values are empty (:func:`heaptransient.tools.tables.write_table`).
    """
    rows = list(rows)
    columns = list(columns or SUMMARY_COLUMNS)
    for row in rows:
        columns += [k for k in row if k not in columns]
    return write_table(rows, path, columns)


def read_csv(path: str | Path) -> list[dict[str, str]]:
    """The rows of a table written by :func:`write_csv`, values as strings (empty for None)."""
    with Path(path).open(newline="") as f:
        return list(csv.DictReader(f))


# ------------------------------------------------------- nothing is lost
class RunsInterrupted(KeyboardInterrupt):
    """Ctrl-C during many runs: ``stored`` of the ``total`` runs are kept in ``path``.

    The message says so and how to continue (``--resume``); the command line prints it
    as one line and exits 130.
    """

    def __init__(self, what: str, path: str | Path, stored: int, total: int) -> None:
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
    overrides : the swept overrides of each scene (:func:`points`); each row is then made tidy
        (:func:`tidy_row`) before it is stored.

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
        overrides: Sequence[Mapping[str, Any]] | None = None,
    ) -> None:
        _check_flags(overwrite, resume)
        self.path = Path(path)
        self.scenes = list(scenes)
        self.overrides = None if overrides is None else list(overrides)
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

    def forget(self, labels: Iterable[str]) -> None:
        """Run the scenes of ``labels`` again although the file holds their rows (call before :meth:`run`)."""
        for label in labels:
            self.done.pop(label, None)

    def run(
        self,
        func: Callable[[Scene], dict] = summary_row,
        *,
        scheduler: Any = None,
        workers: int | None = None,
        on_row: Callable[[Scene, dict], None] | None = None,
    ) -> list[dict]:
        """Run the scenes not in the file yet, append each row as it finishes; the rows in scene order.

        At the start the file is (re)written atomically with the header and the kept rows;
        at the end with all rows in scene order. Ctrl-C raises :class:`RunsInterrupted`; the
        rows finished until then stay in the file. ``on_row(scene, row)`` is called after a
        row is stored (the row with all of ``func``'s keys).
        """
        todo = [s for s in self.scenes if s.name not in self.done]
        given = {s.name: o for s, o in zip(self.scenes, self.overrides)} if self.overrides is not None else None
        new: dict[str, dict] = {}
        # the kept rows only: a row a crash cut short must not have the next one appended to it
        with AppendOnlyFile(self.path, csv_text(self.done.values(), self.columns)) as table:

            def store(index: int, row: dict) -> None:
                scene = todo[index]
                if given is not None:
                    row = tidy_row(scene, given[scene.name], row)
                table.append(csv_text([row], self.columns, header=False))  # on disk before the next run
                new[scene.name] = row
                self.computed += 1
                if on_row is not None:
                    on_row(scene, row)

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

    def __init__(self, path: Path, header: dict, records: dict[str, Any]) -> None:
        self.path = path
        self.header = header
        self.records = records
        """The stored results, by key (those of an earlier, interrupted call with ``resume``)."""
        self._fh: AppendOnlyFile | None = None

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
        assert self._fh is not None  # opened above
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


# ------------------------------------------------------- the tidy sweep
class SweepResult(NamedTuple):
    """What :func:`sweep` returns: the tidy table and, when asked for, the final profiles."""

    table: Any  # pandas.DataFrame, one row per run
    profiles: Any  # xarray.Dataset along the swept axes, or None
    kept: int = 0  # rows kept from the file (resume), not run again


def sweep(
    base: Scene | None,
    axes: Mapping[str, Any],
    *,
    out: str | Path | None = None,
    profiles: bool | str | Path = False,
    overwrite: bool = False,
    resume: bool = False,
    scheduler: Any = None,
    workers: int | None = None,
) -> SweepResult:
    """Run the cartesian product of ``axes`` over ``base`` (:func:`expand`); the tidy table and the profiles.

    Parameters
    ----------
    out : the CSV file of the table (:class:`SweepTable`: checked before the first run, a row
        appended as each run finishes, never replaced without ``overwrite``, continued with
        ``resume``); None keeps the table in memory only.
    profiles : True for the final profiles as an :class:`xarray.Dataset` (:func:`profiles_dataset`; with
        ``resume`` every scene is then run again, there being no store of profiles),
        a path to also write it there as netCDF-4 (``--profiles FILE.nc``: refused if it exists,
        unless ``overwrite`` or ``resume``). With a path, each finished run's profile is kept at
        once in ``FILE.nc.partial.jsonl`` (removed when the file is written), so that ``resume``
        runs only the scenes that have no row or no stored profile.

    Returns a :class:`SweepResult`: ``table`` is the :class:`pandas.DataFrame` of the rows as
    the CSV holds them (module docstring), in scene order; ``profiles`` the Dataset or None.
    Raises :class:`~heaptransient.errors.InputError` before any run for bad axes or paths,
    :class:`RunsInterrupted` on Ctrl-C.
    """
    _check_flags(overwrite, resume)
    if resume and out is None:
        raise InputError("--resume continues the table in --out FILE: give --out")
    base = base if base is not None else Scene(name="sweep")
    given = points(axes)
    scenes = expand(base, **axes)  # bad names and values fail here, before any run
    labels = [s.name for s in scenes]
    twice = sorted({label for label in labels if labels.count(label) > 1})
    if twice:
        raise InputError(f"the sweep has more than one scene named {twice[0]!r}: give each value of an axis once")
    section = any(s.numerics.model == "section" for s in scenes)
    if section and profiles is not False:
        raise InputError(
            "--profiles keeps each run's final profile u(z); a section run's final state is the field u(y, z): "
            "drop --profiles (the table has the section's values; its fields: heaptransient run model=section … --out DIR)"
        )
    columns = table_columns(list(axes), section, any(s.rheology.nonlocal_law for s in scenes))
    func = profile_row if profiles is not False else summary_row
    store = None if profiles is False or profiles is True else _ProfileStore(Path(profiles), labels, overwrite, resume)
    kept: dict[str, dict] = {} if store is None else dict(store.records)
    if out is None:
        rows = run_sweep(scenes, func, scheduler=scheduler, workers=workers)
        rows = [tidy_row(s, o, r) for s, o, r in zip(scenes, given, rows)]
    else:
        table = SweepTable(out, scenes, overwrite=overwrite, resume=resume, columns=columns, overrides=given)
        if func is profile_row:
            table.forget([label for label in labels if label not in kept])  # its profile is not stored: run it again
        if store is not None:
            store.open()

        def keep(scene: Scene, row: dict) -> None:
            if "u" in row:
                value = {"z": row["z"], "u": row["u"]}
                kept[scene.name] = value if store is None else store.append(scene.name, value)

        try:
            rows = table.run(func, scheduler=scheduler, workers=workers, on_row=keep)
        finally:
            if store is not None:
                store.close()
    for row in rows:
        if row.get("scene") in kept:
            row.update(kept[row["scene"]])
    frame = _frame(rows, columns)
    reused = 0 if out is None else len(table.done)
    if profiles is False:
        return SweepResult(frame, None, reused)
    dataset = profiles_dataset(frame, rows, axes, base)
    if store is not None:
        _write_netcdf(dataset, store.target)
        store.finish()
    return SweepResult(frame, dataset, reused)


def _frame(rows: Iterable[Mapping[str, Any]], columns: Sequence[str]) -> Any:
    """The table as pandas reads its CSV (so that the returned and the written table are one)."""
    import pandas as pd

    return pd.read_csv(io.StringIO(csv_text(rows, columns)))


class _ProfileStore(RunLog):
    """``FILE.nc.partial.jsonl``: the final profile of each finished run of ``sweep --profiles FILE.nc``."""

    def __init__(self, target: Path, labels: list[str], overwrite: bool, resume: bool) -> None:
        check_writable_file(target, "--profiles")
        if target.exists() and not (overwrite or resume):
            refuse_existing_file(target, overwrite=False, what="--profiles")
        path = target.with_name(target.name + ".partial.jsonl")
        header = json.loads(dumps({"command": "sweep --profiles", "scenes": labels}, strict=False))
        records = self._read(path, header, "--profiles")[1] if resume and path.is_file() else {}
        super().__init__(path, header, records)
        self.target = target


def profiles_dataset(table: Any, rows: Sequence[Mapping[str, Any]], axes: Mapping[str, Any], base: Scene) -> Any:
    """The final profiles and the table's numbers as one :class:`xarray.Dataset` along the swept axes.

    ``table`` and ``rows`` are in the order of :func:`expand` (a cartesian product, the last
    key fastest), so row ``i`` sits at ``numpy.unravel_index(i, shape)``. Dimensions: the
    swept keys (named by their table columns, :func:`axis_column`), each with the scene's
    values of it as coordinate (None as NaN on a numeric axis), and ``cell``. Variables:
    ``u(*axes, cell)`` (u* at each run's end, in √(gd)) on the coordinate ``z(*axes, cell)``
    (each run's cell centres, depth in d, positive down), NaN beyond a run's cells;
    ``n_cells(*axes)`` the number of cells of each run; ``scene``, ``status`` and ``regime``
    as text and every numeric column of ``table`` along the axes. Units and long names as
    in ``states.nc`` (:mod:`heaptransient.output.layout`): CF's ``units = "1"`` with the
    paper's ``unit``, the SI one and, unless the grains are swept, ``si_per_unit``; the SI
    columns carry their SI ``units``.
    """
    import numpy as np
    import xarray as xr

    from heaptransient import __version__
    from heaptransient.output.files import FORMAT_VERSION
    from heaptransient.output.layout import CONVENTIONS, QUANTITIES, unit_attrs

    keys = [axis_column(k) for k in axes]
    shape = tuple(len(v) if isinstance(v, (list, tuple)) else 1 for v in axes.values())
    swept_grains = bool({"d_mm", "rho_s"} & set(axes))  # then the SI scale differs from run to run
    scales = Scales.of(base.material)

    def attrs_of(column: str) -> dict[str, Any]:
        """Long name and units of a column: its kind by name (``_cf`` a closed form, a unit suffix SI)."""
        name = column.removesuffix("_axis")
        if name in _SI_UNITS:
            return {"long_name": name, "units": _SI_UNITS[name]}
        si = next((k for k in sorted(KINDS.values(), key=lambda k: -len(k.suffix)) if name.endswith(k.suffix)), None)
        if si is not None and name in SI_COLUMNS:
            return {"long_name": name, "units": si.si_unit}
        plain = name.removesuffix("_cf")
        kind = _COLUMN_KINDS.get(plain)
        long_name = QUANTITIES.get(plain, (name, None))[0] + (" (closed form)" if name.endswith("_cf") else "")
        unit = unit_attrs(kind, scales)
        if swept_grains:
            unit.pop("si_per_unit", None)
        return {"long_name": long_name, **unit}

    def grid(values: Any) -> Any:
        return np.asarray(values).reshape(shape)

    cells = max((len(r["u"]) for r in rows if "u" in r), default=0)
    z, u = np.full((len(rows), cells), np.nan), np.full((len(rows), cells), np.nan)
    count = np.zeros(len(rows), dtype=np.int64)
    for i, row in enumerate(rows):
        if "u" in row:
            n = count[i] = len(row["u"])
            z[i, :n], u[i, :n] = row["z"], row["u"]
    dims = (*keys, "cell")
    variables: dict[str, Any] = {
        "u": (dims, u.reshape(*shape, cells), {**attrs_of("u"), "long_name": "downslope velocity u* at the run's end"}),
        "n_cells": (
            keys,
            grid(count),
            {"long_name": "number of cells of the run (the rest of cell is NaN)", "units": "1"},
        ),
    }
    for column in table.columns:
        values = table[column].to_numpy()
        if column in keys:
            continue
        if values.dtype.kind in "fiub":
            variables[column] = (keys, grid(values.astype(float)), attrs_of(column))
        elif column in ("scene", "status", "regime", "error"):
            text = ["" if isinstance(v, float) else str(v) for v in values]  # pandas reads an empty cell as NaN
            variables[column] = (keys, grid(np.array(text, dtype=str)), {"long_name": column})
    coords: dict[str, Any] = {
        "z": (
            dims,
            z.reshape(*shape, cells),
            {**attrs_of("z"), "long_name": "depth below the free surface z* of the cell centres", "positive": "down"},
        )
    }
    for axis, column in enumerate(keys):
        along = grid(table[column].to_numpy())[tuple(slice(None) if a == axis else 0 for a in range(len(keys)))]
        if along.dtype == object:
            along = np.array(["" if isinstance(v, float) else str(v) for v in along], dtype=str)
        coords[column] = (
            (column,),
            along,
            {**attrs_of(column), "long_name": f"swept scene field {column.removesuffix('_axis')}"},
        )
    attrs = {
        "Conventions": CONVENTIONS,
        "title": f"heaptransient sweep of {base.name} over {', '.join(axes)}: final profiles and summaries",
        "source": f"heaptransient {__version__}",
        "heaptransient_format_version": FORMAT_VERSION,
        "swept_axes": ",".join(keys),
        "base_scene": dumps(base.to_dict(), strict=False),
    }
    if not swept_grains:
        attrs.update(grain_diameter_m=scales.d, gravity_m_per_s2=scales.gravity, grain_density_kg_per_m3=scales.rho_s)
    return xr.Dataset(variables, coords=coords, attrs=attrs)


_COLUMN_KINDS = {
    **SUMMARY_KINDS,
    "z": "length",
    "u": "velocity",
    "flux_in": "flux",
    "flux": "flux",
    "grid_depth": "length",
}
"""The kind (:data:`heaptransient.theory.si.KINDS`) of the table's dimensional columns in the paper's units."""

_SI_UNITS = {"mass_flow_kg_per_s": "kg s-1", "grain_density_kg_per_m3": "kg m-3", "wall_time_s": "s"}
"""The UDUNITS of the columns in SI that are not of a kind of :data:`heaptransient.theory.si.KINDS`."""


def _write_netcdf(dataset: Any, path: Path) -> Path:
    """``dataset`` as the netCDF-4 file ``path``, atomically, with the writer of ``states.nc``.

    :func:`heaptransient.output.netcdf.write_layout` writes the layout h5netcdf writes, in
    a tenth of the time ``Dataset.to_netcdf`` takes for the ~50 variables of a sweep (0.19 s
    against 1.5 s for 3 × 3 runs); text as variable-length strings, and CF's
    ``coordinates = "z"`` on the variables along ``cell``, so that xarray reads ``z`` back
    as a coordinate.
    """
    import h5py
    import numpy as np

    from heaptransient.output.layout import Layout, Variable
    from heaptransient.output.netcdf import write_layout

    def variable(name: str, extra: dict[str, Any]) -> Variable:
        data = dataset[name].values
        if data.dtype.kind in "UO":
            data = np.array(data.astype(str).tolist(), dtype=h5py.string_dtype())
        return Variable(dataset[name].dims, data, {**dataset[name].attrs, **extra})

    coords = {name: variable(name, {}) for name in dataset.coords}
    variables = {
        name: variable(name, {"coordinates": "z"} if "cell" in dataset[name].dims else {}) for name in dataset.data_vars
    }
    return write_layout(path, Layout(dict(dataset.sizes), coords, variables, dict(dataset.attrs)))
