"""Run directories carry their format version: the previous (unversioned) format is resumed, a newer one refused.

A run directory as heaptransient wrote it at 622578a — no ``format_version`` anywhere,
the checkpoint in its old layout — resumes and ends exactly as the uninterrupted run,
for a fixed and a fed scene. A file of a newer format is refused by every reader with
one line naming the file and saying to upgrade heaptransient; nothing is changed.
"""

from __future__ import annotations

import json
import shutil

import h5py
import numpy as np
import pytest
from stop_runs import stop_after
from test_checkpoint import write_format_0

from heaptransient.cli import main
from heaptransient.config.scene import Scene
from heaptransient.errors import RunFileError
from heaptransient.output import FORMAT_VERSION, load_run, read_checkpoint, read_diagnostics
from heaptransient.output.writer import DiagnosticsTable
from heaptransient.rundirs import RunInterrupted, resume_run, run_to_directory

SCENES = {
    "fixed": dict(cells=40, t_end=20),
    "fed": dict(feed=31.5, length=1000, initial_angle=24.5, cells=40, t_end=200),
}


def _interrupted(kind, out, after=10):
    """Run the scene of ``kind`` into ``out``, stopped (as SIGTERM does) after its ``after``-th stored state."""
    with stop_after(DiagnosticsTable, "write", after), pytest.raises(RunInterrupted):
        run_to_directory(Scene().with_overrides(**SCENES[kind]), out, plots=False)
    return out


@pytest.fixture(scope="module", params=list(SCENES))
def runs(request, tmp_path_factory):
    """(kind, the uninterrupted run's result and directory, an interrupted run's directory)."""
    kind = request.param
    root = tmp_path_factory.mktemp(kind)
    reference, ref_dir = run_to_directory(Scene().with_overrides(**SCENES[kind]), root / "whole", plots=False)
    return kind, reference, ref_dir, _interrupted(kind, root / "cut")


def _as_622578a_wrote_it(run_dir, kind):
    """Rewrite the run directory in the unversioned format: no format_version, the old checkpoint layout."""
    for name in ("scene.json", "summary.json"):
        data = json.loads((run_dir / name).read_text())
        assert data.pop("format_version") == FORMAT_VERSION
        (run_dir / name).write_text(json.dumps(data, indent=2))
    with h5py.File(run_dir / "states.h5", "a") as f:
        del f.attrs["format_version"]
    snapshot = read_checkpoint(run_dir / "checkpoint.npz", kind)
    (run_dir / "checkpoint.npz").unlink()
    write_format_0(run_dir / "checkpoint.npz", kind, snapshot)


def test_a_run_directory_of_the_unversioned_format_resumes_as_the_uninterrupted_run(runs, tmp_path):
    kind, reference, ref_dir, cut = runs
    run_dir = tmp_path / "old"
    shutil.copytree(cut, run_dir)
    _as_622578a_wrote_it(run_dir, kind)
    with np.load(run_dir / "checkpoint.npz", allow_pickle=False) as ck:
        assert "format_version" not in ck.files and ("meta" in ck.files) == (kind == "fed")
    assert len(load_run(run_dir).times) >= 10  # the plots and animations read it too
    resumed, _ = resume_run(run_dir, plots=False)
    np.testing.assert_array_equal(resumed.times, reference.times)
    np.testing.assert_array_equal(resumed.u, reference.u)
    ours, theirs = resumed.summary(), reference.summary()
    for key in ("status", "t_steady", "v_surf", "q", "h", "residual"):
        assert ours[key] == theirs[key], key
    if kind == "fed":  # a fed checkpoint carries the step counters; a fixed run counts the steps after it
        assert ours["solver"]["steps"] == theirs["solver"]["steps"]
    ref_rows, rows = read_diagnostics(ref_dir / "diagnostics.csv"), read_diagnostics(run_dir / "diagnostics.csv")
    assert rows.keys() == ref_rows.keys()
    for name in rows:
        np.testing.assert_array_equal(rows[name], ref_rows[name])
    # what the resumed run wrote is of the current format
    assert json.loads((run_dir / "summary.json").read_text())["format_version"] == FORMAT_VERSION
    with np.load(run_dir / "checkpoint.npz", allow_pickle=False) as ck:
        assert int(ck["format_version"]) == FORMAT_VERSION


# ------------------------------------------------------------ newer formats
NEWER = FORMAT_VERSION + 1


def _newer_json(path):
    data = json.loads(path.read_text())
    data["format_version"] = NEWER
    path.write_text(json.dumps(data))


def _newer_states(path):
    with h5py.File(path, "a") as f:
        f.attrs["format_version"] = json.dumps(NEWER)  # py-pde's attributes are JSON text


def _newer_checkpoint(path):
    with np.load(path, allow_pickle=False) as ck:
        arrays = {k: ck[k] for k in ck.files}
    arrays["format_version"] = np.array(NEWER)
    np.savez(path, **arrays)


NEWER_FILES = {
    "scene.json": _newer_json,
    "summary.json": _newer_json,
    "states.h5": _newer_states,
    "checkpoint.npz": _newer_checkpoint,
}


def _files(run_dir):
    return {p.name: p.read_bytes() for p in sorted(run_dir.iterdir()) if p.is_file()}


def _says_upgrade(message, path):
    assert message.startswith(f"{path}: ") and "\n" not in message, message
    assert f"run-file format {NEWER}" in message and "upgrade heaptransient" in message, message


@pytest.mark.parametrize("name", list(NEWER_FILES))
def test_a_file_of_a_newer_format_is_refused_by_resume_naming_it(runs, tmp_path, capsys, name):
    kind, _, _, cut = runs
    run_dir = tmp_path / "newer"
    shutil.copytree(cut, run_dir)
    NEWER_FILES[name](run_dir / name)
    before = _files(run_dir)
    with pytest.raises(RunFileError) as info:
        resume_run(run_dir, plots=False)
    assert info.value.path == run_dir / name
    _says_upgrade(str(info.value), run_dir / name)
    assert main(["run", "--resume", str(run_dir), "--no-plots"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("heaptransient: error: ")
    _says_upgrade(err[0].removeprefix("heaptransient: error: "), run_dir / name)
    assert _files(run_dir) == before


@pytest.mark.parametrize("name", ["states.h5", "summary.json"])
def test_a_file_of_a_newer_format_is_refused_by_load_run_naming_it(runs, tmp_path, name):
    run_dir = tmp_path / "newer"
    shutil.copytree(runs[3], run_dir)
    NEWER_FILES[name](run_dir / name)
    with pytest.raises(RunFileError) as info:
        load_run(run_dir)
    _says_upgrade(str(info.value), run_dir / name)
