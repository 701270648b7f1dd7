"""Tidy sweeps: the table and the profiles read with plain pandas and xarray give back each run's own result.

The reading code imports nothing of heaptransient. The truths are each scene's own run
(``simulate(scene)``: its summary, ``z`` and final ``u``, in the test's process), the SI
scales computed here from d and g, and the cartesian product of the axes.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from heaptransient import Scene, simulate
from heaptransient.cli import main
from heaptransient.errors import InputError
from heaptransient.run import simulation
from heaptransient.sweep import sweep
from heaptransient.theory.si import si_summary

README = Path(__file__).resolve().parents[1] / "README.md"
SCENARIOS_MD = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"
WIDTHS, FLUXES = (19.0, 57.0), (1.0, 31.5)
AXES = ["width=19,57", "flux=1,31.5", "cells=40"]
D, G = 0.53e-3, 9.81  # the default grains (glass beads) and gravity


def _scene(width, flux):
    return (
        Scene(name="default")
        .with_overrides(width=width, flux=flux, cells=40)
        .with_overrides(name=f"default[width={width:g},flux={flux:g},cells=40]")
    )


@pytest.fixture(scope="module")
def own():
    """Each run of the sweep, run on its own: ``{(width, flux): Result}``."""
    return {(w, q): simulate(_scene(w, q)) for w in WIDTHS for q in FLUXES}


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("tidy")
    argv = ["sweep", *AXES, "--workers", "2", "--out", str(out / "t.csv"), "--profiles", str(out / "p.nc")]
    assert main(argv) == 0
    return out / "t.csv", out / "p.nc"


SUMMARY_KEYS = ("status", "regime", "theta_deg", "v_surf", "q", "h", "t_steady", "t_end", "kinetic_energy", "residual")


def test_the_table_read_with_pandas_is_each_runs_summary(written, own):
    table = pd.read_csv(written[0])
    assert len(table) == 4 and table["scene"].is_unique
    # tidy: the swept keys are columns, and a pivot over them is the width × flux grid
    h = table.pivot(index="width", columns="flux", values="h")
    assert list(h.index) == list(WIDTHS) and list(h.columns) == list(FLUXES)
    assert (table["cells"] == 40).all()
    for (w, q), result in own.items():
        s = result.summary()
        (row,) = table[(table["width"] == w) & (table["flux"] == q)].to_dict("records")
        assert row["scene"] == _scene(w, q).name
        for key in SUMMARY_KEYS:
            assert row[key] == s[key], key
        assert (row["steps"], row["rejected"], row["newton_iterations"]) == (
            s["solver"]["steps"],
            s["solver"]["rejected"],
            s["solver"]["newton_iterations"],
        )
        assert (row["v_surf_cf"], row["q_cf"], row["h_cf"]) == (
            s["closed_form"]["v_surf"],
            s["closed_form"]["q"],
            s["closed_form"]["yield_depth"],
        )
        assert (row["err_q"], row["err_profile"]) == (s["errors"]["q"], s["errors"]["profile"])
        assert math.isnan(row["t_arrest"]) and s["t_arrest"] is None
        # the SI twins: those of the run's own summary, and the scales computed here
        si = si_summary(s, result.scene.material)
        for key in ("h_m", "v_surf_m_per_s", "q_m2_per_s", "t_steady_s", "width_m", "mass_flow_kg_per_s"):
            assert row[key] == si[key], key
        assert row["h_m"] == pytest.approx(s["h"] * D, rel=1e-12)
        assert row["v_surf_m_per_s"] == pytest.approx(s["v_surf"] * math.sqrt(G * D), rel=1e-12)
        assert row["q_m2_per_s"] == pytest.approx(s["q"] * D * math.sqrt(G * D), rel=1e-12)
        assert row["t_steady_s"] == pytest.approx(s["t_steady"] * math.sqrt(D / G), rel=1e-12)
        assert row["h_cf_m"] == pytest.approx(s["closed_form"]["yield_depth"] * D, rel=1e-12)


def test_the_profiles_read_with_xarray_are_each_runs_final_profile(written, own):
    with xr.open_dataset(written[1]) as ds:
        # cells=40 was given: an axis of one value, as in the table
        assert ds.u.dims == ("width", "flux", "cells", "cell") and ds.z.dims == ds.u.dims
        np.testing.assert_array_equal(ds.cells.values, [40])
        ds = ds.sel(cells=40)
        np.testing.assert_array_equal(ds.width.values, WIDTHS)
        np.testing.assert_array_equal(ds.flux.values, FLUXES)
        for (w, q), result in own.items():
            run = ds.sel(width=w, flux=q)
            np.testing.assert_array_equal(run.z.values, result.z)
            np.testing.assert_array_equal(run.u.values, result.u[-1])
            assert int(run.n_cells) == len(result.z) and str(run.status.values) == "steady"
            assert float(run.h) == result.summary()["h"]
        # units and long names as in states.nc
        assert (ds.u.attrs["units"], ds.u.attrs["unit"], ds.u.attrs["si_units"]) == ("1", "sqrt(g d)", "m s-1")
        assert ds.u.attrs["si_per_unit"] == pytest.approx(math.sqrt(G * D), rel=1e-12)
        assert (ds.z.attrs["unit"], ds.z.attrs["si_units"], ds.z.attrs["positive"]) == ("d", "m", "down")
        assert ds.h_m.attrs["units"] == "m" and ds.v_surf_m_per_s.attrs["units"] == "m s-1"
        assert ds.width.attrs["unit"] == "d" and ds.flux.attrs["unit"] == "d sqrt(g d)"
        assert all(ds[name].attrs.get("long_name") for name in ("u", "z", "h", "v_surf", "q", "width", "flux"))


def test_ragged_grids_are_padded_not_interpolated():
    base = Scene(name="ragged").with_overrides(width=19, flux=1)
    result = sweep(base, {"cells": [30, 40]}, profiles=True, workers=1)
    ds = result.profiles
    assert ds.u.dims == ("cells", "cell") and ds.sizes["cell"] == 40
    for n in (30, 40):
        own = simulate(base.with_overrides(cells=n))
        run = ds.sel(cells=n)
        np.testing.assert_array_equal(run.u.values[:n], own.u[-1])
        np.testing.assert_array_equal(run.z.values[:n], own.z)
        assert np.isnan(run.u.values[n:]).all() and np.isnan(run.z.values[n:]).all() and int(run.n_cells) == n
    # the returned table is the one the CSV would hold, one row per run
    assert list(result.table["cells"]) == [30, 40] and list(result.table["status"]) == ["steady", "steady"]


def test_a_failed_run_keeps_its_swept_keys(monkeypatch):
    real = simulation.simulate

    def fails_wide(scene, **kwargs):
        if scene.width == 57:
            raise ValueError("no grid for this one")
        return real(scene, **kwargs)

    monkeypatch.setattr(simulation, "simulate", fails_wide)
    table = sweep(Scene(name="f").with_overrides(cells=40, flux=1), {"width": [19, 57]}, workers=1).table
    assert list(table["status"]) == ["steady", "failed"]
    assert list(table["width"]) == [19.0, 57.0] and list(table["flux_in"]) == [1.0, 1.0]
    assert np.isnan(table["h"][1]) and table["error"][1] == "ValueError: no grid for this one"


def test_a_swept_t_end_is_its_own_column(tmp_path):
    table = sweep(Scene(name="te").with_overrides(cells=40, width=19, flux=1), {"t_end": [5, 10]}, workers=1).table
    assert list(table["t_end_axis"]) == [5.0, 10.0]  # the swept value
    assert list(table["t_end"]) == pytest.approx([5.0, 10.0], rel=1e-12)  # when each run ended (not steady yet)


# ------------------------------------------------- nothing lost, nothing overwritten
def test_existing_profiles_are_refused_before_any_run(tmp_path, capsys, monkeypatch):
    ran = []
    monkeypatch.setattr(simulation, "simulate", lambda scene, **kw: ran.append(scene) or None)
    (tmp_path / "p.nc").write_text("somebody's file")
    argv = ["sweep", "width=19", "cells=40", "--workers", "1", "--profiles", str(tmp_path / "p.nc")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--profiles" in err and "--overwrite" in err and ran == []
    assert (tmp_path / "p.nc").read_text() == "somebody's file"


def test_an_interrupted_sweep_keeps_its_profiles_and_resume_completes_them(tmp_path, capsys, monkeypatch, written):
    real = simulation.simulate
    stop = "default[width=57,flux=1,cells=40]"
    out, nc = tmp_path / "t.csv", tmp_path / "p.nc"
    argv = ["sweep", *AXES, "--workers", "1", "--out", str(out), "--profiles", str(nc)]

    def interrupt(scene, **kwargs):
        if scene.name == stop:
            raise KeyboardInterrupt
        return real(scene, **kwargs)

    monkeypatch.setattr(simulation, "simulate", interrupt)
    assert main(argv) == 130
    assert "2 of 4" in capsys.readouterr().err and not nc.exists()
    done = []
    monkeypatch.setattr(simulation, "simulate", lambda scene, **kw: done.append(scene.name) or real(scene, **kw))
    assert main([*argv, "--resume"]) == 0
    assert done == [stop, "default[width=57,flux=31.5,cells=40]"]  # only the runs not stored yet
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.nc", "t.csv"]  # the partial store is gone
    with xr.open_dataset(nc) as resumed, xr.open_dataset(written[1]) as whole:
        for name in ("u", "z", "v_surf", "h", "steps", "status"):
            np.testing.assert_array_equal(resumed[name].values, whole[name].values)


# ------------------------------------------------- the docs' example
def _example(path: Path) -> str:
    match = re.search(r"<!-- sweep example -->\s*```python\n(.*?)```", path.read_text(encoding="utf-8"), re.S)
    assert match, f"{path.name} has no sweep example after <!-- sweep example -->"
    return match.group(1)


@pytest.mark.parametrize("doc", [README, SCENARIOS_MD], ids=["README", "scenarios.md"])
def test_the_docs_example_plots_h_against_w_from_the_table(doc, written, tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    code = _example(doc)
    assert len([line for line in code.splitlines() if line.strip()]) <= 6
    monkeypatch.chdir(tmp_path)
    (tmp_path / "table.csv").write_bytes(written[0].read_bytes())
    namespace: dict = {}
    exec(compile(code, doc.name, "exec"), namespace)  # noqa: S102
    assert (tmp_path / "h_of_w.png").stat().st_size > 0
    lines = namespace["ax"].get_lines()
    assert len(lines) == len(FLUXES)
    table = pd.read_csv(written[0])  # as the example reads it (its values are each run's own: first test)
    for line, q in zip(lines, FLUXES):
        np.testing.assert_array_equal(line.get_xdata(), WIDTHS)
        expected = [table[(table["width"] == w) & (table["flux"] == q)]["h"].item() for w in WIDTHS]
        np.testing.assert_array_equal(line.get_ydata(), expected)
    import matplotlib.pyplot as plt

    plt.close("all")


def test_the_dask_path_gives_the_same_tidy_table_and_profiles(written):
    distributed = pytest.importorskip("dask.distributed")
    base = Scene(name="default").with_overrides(cells=40)
    axes = {"width": ["19", "57"], "flux": ["1", "31.5"]}
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster,
        distributed.Client(cluster) as client,
    ):
        result = sweep(base, axes, profiles=True, scheduler=client)
    table = pd.read_csv(written[0])
    for key in ("width", "flux", "status", "v_surf", "q", "h", "h_m", "steps"):
        assert list(result.table[key]) == list(table[key]), key
    with xr.open_dataset(written[1]) as ds:
        np.testing.assert_array_equal(result.profiles.u.values, ds.u.sel(cells=40).values)
        np.testing.assert_array_equal(result.profiles.z.values, ds.z.sel(cells=40).values)


SECTION = {"model": "section", "flux": 5.0, "cells": 24, "cells_y": 8, "eps": 1e-3}


def test_a_section_sweep_has_each_runs_summary_and_the_sections_columns(tmp_path):
    """width × wall over a section scene: each row is its run's summary; h against the closed form's velocity-criterion h."""
    base = Scene(name="sec").with_overrides(**SECTION)
    out = tmp_path / "sec.csv"
    table = sweep(base, {"width": [19, 27], "wall": ["coulomb", "noslip"]}, out=out, workers=1).table
    assert list(pd.read_csv(out).columns) == list(table.columns)
    for col in ("v_wall", "h_wall", "h_yield", "h_yield_wall", "wall_share", "v_wall_m_per_s", "h_wall_m"):
        assert col in table.columns, col
    assert list(table.columns).count("wall") == 1  # the swept key's column
    assert len(table) == 4 and set(table["status"]) == {"steady"}
    for _, row in table.iterrows():
        scene = base.with_overrides(width=row["width"], wall=row["wall"])
        s = simulate(scene).summary()
        for key in ("theta_deg", "v_surf", "q", "h", "v_wall", "h_wall", "h_yield"):
            assert row[key] == pytest.approx(s[key], rel=1e-12), key
        assert row["model"] == "section"
        assert row["h_cf"] == pytest.approx(s["closed_form"]["h_velocity"], rel=1e-12)
        assert row["h_cf_m"] == pytest.approx(row["h_cf"] * D, rel=1e-12)
        assert row["h_wall_m"] == pytest.approx(s["h_wall"] * D, rel=1e-12)
        if row["wall"] == "noslip":  # no 2-D correction against the smooth-wall column
            assert math.isnan(row["err_h"]) and row["v_wall"] == 0.0
        else:
            assert row["err_h"] == pytest.approx(s["h"] / s["closed_form"]["h_velocity"] - 1.0, rel=1e-9)


def test_a_section_sweep_refuses_profiles_before_any_run(tmp_path):
    out, nc = tmp_path / "sec.csv", tmp_path / "sec.nc"
    with pytest.raises(InputError, match=r"--profiles .* u\(y, z\): drop --profiles"):
        sweep(Scene().with_overrides(**SECTION), {"width": [19, 27]}, out=out, profiles=nc, workers=1)
    assert list(tmp_path.iterdir()) == []


def test_a_nonlocal_sweep_has_the_laws_own_columns(tmp_path):
    """angle over a non-local column: γ̇(0), the creep length and max g in each row, equal to its run's summary, with SI twins."""
    base = Scene(name="nl").with_overrides(rheology="nonlocal", width=57, cells=60, t_end=20.0)
    out = tmp_path / "nl.csv"
    table = sweep(base, {"angle": [24.0, 25.0]}, out=out, workers=1).table
    assert list(pd.read_csv(out).columns) == list(table.columns)
    for _, row in table.iterrows():
        s = simulate(base.with_overrides(angle=row["angle"])).summary()
        for key in ("surface_shear_rate", "creep_length", "max_fluidity"):
            assert row[key] == pytest.approx(s[key], rel=1e-12), key
            assert row[key] > 0.0
        assert row["creep_length_m"] == pytest.approx(row["creep_length"] * D, rel=1e-12)
        assert row["surface_shear_rate_per_s"] == pytest.approx(
            row["surface_shear_rate"] * math.sqrt(9.81 / D), rel=1e-9
        )
    local = sweep(Scene(name="loc").with_overrides(t_end=2.0), {"angle": [25.0]}, workers=1).table
    assert "creep_length" not in local.columns  # a local sweep's table is unchanged
