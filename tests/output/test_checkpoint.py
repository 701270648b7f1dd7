"""One checkpoint format for fixed and fed runs (heaptransient.output.checkpoint).

A checkpoint reads back exactly what was written, a kill mid-write never leaves half
of one, the unversioned checkpoints of 622578a (both kinds, in their exact layout) read
as the same snapshots, and a newer format or the other kind of run is refused in one
line that says what to do.
"""

import json
import math

import numpy as np
import pytest

from heaptransient.errors import RunFileError
from heaptransient.output.checkpoint import read_checkpoint, write_checkpoint
from heaptransient.output.files import FORMAT_VERSION, save_npz_atomically


def _fed_snapshot(rng, *, stepped=True, pile=True):
    return {
        "t": 203742.36118240183,
        "y": rng.standard_normal(7),
        "mass0": 1.0 / 3.0,
        "phase": {"kind": "pile", "t_start": 0.1 + 0.2},
        "events": {"t_nucleation": math.pi, "t_accel": 0.0},
        "phases": [{"kind": "plane", "t_start": 0.0, "t_end": 2.5e-300}],
        "notes": ["θ passed θ2 — ünïcode"],
        "plane_y": rng.standard_normal(9) if pile else None,
        "dt": 1e-4,
        "info": {
            "steps": 12,
            "rejected": 1,
            "newton_failures": 0,
            "newton_iterations": 77,
            "rhs_evaluations": 99,
            "dt_max_accepted": 1.5e3,
            "method": "trbdf2",
            "history_t": list(rng.random(12)),
            "history_residual": list(rng.random(12)),
        },
        "monitor": {"flowed": True, "ratio": None},
        "solver_state": {
            "t": 203742.36118240183,
            "y": rng.standard_normal(7),
            "f": rng.standard_normal(7),
            "piece": 2,
            "dt_next": math.inf,
            "dt_last": 0.7,
        }
        if stepped
        else None,
    }


def _fixed_snapshot(rng, *, stepped=True, exact=True):
    u = rng.standard_normal(40)
    state = None
    if stepped:
        state = {"t": 0.1 + 0.2, "dt_next": 1e-3 / 3}
        if exact:
            state.update(du=rng.standard_normal(40), dt_prev=2.0 / 3.0)
    snapshot = {"t": 0.1 + 0.2, "u": u, "solver_state": state}
    if stepped:  # the event monitor's memory, with the step state
        snapshot["monitor"] = {"peak": 1.0 / 3.0, "t_arrest": None, "accel": -0.0, "t_accel": 2.5e-300}
    return snapshot


def _equal(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple, np.ndarray)) and not isinstance(a, str):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    return a == b and type(a) is type(b) or (isinstance(a, float) and float(b) == a)


SNAPSHOTS = [
    pytest.param("fed", dict(stepped=stepped, pile=pile), id=f"fed-stepped={stepped}-pile={pile}")
    for stepped in (True, False)
    for pile in (True, False)
] + [
    pytest.param("fixed", dict(stepped=stepped, exact=exact), id=f"fixed-stepped={stepped}-exact={exact}")
    for stepped, exact in ((True, True), (True, False), (False, False))
]


def _snapshot(kind, rng, **options):
    return (_fed_snapshot if kind == "fed" else _fixed_snapshot)(rng, **options)


@pytest.mark.parametrize(("kind", "options"), SNAPSHOTS)
def test_round_trip_is_exact(tmp_path, kind, options):
    snap = _snapshot(kind, np.random.default_rng(3), **options)
    write_checkpoint(tmp_path / "checkpoint.npz", kind, snap)
    assert _equal(read_checkpoint(tmp_path / "checkpoint.npz", kind), snap)


def test_the_layout_is_the_documented_one(tmp_path):
    """format_version, meta = {kind, snapshot without arrays, arrays by dotted path}, one entry per array."""
    snap = _fed_snapshot(np.random.default_rng(5))
    write_checkpoint(tmp_path / "c.npz", "fed", snap)
    with np.load(tmp_path / "c.npz", allow_pickle=False) as ck:
        names = set(ck.files)
        assert int(ck["format_version"]) == FORMAT_VERSION
        meta = json.loads(str(ck["meta"]))
        np.testing.assert_array_equal(ck["solver_state.f"], snap["solver_state"]["f"])
    arrays = {"y", "plane_y", "solver_state.y", "solver_state.f", "info.history_t", "info.history_residual"}
    assert names == {"format_version", "meta", *arrays}
    assert meta["kind"] == "fed" and set(meta["arrays"]) == arrays
    assert meta["arrays"]["info.history_t"] == "list" and meta["arrays"]["y"] == "array"
    assert "y" not in meta["snapshot"] and "f" not in meta["snapshot"]["solver_state"]
    assert meta["snapshot"]["solver_state"]["dt_next"] == math.inf  # JSON's Infinity, not jsonable's "inf"


