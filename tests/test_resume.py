"""Nothing a run has written is lost: Ctrl-C / SIGTERM / SIGKILL, and --resume (subprocesses)."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pde
import pytest
from stop_runs import stop_after

from heaptransient.config.scene import Scene
from heaptransient.output import read_diagnostics
from heaptransient.rundirs import RunInterrupted, resume_run, run_to_directory

# slow enough (a few seconds) to be interrupted half way
SLOW = ["cells=1500"]
CLI = [sys.executable, "-m", "heaptransient.cli"]


def _start(out_dir):
    return subprocess.Popen(
        [*CLI, "run", *SLOW, "--out", str(out_dir), "--json", "--no-plots"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _wait_for_rows(path, rows, proc, timeout=60.0):
    start = time.monotonic()
    while time.monotonic() - start < timeout:
        if path.is_file() and sum(1 for _ in path.open()) > rows:
            return
        if proc.poll() is not None:
            pytest.fail(f"run ended before it could be interrupted: {proc.communicate()}")
        time.sleep(0.02)
    pytest.fail("run wrote no diagnostics")


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    result, _ = run_to_directory(Scene().with_overrides(cells=1500), tmp_path_factory.mktemp("a"), plots=False)
    return {**result.summary(), "times": np.array(result.times)}


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_interrupt_then_resume_ends_as_the_uninterrupted_run(tmp_path, uninterrupted, sig):
    run_dir = tmp_path / "b"
    proc = _start(run_dir)
    _wait_for_rows(run_dir / "diagnostics.csv", 30, proc)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode != 0
    assert "Traceback" not in err and "interrupted" in err
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert 0 < summary["t_reached"] < uninterrupted["t_steady"]
    storage = pde.FileStorage(run_dir / "states.h5", write_mode="readonly")
    assert len(storage) == summary["states_stored"] >= 30
    storage.close()

    done = subprocess.run(
        [*CLI, "run", "--resume", str(run_dir), "--json", "--no-plots"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    resumed = json.loads(done.stdout)
    assert resumed["status"] == "steady"
    for key in ("t_steady", "v_surf", "q", "h"):
        assert resumed[key] == pytest.approx(uninterrupted[key], rel=1e-10, abs=0), key
    storage = pde.FileStorage(run_dir / "states.h5", write_mode="readonly")
    times = np.array(storage.times)
    storage.close()
    np.testing.assert_array_equal(times, uninterrupted["times"])  # every state once, none overwritten


def test_sigkill_leaves_a_storage_that_opens_with_every_flushed_state(tmp_path, uninterrupted):
    run_dir = tmp_path / "k"
    proc = _start(run_dir)
    _wait_for_rows(run_dir / "diagnostics.csv", 30, proc)
    proc.kill()
    proc.communicate(timeout=60)
    rows = sum(1 for _ in (run_dir / "diagnostics.csv").open()) - 1
    storage = pde.FileStorage(run_dir / "states.h5", write_mode="readonly")
    # the state of every diagnostics row was written (and closed) before its row; a state
    # after the last row may be the one the kill cut in half (HDF5 is not crash-safe
    # inside a write), and the resume drops it with everything past the checkpoint
    assert len(storage) >= rows >= 30
    assert np.all(np.isfinite(storage.data[:rows]))
    storage.close()
    # and the run can be taken up again from its checkpoint
    done = subprocess.run(
        [*CLI, "run", "--resume", str(run_dir), "--json", "--no-plots"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["v_surf"] == pytest.approx(uninterrupted["v_surf"], rel=1e-10)


def test_resume_of_a_finished_run_is_refused(tmp_path):
    run_to_directory(Scene().with_overrides(width=19, flux=1, cells=50), tmp_path, plots=False)
    done = subprocess.run([*CLI, "run", "--resume", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "nothing to resume" in done.stderr and "Traceback" not in done.stderr


def test_resume_of_a_directory_that_is_no_run(tmp_path):
    done = subprocess.run([*CLI, "run", "--resume", str(tmp_path)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "not an interrupted heaptransient run directory" in done.stderr


FED = ["width=57", "feed=31.5", "length=2000", "initial_angle=24", "cells=1500"]
SUMMARY_KEYS = ("status", "t_end", "t_steady", "v_surf", "q", "h", "theta_deg", "mass_error")


@pytest.fixture(scope="module")
def fed_uninterrupted(tmp_path_factory):
    scene = Scene().with_overrides(**dict(arg.split("=") for arg in FED))
    result, _ = run_to_directory(scene, tmp_path_factory.mktemp("fed"), plots=False)
    return {**result.summary(), "times": np.array(result.times)}


def _same_summary(resumed, reference):
    for key in SUMMARY_KEYS:
        if isinstance(reference[key], float):
            assert resumed[key] == pytest.approx(reference[key], rel=1e-10, abs=0), key
        else:
            assert resumed[key] == reference[key], key
    assert resumed["solver"]["steps"] == reference["solver"]["steps"]
    assert resumed["phases"] == reference["phases"]


@pytest.mark.parametrize("kill", [False, True])
def test_fed_runs_stop_cleanly_keep_their_states_and_resume(tmp_path, kill, fed_uninterrupted):
    run_dir = tmp_path / "fed"
    proc = subprocess.Popen(
        [*CLI, "run", *FED, "--out", str(run_dir), "--json", "--no-plots"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_for_rows(run_dir / "diagnostics.csv", 30, proc)
    proc.kill() if kill else proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "Traceback" not in err
    rows = sum(1 for _ in (run_dir / "diagnostics.csv").open()) - 1
    storage = pde.FileStorage(run_dir / "states.h5", write_mode="readonly")
    assert len(storage) >= rows >= 30
    assert np.all(np.isfinite(storage.data[: len(storage)]))
    storage.close()
    if not kill:
        assert json.loads((run_dir / "summary.json").read_text())["status"] == "interrupted"

    done = subprocess.run(
        [*CLI, "run", "--resume", str(run_dir), "--json", "--no-plots"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    _same_summary(json.loads(done.stdout), fed_uninterrupted)
    storage = pde.FileStorage(run_dir / "states.h5", write_mode="readonly")
    times = np.array(storage.times)
    storage.close()
    np.testing.assert_array_equal(times, fed_uninterrupted["times"])  # every state once, none overwritten
    np.testing.assert_array_equal(read_diagnostics(run_dir / "diagnostics.csv")["t"], times)


# the ramp onto an incline: a plane phase, nucleation, then a pile phase
PLANE_TO_PILE = dict(
    width=57, incline=25, feed=25, feed_to=38, feed_duration=4e5, length=1000, initial="steady", t_end=6e5, cells=60
)


@pytest.fixture(scope="module")
def plane_to_pile(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("ptp")
    result, _ = run_to_directory(Scene().with_overrides(**PLANE_TO_PILE), run_dir, plots=False)
    assert result.status == "steady" and result.nucleation is not None
    return result, run_dir


@pytest.mark.parametrize("where", ["plane", "at nucleation", "first pile state", "pile"])
def test_fed_resume_across_the_phases_ends_as_the_uninterrupted_run(tmp_path, plane_to_pile, where):
    from heaptransient.run.fed_simulation import FedRecorder

    reference, ref_dir = plane_to_pile
    n_plane = int(np.searchsorted(reference.times, reference.nucleation["t"], side="right"))  # states up to it
    k = {
        "plane": n_plane // 2,
        "at nucleation": n_plane + 1,
        "first pile state": n_plane + 2,
        "pile": (n_plane + len(reference.times)) // 2,
    }[where]
    scene = Scene().with_overrides(**PLANE_TO_PILE)
    with stop_after(FedRecorder, "record", k), pytest.raises(RunInterrupted):  # right after the k-th stored state
        run_to_directory(scene, tmp_path, plots=False)
    assert json.loads((tmp_path / "summary.json").read_text())["status"] == "interrupted"
    resumed, _ = resume_run(tmp_path, plots=False)
    _same_summary(resumed.summary(), reference.summary())
    assert resumed.nucleation == reference.nucleation
    # the files end as the uninterrupted run's: every state and row once, the same values
    assert np.array_equal(resumed.times, reference.times)
    for name in ("t", "theta", "q", "mass_error"):
        ref = read_diagnostics(ref_dir / "diagnostics.csv")[name]
        np.testing.assert_allclose(read_diagnostics(tmp_path / "diagnostics.csv")[name], ref, rtol=1e-10, atol=0)
    storage = pde.FileStorage(tmp_path / "states.h5", write_mode="readonly")
    ref_storage = pde.FileStorage(ref_dir / "states.h5", write_mode="readonly")
    np.testing.assert_allclose(np.array(storage.data), np.array(ref_storage.data), rtol=1e-10, atol=1e-14)
    storage.close()
    ref_storage.close()


# stored every 1e-5, closer than half the first step py-pde is given (it fires a tracker within
# dt/2 of its time): a resume from a stored time once stored the next state at the resume time
DENSE_STORAGE = {
    "fixed": dict(cells=40, t_end=8e-5, t_store=1e-5),
    "fed": dict(feed=31.5, length=1000, initial_angle=24.5, cells=40, t_end=8e-5, t_store=1e-5),
}


@pytest.mark.parametrize("kind", list(DENSE_STORAGE))
def test_a_resume_from_a_stored_time_stores_every_later_time_once(tmp_path, kind):
    from heaptransient.output.writer import DiagnosticsTable

    scene = Scene().with_overrides(**DENSE_STORAGE[kind])
    reference, ref_dir = run_to_directory(scene, tmp_path / "whole", plots=False)
    with stop_after(DiagnosticsTable, "write", 3), pytest.raises(RunInterrupted):  # right after t = 2e-5
        run_to_directory(scene, tmp_path / "cut", plots=False)
    resumed, _ = resume_run(tmp_path / "cut", plots=False)
    rows, ref_rows = (
        read_diagnostics(tmp_path / "cut" / "diagnostics.csv"),
        read_diagnostics(ref_dir / "diagnostics.csv"),
    )
    np.testing.assert_array_equal(rows["t"], scene.run.store_times())  # each stored time once, none skipped
    np.testing.assert_array_equal(rows["t"], ref_rows["t"])
    np.testing.assert_array_equal(rows["v_surf"], ref_rows["v_surf"])
    np.testing.assert_array_equal(resumed.times, reference.times)


def test_a_section_run_stops_keeps_its_states_and_resumes_as_the_uninterrupted_run(tmp_path):
    """model=section: a stop (as SIGTERM) after the 12th row, then --resume: the uninterrupted run, bit for bit."""
    from heaptransient.output.writer import DiagnosticsTable

    scene = Scene().with_overrides(
        model="section", width=19, angle=24, bottom=10, cells=16, cells_y=8, eps=1e-3, t_end=300, steady_tol=1e-6
    )
    reference, ref_dir = run_to_directory(scene, tmp_path / "whole", plots=False)
    assert reference.status == "steady"
    with stop_after(DiagnosticsTable, "write", 12), pytest.raises(RunInterrupted):
        run_to_directory(scene, tmp_path / "cut", plots=False)
    cut = json.loads((tmp_path / "cut" / "summary.json").read_text())
    assert cut["status"] == "interrupted" and cut["states_stored"] >= 12
    resumed, _ = resume_run(tmp_path / "cut", plots=False)
    assert resumed.status == "steady" and resumed.t_steady == reference.t_steady
    np.testing.assert_array_equal(resumed.times, reference.times)
    np.testing.assert_array_equal(resumed.u, reference.u)
    rows, ref_rows = (read_diagnostics(d / "diagnostics.csv") for d in (tmp_path / "cut", ref_dir))
    for key in ("t", "v_surf", "q", "h", "v_wall", "h_wall", "wall_dissipation"):
        np.testing.assert_array_equal(rows[key], ref_rows[key])
    storage = pde.FileStorage(tmp_path / "cut" / "states.h5", write_mode="readonly")
    assert np.asarray(storage.data).shape == (reference.times.size, 4, 16)
    storage.close()


def test_a_non_local_run_stops_keeps_u_and_g_and_resumes_as_the_uninterrupted_run(tmp_path):
    """rheology=nonlocal: a stop (as SIGTERM) after the 40th row, then --resume: the uninterrupted run, bit for bit.

    The state is the pair (u, g): the checkpoint holds both, and the resumed run continues the
    fluidity where it stopped (from the seed of a fresh start it would take other steps).
    """
    from heaptransient.output.checkpoint import read_checkpoint
    from heaptransient.output.writer import DiagnosticsTable

    scene = Scene().with_overrides(rheology="nonlocal", width=19, angle=24, bottom=10, cells=16)
    reference, ref_dir = run_to_directory(scene, tmp_path / "whole", plots=False)
    assert reference.status == "steady"
    with stop_after(DiagnosticsTable, "write", 40), pytest.raises(RunInterrupted):
        run_to_directory(scene, tmp_path / "cut", plots=False)
    cut = json.loads((tmp_path / "cut" / "summary.json").read_text())
    assert cut["status"] == "interrupted" and cut["states_stored"] >= 40
    snapshot = read_checkpoint(tmp_path / "cut" / "checkpoint.npz", "fixed")
    assert snapshot["u"].shape == snapshot["g"].shape == (16,) and 0 < snapshot["t"] < reference.t_steady
    assert np.max(snapshot["g"]) > 0 and np.max(snapshot["u"]) > 0
    resumed, _ = resume_run(tmp_path / "cut", plots=False)
    assert resumed.status == "steady" and resumed.t_steady == reference.t_steady
    np.testing.assert_array_equal(resumed.times, reference.times)
    np.testing.assert_array_equal(resumed.u, reference.u)
    np.testing.assert_array_equal(resumed.g, reference.g)
    rows, ref_rows = (read_diagnostics(d / "diagnostics.csv") for d in (tmp_path / "cut", ref_dir))
    for key in ("t", "v_surf", "q", "h", "surface_shear_rate", "creep_length", "max_fluidity"):
        np.testing.assert_array_equal(rows[key], ref_rows[key])
    storage = pde.FileStorage(tmp_path / "cut" / "states.h5", write_mode="readonly")
    assert np.asarray(storage.data).shape == (reference.times.size, 2, 16)
    storage.close()


def test_a_non_local_section_run_stops_keeps_u_and_g_and_resumes_as_the_uninterrupted_run(tmp_path):
    """model=section rheology=nonlocal: a stop (as SIGTERM) after the 40th row, then --resume: the uninterrupted
    run, bit for bit; the checkpoint holds the fields u(y, z) and g(y, z) flat."""
    from heaptransient.output.checkpoint import read_checkpoint
    from heaptransient.output.writer import DiagnosticsTable

    scene = Scene().with_overrides(
        model="section", rheology="nonlocal", width=19, angle=24, bottom=10, cells=16, cells_y=8
    )
    reference, ref_dir = run_to_directory(scene, tmp_path / "whole", plots=False)
    assert reference.status == "steady"
    with stop_after(DiagnosticsTable, "write", 40), pytest.raises(RunInterrupted):
        run_to_directory(scene, tmp_path / "cut", plots=False)
    cut = json.loads((tmp_path / "cut" / "summary.json").read_text())
    assert cut["status"] == "interrupted" and cut["states_stored"] >= 40
    snapshot = read_checkpoint(tmp_path / "cut" / "checkpoint.npz", "fixed")
    assert snapshot["u"].shape == snapshot["g"].shape == (4 * 16,) and 0 < snapshot["t"] < reference.t_steady
    resumed, _ = resume_run(tmp_path / "cut", plots=False)
    assert resumed.status == "steady" and resumed.t_steady == reference.t_steady
    np.testing.assert_array_equal(resumed.times, reference.times)
    np.testing.assert_array_equal(resumed.u, reference.u)
    np.testing.assert_array_equal(resumed.g, reference.g)
    rows, ref_rows = (read_diagnostics(d / "diagnostics.csv") for d in (tmp_path / "cut", ref_dir))
    for key in ("t", "v_surf", "q", "h", "v_wall", "h_yield", "surface_shear_rate", "max_fluidity"):
        np.testing.assert_array_equal(rows[key], ref_rows[key])
    storage = pde.FileStorage(tmp_path / "cut" / "states.h5", write_mode="readonly")
    assert np.asarray(storage.data).shape == (reference.times.size, 2, 4, 16)
    storage.close()


def test_a_local_checkpoint_is_not_resumed_as_a_non_local_run(tmp_path):
    """A scene.json made non-local beside a local run's files: refused in one line naming the checkpoint."""
    from heaptransient.errors import RunFileError
    from heaptransient.output.writer import DiagnosticsTable

    scene = Scene().with_overrides(width=19, angle=24, bottom=10, cells=16)
    with stop_after(DiagnosticsTable, "write", 10), pytest.raises(RunInterrupted):
        run_to_directory(scene, tmp_path, plots=False)
    scene_file = tmp_path / "scene.json"
    fields = json.loads(scene_file.read_text())
    fields["rheology"]["law"] = "nonlocal"
    scene_file.write_text(json.dumps(fields))
    with pytest.raises(RunFileError) as info:
        resume_run(tmp_path, plots=False)
    message = str(info.value)
    assert message.startswith(str(tmp_path / "checkpoint.npz")) and "no fluidity g" in message
    assert "different runs" in message and "\n" not in message
