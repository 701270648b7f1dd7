"""The work–precision benchmark: its quick mode runs and writes well-formed CSV and JSON.

Speed is measured by ``benchmarks/work_precision.py``, never asserted here.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from heaptransient import bench
from heaptransient.cli import main

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def quick_results(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    status = main(["bench", "--out", str(out), "--json"])
    assert status == 0
    return out


def _rows(path):
    with path.open() as fh:
        reader = csv.DictReader(fh)
        return reader.fieldnames, list(reader)


def _number_or_empty(text):
    if text == "":
        return True
    try:
        return math.isfinite(float(text))
    except ValueError:
        return False


def test_quick_mode_writes_runs_csv(quick_results):
    fields, rows = _rows(quick_results / "runs.csv")
    assert tuple(fields) == bench.RUN_FIELDS
    assert {r["solver"] for r in rows} == {"heap-trbdf2", "heap-euler", "pde-scipy-sparse"}
    numeric = ("cells", "eps", "rtol", "setup_wall_s", "setup_cpu_s", "t_stop", "stepping_wall_s", "stepping_cpu_s",
               "rhs_evaluations", "err_v_surf", "err_q", "err_h", "err_profile", "limit_s")
    for r in rows:
        assert r["status"] in ("ok", "capped", "failed", "skipped")
        assert all(_number_or_empty(r[k]) for k in numeric), r
        if r["status"] == "ok":
            assert float(r["stepping_wall_s"]) > 0 and float(r["setup_wall_s"]) >= 0
            assert float(r["err_v_surf"]) < 1e-2  # the quick scenes reach steady state near the closed form


def test_quick_mode_writes_targets_csv(quick_results):
    fields, rows = _rows(quick_results / "targets.csv")
    assert tuple(fields) == bench.TARGET_FIELDS
    _, runs = _rows(quick_results / "runs.csv")
    assert len(rows) == len(runs) * len(bench.QUANTITIES) * len(bench.TOLERANCES)
    for r in rows:
        assert r["quantity"] in bench.QUANTITIES
        assert float(r["tol"]) in bench.TOLERANCES
        assert r["status"] in ("reached", "reached (tracked only)", "missed in clean run", "never", "failed") \
            or r["status"].startswith(">")
        if r["status"] == "reached":
            assert float(r["t_target"]) > 0 and float(r["stepping_wall_s"]) > 0
            err = float(r["err_v_surf"]) if r["quantity"].startswith("v_surf") else max(
                float(r[k]) for k in ("err_v_surf", "err_q", "err_h"))
            # the clean re-run stops where the tracked run met the target, and met it too
            assert err <= float(r["tol"])


def test_quick_mode_writes_summary_json(quick_results):
    summary = json.loads((quick_results / "summary.json").read_text())
    assert summary["mode"] == "quick"
    assert summary["machine"]["nproc"] >= 1 and summary["machine"]["py-pde"].startswith("0.59")
    assert set(summary["fastest_to_1e-3"]) == {"heaptransient", "py-pde"}
    assert summary["wall_s"] < 60


def test_docs_tables_and_figures_build_from_quick_results(quick_results, tmp_path):
    spec = importlib.util.spec_from_file_location("work_precision", ROOT / "benchmarks" / "work_precision.py")
    wp = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(wp)
    blocks = wp.tables(quick_results)
    assert "machine" in blocks and blocks["fastest"].startswith("| target")
    doc = tmp_path / "doc.md"
    doc.write_text("intro\n<!-- bench:machine -->\nold\n<!-- /bench:machine -->\nend\n")
    wp.update_doc(blocks, doc)
    text = doc.read_text()
    assert "old" not in text and "| nproc |" in text and text.endswith("end\n")
    made = wp.figures(quick_results, fig_dir=tmp_path / "figures")
    assert all(p.stat().st_size > 0 for p in made)


def test_checkpoints_and_targets():
    times = bench.checkpoints(1000.0)
    assert times[0] == pytest.approx(0.1) and times[-1] == 1000.0 and np.all(np.diff(times) > 0)
    assert len(times) == bench.CHECKPOINTS_PER_DECADE * 4 + 1
    t = np.array([1.0, 2.0, 3.0, 4.0])
    mask = np.array([False, True, False, True])
    assert bench._first(t, mask) == 2.0
    assert bench._first_to_stay(t, mask) == 4.0
    assert bench._first_to_stay(t, ~mask) is None


def test_tridiagonal_pattern():
    pattern = bench.tridiagonal_pattern(5).toarray()
    assert np.array_equal(pattern, (np.abs(np.subtract.outer(np.arange(5), np.arange(5))) <= 1).astype(float))


def test_fed_section_measures_a_fed_heap_against_its_closed_form():
    rows = bench.fed_work_precision(cells=(50,), rtols=(1e-2,), log=lambda msg: None)
    (row,) = rows
    assert row["status"] == "steady" and row["steps"] > 0 and row["wall_s"] > 0
    assert abs(row["err_theta_deg"]) < 1e-3 and abs(row["err_v_surf"]) < 1e-3  # second-order grid error at N = 50
    assert row["mass_error"] < 1e-12