def test_a_write_replaces_the_file_atomically(tmp_path, monkeypatch):
    """A failure while writing leaves the previous checkpoint intact."""
    path = tmp_path / "checkpoint.npz"
    rng = np.random.default_rng(4)
    first = _fed_snapshot(rng)
    write_checkpoint(path, "fed", first)

    def broken(file, **arrays):
        with open(file, "wb") as fh:
            fh.write(b"half a checkpoint")
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", broken)
    with pytest.raises(OSError, match="disk full"):
        write_checkpoint(path, "fed", _fed_snapshot(rng))
    monkeypatch.undo()
    assert _equal(read_checkpoint(path, "fed"), first)


# ------------------------------------------------------------- format 0 (622578a)
def write_fixed_0(path, t, u, solver_state):
    """The arrays of ``Checkpoint.handle`` at 622578a (heaptransient/output/rundir.py), written as it wrote them."""
    state = solver_state or {}
    du = state.get("du")
    arrays = {
        "t": float(t),
        "u": u.copy(),
        "dt_next": float(state.get("dt_next", math.nan)),
        "du": np.array([]) if du is None else np.array(du),
        "dt_prev": float(state.get("dt_prev") or math.nan),
    }
    save_npz_atomically(path, **arrays)


def write_fed_0(path, snapshot):
    """``fed_checkpoint.write`` of 622578a (heaptransient/output/fed_checkpoint.py), verbatim."""
    _ARRAYS = ("y", "plane_y")
    _SOLVER_ARRAYS = ("y", "f")
    _HISTORY = ("history_t", "history_residual")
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


def write_format_0(path, kind, snapshot):
    """``snapshot`` in the unversioned layout of 622578a."""
    if kind == "fed":
        write_fed_0(path, snapshot)
    else:
        write_fixed_0(path, snapshot["t"], snapshot["u"], snapshot["solver_state"])


@pytest.mark.parametrize(("kind", "options"), SNAPSHOTS)
def test_the_unversioned_format_of_622578a_reads_as_the_same_snapshot(tmp_path, kind, options):
    snap = _snapshot(kind, np.random.default_rng(6), **options)
    write_format_0(tmp_path / "old.npz", kind, snap)
    with np.load(tmp_path / "old.npz", allow_pickle=False) as ck:
        assert "format_version" not in ck.files  # it is the old layout
    if kind == "fixed":
        snap.pop("monitor", None)  # a fixed run's monitor memory is newer than that format
    assert _equal(read_checkpoint(tmp_path / "old.npz", kind), snap)


def test_an_unversioned_fixed_checkpoint_stored_before_the_first_step_has_no_step_state(tmp_path):
    """622578a wrote dt_next = NaN and an empty du before the first step: no step state, as it read it."""
    u = np.linspace(0.0, 1.0, 40)
    write_fixed_0(tmp_path / "old.npz", 0.0, u, None)
    back = read_checkpoint(tmp_path / "old.npz", "fixed")
    assert back["t"] == 0.0 and back["solver_state"] is None
    np.testing.assert_array_equal(back["u"], u)


# ------------------------------------------------------------------ refusals
def _one_line(err, path, *says):
    message = str(err)
    assert message.startswith(f"{path}: ") and "\n" not in message, message
    for text in says:
        assert text in message, message


def _set_version(path, version):
    with np.load(path, allow_pickle=False) as ck:
        arrays = {k: ck[k] for k in ck.files}
    arrays["format_version"] = np.array(version)
    np.savez(path, **arrays)


@pytest.mark.parametrize("kind", ["fixed", "fed"])
def test_a_newer_format_is_refused_saying_to_upgrade(tmp_path, kind):
    path = tmp_path / "checkpoint.npz"
    write_checkpoint(path, kind, _snapshot(kind, np.random.default_rng(7)))
    _set_version(path, FORMAT_VERSION + 1)
    with pytest.raises(RunFileError) as info:
        read_checkpoint(path, kind)
    _one_line(info.value, path, f"format {FORMAT_VERSION + 1}", "newer heaptransient", "upgrade heaptransient")


