"""Memory and disk bounds (issue #12): a run that would not fit is refused at once, before anything is written."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from collections import namedtuple

import pytest

from heaptransient.cli import main
from heaptransient.config.scene import Scene
from heaptransient.errors import InputError
from heaptransient.run import resources
from heaptransient.run.resources import Estimate, check_fits, estimate, stored_states
from heaptransient.run.simulation import simulate
from heaptransient.rundirs import run_to_directory

BILLION = Scene().with_overrides(cells=10**9)
FED = dict(feed=31.5, length=1000, initial_angle=24.5)


def _has_gb(monkeypatch, gb):
    monkeypatch.setattr(resources, "available_memory", lambda: gb * 1e9)


def test_a_billion_cells_are_refused_at_once_and_nothing_is_written(tmp_path):
    start = time.perf_counter()
    with pytest.raises(InputError) as err:
        run_to_directory(BILLION, tmp_path / "run")
    assert time.perf_counter() - start < 0.5  # no per-cell array was made
    message = str(err.value)
    assert message.startswith("cells = 1000000000: ") and "\n" not in message
    assert "TB of memory" in message and "available" in message and "--max-memory GB to try anyway" in message
    assert not (tmp_path / "run").exists()


def test_fed_runs_and_simulate_refuse_too(tmp_path):
    start = time.perf_counter()
    with pytest.raises(InputError, match=r"^cells = 1000000000: "):
        run_to_directory(BILLION.with_overrides(**FED), tmp_path / "fed")
    with pytest.raises(InputError, match=r"^cells = 1000000000: "):
        simulate(BILLION)  # in process: the states would be held in memory as well
    assert time.perf_counter() - start < 0.5
    assert not (tmp_path / "fed").exists()


def test_the_command_line_prints_one_line_and_exits_2(tmp_path, capsys):
    assert main(["run", "cells=1000000000", "--out", str(tmp_path / "run"), "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cells = 1000000000" in err and "Traceback" not in err
    assert not (tmp_path / "run").exists()


def test_the_default_scene_fits(tmp_path):
    est = check_fits(Scene(), tmp_path / "run", plots=True)
    assert isinstance(est, Estimate)
    assert est.cells == 200 and est.states == len(Scene().run.store_times())
    assert est.memory < 0.5e9 and est.states_file < 1e6
    assert not (tmp_path / "run").exists()


def test_max_memory_overrides_the_machine(monkeypatch, tmp_path):
    _has_gb(monkeypatch, 2)
    big = Scene().with_overrides(cells=10**6)  # ≈ 3.3 GB with its 251 stored states
    with pytest.raises(InputError, match="the machine has 2 GB available"):
        check_fits(big, tmp_path)
    assert check_fits(big, tmp_path, max_memory=10e9).memory == estimate(big).memory  # "try anyway"
    with pytest.raises(InputError, match="--max-memory allows 1 GB") as err:
        check_fits(big, tmp_path, max_memory=1e9)
    assert "to try anyway" not in str(err.value)
    with pytest.raises(InputError, match=r"^max_memory = 0 is invalid"):
        check_fits(big, tmp_path, max_memory=0)
    with pytest.raises(InputError, match=r"^cells = 200: .*the process alone takes ≈ 250 MB"):
        check_fits(Scene(), tmp_path, max_memory=1e6)


def test_the_message_says_what_to_change(monkeypatch):
    _has_gb(monkeypatch, 24)
    plotted = Scene().with_overrides(cells=10**6)  # fits without its plots (the kymograph of every state)
    message = str(pytest.raises(InputError, check_fits, plotted, None, plots=True).value)
    assert "use --no-plots (they draw every stored state)" in message and "t_store" in message
    check_fits(plotted, None, plots=False)
    message = str(pytest.raises(InputError, check_fits, plotted, None, plots=True, animate=True).value)
    assert "--no-plots and no --animate" in message
    stored = Scene().with_overrides(t_store=1e-9)  # 2·10^13 stored states of 200 cells
    start = time.perf_counter()
    message = str(pytest.raises(InputError, check_fits, stored, None).value)
    assert time.perf_counter() - start < 0.1  # counted, not listed: store_times() would allocate 160 TB
    assert message.startswith("t_store = 1e-09, t_end = 20000: ")  # no number of cells would fit
    assert "fewer stored states (a larger t_store, a shorter t_end)" in message


def test_the_disk_check_names_t_store_and_t_end(monkeypatch, tmp_path):
    Usage = namedtuple("Usage", "total used free")
    seen = []

    def disk_usage(path):
        seen.append(path)
        return Usage(100e9, 99.99e9, 10e6)  # 10 MB free

    monkeypatch.setattr(resources.shutil, "disk_usage", disk_usage)
    scene = Scene().with_overrides(cells=10**5)  # 251 states of 10^5 cells ≈ 200 MB
    with pytest.raises(InputError) as err:
        run_to_directory(scene, tmp_path / "a" / "b")
    message = str(err.value)
    assert message.startswith("t_store = None, t_end = 20000: 251 stored states of 100000 cells need ≈ ")
    assert "10 MB free" in message and "a larger t_store, a shorter t_end" in message
    assert seen == [tmp_path]  # the nearest existing parent
    assert not (tmp_path / "a").exists()
    assert check_fits(Scene(), tmp_path / "a").disk < 10e6  # the default scene needs little


def test_stored_states_are_counted_without_listing_them():
    assert stored_states(Scene()) == len(Scene().run.store_times())
    assert stored_states(Scene().with_overrides(t_store=10.0, t_end=100.0)) == 11
    assert stored_states(Scene().with_overrides(**FED)) == len(Scene().run.store_times()) + 2  # phase changes
    assert stored_states(Scene().with_overrides(t_store=1e-6)) == pytest.approx(2e10, rel=1e-6)


_PEAK = """
import json, sys
from heaptransient.rundirs import run_to_directory
from heaptransient.run.resources import estimate
from heaptransient.config.scene import Scene
scene = Scene().with_overrides(**json.loads(sys.argv[2]))
run_to_directory(scene, sys.argv[1], plots=False)
peak = [int(line.split()[1]) * 1024 for line in open("/proc/self/status") if line.startswith("VmHWM")][0]
print(json.dumps({"peak": peak, "estimate": estimate(scene).memory}))
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads VmHWM of /proc/self/status")
@pytest.mark.parametrize(
    "fields",
    [
        {"cells": 200000, "t_end": 1e-6, "t_store": 1e-6},
        # u and g, their Jacobian and its banded LU: 2.2 kB a cell, not the local column's 560 B
        {
            "rheology": "nonlocal",
            "width": 57,
            "angle": 25,
            "grid": "uniform",
            "cells": 40000,
            "t_end": 0.002,
            "t_store": 0.002,
        },
    ],
    ids=["local", "nonlocal"],
)
def test_the_estimate_bounds_the_measured_peak(tmp_path, fields):
    """A run in a fresh process: its peak memory is below the estimate, and not far."""
    done = subprocess.run(
        [sys.executable, "-c", _PEAK, str(tmp_path / "run"), json.dumps(fields)], capture_output=True, text=True,
        timeout=300,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    out = json.loads(done.stdout.strip().splitlines()[-1])
    assert 0.6 * out["estimate"] < out["peak"] <= out["estimate"]
