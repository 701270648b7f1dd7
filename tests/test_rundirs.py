"""Run directories: contents, the HDF5 storage read back by py-pde, plots, and interrupted runs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pde
import pytest

from heaptransient import Scene
from heaptransient.cli import main
from heaptransient.output import FORMAT_VERSION, load_run, read_diagnostics
from heaptransient.rundirs import RunInterrupted, run_to_directory

QUICK = Scene(name="quick").with_overrides(width=19, flux=1, cells=60)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "quick"
    result, run_dir = run_to_directory(QUICK, out)
    return result, run_dir


def test_run_directory_holds_storage_summary_diagnostics_and_plots(quick_run):
    result, run_dir = quick_run
    names = {p.name for p in run_dir.iterdir()}
    assert {
        "states.h5",
        "summary.json",
        "scene.json",
        "diagnostics.csv",
        "profile.png",
        "timeseries.png",
        "kymograph.png",
    } <= names
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["status"] == "steady" == result.status
    scene_file = json.loads((run_dir / "scene.json").read_text())
    # every file says which run-file format it is in (heaptransient.output.files.FORMAT_VERSION)
    assert scene_file.pop("format_version") == summary["format_version"] == FORMAT_VERSION
    assert summary["scene_fields"] == scene_file
    assert summary["scene_fields"]["channel"]["width"] == 19.0
    for png in ("profile.png", "timeseries.png", "kymograph.png"):
        assert (run_dir / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_hdf5_opens_with_pde_filestorage_and_holds_every_state(quick_run):
    result, run_dir = quick_run
    storage = pde.FileStorage(run_dir / "states.h5", write_mode="readonly")
    try:
        assert len(storage) == len(result.times) == result.u.shape[0]
        np.testing.assert_array_equal(np.array(storage.times), result.times)
        np.testing.assert_array_equal(storage[-1].data, result.u[-1])
        np.testing.assert_allclose(storage.info["z"], result.z, rtol=0, atol=0)
        np.testing.assert_allclose(storage.info["closed_form_u"], result.pde.closed_form(), rtol=1e-15)
        assert storage.info["format_version"] == FORMAT_VERSION
    finally:
        storage.close()


def test_diagnostics_csv_is_the_result_time_series(quick_run):
    result, run_dir = quick_run
    table = read_diagnostics(run_dir / "diagnostics.csv")
    np.testing.assert_array_equal(table["t"], result.times)
    for key in ("v_surf", "q", "h", "residual"):
        np.testing.assert_allclose(table[key], result.diagnostics[key], rtol=1e-15, atol=0)


def test_load_run_round_trip(quick_run):
    result, run_dir = quick_run
    data = load_run(run_dir)
    np.testing.assert_array_equal(data.u, result.u)
    assert data.status == "steady" and data.status_at(0.0) == "relaxing" and data.status_at(data.times[-1]) == "steady"
    assert data.closed_form["q"] == pytest.approx(1.0)


def test_bad_scene_makes_no_directory(tmp_path):
    with pytest.raises(ValueError, match="numerics.depth = 10 is invalid"):
        run_to_directory(Scene().with_overrides(grid_depth=10), tmp_path / "never")
    assert not (tmp_path / "never").exists()


def test_cli_run_writes_default_directory_under_runs(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", "width=19", "flux=1", "cells=40", "--no-plots"]) == 0
    out = capsys.readouterr().out
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert run_dir.name.startswith("default-")
    assert f"output        {Path('runs') / run_dir.name}" in out
    assert (run_dir / "states.h5").is_file()


def test_json_mode_prints_one_object_and_no_progress(tmp_path, capsys):
    assert (
        main(
            [
                "run",
                "width=19",
                "flux=1",
                "cells=40",
                "--no-plots",
                "--json",
                "--progress",
                "--out",
                str(tmp_path / "r"),
            ]
        )
        == 0
    )
    out, err = capsys.readouterr()
    assert err == ""
    assert json.loads(out)["run_dir"] == str(tmp_path / "r")


def test_progress_bar_on_request(tmp_path, capsys):
    assert (
        main(["run", "width=19", "flux=1", "cells=40", "--no-plots", "--progress", "--out", str(tmp_path / "r")]) == 0
    )
    err = capsys.readouterr().err
    assert "default" in err and "100%" in err


def test_fed_run_progress_bar_spans_the_phases_and_leaves_the_steps_alone(tmp_path, capsys):
    """One bar over a plane and its pile; it updates at the stored times only, so the run takes the same steps."""
    args = [
        "run",
        "width=57",
        "incline=25",
        "feed=25",
        "feed_to=38",
        "feed_duration=4e5",
        "length=1000",
        "initial=steady",
        "t_end=6e5",
        "cells=40",
        "--no-plots",
    ]
    assert main([*args, "--progress", "--out", str(tmp_path / "p")]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "100%" in err and "residual" in err  # one bar, finished
    assert main([*args, "--json", "--out", str(tmp_path / "q")]) == 0
    plain = json.loads(capsys.readouterr().out)
    shown = json.loads((tmp_path / "p" / "summary.json").read_text())
    assert [p["kind"] for p in shown["phases"]] == ["plane", "pile"]
    assert shown["solver"]["steps"] == plain["solver"]["steps"] and shown["t_steady"] == plain["t_steady"]


def test_keyboard_interrupt_keeps_what_was_written(tmp_path, monkeypatch):
    """An interrupt mid-run leaves a readable HDF5, the CSV rows and a summary saying 'interrupted'."""
    from heaptransient.output import writer

    calls = {"n": 0}
    original = writer.CsvDiagnostics.handle

    def handle(self, field, t):
        original(self, field, t)
        calls["n"] += 1
        if calls["n"] == 40:
            raise KeyboardInterrupt

    monkeypatch.setattr(writer.CsvDiagnostics, "handle", handle)
    with pytest.raises(RunInterrupted) as info:
        run_to_directory(QUICK, tmp_path / "cut")
    summary = json.loads((tmp_path / "cut" / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    assert summary["t_reached"] == info.value.t_reached > 0
    data = load_run(tmp_path / "cut")
    assert len(data.times) == 40 == summary["states_stored"]
    assert data.times[-1] == summary["t_reached"]
    assert np.all(np.isfinite(data.u))


def test_sigterm_stops_a_cli_run_and_keeps_its_states(tmp_path):
    out = tmp_path / "term"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "heaptransient.cli",
            "run",
            "width=570",
            "flux=1",
            "cells=2000",
            "t_store=0.25",
            "steady_tol=1e-12",
            "--out",
            str(out),
            "--no-plots",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # after the second stored state: at least one step taken, however long a cold numba cache takes to
    # compile the first one (on a fresh checkout the stop otherwise came during that compile, at t = 0)
    rows = out / "diagnostics.csv"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not (rows.is_file() and rows.read_text().count("\n") >= 3):
        assert proc.poll() is None, proc.communicate()[1]
        time.sleep(0.05)
    time.sleep(0.5)
    os.kill(proc.pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted at t*" in err and "Traceback" not in err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    data = load_run(out)
    assert len(data.times) >= 2 and data.times[-1] == summary["t_reached"]


def test_throttle_writes_the_first_then_at_most_one_per_interval_and_the_last_on_flush(monkeypatch):
    from heaptransient.run import trackers

    clock = [100.0]
    monkeypatch.setattr(trackers.time, "monotonic", lambda: clock[0])  # Throttle lives in trackers
    written = []
    throttle = trackers.Throttle(written.append, interval=0.5)
    for k in range(5):  # five stored times within 0.4 s
        throttle.offer(k)
        clock[0] += 0.1
    assert written == [0]  # the first at once, the rest pending
    clock[0] += 0.2  # 0.6 s after the first write
    throttle.offer(5)
    assert written == [0, 5]
    throttle.offer(6)
    throttle.flush()  # a stop writes the newest, and only once
    throttle.flush()
    assert written == [0, 5, 6]


def test_api_refuses_a_used_directory_and_overwrite_leaves_nothing_stale(tmp_path):
    """run_to_directory(out_dir) never replaces a run unless asked; asked, it leaves no file of the old run."""
    from heaptransient.errors import OutputExistsError

    scene = Scene().with_overrides(width=19, flux=1, cells=40, t_end=5)
    run_to_directory(scene, tmp_path, plots=True)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    assert "profile.png" in before
    with pytest.raises(OutputExistsError, match="out_dir .*not empty.*--overwrite"):
        run_to_directory(scene, tmp_path, plots=False)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    (tmp_path / "notes.txt").write_text("mine")
    run_to_directory(scene.with_overrides(t_end=6), tmp_path, plots=False, overwrite=True)
    names = {p.name for p in tmp_path.iterdir()}
    assert "profile.png" not in names  # the old run's plots are gone with it
    assert (tmp_path / "notes.txt").read_text() == "mine"  # files that are not a run's stay
    assert json.loads((tmp_path / "summary.json").read_text())["t_end"] == 6.0


def test_the_reader_api_loads_no_pde_and_the_driver_names_its_new_place():
    """``from heaptransient.output import load_run`` (docs/scenarios.md) loads neither py-pde nor h5py;
    the driver's names, documented as heaptransient.output.<name> before the re-layout, say where they went."""
    code = (
        "import sys\n"
        "from heaptransient.output import load_run, read_diagnostics, read_summary\n"
        "print(sorted(m for m in ('pde', 'h5py', 'numba', 'matplotlib') if m in sys.modules))\n"
        "import heaptransient.output as output\n"
        "try:\n"
        "    output.run_to_directory\n"
        "except AttributeError as err:\n"
        "    print(err)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.splitlines()
    assert out[0] == "[]", out
    assert "heaptransient.rundirs.run_to_directory" in out[1], out
