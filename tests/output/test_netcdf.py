"""``states.nc``: a fresh run's states read with xarray alone, checked against the run's own result.

The reading code of the first tests imports nothing of heaptransient: the file must be
usable by the tools of the field. The truths are the run's in-memory Result (times,
depths, profiles, diagnostics) and the SI scales computed here from d and g.
"""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pytest
import xarray as xr
from stop_runs import stop_after

from heaptransient import Scene
from heaptransient.errors import RunFileError
from heaptransient.rundirs import RunInterrupted, resume_run, run_to_directory

FIXED = Scene(name="nc-fixed").with_overrides(width=19, flux=1, cells=60)
FED = Scene(name="nc-fed").with_overrides(width=57, feed=31.5, length=1000, initial_angle=24.5, cells=40, t_end=3000)
D = 0.53e-3  # the scenes' grain diameter in m (glass beads)
G = 9.81


@pytest.fixture(scope="module")
def fixed(tmp_path_factory):
    return run_to_directory(FIXED, tmp_path_factory.mktemp("nc") / "fixed", plots=False)


@pytest.fixture(scope="module")
def fed(tmp_path_factory):
    return run_to_directory(FED, tmp_path_factory.mktemp("nc") / "fed", plots=False)


def test_xarray_opens_a_fresh_run_with_its_coordinates_units_and_values(fixed):
    result, run_dir = fixed
    with xr.open_dataset(run_dir / "states.nc") as ds:
        assert set(ds.u.dims) == {"t", "z"} and ds.u.dims == ("t", "z")
        np.testing.assert_array_equal(ds.t.values, result.times)
        np.testing.assert_array_equal(ds.z.values, result.z)
        np.testing.assert_array_equal(ds.u.values, result.u)
        for name in ("v_surf", "q", "h", "residual"):
            np.testing.assert_array_equal(ds[name].values, result.diagnostics[name])
        # the closed form where it exists, and the final state near it
        np.testing.assert_allclose(ds.u.isel(t=-1), ds.closed_form_u, rtol=0, atol=1e-3 * float(ds.closed_form_u[0]))
        # units: CF's "1" with the paper's unit and the SI one named; SI coordinates
        assert (ds.t.attrs["units"], ds.t.attrs["unit"], ds.t.attrs["si_units"]) == ("1", "sqrt(d/g)", "s")
        assert (ds.z.attrs["unit"], ds.z.attrs["si_units"], ds.z.attrs["positive"]) == ("d", "m", "down")
        assert (ds.u.attrs["unit"], ds.u.attrs["si_units"]) == ("sqrt(g d)", "m s-1")
        assert ds.u.attrs["si_per_unit"] == pytest.approx(math.sqrt(G * D), rel=1e-12)
        assert ds.t.attrs["si_per_unit"] == pytest.approx(math.sqrt(D / G), rel=1e-12)
        np.testing.assert_allclose(ds.t_s.values, result.times * math.sqrt(D / G), rtol=1e-12)
        np.testing.assert_allclose(ds.z_m.values, result.z * D, rtol=1e-12)
        assert {"t_s", "z_m"} <= set(ds.coords) and ds.t_s.attrs["units"] == "s" and ds.z_m.attrs["units"] == "m"
        assert all(ds[name].attrs.get("long_name") for name in ds.variables if name != "z_bounds")
        # cell bounds enclose their centres; the faces tile the column
        bounds = ds.z_bounds.values
        assert np.all(bounds[:, 0] < ds.z.values) and np.all(ds.z.values < bounds[:, 1])
        np.testing.assert_array_equal(bounds[1:, 0], bounds[:-1, 1])
        # the scene, the closed form, the status and the format as attributes
        assert ds.attrs["Conventions"].startswith("CF-") and ds.attrs["heaptransient_format_version"] == 1
        assert json.loads(ds.attrs["scene"])["channel"]["width"] == 19
        assert ds.attrs["closed_form_v_surf"] == result.closed_form.v_surf
        assert ds.attrs["status"] == result.status == "steady" and ds.attrs["t_steady"] == result.t_steady


def test_a_fed_run_stores_its_profiles_on_the_fixed_output_depths(fed):
    result, run_dir = fed
    with xr.open_dataset(run_dir / "states.nc") as ds:
        np.testing.assert_array_equal(ds.z.values, result.z)
        np.testing.assert_array_equal(ds.u.values, result.u)
        np.testing.assert_array_equal(ds.theta.values, result.diagnostics["theta"])
        assert ds.surface.attrs["si_units"] == "m" and ds.feed.attrs["si_units"] == "m2 s-1"
        assert ds.attrs["closed_form_theta_deg"] == result.closed_form.theta_deg


