"""The work–precision benchmark: its quick mode runs and writes well-formed CSV and JSON.

Speed is measured by ``benchmarks/work_precision.py``, never asserted here. The full benchmark's own
parts (``benchmarks/harness.py``) are tested in test_benchmark_harness.py.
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
from heaptransient.run.diagnostics import first_time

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
    numeric = (
        "cells",
        "eps",
        "rtol",
        "setup_wall_s",
        "setup_cpu_s",
        "t_stop",
        "stepping_wall_s",
        "stepping_cpu_s",
        "rhs_evaluations",
        "err_v_surf",
        "err_q",
        "err_h",
        "err_profile",
        "limit_s",
    )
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
        assert r["status"] in ("reached", "reached (tracked only)", "missed in clean run", "never", "failed") or r[
            "status"
        ].startswith(">")
        if r["status"] == "reached":
            assert float(r["t_target"]) > 0 and float(r["stepping_wall_s"]) > 0
            err = (
                float(r["err_v_surf"])
                if r["quantity"].startswith("v_surf")
                else max(float(r[k]) for k in ("err_v_surf", "err_q", "err_h"))
            )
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
    assert bench._first(t, np.zeros(4, dtype=bool)) is None
    # "stays within tol": the first checkpoint from which the mask holds to the end (bench's targets rely on
    # it being a checkpoint time, where the clean re-run stops and checks the error)
    assert first_time(t, mask) == 4.0 and first_time(t, np.ones(4, dtype=bool)) == 1.0
    assert first_time(t, ~mask) is None


def test_tridiagonal_pattern():
    pattern = bench.tridiagonal_pattern(5).toarray()
    assert np.array_equal(pattern, (np.abs(np.subtract.outer(np.arange(5), np.arange(5))) <= 1).astype(float))


# ------------------------------------------------- nothing lost, nothing overwritten
STABLE_RUN = (
    "sweep",
    "scene",
    "solver",
    "regularisation",
    "cells",
    "eps",
    "rtol",
    "status",
    "t_stop",
    "t_steady",
    "steps",
    "rejected",
    "newton_iterations",
    "rhs_evaluations",
    "err_v_surf",
    "err_q",
    "err_h",
    "err_profile",
    "repeats",
    "limit_s",
)


@pytest.fixture
def calls(monkeypatch):
    """The configurations measured and the reference runs made during the test (real ones)."""
    made = {"config": [], "t_end": []}
    run_config, reference_t_end = bench.run_config, bench.reference_t_end

    def counting_config(config, **kwargs):
        made["config"].append(config.solver)
        return run_config(config, **kwargs)

    def counting_t_end(scene, *args):
        made["t_end"].append(scene)
        return reference_t_end(scene, *args)

    monkeypatch.setattr(bench, "run_config", counting_config)
    monkeypatch.setattr(bench, "reference_t_end", counting_t_end)
    return made


@pytest.mark.parametrize("out", ["/proc/heaptransient-test/bench", "plain-file/bench"])
def test_bench_refuses_an_unwritable_out_before_any_run(out, tmp_path, monkeypatch, capsys, calls):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "plain-file").write_text("x")
    assert main(["bench", "--out", out]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--out {out}" in err
    assert calls == {"config": [], "t_end": []}


def test_bench_refuses_a_non_empty_out_unless_overwrite(tmp_path, capsys, calls):
    (tmp_path / "runs.csv").write_text("earlier results\n")
    assert main(["bench", "--out", str(tmp_path), "--json"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--overwrite" in err
    assert main(["bench", "--out", str(tmp_path), "--json", "--resume"]) == 2
    assert "holds no interrupted" in capsys.readouterr().err
    assert (tmp_path / "runs.csv").read_text() == "earlier results\n" and calls["config"] == []
    assert main(["bench", "--out", str(tmp_path), "--json", "--overwrite"]) == 0
    fields, rows = _rows(tmp_path / "runs.csv")
    assert tuple(fields) == bench.RUN_FIELDS and len(rows) == 3
    assert not (tmp_path / bench_progress()).exists()  # removed once the outputs are written


def bench_progress():
    from heaptransient.sweep import RunLog

    return RunLog.NAME


def test_interrupted_bench_resumes_from_its_stored_runs(tmp_path, monkeypatch, capsys, calls, quick_results):
    out = tmp_path / "bench"
    counting = bench.run_config

    def stop_at_second(config, **kwargs):
        if len(calls["config"]) == 1:
            calls["config"].append(config.solver)
            raise KeyboardInterrupt
        return counting(config, **kwargs)

    monkeypatch.setattr(bench, "run_config", stop_at_second)
    assert main(["bench", "--out", str(out), "--json"]) == 130
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "1 of 3" in err and "--resume" in err
    progress = out / bench_progress()
    records = [json.loads(line) for line in progress.read_text().splitlines()[1:]]
    assert [r["key"].split("|")[0] for r in records] == ["t_end", "quick"]  # stored as they were known
    stored_row = records[1]["value"]["row"]

    # a plain second call refuses to overwrite the partial result and says how to continue it
    assert main(["bench", "--out", str(out), "--json"]) == 2
    err = capsys.readouterr().err
    assert "1 finished run of an interrupted heaptransient bench: continue them with --resume" in err

    monkeypatch.setattr(bench, "run_config", counting)
    calls["config"].clear()
    calls["t_end"].clear()
    assert main(["bench", "--out", str(out), "--json", "--resume"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["resumed_runs"] == 1
    assert calls == {"config": ["heap-euler", "pde-scipy-sparse"], "t_end": []}  # only what was not stored
    assert not progress.exists()
    _, rows = _rows(out / "runs.csv")
    _, reference = _rows(quick_results / "runs.csv")
    assert [{k: r[k] for k in STABLE_RUN} for r in rows] == [{k: r[k] for k in STABLE_RUN} for r in reference]
    # the stored measurement is the one in the table (its timings too), not a new one
    assert rows[0]["stepping_wall_s"] == str(stored_row["stepping_wall_s"])
    _, targets = _rows(out / "targets.csv")
    assert len(targets) == len(rows) * len(bench.QUANTITIES) * len(bench.TOLERANCES)


def test_run_plan_without_a_progress_log_is_unchanged():
    """benchmarks/work_precision.py calls run_plan without one: nothing is stored, everything is measured."""
    configs = [bench.Config("pile", "heap-euler", "sqrt", 25, 1e-2, 1e-2, "check")]
    runs, targets, series, t_ends = bench.run_plan(
        configs, limit=5.0, repeats=1, log=lambda msg: None, t_ends={"pile": 50.0}
    )
    assert len(runs) == 1 and runs[0]["status"] in ("ok", "capped") and t_ends == {"pile": 50.0}
    assert set(series) == {bench._key(configs[0])}
