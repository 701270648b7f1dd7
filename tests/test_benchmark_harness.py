"""The full benchmark's own parts (``benchmarks/harness.py``): its plan, sections and the end-to-end child.

Speed is measured by ``benchmarks/work_precision.py``, never asserted here.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import harness  # noqa: E402  (benchmarks/ is not a package: work_precision.py imports it from its folder)

from heaptransient import bench  # noqa: E402


def test_full_plan_covers_every_sweep_with_known_solvers():
    configs = harness.full_plan()
    assert {c.sweep for c in configs} == {"solvers", "plane", "regularisation", "tolerance", "scaling", "fair", "best"}
    assert all(c.solver in bench.SOLVERS and c.scene in bench.SCENES for c in configs)
    assert len({bench._key(c) for c in configs}) == len(configs)
    assert not {bench._key(c) for c in bench.quick_plan()} & {bench._key(c) for c in configs}


def test_fed_section_measures_a_fed_heap_against_its_closed_form():
    rows = harness.fed_work_precision(cells=(50,), rtols=(1e-2,), log=lambda msg: None)
    (row,) = rows
    assert row["status"] == "steady" and row["steps"] > 0 and row["wall_s"] > 0
    assert abs(row["err_theta_deg"]) < 1e-3 and abs(row["err_v_surf"]) < 1e-3  # second-order grid error at N = 50
    assert row["mass_error"] < 1e-12


def test_end_to_end_runs_this_file_as_its_child_process():
    config = bench.Config("pile", "heap-euler", "sqrt", 25, 1e-2, 1e-2, "e2e")
    out = harness.end_to_end(config, 5.0, repeats=1)
    assert out["t"] == pytest.approx(5.0) and len(out["walls_s"]) == 1 and out["wall_s"] > 0
    assert set(out) >= {"err_v_surf", "err_q", "err_h", "err_profile"}


def test_harness_script_refuses_anything_but_its_child_mode(capsys):
    assert harness.main([]) == 2
    assert "work_precision.py" in capsys.readouterr().err