@pytest.mark.parametrize("version", [0, -1, 1.5])
def test_a_format_version_that_is_no_format_number_is_damage(tmp_path, version):
    path = tmp_path / "checkpoint.npz"
    write_checkpoint(path, "fixed", _fixed_snapshot(np.random.default_rng(8)))
    _set_version(path, version)
    with pytest.raises(RunFileError) as info:
        read_checkpoint(path, "fixed")
    _one_line(info.value, path, "format_version", "not a format number")


@pytest.mark.parametrize(("written", "read"), [("fixed", "fed"), ("fed", "fixed")])
def test_the_checkpoint_of_the_other_kind_of_run_is_of_different_runs(tmp_path, written, read):
    path = tmp_path / "checkpoint.npz"
    write_checkpoint(path, written, _snapshot(written, np.random.default_rng(9)))
    with pytest.raises(RunFileError) as info:
        read_checkpoint(path, read)
    _one_line(info.value, path, f"checkpoint of a {written} run", "different runs")


@pytest.mark.parametrize("memory", [{"peak": None}, {"peak": 1.0, "t_arrest": "soon"}, [1.0]])
def test_a_damaged_monitor_memory_is_refused_naming_it(tmp_path, memory):
    snap = _fixed_snapshot(np.random.default_rng(4))
    snap["monitor"] = memory
    write_checkpoint(tmp_path / "checkpoint.npz", "fixed", snap)
    with pytest.raises(RunFileError, match="event monitor"):
        read_checkpoint(tmp_path / "checkpoint.npz", "fixed")


def test_a_non_local_snapshot_keeps_its_fluidity_exactly(tmp_path):
    """rheology=nonlocal: the profiles u and g side by side, both read back bit for bit."""
    rng = np.random.default_rng(10)
    snap = {**_fixed_snapshot(rng), "g": rng.random(40)}
    write_checkpoint(tmp_path / "checkpoint.npz", "fixed", snap)
    assert _equal(read_checkpoint(tmp_path / "checkpoint.npz", "fixed"), snap)


@pytest.mark.parametrize("g", [np.ones(39), np.array([np.nan] * 40), [0.5] * 40], ids=["short", "nan", "list"])
def test_a_fluidity_that_does_not_fit_its_profile_is_refused_naming_it(tmp_path, g):
    path = tmp_path / "checkpoint.npz"
    snap = {**_fixed_snapshot(np.random.default_rng(11)), "g": g}
    write_checkpoint(path, "fixed", snap)
    with pytest.raises(RunFileError) as info:
        read_checkpoint(path, "fixed")
    _one_line(info.value, path, "fluidity g", "40 cells")


@pytest.mark.parametrize("kind", ["fixed", "fed"])
def test_a_stop_between_two_attempts_of_a_step_keeps_its_rejection_exactly(tmp_path, kind):
    snap = _snapshot(kind, np.random.default_rng(12))
    snap["solver_state"]["rejection"] = [snap["solver_state"]["t"], 2]
    write_checkpoint(tmp_path / "checkpoint.npz", kind, snap)
    assert _equal(read_checkpoint(tmp_path / "checkpoint.npz", kind), snap)


@pytest.mark.parametrize("kind", ["fixed", "fed"])
@pytest.mark.parametrize("rejection", [[1.0], [1.0, 0], [1.0, 1.5], ["t", 1], [1.0, True], {"t": 1.0}])
def test_a_damaged_rejection_is_refused_naming_it(tmp_path, kind, rejection):
    snap = _snapshot(kind, np.random.default_rng(13))
    snap["solver_state"]["rejection"] = rejection
    write_checkpoint(tmp_path / "checkpoint.npz", kind, snap)
    with pytest.raises(RunFileError, match="rejection"):
        read_checkpoint(tmp_path / "checkpoint.npz", kind)


def test_a_fixed_runs_snapshot_takes_the_rejection_the_solver_left():
    from types import SimpleNamespace

    from heaptransient.output.writer import fixed_snapshot

    eq = SimpleNamespace(solver_state={"t": 2.0, "dt_next": 1e-5, "rejection": [2.0, 1]}, monitor=None)
    assert fixed_snapshot(eq, np.ones(4), 2.0)["solver_state"] == {"t": 2.0, "dt_next": 1e-5, "rejection": [2.0, 1]}
    eq.solver_state = {"t": 2.0, "dt_next": 1e-5}  # no stop between attempts: none
    assert "rejection" not in fixed_snapshot(eq, np.ones(4), 2.0)["solver_state"]
