"""``states.nc``: a run's states and diagnostics as a self-describing netCDF-4/CF file, and its checking reader.

``states.h5`` is py-pde's storage (what ``--resume`` and py-pde read); ``states.nc``
beside it holds the same states with their coordinates, units and attributes in the
layout of :mod:`heaptransient.output.layout`, readable with no heaptransient code::

    import xarray as xr
    ds = xr.open_dataset("runs/default-…/states.nc")   # coordinates t, z; u(t, z), v_surf(t), …
    ds.u.sel(t=100, method="nearest").plot(y="z", yincrease=False)

It is written when a run ends (from its Result) or is interrupted (from the checked
files of the run directory, :func:`write_states_nc`) — with h5py, in the layout
h5netcdf writes (:func:`write_layout`), and read with h5netcdf (:func:`read_states_nc`) —
through a temporary file that is renamed: a kill leaves the previous file or the new one. A resume removes it (it
would be stale) and the resumed run writes it again. Its data variables name their
SI coordinates in CF's ``coordinates`` attribute, so xarray shows ``t_s`` and ``z_m``
as coordinates too.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from heaptransient.errors import RunFileError
from heaptransient.output.files import NOT_OURS, REMAKE, STATES_NC, check_format_version, require_file
from heaptransient.output.layout import Layout, layout
from heaptransient.output.rundata import RunData, load_run

_COORDINATES = {
    ("t", "z"): "t_s z_m",
    ("t", "y", "z"): "t_s y_m z_m",
    ("t",): "t_s",
    ("z",): "z_m",
}  # CF: the auxiliary (SI) coordinates of a variable


def write_layout(path: str | Path, lay: Layout) -> Path:
    """Write ``lay`` to the netCDF-4 file ``path``, atomically (a temporary file, then a rename).

    netCDF-4 is HDF5 with conventions, written here with h5py as h5netcdf writes them
    (tests/output/test_netcdf.py checks the two files agree): each dimension is an HDF5
    dimension scale with its ``_Netcdf4Dimid`` — the coordinate variable of that name,
    or, for a dimension without one (``nv``), an empty scale whose ``NAME`` says so —
    attached to the axes of every variable on it; each variable records its dimension
    ids in ``_Netcdf4Coordinates``; the file its ``_NCProperties``. h5netcdf's own
    writer takes three times as long (29 ms against 11 ms for the 190 states of the
    default run, whose solving takes 0.35 s), for the bookkeeping of its Python objects.
    """
    import h5py

    path = Path(path)
    tmp = path.with_name(path.stem + ".tmp.nc")
    with h5py.File(tmp, "w", track_order=True) as f:  # netCDF-4 lists variables in creation order
        f.attrs["_NCProperties"] = np.bytes_(
            f"version=2,heaptransient=1,hdf5={h5py.version.hdf5_version},h5py={h5py.__version__}"
        )
        ids = {dim: np.int32(i) for i, dim in enumerate(lay.dims)}
        scales = {}
        for dim, size in lay.dims.items():
            if dim in lay.coords:
                scale = f.create_dataset(dim, data=lay.coords[dim].data)
                scale.make_scale(dim)
            else:
                scale = f.create_dataset(dim, (size,), dtype=">f4")
                scale.make_scale(f"This is a netCDF dimension but not a netCDF variable.{size:10d}")
            scale.attrs["_Netcdf4Dimid"] = ids[dim]
            scales[dim] = scale
        for name, var in {**lay.coords, **lay.variables}.items():
            dataset = scales.get(name)
            if dataset is None:
                dataset = f.create_dataset(name, data=var.data)
                for axis, dim in enumerate(var.dims):
                    dataset.dims[axis].attach_scale(scales[dim])
            dataset.attrs["_Netcdf4Coordinates"] = np.array([ids[d] for d in var.dims], dtype=np.int32)
            attrs = dict(var.attrs)
            if name in lay.variables and var.dims in _COORDINATES:
                attrs["coordinates"] = _COORDINATES[var.dims]
            for key, value in attrs.items():
                dataset.attrs[key] = value
        for key, value in lay.attrs.items():
            f.attrs[key] = value
    tmp.replace(path)
    return path


def write_states_nc(run_dir: str | Path, data: RunData | None = None) -> Path:
    """``RUN_DIR/states.nc`` of the run in ``run_dir`` (read with :func:`load_run` unless ``data`` is given)."""
    run_dir = Path(run_dir)
    return write_layout(run_dir / STATES_NC, layout(load_run(run_dir) if data is None else data))


class NetcdfStates(NamedTuple):
    """The checked content of a ``states.nc`` (:func:`read_states_nc`)."""

    times: np.ndarray
    z: np.ndarray
    u: np.ndarray  # (len(times), len(z)); a section's (len(times), len(y), len(z))
    diagnostics: dict[str, np.ndarray]
    attrs: dict[str, Any]
    g: np.ndarray | None = None  # a non-local run's fluidity g(t, z), as u


def read_states_nc(path: str | Path) -> NetcdfStates:
    """The coordinates, profiles, diagnostics and global attributes of a ``states.nc``, checked.

    It must be a netCDF-4 (HDF5) file with the dimensions ``t`` and ``z``, the
    coordinates ``t`` (finite, increasing) and ``z``, the variable ``u(t, z)`` (a
    non-local run's ``g(t, z)`` beside it), 1-D float variables along ``t`` for the diagnostics, and a
    ``heaptransient_format_version`` this heaptransient reads. Anything else — a
    missing, empty, truncated, foreign or newer file — raises one
    :class:`~heaptransient.errors.RunFileError` naming it.
    """
    import h5netcdf

    path = Path(path)
    foreign = f"{NOT_OURS} states.nc; {REMAKE}"
    require_file(path, "a run writes it when it ends or is interrupted; a run killed before that has none")
    if path.stat().st_size == 0:
        raise RunFileError(path, f"is empty (0 bytes), not a netCDF-4 file: the file was cut short; {REMAKE}")
    try:
        f = h5netcdf.File(path, "r")
    except (OSError, ValueError) as err:
        raise RunFileError(path, f"cannot be opened as netCDF-4/HDF5 ({err}): {foreign}") from None
    with f:
        try:
            attrs = {key: _plain(value) for key, value in f.attrs.items()}
            check_format_version(path, attrs.get("heaptransient_format_version"), "states.nc")
            missing = [name for name in ("t", "z", "u") if name not in f.variables]
            if missing:
                raise RunFileError(path, f"has no variable {', '.join(missing)}: {foreign}")
            t, z, u = (np.asarray(f.variables[name][...]) for name in ("t", "z", "u"))
            dims = ("t", "y", "z") if "y" in f.variables else ("t", "z")  # a section's u(t, y, z)
            if f.variables["u"].dimensions != dims or t.ndim != 1 or z.ndim != 1:
                raise RunFileError(
                    path,
                    f"its u is not a variable u({', '.join(dims)}) on 1-D coordinates {' and '.join(dims)}: {foreign}",
                )
            g = np.asarray(f.variables["g"][...]) if "g" in f.variables else None
            if g is not None and (f.variables["g"].dimensions != dims or g.shape != u.shape):
                raise RunFileError(path, f"its g is not a variable g({', '.join(dims)}) of the shape of u: {foreign}")
            diagnostics = {
                name: np.asarray(var[...])
                for name, var in f.variables.items()
                if var.dimensions == ("t",) and name not in ("t", "t_s")
            }
        except RunFileError:
            raise
        except (OSError, KeyError, RuntimeError, ValueError, TypeError) as err:  # h5py reading damaged data
            raise RunFileError(path, f"cannot be read ({err}): the file is damaged; {REMAKE}") from None
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise RunFileError(path, f"its times t are not finite and increasing: the file is damaged; {REMAKE}")
    return NetcdfStates(t, z, u, diagnostics, attrs, g)


def _plain(value: Any) -> Any:
    """An attribute as a Python value (h5py gives NumPy scalars)."""
    return value.item() if isinstance(value, np.generic) else value
