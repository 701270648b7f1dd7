"""Nothing a run has written is lost: Ctrl-C / SIGTERM / SIGKILL, and --resume (subprocesses)."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pde
import pytest

from heaptransient.output import run_to_directory
from heaptransient.scene import Scene

# slow enough (a few seconds) to be interrupted half way
SLOW = ["cells=1500"]
CLI = [sys.executable, "-m", "heaptransient.cli"]


def _start(out_dir):
    return subprocess.Popen([*CLI, "run", *SLOW, "--out", str(out_dir), "--json", "--no-plots"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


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
    return result.summary()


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

    done = subprocess.run([*CLI, "run", "--resume", str(run_dir), "--json", "--no-plots"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    resumed = json.loads(done.stdout)
    assert resumed["status"] == "steady"
    for key in ("t_steady", "v_surf", "q", "h"):
        assert resumed[key] == pytest.approx(uninterrupted[key], rel=1e-10, abs=0), key
    storage = pde.FileStorage(run_dir / "states.h5", write_mode="readonly")
    times = np.array(storage.times)
    storage.close()
    assert np.all(np.diff(times) > 0)  # no state stored twice


def test_sigkill_leaves_a_storage_that_opens_with_every_flushed_state(tmp_path, uninterrupted):
    run_dir = tmp_path / "k"
    proc = _start(run_dir)
    _wait_for_rows(run_dir / "diagnostics.csv", 30, proc)
    proc.kill()
    proc.communicate(timeout=60)
    rows = sum(1 for _ in (run_dir / "diagnostics.csv").open()) - 1
    storage = pde.FileStorage(run_dir / "states.h5", write_mode="readonly")
    # the state of every diagnostics row was written (and closed) before its row
    assert len(storage) >= rows >= 30
    assert np.all(np.isfinite(storage.data[: len(storage)]))
    storage.close()
    # and the run can be taken up again from its checkpoint
    done = subprocess.run([*CLI, "run", "--resume", str(run_dir), "--json", "--no-plots"],
                          capture_output=True, text=True, timeout=120)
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


@pytest.mark.parametrize("kill", [False, True])
def test_fed_runs_stop_cleanly_and_keep_their_states(tmp_path, kill):
    run_dir = tmp_path / "fed"
    proc = subprocess.Popen([*CLI, "run", *FED, "--out", str(run_dir), "--json", "--no-plots"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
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


def test_resume_of_a_fed_run_says_it_is_not_supported(tmp_path):
    run_dir = tmp_path / "fed"
    proc = subprocess.Popen([*CLI, "run", *FED, "--out", str(run_dir), "--json", "--no-plots"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_for_rows(run_dir / "diagnostics.csv", 10, proc)
    proc.send_signal(signal.SIGTERM)
    proc.communicate(timeout=60)
    done = subprocess.run([*CLI, "run", "--resume", str(run_dir)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2
    assert "fed run is not supported yet" in done.stderr and "Traceback" not in done.stderr
