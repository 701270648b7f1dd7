"""The checkpoint of a fed run: everything :func:`~heaptransient.run.fed_simulation.simulate_fed` needs to go on.

A fed run carries more than its velocity profile: the surface variable and the
outflux (the state vector y), the phase it is in (and, for a pile on an incline,
the plane state it nucleated from, which rebuilds the pile's geometry), the events
seen so far, the phase monitor's memory, the step counters and the solver's step
state (the next step size and the cached rate of the last step). A snapshot of all
of that is taken at every stored time and written (at most every 0.5 s, and at
every stop: :class:`heaptransient.output.rundir.Throttle`) — arrays in ``.npz``, the rest
as JSON inside it (floats round-trip exactly) — through a temporary file that is
renamed, so a kill leaves the previous or the new checkpoint, never half of one.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from heaptransient.errors import RunFileError
from heaptransient.output.rundir import REMAKE, read_npz, save_npz_atomically

_ARRAYS = ("y", "plane_y")
_SOLVER_ARRAYS = ("y", "f")
_HISTORY = ("history_t", "history_residual")


def write(path, snapshot):
    """Write ``snapshot`` (from ``simulate_fed(checkpoint=…)``) to ``path`` atomically."""
    arrays = {name: np.asarray(snapshot[name]) for name in _ARRAYS if snapshot[name] is not None}
    info = dict(snapshot["info"])
    for name in _HISTORY:
        arrays["info_" + name] = np.asarray(info.pop(name), dtype=float)
    solver = snapshot["solver_state"]
    if solver is not None:
        solver = dict(solver)
        for name in _SOLVER_ARRAYS:
            arrays["solver_" + name] = np.asarray(solver.pop(name))
    rest = {k: v for k, v in snapshot.items() if k not in (*_ARRAYS, "info", "solver_state")}
    rest.update(info=info, solver_state=solver)
    arrays["meta"] = np.array(json.dumps(rest))
    save_npz_atomically(path, **arrays)


_LAYOUT = {
    "meta": "text",
    "y": "vector",
    "plane_y": "vector?",
    "info_history_t": "vector",
    "info_history_residual": "vector",
    "solver_y": "vector?",
    "solver_f": "vector?",
}
# what the loop takes over from the snapshot (fed_simulation.simulate_fed), by JSON kind; "?": may be null
_META = {
    "t": "number",
    "mass0": "number",
    "dt": "number",
    "phase": "object?",
    "events": "object",
    "phases": "array",
    "notes": "array",
    "monitor": "object",
    "info": "object",
    "solver_state": "object?",
}
_INFO_COUNTS = ("steps", "rejected", "newton_failures", "newton_iterations", "rhs_evaluations", "dt_max_accepted")
_KINDS = {"number": (int, float), "object": dict, "array": list}


def read(path: str | Path) -> dict:
    """The snapshot written by :func:`write` (without the history, which the run directory holds).

    Read by :func:`heaptransient.output.rundir.read_npz` (never unpickled) and checked:
    the arrays y (finite), the history and, with a solver state, its y and f; the
    JSON ``meta`` an object with what the loop takes over (time, phase, events,
    counters, monitor, solver state) of the right kinds. Anything else raises one
    :class:`~heaptransient.errors.RunFileError` naming the file.
    """
    path = Path(path)
    ck = read_npz(path, _LAYOUT, "fed checkpoint")
    damaged = f"it is damaged, or not the checkpoint of a fed heaptransient run; {REMAKE}"
    try:
        snapshot = json.loads(str(ck["meta"]))
    except (ValueError, RecursionError):
        raise RunFileError(path, f"its array 'meta' is not JSON text: {damaged}") from None
    if not isinstance(snapshot, dict):
        raise RunFileError(path, f"its array 'meta' is not a JSON object: {damaged}")
    for key, spec in _META.items():
        value, kind = snapshot.get(key), _KINDS[spec.rstrip("?")]
        fits = isinstance(value, kind) and not isinstance(value, bool) or (value is None and spec.endswith("?"))
        if key not in snapshot or not fits:
            raise RunFileError(path, f"its meta field {key!r} is missing or not a JSON {spec.rstrip('?')}: {damaged}")
    info = snapshot["info"]
    if not all(isinstance(info.get(k), (int, float)) and not isinstance(info.get(k), bool) for k in _INFO_COUNTS):
        raise RunFileError(
            path, f"its meta field 'info' lacks the step counters ({', '.join(_INFO_COUNTS)}): {damaged}"
        )
    if not {"flowed", "ratio"} <= snapshot["monitor"].keys():
        raise RunFileError(path, f"its meta field 'monitor' lacks 'flowed' and 'ratio': {damaged}")
    if not math.isfinite(snapshot["t"]) or snapshot["t"] < 0 or ck["y"].size == 0 or not np.all(np.isfinite(ck["y"])):
        raise RunFileError(path, f"its time or its state y is not finite: {damaged}")
    for name in _ARRAYS:
        snapshot[name] = ck.get(name)
    for name in _HISTORY:
        snapshot["info"][name] = ck["info_" + name].tolist()
    if snapshot["solver_state"] is not None:
        for name in _SOLVER_ARRAYS:
            if "solver_" + name not in ck:
                raise RunFileError(path, f"has a solver state without its array 'solver_{name}': {damaged}")
            snapshot["solver_state"][name] = ck["solver_" + name]
    return snapshot
