"""``checkpoint.npz``: everything a run needs to go on, one format for fixed and fed runs.

A checkpoint is a *snapshot*: a dict of JSON values and 1-D arrays, taken at a stored
time (or at the step boundary a stop ended at). What it holds depends on the run's
kind, ``"fixed"`` (a surface that does not move) or ``"fed"`` (the surface and the
outflux are unknowns too):

``fixed``
    ``t``; the profile ``u`` (a section's field u(y, z) flat) and, of a non-local run
    (``rheology=nonlocal``), its fluidity profile ``g``; ``solver_state``: None (stored before the first step) or
    ``{"t", "dt_next"}`` (after a stop between two attempts of the step from t, with ``rejection``
    = [t, the attempts rejected]) and, in the exact-yield mode, the previous increment ``du``
    with its step ``dt_prev``; with a step state, the event monitor's memory ``monitor``
    (``peak``, ``t_arrest``, ``accel``, ``t_accel``: a checkpoint without it — format 0, or
    written before 2026-12-16 — starts a new monitor from the stored state) — so that a
    resumed run takes exactly the steps the uninterrupted one takes and sees the same events;
``fed``
    ``t``; the state vector ``y`` (u, surface, outflux); the phase, the plane state
    ``plane_y`` a pile nucleated from, the events, phases and notes so far, the phase
    monitor's memory, the step counters ``info`` (with the residual history) and the
    solver's step state (``y``, the cached rate ``f``, ``dt_next`` …).

Format 1 (:data:`~heaptransient.output.files.FORMAT_VERSION`) stores the snapshot as
``.npz`` entries: ``format_version``; ``meta``, JSON text of
``{"kind", "snapshot", "arrays"}`` — the snapshot without its arrays, and the dotted
path of each array (``"solver_state.y"``) with how it is given back (``"array"``, or
``"list"`` for a list of floats such as the residual history, stored as an array
because JSON of 10⁵ floats costs 0.1 s per checkpoint); and one entry per array under
its dotted path. JSON floats round-trip exactly (``repr``), non-finite ones as
``Infinity`` / ``NaN``: the JSON of the snapshot is written by ``json`` directly, not
:func:`heaptransient.tools.jsonio.jsonable`, which would turn ``inf`` into a string.

Format 0 — the checkpoints of heaptransient up to 622578a, without a version — is read
too: a fixed run's arrays ``t, u, dt_next, du, dt_prev`` (NaN ``dt_next``: no step yet;
an empty ``du``: none), a fed run's ``meta`` JSON with the arrays ``y``, ``plane_y``,
``info_history_t``, ``info_history_residual``, ``solver_y``, ``solver_f``.

Writes go through a temporary file that is renamed
(:func:`~heaptransient.output.files.save_npz_atomically`): a kill leaves the previous or
the new checkpoint, never half of one. Reads go through
:func:`~heaptransient.output.files.read_npz` (never unpickled) and check what the run
takes over; anything else raises one :class:`~heaptransient.errors.RunFileError`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from heaptransient.errors import RunFileError
from heaptransient.output.files import (
    FORMAT_VERSION,
    NOT_OURS,
    REMAKE,
    SCENE,
    check_format_version,
    is_number,
    read_npz,
    save_npz_atomically,
)

KINDS = ("fixed", "fed")
"""The kinds of run: a fixed surface (no feed), a fed one (the surface moves)."""


def write_checkpoint(path: str | Path, kind: str, snapshot: dict[str, Any]) -> None:
    """Write the ``snapshot`` of a run of ``kind`` to ``path`` atomically, in the current format."""
    arrays: dict[str, np.ndarray] = {}
    given_as: dict[str, str] = {}

    def strip(node: dict[str, Any], prefix: str) -> dict[str, Any]:
        rest = {}
        for key, value in node.items():
            name = prefix + key
            if isinstance(value, np.ndarray):
                arrays[name], given_as[name] = value, "array"
            elif isinstance(value, list) and value and all(isinstance(v, float) for v in value):
                arrays[name], given_as[name] = np.asarray(value, dtype=float), "list"
            elif isinstance(value, dict):
                rest[key] = strip(value, name + ".")
            else:
                rest[key] = value
        return rest

    meta = {"kind": kind, "snapshot": strip(snapshot, ""), "arrays": given_as}
    save_npz_atomically(path, format_version=np.array(FORMAT_VERSION), meta=np.array(json.dumps(meta)), **arrays)


def read_checkpoint(path: str | Path, kind: str) -> dict[str, Any]:
    """The snapshot in the checkpoint of a run of ``kind``, checked (module docstring); any format this reads.

    A file of a newer format says to upgrade heaptransient; the checkpoint of the other
    kind of run says the files are of different runs; a damaged or foreign one says so.
    """
    path = Path(path)
    what = "fed checkpoint" if kind == "fed" else "checkpoint"
    head = read_npz(path, {"format_version": "scalar?"}, what)
    version = check_format_version(path, head.get("format_version"), what)
    snapshot = _read_format_0(path, kind, what) if version == 0 else _read_format_1(path, kind, what)
    (_check_fed if kind == "fed" else _check_fixed)(path, snapshot)
    return snapshot


def _read_format_1(path: Path, kind: str, what: str) -> dict[str, Any]:
    damaged = f"{NOT_OURS} {what}; {REMAKE}"
    text = str(read_npz(path, {"format_version": "scalar", "meta": "text"}, what)["meta"])
    try:
        meta = json.loads(text)
    except (ValueError, RecursionError):
        raise RunFileError(path, f"its array 'meta' is not JSON text: {damaged}") from None
    if not (
        isinstance(meta, dict)
        and isinstance(meta.get("snapshot"), dict)
        and isinstance(meta.get("arrays"), dict)
        and all(isinstance(k, str) and v in ("array", "list") for k, v in meta["arrays"].items())
    ):
        raise RunFileError(path, f"its array 'meta' is not an object with a snapshot and its arrays: {damaged}")
    if meta.get("kind") != kind:
        stored = meta.get("kind")
        theirs = f"a {stored} run" if stored in KINDS else f"a run of kind {stored!r}"
        raise RunFileError(
            path,
            f"holds the checkpoint of {theirs}, where the scene in {SCENE} makes a {kind} run "
            f"({'with' if kind == 'fed' else 'without'} a feed): the files are of different runs; {REMAKE}",
        )
    arrays = read_npz(path, dict.fromkeys(meta["arrays"], "vector"), what)
    snapshot = meta["snapshot"]
    for name, given_as in meta["arrays"].items():
        *parents, key = name.split(".")
        node = snapshot
        for parent in parents:
            node = node.get(parent) if isinstance(node, dict) else None
        if not isinstance(node, dict):
            raise RunFileError(path, f"its array {name!r} has no place in its snapshot: {damaged}")
        node[key] = arrays[name].tolist() if given_as == "list" else arrays[name]
    return snapshot


# ------------------------------------------------------------------ format 0
_FIXED_0 = {"t": "scalar", "u": "vector", "dt_next": "scalar", "du": "vector", "dt_prev": "scalar?"}
_FED_0 = {
    "meta": "text",
    "y": "vector",
    "plane_y": "vector?",
    "info_history_t": "vector",
    "info_history_residual": "vector",
    "solver_y": "vector?",
    "solver_f": "vector?",
}


def _read_format_0(path: Path, kind: str, what: str) -> dict[str, Any]:
    """The snapshot of an unversioned checkpoint (heaptransient up to 622578a), in the layout of format 1."""
    if kind == "fixed":
        ck = read_npz(path, _FIXED_0, what)
        t = float(ck["t"])
        state: dict[str, Any] = {"t": t, "dt_next": float(ck["dt_next"])}  # a NaN dt_next: no step yet
        if ck["du"].size:  # an empty du: no previous increment
            state.update(du=ck["du"], dt_prev=float(ck["dt_prev"]) if "dt_prev" in ck else None)
        return {"t": t, "u": ck["u"], "solver_state": state}
    ck = read_npz(path, _FED_0, what)
    damaged = f"it is damaged, or not the checkpoint of a fed heaptransient run; {REMAKE}"
    try:
        snapshot = json.loads(str(ck["meta"]))
    except (ValueError, RecursionError):
        raise RunFileError(path, f"its array 'meta' is not JSON text: {damaged}") from None
    if not isinstance(snapshot, dict):
        raise RunFileError(path, f"its array 'meta' is not a JSON object: {damaged}")
    snapshot["y"], snapshot["plane_y"] = ck["y"], ck.get("plane_y")
    if isinstance(snapshot.get("info"), dict):
        for name in ("history_t", "history_residual"):
            snapshot["info"][name] = ck["info_" + name].tolist()
    if isinstance(snapshot.get("solver_state"), dict):
        for name in ("y", "f"):
            if "solver_" + name not in ck:
                raise RunFileError(path, f"has a solver state without its array 'solver_{name}': {damaged}")
            snapshot["solver_state"][name] = ck["solver_" + name]
    return snapshot


# ------------------------------------------------------- what a run takes over
def _check_fixed(path: Path, snap: dict[str, Any]) -> None:
    """A finite time ≥ 0, a finite profile u (and g of as many cells, if any), and a step state that fits it (or none).

    A step state whose ``dt_next`` is not finite was stored before the first step: it
    becomes None (the resumed run starts its step control afresh, as the first run did).
    """
    damaged = f"{NOT_OURS} checkpoint; {REMAKE}"
    t: Any = snap.get("t")
    u, state = snap.get("u"), snap.get("solver_state")
    if not is_number(t) or not math.isfinite(t) or t < 0:
        raise RunFileError(path, f"its time t = {t!r} is not a finite time ≥ 0: {damaged}")
    if not isinstance(u, np.ndarray) or u.size == 0 or not np.all(np.isfinite(u)):
        raise RunFileError(path, f"its profile u is empty or not finite: {damaged}")
    g = snap.get("g", u)  # a non-local run's fluidity, of as many cells
    if not isinstance(g, np.ndarray) or g.shape != u.shape or not np.all(np.isfinite(g)):
        raise RunFileError(path, f"its fluidity g is not a finite profile of the {u.size} cells of u: {damaged}")
    if state is not None and not (isinstance(state, dict) and is_number(state.get("dt_next"))):
        raise RunFileError(path, f"its solver state is not an object with a step dt_next: {damaged}")
    if state is not None and "du" in state:
        du = state["du"]
        if not isinstance(du, np.ndarray) or du.size != u.size or not is_number(state.get("dt_prev")):
            size = du.size if isinstance(du, np.ndarray) else "no"
            raise RunFileError(
                path,
                f"its increment du ({size} values, for {u.size} cells) or its step "
                f"dt_prev does not fit its profile: {damaged}",
            )
    monitor = snap.get("monitor")
    if monitor is not None and not (
        isinstance(monitor, dict)
        and is_number(monitor.get("peak"))
        and all(monitor.get(k) is None or is_number(monitor[k]) for k in ("t_arrest", "accel", "t_accel"))
    ):
        raise RunFileError(
            path, f"its event monitor's memory (peak, t_arrest, accel, t_accel) is not numbers: {damaged}"
        )
    _check_rejection(path, state, damaged)
    if state is not None and not math.isfinite(state["dt_next"]):
        snap["solver_state"] = None


def _check_rejection(path: Path, state: Any, damaged: str) -> None:
    """A step state's ``rejection``, if any: [the time of the step rejected, how often] (a stop between two attempts)."""
    rejection = state.get("rejection") if isinstance(state, dict) else None
    if rejection is None:
        return
    if not (
        isinstance(rejection, list)
        and len(rejection) == 2
        and is_number(rejection[0])
        and isinstance(rejection[1], int)
        and not isinstance(rejection[1], bool)
        and rejection[1] >= 1
    ):
        raise RunFileError(path, f"its solver state's rejection {rejection!r} is not [a time, a count ≥ 1]: {damaged}")


