"""Every run file a command reads is checked on open (issue #12).

A damaged, truncated, empty or foreign ``states.h5``, ``checkpoint.npz``,
``scene.json``, ``summary.json`` or ``diagnostics.csv`` gives one RunFileError (the
API) or one line on stderr and exit 2 (the CLI) naming the file — never a
traceback, never numpy's invitation to unpickle, never "holds no stored states
yet" for a corrupt file — and a refused resume changes no file.
"""

from __future__ import annotations

import json
import pickle
import shutil

import h5py
import numpy as np
import pytest
from stop_runs import stop_after

from heaptransient.cli import main
from heaptransient.config.scene import Scene
from heaptransient.errors import InputError, RunFileError
from heaptransient.output import load_run
from heaptransient.rundirs import RunInterrupted, resume_run, run_to_directory

SCENE = dict(cells=40, t_end=20)
FED_SCENE = dict(feed=31.5, length=1000, initial_angle=24.5, cells=40, t_end=200)
RUN_FILES = ("states.h5", "checkpoint.npz", "scene.json", "summary.json", "diagnostics.csv")
READ_BY_LOAD = ("states.h5", "diagnostics.csv", "summary.json")  # load_run / animate; resume reads all five
PICKLE_INVITATION = ("allow_pickle", "pickle.load", "trust the file", "unsafely")


def _interrupted(scene, run, out, patch_target, method, after=10):
    """Run ``scene`` into ``out`` and stop it (as SIGTERM does) after the ``after``-th stored state."""
    with stop_after(patch_target, method, after), pytest.raises(RunInterrupted):
        run(scene, out, plots=False)
    return out


@pytest.fixture(scope="module")
def plain_run(tmp_path_factory):
    """An interrupted plain run: all five files, resumable."""
    from heaptransient.output.writer import CsvDiagnostics

    out = tmp_path_factory.mktemp("runs") / "plain"
    return _interrupted(Scene().with_overrides(**SCENE), run_to_directory, out, CsvDiagnostics, "handle")


@pytest.fixture(scope="module")
def fed_run(tmp_path_factory):
    """An interrupted fed run (its checkpoint is the fed kind, with JSON meta)."""
    from heaptransient.run.fed_simulation import FedRecorder

    out = tmp_path_factory.mktemp("runs") / "fed"
    return _interrupted(Scene().with_overrides(**FED_SCENE), run_to_directory, out, FedRecorder, "record")


@pytest.fixture
def run_copy(plain_run, tmp_path):
    d = tmp_path / "run"
    shutil.copytree(plain_run, d)
    return d


# ------------------------------------------------------------------ damages
def _zero(path):
    path.write_bytes(b"")


