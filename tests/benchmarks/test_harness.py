"""The full benchmark's own parts (``benchmarks/harness.py``): its plan, sections and the end-to-end child.

Speed is measured by ``benchmarks/work_precision.py``, never asserted here.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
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


def test_a_stock_configuration_costlier_than_a_capped_one_is_dominated():
    capped = [bench.Config("pile", "pde-euler", "sqrt", 100, 1e-3, 1e-4, "solvers")]
    finer = bench.Config("pile", "pde-euler", "sqrt", 200, 1e-4, 1e-4, "solvers")
    assert harness.dominated(finer, capped) is capped[0]
    coarser = bench.Config("pile", "pde-euler", "sqrt", 50, 1e-4, 1e-4, "solvers")
    other = bench.Config("pile", "pde-euler", "capped", 200, 1e-4, 1e-4, "solvers")
    heap = bench.Config("pile", "heap-trbdf2", "sqrt", 200, 1e-4, 1e-4, "solvers")
    heap_capped = [bench.Config("pile", "heap-trbdf2", "sqrt", 100, 1e-3, 1e-4, "solvers")]
    assert harness.dominated(coarser, capped) is None and harness.dominated(other, capped) is None
    assert harness.dominated(heap, heap_capped) is None  # heaptransient's solvers are always measured


def test_run_plan_skips_what_the_rule_dominates_without_running_it(monkeypatch):
    first = bench.Config("pile", "pde-euler", "sqrt", 100, 1e-3, 1e-4, "solvers")
    second = bench.Config("pile", "pde-euler", "sqrt", 200, 1e-4, 1e-4, "solvers")
    ran = []

    def capped_run(config, **kwargs):
        ran.append(config)
        row = dict.fromkeys(bench.RUN_FIELDS)
        row.update({k: getattr(config, k) for k in bench.KEY_FIELDS}, status="capped", note="")
        return row, [], {}

    monkeypatch.setattr(bench, "run_config", capped_run)
    runs, targets, _, _ = bench.run_plan(
        [first, second], limit=1.0, repeats=1, log=lambda msg: None, t_ends={"pile": 10.0}, skip=harness.dominated
    )
    assert ran == [first] and [r["status"] for r in runs] == ["capped", "skipped"]
    assert "cells=100" in runs[1]["note"]
    assert len(targets) == len(bench.QUANTITIES) * len(bench.TOLERANCES)
    assert {t["status"] for t in targets} == {"> 1 s"}
    # without the rule both run
    ran.clear()
    bench.run_plan([first, second], limit=1.0, repeats=1, log=lambda msg: None, t_ends={"pile": 10.0})
    assert ran == [first, second]


def test_section_rows_converge_to_their_references_and_stop_a_stock_run_past_the_limit(monkeypatch, tmp_path):
    """The section's work–precision rows: each solver's error falls with its rtol, and ends near the steady section.

    Transient to t* = 20 against heap-section at rtol 1e-9 (the reference), steady to t* = 3000
    against the steady section (Newton), on the coarsest grid; a zero limit stops py-pde's BDF.
    """
    import work_precision

    solvers = {name: dict(spec, rtols=(1e-3, 1e-5)) for name, spec in harness.SECTION_SOLVERS.items()}
    monkeypatch.setattr(harness, "SECTION_SOLVERS", solvers)
    rows = harness.section_work_precision(
        grids=((12, 24),), modes={"transient": 20.0, "steady": 3000.0}, repeats=1, log=lambda msg: None
    )
    assert len(rows) == 2 * len(solvers) * 2 and all(r["status"] == "ok" and r["cells"] == 288 for r in rows)
    for mode in ("transient", "steady"):
        for name in solvers:
            loose, tight = (r["err_u"] for r in rows if r["mode"] == mode and r["solver"] == name)
            assert tight < loose < 1e-2, (mode, name, loose, tight)
    assert max(r["err_u"] for r in rows if r["mode"] == "steady") < 1e-4  # t* = 3000 is past t_steady ≈ 1000
    path = tmp_path / "section.csv"
    from heaptransient.tools.tables import write_table

    write_table(rows, path, list(rows[0]))
    block = work_precision.section_tables(tmp_path)["section"]
    assert block.count("\n") == 1 + sum(len(t) for t in work_precision.SECTION_TOLERANCES.values())

    stopped = harness.section_work_precision(
        grids=((12, 24),), modes={"transient": 20.0}, repeats=1, limit=0.0, log=lambda msg: None
    )
    assert all((r["status"] == "ok") == r["solver"].startswith("heap") for r in stopped)