# what a fed run takes over from the snapshot (fed_simulation.simulate_fed), by JSON kind; "?": may be null
_FED_META = {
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
_JSON_TYPES: dict[str, type | tuple[type, ...]] = {"number": (int, float), "object": dict, "array": list}


def _check_fed(path: Path, snap: dict[str, Any]) -> None:
    """The loop's state of the right kinds: time, phase, events, counters, monitor, the finite y, the solver's arrays."""
    damaged = f"it is damaged, or not the checkpoint of a fed heaptransient run; {REMAKE}"
    for key, spec in _FED_META.items():
        value, kind = snap.get(key), _JSON_TYPES[spec.rstrip("?")]
        fits = isinstance(value, kind) and not isinstance(value, bool) or (value is None and spec.endswith("?"))
        if key not in snap or not fits:
            raise RunFileError(path, f"its meta field {key!r} is missing or not a JSON {spec.rstrip('?')}: {damaged}")
    info = snap["info"]
    if not all(is_number(info.get(k)) for k in _INFO_COUNTS) or not all(
        isinstance(info.get(k), list) for k in ("history_t", "history_residual")
    ):
        raise RunFileError(
            path, f"its meta field 'info' lacks the step counters ({', '.join(_INFO_COUNTS)}): {damaged}"
        )
    if not {"flowed", "ratio"} <= snap["monitor"].keys():
        raise RunFileError(path, f"its meta field 'monitor' lacks 'flowed' and 'ratio': {damaged}")
    y = snap.get("y")
    finite_y = isinstance(y, np.ndarray) and y.size > 0 and bool(np.all(np.isfinite(y)))
    if not math.isfinite(snap["t"]) or snap["t"] < 0 or not finite_y:
        raise RunFileError(path, f"its time or its state y is not finite: {damaged}")
    if not (snap.get("plane_y") is None or isinstance(snap["plane_y"], np.ndarray)):
        raise RunFileError(path, f"its plane state plane_y is not an array: {damaged}")
    solver = snap["solver_state"]
    if solver is not None and not (
        isinstance(solver.get("y"), np.ndarray) and (solver.get("f") is None or isinstance(solver["f"], np.ndarray))
    ):
        raise RunFileError(path, f"has a solver state without its arrays y and f: {damaged}")
    _check_rejection(path, solver, damaged)