def _half(path):
    raw = path.read_bytes()
    path.write_bytes(raw[: len(raw) // 2])


def _garbage(path):
    path.write_bytes(np.random.default_rng(12).integers(0, 256, 4096, dtype=np.uint8).tobytes())


def _text(path):
    path.write_text("these are some notes, not a run file\nsecond line\n")


def _h5_without_datasets(path):
    with h5py.File(path, "w") as f:
        f.create_group("results")
        f["other"] = np.arange(3.0)


def _h5_wrong_shapes(path):
    with h5py.File(path, "w") as f:
        f["times"] = np.zeros((3, 2))
        f["data"] = np.zeros(3)


def _h5_without_depths(path):
    with h5py.File(path, "w") as f:  # py-pde's layout, but not heaptransient's attributes
        f["times"] = np.arange(3.0)
        f["data"] = np.zeros((3, 40))
        f.attrs["z"] = "not json ["


def _h5_closed_form_not_numbers(path):
    with h5py.File(path, "a") as f:
        f.attrs["closed_form"] = json.dumps({"regime": "pile", "yield_depth": "deep"})


def _h5_times_damaged(path):
    with h5py.File(path, "a") as f:
        f["times"][2] = np.nan


def _npz_missing_keys(path):
    np.savez(path, t=np.array(1.0))


def _npz_object_arrays(path):
    objects = np.array([{"x": 1}, None], dtype=object)  # np.savez pickles these
    np.savez(
        path, meta=objects, t=np.array(1.0), u=objects, dt_next=np.array(1.0), du=np.array([]), dt_prev=np.array(1.0)
    )


def _pickle_file(path):
    path.write_bytes(pickle.dumps({"t": 1.0, "u": [0.0] * 40}))


def _npy_file(path):
    with path.open("wb") as fh:
        np.save(fh, np.zeros(40))


def _npz_wrong_shapes(path):
    np.savez(
        path, t=np.array([1.0, 2.0]), u=np.zeros((2, 40)), dt_next=np.array(1.0), du=np.array([]), dt_prev=np.array(1.0)
    )


def _edit_npz(path, **changes):
    """Rewrite the archive with some arrays replaced: ``changes[key](old array) -> new array``."""
    with np.load(path) as ck:
        arrays = {k: ck[k] for k in ck}
    arrays.update({k: change(arrays.get(k)) for k, change in changes.items()})
    np.savez(path, **arrays)


def _npz_other_cells(path):
    _edit_npz(path, u=lambda u: np.zeros(17))


def _edit_snapshot(path, change):
    """Rewrite the JSON part of a checkpoint (format 1: ``meta`` = {kind, snapshot, arrays}) with ``change(snapshot)``."""

    def edit(meta):
        data = json.loads(str(meta))
        change(data["snapshot"])
        return np.array(json.dumps(data))

    _edit_npz(path, meta=edit)


def _npz_other_time(path):
    _edit_snapshot(path, lambda snap: snap.update(t=snap["t"] * 0.5 + 1e-9))  # not a stored time


def _json(value):
    def write(path):
        path.write_text(json.dumps(value))

    write.__name__ = f"_json_{type(value).__name__}"
    return write


def _scene_edit(**sections):
    def write(path):
        data = json.loads(path.read_text())
        data.update(sections)
        path.write_text(json.dumps(data))

    write.__name__ = "_scene_" + "_".join(f"{key}_{type(value).__name__}" for key, value in sections.items())
    return write


def _summary_status_not_text(path):
    data = json.loads(path.read_text())
    data["status"] = ["interrupted"]
    path.write_text(json.dumps(data))


def _csv_header_only(path):
    path.write_text(path.read_text().splitlines()[0] + "\n")


def _csv_foreign(path):
    path.write_text("a,b,c\n1,2,3\n")


def _csv_not_a_number(path):
    lines = path.read_text().splitlines(keepends=True)
    fields = lines[3].split(",")
    fields[1] = "0.1x7"
    lines[3] = ",".join(fields)
    path.write_text("".join(lines))


def _csv_short_row_inside(path):
    lines = path.read_text().splitlines(keepends=True)
    lines[3] = ",".join(lines[3].split(",")[:3]) + "\r\n"
    path.write_text("".join(lines), newline="")


def _csv_missing_column(path):
    rows = [line.rstrip("\r\n").split(",") for line in path.read_text().splitlines()]
    keep = [i for i, name in enumerate(rows[0]) if name != "q"]
    path.write_text("".join(",".join(row[i] for i in keep) + "\n" for row in rows))


GENERIC = [_zero, _half, _garbage, _text]
DAMAGES = {
    "states.h5": [
        *GENERIC,
        _h5_without_datasets,
        _h5_wrong_shapes,
        _h5_without_depths,
        _h5_closed_form_not_numbers,
        _h5_times_damaged,
        _npy_file,
    ],
    "checkpoint.npz": [
        *GENERIC,
        _npz_missing_keys,
        _npz_object_arrays,
        _pickle_file,
        _npy_file,
        _npz_wrong_shapes,
        _npz_other_cells,
        _npz_other_time,
    ],
    "scene.json": [
        *GENERIC,
        _json([1, 2, 3]),
        _json(3.5),
        _json("scene"),
        _json({"colour": "red"}),
        _scene_edit(material={"mu_s": -1.0}),
        _scene_edit(material=5),
        _scene_edit(feed=[1]),
        _scene_edit(name=7),
        _scene_edit(numerics={"cells": "many"}),
    ],
    "summary.json": [*GENERIC, _json([1]), _json(None), _summary_status_not_text],
    "diagnostics.csv": [
        *GENERIC,
        _csv_header_only,
        _csv_foreign,
        _csv_not_a_number,
        _csv_short_row_inside,
        _csv_missing_column,
    ],
}
CASES = [
    pytest.param(name, damage, id=f"{name}-{damage.__name__.strip('_')}")
    for name, damages in DAMAGES.items()
    for damage in damages
]
LOAD_CASES = [case for case in CASES if case.values[0] in READ_BY_LOAD]


def _snapshot(run_dir):
    return {p.name: p.read_bytes() for p in sorted(run_dir.iterdir()) if p.is_file()}


def _assert_names(err, run_dir, name):
    message = str(err)
    assert err.path == run_dir / name, message
    assert message.startswith(str(run_dir / name) + ":")
    assert "\n" not in message
    assert not any(text in message for text in PICKLE_INVITATION), message
    assert "no stored states yet" not in message  # that is said of an intact, empty storage only


def _assert_one_line(capsys, run_dir, name):
    err = capsys.readouterr().err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("heaptransient: error: ") and str(run_dir / name) in lines[0], err
    assert not any(text in err for text in PICKLE_INVITATION), err


# ------------------------------------------------------------------- the API
@pytest.mark.parametrize(("name", "damage"), LOAD_CASES)
def test_load_run_names_the_damaged_file(run_copy, name, damage):
    damage(run_copy / name)
    with pytest.raises(RunFileError) as info:
        load_run(run_copy)
    _assert_names(info.value, run_copy, name)


@pytest.mark.parametrize(("name", "damage"), CASES)
def test_resume_run_names_the_damaged_file_and_changes_nothing(run_copy, name, damage):
    damage(run_copy / name)
    before = _snapshot(run_copy)
    with pytest.raises(RunFileError) as info:
        resume_run(run_copy, plots=False)
    _assert_names(info.value, run_copy, name)
    assert _snapshot(run_copy) == before  # every file is checked before truncate_run cuts any


# ------------------------------------------------------------------- the CLI
@pytest.mark.parametrize(("name", "damage"), CASES)
def test_cli_resume_prints_one_line_naming_the_file(run_copy, capsys, name, damage):
    damage(run_copy / name)
    assert main(["run", "--resume", str(run_copy), "--no-plots"]) == 2
    _assert_one_line(capsys, run_copy, name)


@pytest.mark.parametrize(("name", "damage"), LOAD_CASES)
def test_cli_animate_prints_one_line_naming_the_file(run_copy, capsys, name, damage):
    damage(run_copy / name)
    assert main(["animate", str(run_copy), "--gif", "--frames", "3"]) == 2
    _assert_one_line(capsys, run_copy, name)
    assert not (run_copy / "animation.gif").exists()


# ------------------------------------------------------------ the fed checkpoint
def _meta_edit(change):
    def write(path):
        _edit_npz(path, meta=lambda meta: np.array(change(str(meta))))

    return write


def _fed_y_other_size(path):
    _edit_npz(path, y=lambda y: np.zeros(7))


def _drop_snapshot_key(key):
    def write(path):
        _edit_snapshot(path, lambda snap: snap.pop(key))

    return write


FED_DAMAGES = [
    pytest.param(_zero, id="zero"),
    pytest.param(_half, id="half"),
    pytest.param(_garbage, id="garbage"),
    pytest.param(_npz_missing_keys, id="missing-keys"),
    pytest.param(_npz_object_arrays, id="object-arrays"),
    pytest.param(_meta_edit(lambda text: text[: len(text) // 2]), id="meta-truncated"),
    pytest.param(_meta_edit(lambda text: "[1, 2]"), id="meta-not-an-object"),
    pytest.param(_drop_snapshot_key("phase"), id="meta-without-phase"),
    pytest.param(_drop_snapshot_key("monitor"), id="meta-without-monitor"),
    pytest.param(_fed_y_other_size, id="y-of-another-size"),
]


@pytest.mark.parametrize("damage", FED_DAMAGES)
def test_a_damaged_fed_checkpoint_is_named(fed_run, tmp_path, capsys, damage):
    d = tmp_path / "fed"
    shutil.copytree(fed_run, d)
    damage(d / "checkpoint.npz")
    before = _snapshot(d)
    with pytest.raises(RunFileError) as info:
        resume_run(d, plots=False)
    _assert_names(info.value, d, "checkpoint.npz")
    assert _snapshot(d) == before
    assert main(["run", "--resume", str(d), "--no-plots"]) == 2
    _assert_one_line(capsys, d, "checkpoint.npz")


# ------------------------------------------------------ never a pickle load
@pytest.mark.parametrize("damage", [_npz_object_arrays, _pickle_file, _garbage, _text])
def test_no_checkpoint_is_ever_unpickled_nor_invites_it(run_copy, monkeypatch, capsys, damage):
    def refuse(*args, **kwargs):
        raise AssertionError("a run file was unpickled")

    damage(run_copy / "checkpoint.npz")
    monkeypatch.setattr(pickle, "load", refuse)
    monkeypatch.setattr(pickle, "loads", refuse)
    with pytest.raises(RunFileError) as info:
        resume_run(run_copy, plots=False)
    assert not any(text in str(info.value) for text in PICKLE_INVITATION)
    assert main(["run", "--resume", str(run_copy), "--no-plots"]) == 2
    assert not any(text in capsys.readouterr().err for text in PICKLE_INVITATION)


# ----------------------------------------------------- empty is not corrupt
def test_an_intact_storage_without_states_says_so(run_copy):
    with h5py.File(run_copy / "states.h5", "a") as f:  # a run stopped before its first state
        for name in ("times", "data"):
            f[name].resize(0, axis=0)
        f.attrs["data_length"] = "0"
    with pytest.raises(RunFileError, match="holds no stored states yet") as info:
        load_run(run_copy)
    assert info.value.path == run_copy / "states.h5"


@pytest.mark.parametrize("damage", [_zero, _half, _garbage, _text])
def test_a_corrupt_storage_never_says_it_is_merely_empty(run_copy, damage):
    damage(run_copy / "states.h5")
    with pytest.raises(RunFileError) as info:
        load_run(run_copy)
    assert "no stored states" not in str(info.value)
    assert any(word in info.value.problem for word in ("empty (0 bytes)", "truncated", "not an HDF5 file"))


# ------------------------------------------------------ missing files, no run
@pytest.mark.parametrize("call", [load_run, lambda d: resume_run(d, plots=False)], ids=["load_run", "resume_run"])
def test_a_directory_that_is_no_run_is_said_to_be_none(tmp_path, call):
    (tmp_path / "notes.txt").write_text("hello")
    with pytest.raises(RunFileError, match="this is not a.* heaptransient run directory") as info:
        call(tmp_path)
    assert info.value.path == tmp_path
    with pytest.raises(RunFileError, match="no such directory"):
        call(tmp_path / "absent")


@pytest.mark.parametrize(
    ("name", "call"),
    [
        ("checkpoint.npz", "resume"),
        ("states.h5", "resume"),
        ("scene.json", "resume"),
        ("diagnostics.csv", "resume"),
        ("states.h5", "load"),
        ("diagnostics.csv", "load"),
    ],
)
def test_a_missing_file_is_named(run_copy, name, call):
    (run_copy / name).unlink()
    with pytest.raises(RunFileError, match="missing") as info:
        resume_run(run_copy, plots=False) if call == "resume" else load_run(run_copy)
    assert info.value.path == run_copy / name


def test_cli_resume_of_a_directory_that_is_no_run(tmp_path, capsys):
    assert main(["run", "--resume", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert "not an interrupted heaptransient run directory" in err


def test_a_finished_run_is_not_resumed(tmp_path):
    run_to_directory(Scene().with_overrides(width=19, flux=1, cells=40), tmp_path, plots=False)
    with pytest.raises(InputError, match="nothing to resume") as info:
        resume_run(tmp_path, plots=False)
    assert not isinstance(info.value, RunFileError)


# ----------------------------------------------- and intact files still work
def test_an_intact_copy_loads_and_resumes(run_copy):
    before = load_run(run_copy)
    assert len(before.times) == 10
    result, _ = resume_run(run_copy, plots=False)
    after = load_run(run_copy)
    np.testing.assert_array_equal(after.times, np.asarray(result.times))
    np.testing.assert_array_equal(after.u[:10], before.u)


@pytest.mark.parametrize("left", [0.0, np.nan])  # HDF5's fill value, or whatever the kill left in the slot
def test_a_state_cut_short_by_a_kill_is_dropped_not_refused(run_copy, left):
    """A SIGKILL inside the write of a state can leave the file grown by it with its time not written
    (tests/test_resume.py met it): the states before it are read, and the run resumes from its checkpoint."""
    before = load_run(run_copy)
    with h5py.File(run_copy / "states.h5", "a") as f:
        count = f["times"].shape[0]
        for name in ("times", "data"):
            f[name].resize(count + 1, axis=0)
        f["times"][count] = left
        if "data_length" in f.attrs:
            f.attrs["data_length"] = json.dumps(count + 1)
    np.testing.assert_array_equal(load_run(run_copy).times, before.times)
    result, _ = resume_run(run_copy, plots=False)
    after = load_run(run_copy)
    np.testing.assert_array_equal(after.times, np.asarray(result.times))
    np.testing.assert_array_equal(after.u[: len(before.times)], before.u)


def test_a_state_whose_time_is_damaged_before_the_last_is_refused(run_copy):
    with h5py.File(run_copy / "states.h5", "a") as f:
        f["times"][-2] = f["times"][-3]  # not increasing, one state before the last
    with pytest.raises(RunFileError, match="not finite and increasing"):
        load_run(run_copy)


def test_a_row_cut_short_by_a_kill_is_dropped_not_refused(run_copy):
    """A kill mid-write leaves a last line without its line end: the rows before it are read."""
    path = run_copy / "diagnostics.csv"
    text = path.read_text()
    path.write_text(text + "0.5,0.12", newline="")
    assert len(load_run(run_copy).times) == 10


@pytest.mark.parametrize(
    ("fields", "shape"), [(["u", "x"], (3, 2, 4)), (["u", "g"], (3, 3, 4)), ("u, g", (3, 2, 4))], ids=str
)
def test_stored_pairs_that_are_not_a_non_local_run_s_u_and_g_are_refused(tmp_path, fields, shape):
    """A states.h5 of 3-D data naming its fields must hold the pairs (u, g) of a non-local run."""
    from heaptransient.output.storage import read_states

    path = tmp_path / "states.h5"
    with h5py.File(path, "w") as f:
        f["times"], f["data"] = np.arange(3.0), np.zeros(shape)
        f.attrs["z"], f.attrs["fields"] = json.dumps([0.5, 1.5, 2.5, 3.5]), json.dumps(fields)
    with pytest.raises(RunFileError) as info:
        read_states(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message and "['u', 'g'] of a non-local run" in message


@pytest.mark.parametrize(
    ("attrs", "shape", "says"),
    [
        ({"fields": ["u", "g"]}, (3, 2, 2, 4), "positions 'y' of a section"),  # no y: not a section's pairs
        ({"fields": ["u", "g"], "model": "section", "y": [1.0, 2.0, 3.0]}, (3, 2, 2, 4), "positions 'y'"),
        ({"model": "section", "y": [1.0, 2.0]}, (3, 2, 2, 4), "non-local section's pairs (u, g) only"),
    ],
    ids=["pairs-without-y", "y-of-another-count", "4-D-without-fields"],
)
def test_4d_states_must_be_a_non_local_section_s_pairs(tmp_path, attrs, shape, says):
    """A states.h5 of 4-D data holds (u, g) on a section's (y, z): the fields named, the y positions one per column."""
    from heaptransient.output.storage import read_states

    path = tmp_path / "states.h5"
    with h5py.File(path, "w") as f:
        f["times"], f["data"] = np.arange(3.0), np.zeros(shape)
        f.attrs["z"] = json.dumps([0.5, 1.5, 2.5, 3.5])
        for key, value in attrs.items():
            f.attrs[key] = json.dumps(value)
    with pytest.raises(RunFileError) as info:
        read_states(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message and says in message


def test_a_non_local_section_s_pairs_are_read(tmp_path):
    from heaptransient.output.storage import read_states

    path = tmp_path / "states.h5"
    data = np.arange(48.0).reshape(3, 2, 2, 4)
    with h5py.File(path, "w") as f:
        f["times"], f["data"] = np.arange(3.0), data
        f.attrs["z"], f.attrs["y"] = json.dumps([0.5, 1.5, 2.5, 3.5]), json.dumps([1.0, 3.0])
        f.attrs["fields"], f.attrs["model"] = json.dumps(["u", "g"]), json.dumps("section")
    np.testing.assert_array_equal(read_states(path).u, data)
