"""benchmarks/compare_trees.py: two source trees timed row by row in one session (speed is reported, not asserted)."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "benchmarks" / "compare_trees.py"
spec = importlib.util.spec_from_file_location("compare_trees", SCRIPT)
ct = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ct)

ROW = {"section": "sweep", "key": ["solvers", "pile", "heap-euler", "sqrt", 25, 1e-2, 1e-2]}


def _m(cpu_s, steps=10, newton=20, status="ok", wall_s=None):
    wall_s = wall_s if wall_s is not None else cpu_s and 2 * cpu_s
    return {"status": status, "cpu_s": cpu_s, "wall_s": wall_s, "steps": steps, "newton_iterations": newton}


def test_the_summary_takes_the_best_round_of_each_tree_and_flags_what_is_slower():
    rows = [
        ROW,
        {"section": "fed", "cells": 50, "rtol": 1e-2},
        {"section": "physical", "width": 57, "scaled_flux": 1e-3},
    ]
    names = [ct.row_id(r) for r in rows]
    runs = {
        names[0]: {"old": [_m(1.0), _m(1.2)], "new": [_m(1.15, wall_s=2.0), _m(1.3)]},  # 15 % slower at best
        names[1]: {"old": [_m(2.0)], "new": [_m(2.1, steps=11)]},  # 5 %: within, but other work
        names[2]: {"old": [_m(1.0)], "new": [_m(None, status="capped")]},
    }
    slower, other, capped = ct.summarise(rows, runs, threshold=0.10)
    assert slower["old_s"] == 1.0 and slower["new_s"] == 1.15 and slower["ratio"] == pytest.approx(1.15)
    assert slower["old_spread"] == pytest.approx(0.2) and slower["flags"] == ["SLOWER"]
    assert slower["other_ratio"] == pytest.approx(1.0)  # the wall times: 2.0 against 2.0
    assert ct.summarise(rows, runs, threshold=0.10, clock="wall")[0]["flags"] == []
    assert other["ratio"] == pytest.approx(1.05) and other["flags"] == ["steps differ"]
    assert capped["ratio"] is None and capped["flags"] == ["not compared"] and capped["new_status"] == "capped"
    text = ct.table([slower, other, capped], 0.10)
    assert "2 rows compared" in text and "1 more than 10% slower" in text and "new capped" in text


def test_a_tree_compared_with_itself_runs_each_row_in_its_own_environment(tmp_path):
    out = tmp_path / "out"
    args = [str(ROOT), str(ROOT), "--quick", "--match", "plane/plane heap-trbdf2", "--rounds", "1"]
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), *args, "--repeats", "1", "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode in (0, 1), proc.stderr  # 1: noise made the one row "slower", which is not asserted
    report = json.loads((out / "compare.json").read_text())
    (line,) = report["lines"]
    assert line["row"].startswith("plane/plane heap-trbdf2") and line["ratio"] is not None
    assert line["old_steps"] == line["new_steps"] > 0 and "steps differ" not in line["flags"]
    assert set(report["runs"][line["row"]]) == {"old", "new"}
    assert "| plane/plane heap-trbdf2" in (out / "compare.md").read_text()


def test_the_child_refuses_a_package_from_another_tree(tmp_path):
    fake = tmp_path / "tree"
    (fake / "benchmarks").mkdir(parents=True)
    (fake / "benchmarks" / "harness.py").write_text("")
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), "child", "--tree", str(fake), "plan"],
        input="{}",
        capture_output=True,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        check=False,
    )
    assert proc.returncode != 0 and "not from" in proc.stderr
