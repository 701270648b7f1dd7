"""benchmarks/fluidity_validation.py: its θ(Q*) by transient runs against the run's own steady θ(Q*), and its h estimator."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

import fluidity_validation as fv  # noqa: E402  (benchmarks/ is not a package)


def test_velocity_depth_is_exact_on_a_linear_profile():
    z = np.linspace(0.0, 10.0, 11)
    u = 2.0 * (1.0 - z / 10.0)
    assert fv.velocity_depth(z, u, 2.0, 0.05) == pytest.approx(9.5, abs=1e-12)
    assert fv.velocity_depth(z, u, 2.0, 0.2) == pytest.approx(8.0, abs=1e-12)


@pytest.mark.slow
def test_theta_of_q_by_transient_runs_is_the_steady_one():
    """W* = 57, Q* = 31.5, where the run's own steady θ(Q) search works: the two routes give one angle."""
    scene = fv.BASE.with_overrides(name="tq", width=57, flux=31.5, cells=100)
    steady = fv.simulate(scene)
    assert steady.pde.theta_source == fv.THETA_SOURCE["flux"]
    run = fv.transient_flux_angle(scene, 31.5, steady.scene.steady().tan_theta)
    assert abs(run.final["q"] / 31.5 - 1.0) < 1e-7
    assert abs(run.pde.tan_theta / steady.pde.tan_theta - 1.0) < 1e-6
