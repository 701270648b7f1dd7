"""``heaptransient run model=section … --json``: the column's keys and the section's, and its run directory."""

import json
import subprocess
import sys

import numpy as np
import pytest

from heaptransient.output.files import read_diagnostics
from heaptransient.run.section_diagnostics import FIELDS


def test_run_section_json_and_directory(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["model=section", "width=19", "angle=24", "bottom=10", "cells=16", "cells_y=8", "eps=1e-3", "t_end=20"]
    done = subprocess.run(
        [sys.executable, "-m", "heaptransient", "run", *argv, "--out", str(out), "--json"],
        capture_output=True, text=True, check=False, cwd=tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    summary = json.loads(done.stdout)
    for key in ("status", "theta_deg", "t_steady", "q", "v_surf", "h", "v_wall", "h_wall", "closed_form"):
        assert key in summary, key
    assert summary["model"] == "section" and abs(summary["theta_deg"] - 24.0) <= 1e-12
    assert summary["closed_form"]["v_surf"] > 0
    rows = read_diagnostics(out / "diagnostics.csv", required=FIELDS)
    assert rows["t"][-1] == 20.0
    assert rows["v_surf"][-1] == summary["v_surf"] and rows["q"][-1] == summary["q"]
    import h5py

    with h5py.File(out / "states.h5") as f:
        data = np.asarray(f["data"])
    assert data.shape[1:] == (4, 16)  # u(y, z) on the half channel
    assert data.shape[0] == rows["t"].size
    from heaptransient.output.netcdf import read_states_nc

    nc = read_states_nc(out / "states.nc")
    np.testing.assert_array_equal(nc.u, data)
    assert nc.diagnostics["v_wall"][-1] == summary["v_wall"]
    assert sorted(p.name for p in out.glob("*.png")) == ["section.png", "timeseries.png"]
    si = summary["si"]
    scale = si["v_surf_m_per_s"] / summary["v_surf"]
    assert si["v_wall_m_per_s"] == pytest.approx(summary["v_wall"] * scale, rel=1e-14)
    assert si["h_wall_m"] == pytest.approx(summary["h_wall"] * si["grain_diameter_m"], rel=1e-14)
    for key in ("h_yield", "h_yield_wall"):
        assert si[f"{key}_m"] == pytest.approx(summary[key] * si["grain_diameter_m"], rel=1e-14)
    assert si["closed_form"]["h_velocity_m"] == pytest.approx(
        summary["closed_form"]["h_velocity"] * si["grain_diameter_m"], rel=1e-14
    )
    assert si["energy"]["wall_dissipation_W_per_m2"] > 0
    from heaptransient.cli import _print_summary

    _print_summary(summary)  # the block a run without --json prints
    text = capsys.readouterr().out
    assert "on the centre line" in text and "width-averaged" in text and "section/column − 1" in text
    assert f"wall          V_surf* {summary['v_wall']:.6g}" in text and "rel. error" not in text
