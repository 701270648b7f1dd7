"""Runs of every kind the plots must draw (:mod:`run_kinds`), written once per session."""

from __future__ import annotations

import pytest
from run_kinds import KINDS
from stop_runs import stop_after

from heaptransient.rundirs import RunInterrupted, run_to_directory


@pytest.fixture(scope="session")
def run_dirs(tmp_path_factory):
    """``{kind: run directory}``, written without plots (the tests draw them)."""
    from heaptransient.output.writer import CsvDiagnostics

    root = tmp_path_factory.mktemp("kinds")
    dirs = {}
    for kind, scene in KINDS.items():
        _, dirs[kind] = run_to_directory(scene, root / kind, plots=False)
    with stop_after(CsvDiagnostics, "handle", 30), pytest.raises(RunInterrupted):
        run_to_directory(KINDS["steady"].with_overrides(name="interrupted"), root / "interrupted", plots=False)
    dirs["interrupted"] = root / "interrupted"
    return dirs
