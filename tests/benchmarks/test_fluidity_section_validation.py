"""benchmarks/fluidity_section_validation.py: each case carries its Q* at the section's own θ, and its coarse check."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

import fluidity_section_validation as fsv  # noqa: E402  (benchmarks/ is not a package)


def test_a_case_carries_its_flux_at_the_sections_own_angle():
    """W* = 57, Q* = 31.5 on a coarse grid: the secant's θ carries Q* (q is the section's width-averaged flux), the
    profile V(y)/V_max rises towards the centre line below 1, and the coarse check differs by a grid error (< 1 %)."""
    case = next(c for c in fsv.sv.cases() if c["name"] == "W*=57 Q*=31.5")
    row = fsv.run_case(case, 60, 16)
    assert row["theta_source"] == fsv.THETA_SOURCE["flux"]
    assert abs(row["q"] / 31.5 - 1.0) < 1e-6
    profile = np.array(row["profile"])
    assert np.all(np.diff(profile) > 0) and profile[-1] < 1.0
    assert row["v_wall"] < row["v_centre"] and row["h_wall"] < row["h_centre"]
    assert all(abs(e) < 1e-2 for e in row["err"].values()), row["err"]
