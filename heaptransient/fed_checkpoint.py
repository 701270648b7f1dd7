"""The checkpoint of a fed run: everything :func:`~heaptransient.fed_simulation.simulate_fed` needs to go on.

A fed run carries more than its velocity profile: the surface variable and the
outflux (the state vector y), the phase it is in (and, for a pile on an incline,
the plane state it nucleated from, which rebuilds the pile's geometry), the events
seen so far, the phase monitor's memory, the step counters and the solver's step
state (the next step size and the cached rate of the last step). A snapshot of all
of that is taken at every stored time and written (at most every 0.5 s, and at
every stop: :class:`heaptransient.output.Throttle`) — arrays in ``.npz``, the rest
as JSON inside it (floats round-trip exactly) — through a temporary file that is
renamed, so a kill leaves the previous or the new checkpoint, never half of one.
"""

from __future__ import annotations

import json

import numpy as np

from .output import save_npz_atomically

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


def read(path):
    """The snapshot written by :func:`write` (without the history, which the run directory holds)."""
    with np.load(path) as ck:
        snapshot = json.loads(str(ck["meta"]))
        for name in _ARRAYS:
            snapshot[name] = np.array(ck[name]) if name in ck else None
        for name in _HISTORY:
            snapshot["info"][name] = ck["info_" + name].tolist()
        if snapshot["solver_state"] is not None:
            for name in _SOLVER_ARRAYS:
                snapshot["solver_state"][name] = np.array(ck["solver_" + name])
    return snapshot
