"""``heaptransient run rheology=nonlocal … --json``: the non-local column, its keys, and its run directory.

Truths: the in-memory run of the same scene (``simulate``: the run directory must hold the
non-local column's run, not the local column's that the CLI once ran), the stored files
agreeing with each other (states.h5, states.nc, diagnostics.csv, summary.json), and the SI
scales computed here.
"""

import json
import math
import subprocess
import sys

import h5py
import numpy as np
import pytest
from bad_inputs import CASES, run_case

from heaptransient import Scene, simulate
from heaptransient.output.files import read_diagnostics
from heaptransient.output.netcdf import read_states_nc
from heaptransient.run.fluidity_diagnostics import FIELDS

ARGV = ["rheology=nonlocal", "width=19", "angle=24", "cells=40"]
D, G = 0.53e-3, 9.81  # glass beads, m; m/s²


def _run(tmp_path, argv, *flags):
    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "heaptransient", "run", *argv, "--out", str(out), "--json", *flags],
        capture_output=True, text=True, check=False, cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout), out


@pytest.fixture(scope="module")
def nonlocal_run(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("nonlocal"), ARGV)


def test_run_json_has_the_column_s_keys_and_the_non_local_ones_of_the_non_local_run(nonlocal_run):
    summary, _ = nonlocal_run
    for key in ("status", "theta_deg", "t_steady", "q", "v_surf", "h", "closed_form", "errors", "solver"):
        assert key in summary, key
    assert summary["rheology"]["law"] == "nonlocal" and summary["status"] == "steady"
    # the run directory's run is the in-memory non-local run of the same scene, not the local column's
    memory = simulate(Scene().with_overrides(**dict(a.split("=") for a in ARGV))).summary()
    for key in ("t_steady", "v_surf", "q", "h", "surface_shear_rate", "creep_length", "max_fluidity"):
        assert summary[key] == memory[key], key
    # the non-local correction: a finite surface shear rate (0 in the local law) and a creep tail below h
    assert summary["surface_shear_rate"] > 0 and summary["creep_length"] > 0
    assert abs(summary["errors"]["v_surf"]) > 0.05  # far from the local law's V_surf: not the local column


def test_the_run_directory_holds_u_and_g_in_every_file(nonlocal_run):
    summary, out = nonlocal_run
    rows = read_diagnostics(out / "diagnostics.csv", required=FIELDS)
    for key in ("v_surf", "q", "h", "surface_shear_rate", "max_fluidity"):
        assert rows[key][-1] == summary[key], key
    with h5py.File(out / "states.h5") as f:
        data = np.asarray(f["data"])
        assert json.loads(f.attrs["fields"]) == ["u", "g"] and json.loads(f.attrs["rheology"]) == "nonlocal"
    cells = summary["solver"]["cells"]
    assert data.shape == (rows["t"].size, 2, cells)
    nc = read_states_nc(out / "states.nc")
    np.testing.assert_array_equal(nc.u, data[:, 0])
    np.testing.assert_array_equal(nc.g, data[:, 1])
    np.testing.assert_array_equal(nc.times, rows["t"])
    assert nc.diagnostics["surface_shear_rate"][-1] == summary["surface_shear_rate"]
    assert nc.diagnostics["creep_length"][-1] == summary["creep_length"]
    assert np.max(data[-1, 1]) == summary["max_fluidity"]
    assert "g(z, t)" in nc.attrs["title"]
    with h5py.File(out / "states.nc") as f:
        g = f["g"].attrs
        assert (g["unit"], g["si_units"], g["units"]) == ("sqrt(g/d)", "s-1", "1")
        assert g["si_per_unit"] == pytest.approx(math.sqrt(G / D), rel=1e-12)
        assert "fluidity" in g["long_name"]
        assert f["creep_length"].attrs["si_units"] == "m" and f["surface_shear_rate"].attrs["si_units"] == "s-1"
    stored = json.loads((out / "summary.json").read_text())
    assert {k: stored[k] for k in ("surface_shear_rate", "creep_length", "rheology")} == {
        k: summary[k] for k in ("surface_shear_rate", "creep_length", "rheology")
    }
    si = summary["si"]
    assert si["surface_shear_rate_per_s"] == pytest.approx(summary["surface_shear_rate"] * math.sqrt(G / D), rel=1e-14)
    assert si["creep_length_m"] == pytest.approx(summary["creep_length"] * D, rel=1e-14)
    assert sorted(p.name for p in out.glob("*.png")) == ["kymograph.png", "profile.png", "timeseries.png"]


def test_the_printed_block_shows_the_non_local_lines_and_the_local_law_beside(nonlocal_run, capsys):
    from heaptransient.cli import _print_summary

    summary, _ = nonlocal_run
    _print_summary(summary)
    text = capsys.readouterr().out
    assert "non-local fluidity (linear), A = 0.48, t0 = 1" in text
    assert f"γ̇(0)*         {summary['surface_shear_rate']:.6g}" in text and "1/s" in text
    assert f"creep length  {summary['creep_length']:.6g}" in text
    assert f"(local law {summary['closed_form']['v_surf']:.6g}, non-local/local − 1 = " in text
    assert "rel. error" not in text and "θ_c = " in text


def test_width_inf_runs_an_incline_without_side_walls(tmp_path):
    """``width=inf`` is no side walls for run as for steady: the model's h_stop, the plots drawn."""
    summary, out = _run(tmp_path, ["rheology=nonlocal", "width=inf", "bottom=20", "angle=25", "cells=40"])
    assert summary["width"] is None and summary["regime"] == "plane" and summary["status"] == "steady"
    assert summary["thresholds"]["h_stop"] > 0 and "mass_flow_kg_per_s" not in summary["si"]
    assert (out / "profile.png").stat().st_size > 0


@pytest.mark.parametrize("case", [c for c in CASES if c.what.startswith("non-local")], ids=lambda c: c.what)
def test_a_refused_non_local_scene_writes_nothing(case, tmp_path):
    """Negative A, t0 ≤ 0, exact yield, the section's unknown wall condition, a feed: one line naming the field, exit 2, no file made."""
    work = tmp_path / "work"
    work.mkdir()
    status, out, err, _ = run_case(case, work, tmp_path / "templates")
    assert status == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    assert list(work.iterdir()) == []
