"""The one Result (heaptransient.run.result): the summary keys of each kind of run, the closed form it compares with."""

import json

import numpy as np
import pytest

from heaptransient import Scene, simulate
from heaptransient.run.result import FedResult, Result

HEAD = [
    "scene", "status", "regime", "t_end", "t_steady", "t_arrest", "t_accel", "accel_depth",
    "surface_acceleration", "theta_deg", "width", "bottom", "v_surf", "q", "h", "kinetic_energy",
    "residual", "closed_form", "errors",
]  # fmt: skip
SOLVER = [
    "method", "steps", "rejected", "newton_failures", "newton_iterations", "mean_newton_per_step",
    "cells", "grid_depth", "regularisation", "eps", "dt_max",
]  # fmt: skip


def test_a_fixed_run_summarises_with_the_keys_of_a_fixed_run():
    result = simulate(Scene().with_overrides(cells=40, t_end=5))
    summary = result.summary()
    assert type(result) is Result and not result.fed
    assert list(summary) == [*HEAD, "solver", "wall_time_s", "notes"]
    assert list(summary["closed_form"]) == ["v_surf", "q", "h", "yield_depth"]
    assert list(summary["errors"]) == ["v_surf", "q", "h", "profile"]
    assert list(summary["solver"]) == [*SOLVER, "dt_over_explicit_limit"]
    cf = result.pde.steady
    assert (
        summary["theta_deg"] == cf.theta_deg and summary["errors"]["v_surf"] == result.final["v_surf"] / cf.v_surf - 1
    )
    profile = result.closed_form_profile()
    assert summary["errors"]["profile"] == np.max(np.abs(result.u[-1] - profile)) / cf.v_surf
    json.dumps(summary)


def test_a_fed_run_summarises_with_the_feed_and_its_mass_balance():
    scene = Scene().with_overrides(width=57, feed=31.5, length=1000, initial_angle=24.5, cells=30, t_end=50)
    result = simulate(scene)
    summary = result.summary()
    assert FedResult is Result and result.fed
    assert list(summary) == [*HEAD, "mass_error", "feed", "nucleation", "phases", "solver", "wall_time_s", "notes"]
    assert list(summary["closed_form"]) == ["v_surf", "q", "h", "yield_depth", "theta_deg"]
    assert list(summary["errors"]) == ["v_surf", "q", "h", "theta_deg", "profile"]
    assert list(summary["solver"]) == SOLVER
    assert summary["theta_deg"] == result.final["theta"]
    assert summary["errors"]["theta_deg"] == pytest.approx(result.final["theta"] - result.pde.target.theta_deg)
    assert summary["feed"]["fed_mass"] == pytest.approx(
        31.5 * result.times[-1], rel=1e-12
    )  # ∫Q_in dt of a constant feed
    assert summary["phases"] == [{"kind": "heap", "t_start": 0.0, "t_end": result.times[-1]}]
    json.dumps(summary)