def test_the_file_agrees_with_what_h5netcdf_itself_writes(fixed, tmp_path):
    """The h5py writer lays the file out as h5netcdf does: the same Dataset and the same netCDF-4 bookkeeping."""
    import h5netcdf

    from heaptransient.output import load_run
    from heaptransient.output.layout import layout

    _, run_dir = fixed
    lay = layout(load_run(run_dir))
    reference = tmp_path / "h5netcdf.nc"
    with h5netcdf.File(reference, "w") as f:
        f.dimensions = dict(lay.dims)
        for name, var in {**lay.coords, **lay.variables}.items():
            created = f.create_variable(name, var.dims, float, data=var.data)
            created.attrs.update(var.attrs)
            if name in lay.variables and name != "z_bounds":
                created.attrs["coordinates"] = {2: "t_s z_m"}.get(len(var.dims), "t_s" if var.dims == ("t",) else "z_m")
        f.attrs.update(lay.attrs)
    with xr.open_dataset(run_dir / "states.nc") as ours, xr.open_dataset(reference) as theirs:
        xr.testing.assert_identical(ours, theirs)
    with h5py.File(run_dir / "states.nc") as ours, h5py.File(reference) as theirs:
        assert sorted(ours) == sorted(theirs)
        for name in theirs:
            for key in ("_Netcdf4Dimid", "_Netcdf4Coordinates", "CLASS", "NAME"):
                assert (key in ours[name].attrs) == (key in theirs[name].attrs), (name, key)
                if key in theirs[name].attrs:
                    assert np.array_equal(ours[name].attrs[key], theirs[name].attrs[key]), (name, key)
            assert ours[name].dims[0].keys() == theirs[name].dims[0].keys(), name


def test_an_interrupted_run_has_its_states_nc_and_a_resume_rewrites_it_whole(tmp_path, fixed):
    from heaptransient.output.writer import CsvDiagnostics

    reference, _ = fixed
    with stop_after(CsvDiagnostics, "handle", 40), pytest.raises(RunInterrupted):
        run_to_directory(FIXED, tmp_path, plots=False)
    with xr.open_dataset(tmp_path / "states.nc") as ds:
        assert ds.attrs["status"] == "interrupted" and ds.sizes["t"] == 40
        np.testing.assert_array_equal(ds.t.values, reference.times[:40])
    resume_run(tmp_path, plots=False)
    with xr.open_dataset(tmp_path / "states.nc") as ds:
        assert ds.attrs["status"] == "steady"
        np.testing.assert_array_equal(ds.t.values, reference.times)
        np.testing.assert_array_equal(ds.u.values, reference.u)


# ------------------------------------------------------------ the reader
def _cut(path):
    path.write_bytes(path.read_bytes()[:2000])


def _empty(path):
    path.write_bytes(b"")


def _text(path):
    path.write_text("not netCDF\n")


def _newer(path):
    with h5py.File(path, "a") as f:
        f.attrs["heaptransient_format_version"] = 99


def _no_u(path):
    with h5py.File(path, "a") as f:
        del f["u"]


def _gone(path):
    path.unlink()


@pytest.mark.parametrize("damage", [_cut, _empty, _text, _newer, _no_u, _gone])
def test_the_reader_names_a_damaged_states_nc_in_one_line(fixed, tmp_path, damage):
    from heaptransient.output.netcdf import read_states_nc

    _, run_dir = fixed
    path = tmp_path / "states.nc"
    path.write_bytes((run_dir / "states.nc").read_bytes())
    read_states_nc(path)  # intact
    damage(path)
    with pytest.raises(RunFileError) as info:
        read_states_nc(path)
    message = str(info.value)
    assert message.startswith(f"{path}:") and "\n" not in message
    if damage is _newer:
        assert "upgrade heaptransient" in message


def test_the_reader_gives_back_what_the_run_stored(fixed):
    from heaptransient.output.netcdf import read_states_nc

    result, run_dir = fixed
    stored = read_states_nc(run_dir / "states.nc")
    np.testing.assert_array_equal(stored.u, result.u)
    np.testing.assert_array_equal(stored.diagnostics["q"], result.diagnostics["q"])
    assert stored.attrs["scene_name"] == "nc-fixed"
