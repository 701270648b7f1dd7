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
"""

from __future__ import annotations

import csv
import itertools
import math
import os
from pathlib import Path

from .scene import Scene

SUMMARY_COLUMNS = (
    "scene", "status", "regime", "width", "bottom", "flux_in", "angle_in", "theta_deg", "tan_theta",
    "v_surf", "q", "h", "v_surf_cf", "q_cf", "h_cf", "err_v_surf", "err_q", "err_h", "err_profile",
    "t_steady", "t_arrest", "t_accel", "t_end", "steps", "rejected", "wall_time_s", "error",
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
    from .simulation import simulate

    return flat_summary(simulate(scene).summary(), scene)


def flat_summary(s, scene):
    """One row of scalars from ``Result.summary()``."""
    cf, err = s["closed_form"], s["errors"]
    return {
        "scene": scene.name, "status": s["status"], "regime": s["regime"], "width": scene.width,
        "bottom": scene.bottom.depth,
        # a fed scene is driven by its feed (its drive is unused): report the feed at t = 0
        "flux_in": scene.drive.flux if scene.feed is None else scene.feed.flux,
        "angle_in": scene.drive.angle if scene.feed is None else None,
        "theta_deg": s["theta_deg"], "tan_theta": math.tan(math.radians(s["theta_deg"])),
        "v_surf": s["v_surf"], "q": s["q"], "h": s["h"],
        "v_surf_cf": cf["v_surf"], "q_cf": cf["q"], "h_cf": cf["yield_depth"] if s["regime"] == "pile" else cf["h"],
        "err_v_surf": err["v_surf"], "err_q": err["q"], "err_h": err["h"], "err_profile": err["profile"],
        "t_steady": s["t_steady"], "t_arrest": s["t_arrest"], "t_accel": s["t_accel"], "t_end": s["t_end"],
        "steps": s["solver"]["steps"], "rejected": s["solver"]["rejected"], "wall_time_s": s["wall_time_s"],
        "error": None,
    }


def _call(func, scene):
    """``func(scene)``, or a ``failed`` row saying why (runs in the worker)."""
    try:
        return func(scene)
    except Exception as err:  # noqa: BLE001  (reported in the table, not lost)
        return {"scene": getattr(scene, "name", str(scene)), "status": "failed",
                "error": f"{type(err).__name__}: {err}".splitlines()[0]}


def run_sweep(scenes, func=summary_row, *, scheduler=None, workers=None):
    """``[func(scene) for scene in scenes]``, in parallel; see the module docstring.

    Parameters
    ----------
    func : a module-level function of one :class:`Scene` (it is sent to the workers by reference).
    scheduler : Dask scheduler address or ``dask.distributed.Client``; ``None`` for local processes.
    workers : number of local processes (default: the number of cores); 1 runs serially here.
    """
    scenes = list(scenes)
    if scheduler is not None:
        return _run_dask(scenes, func, scheduler)
    workers = min(workers or os.cpu_count() or 1, max(1, len(scenes)))
    if workers == 1:
        return [_call(func, scene) for scene in scenes]
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(_call, itertools.repeat(func), scenes))


def _run_dask(scenes, func, scheduler):
    try:
        from dask.distributed import Client
    except ImportError as err:
        raise RuntimeError('a Dask scheduler needs dask.distributed: pip install "heaptransient[dask]"') from err
    own = not isinstance(scheduler, Client)
    try:
        client = Client(scheduler, timeout=20) if own else scheduler
    except (OSError, TimeoutError, ValueError) as err:
        raise RuntimeError(f"scheduler {scheduler!r}: cannot connect to the Dask scheduler ({err})") from None
    try:
        futures = client.map(_call, [func] * len(scenes), scenes, pure=False)
        return client.gather(futures)
    finally:
        if own:
            client.close()


def write_csv(rows, path, columns=None):
    """Write ``rows`` (dicts) as one CSV table to a path or an open text file; returns the path (or file).

    Columns are :data:`SUMMARY_COLUMNS` then any others the rows have; missing values are empty.
    """
    columns = list(columns or SUMMARY_COLUMNS)
    for row in rows:
        columns += [k for k in row if k not in columns]

    def write(f):
        writer = csv.DictWriter(f, fieldnames=columns, restval="")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if row.get(k) is None else row.get(k)) for k in columns})

    if hasattr(path, "write"):
        write(path)
        return path
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        write(f)
    return path


def read_csv(path):
    """The rows of a table written by :func:`write_csv`, values as strings (empty for None)."""
    with Path(path).open(newline="") as f:
        return list(csv.DictReader(f))
