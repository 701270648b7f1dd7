"""``heaptransient run model=section rheology=nonlocal … --json``: the non-local section, its keys, its run directory.

Truths: the in-memory run of the same scene (``simulate``), the stored files agreeing with each other
(states.h5, states.nc, diagnostics.csv, summary.json), xarray opening states.nc, and the SI scales
computed here.
"""

import json
import math
import subprocess
import sys

import h5py
import numpy as np
import pytest

from heaptransient import Scene, simulate
from heaptransient.output.files import read_diagnostics
from heaptransient.output.netcdf import read_states_nc
from heaptransient.run.section_fluidity_diagnostics import FIELDS

# a pile (no rigid bottom): the centre line's creep tail lies inside the grid
ARGV = ["model=section", "rheology=nonlocal", "width=19", "angle=24", "cells=30", "cells_y=8"]
D, G = 0.53e-3, 9.81  # glass beads, m; m/s²


@pytest.fixture(scope="module")
def section_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("nonlocal_section")
    out = tmp / "run"
    done = subprocess.run(
        [sys.executable, "-m", "heaptransient", "run", *ARGV, "--out", str(out), "--json"],
        capture_output=True, text=True, check=False, cwd=tmp,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout), out


def test_run_json_has_the_section_s_keys_and_the_non_local_ones(section_run):
    summary, _ = section_run
    for key in ("status", "theta_deg", "t_steady", "q", "v_surf", "h", "v_wall", "h_wall", "closed_form", "errors"):
        assert key in summary, key
    assert summary["model"] == "section" and summary["rheology"]["law"] == "nonlocal"
    assert summary["status"] == "steady"
    for key in ("surface_shear_rate", "creep_length", "h_yield", "max_fluidity"):
        assert isinstance(summary[key], float) and math.isfinite(summary[key]) and summary[key] > 0, key
    # the run directory's run is the in-memory run of the same scene
    memory = simulate(Scene().with_overrides(**dict(a.split("=") for a in ARGV))).summary()
    for key in ("t_steady", "v_surf", "q", "h", "h_yield", "surface_shear_rate", "creep_length", "max_fluidity"):
        assert summary[key] == memory[key], key
    si = summary["si"]
    assert si["surface_shear_rate_per_s"] == pytest.approx(summary["surface_shear_rate"] * math.sqrt(G / D), rel=1e-14)
    assert si["creep_length_m"] == pytest.approx(summary["creep_length"] * D, rel=1e-14)


def test_the_run_directory_holds_u_and_g_of_the_section(section_run):
    summary, out = section_run
    rows = read_diagnostics(out / "diagnostics.csv", required=FIELDS)
    for key in ("v_surf", "q", "h", "v_wall", "surface_shear_rate", "creep_length", "max_fluidity"):
        assert rows[key][-1] == summary[key], key
    with h5py.File(out / "states.h5") as f:
        data = np.asarray(f["data"])
        assert json.loads(f.attrs["fields"]) == ["u", "g"] and json.loads(f.attrs["model"]) == "section"
        y = json.loads(f.attrs["y"])
    assert data.shape == (rows["t"].size, 2, 4, 30)  # (u, g) on the half channel's 4 × 30 cells
    nc = read_states_nc(out / "states.nc")
    np.testing.assert_array_equal(nc.u, data[:, 0])
    np.testing.assert_array_equal(nc.g, data[:, 1])
    assert np.max(data[-1, 1]) == summary["max_fluidity"]
    assert sorted(p.name for p in out.glob("*.png")) == ["section.png", "timeseries.png"]
    xr = pytest.importorskip("xarray")
    with xr.open_dataset(out / "states.nc") as ds:
        assert ds["u"].dims == ds["g"].dims == ("t", "y", "z")
        np.testing.assert_array_equal(ds["y"].values, y)
        np.testing.assert_array_equal(ds["g"].values, data[:, 1])
        g, u = ds["g"].attrs, ds["u"].attrs
        assert (g["unit"], g["si_units"], g["units"]) == ("sqrt(g/d)", "s-1", "1")
        assert g["si_per_unit"] == pytest.approx(math.sqrt(G / D), rel=1e-12)
        assert (u["unit"], u["si_units"]) == ("sqrt(g d)", "m s-1")
        assert ds["y_m"].attrs["units"] == "m" and ds["t_s"].attrs["units"] == "s"
        assert ds["creep_length"].attrs["si_units"] == "m"
        assert "g(y, z, t)" in ds.attrs["title"]


def test_the_printed_block_names_the_static_depth_and_the_column_s_threshold(section_run, capsys):
    from heaptransient.cli import _print_summary

    summary, _ = section_run
    _print_summary(summary)
    text = capsys.readouterr().out
    assert "non-local fluidity (linear), A = 0.48, t0 = 1" in text
    assert f"γ̇(0)*         {summary['surface_shear_rate']:.6g}" in text
    assert f"creep length  {summary['creep_length']:.6g}" in text
    assert f"static depth  h* {summary['h_yield']:.6g} centre" in text and "drifts with eps" not in text
    assert "of the fluidity column at this width" in text and "section/column − 1" in text
