"""The self-describing layout of a run's states: coordinates, variables, units and attributes (netCDF-4/CF).

One description serves the file ``states.nc`` (:mod:`heaptransient.output.netcdf`
writes it with h5netcdf) and :meth:`RunData.to_xarray
<heaptransient.output.rundata.RunData.to_xarray>` (the same Dataset in memory)::

    dimensions  t (stored times), z (cells), nv = 2 (the faces of a cell)
    coordinates t(t)      time t*               in √(d/g)   (t_s(t): the same in s)
                z(z)      depth below the free surface z*, positive down, in d
                          (z_m(z): in m; z_bounds(z, nv): the faces of each cell)
    variables   u(t, z)   downslope velocity u* in √(gd)
                g(t, z)   a non-local run's fluidity g* in √(g/d)
                closed_form_u(z)   the closed-form steady profile V(z), where one exists
                v_surf(t), q(t), h(t), …   the diagnostics of the run's kind

A section run (``model=section``) adds the dimension and coordinate ``y`` (distance from
the side wall, in d; ``y_m`` in m, ``y_bounds``) and stores ``u(t, y, z)``; its
``closed_form_u(z)`` is the column's. A non-local run (``rheology=nonlocal``) adds its
fluidity ``g(t, z)`` (in √(g/d), a shear rate: γ̇ = μ g; SI 1/s); its ``closed_form_u(z)`` is the
local law's. A non-local section has both: ``u(t, y, z)`` and ``g(t, y, z)``.

Dimensionless values carry CF's ``units = "1"`` (UDUNITS would read "d" as a day and
"g" as a gram) with ``unit`` naming the paper's unit (``"sqrt(g d)"``), ``si_units``
the SI one and ``si_per_unit`` its value for the scene's grain size
(:mod:`heaptransient.theory.si`); the SI coordinates ``t_s`` and ``z_m`` have ``units``
``"s"`` and ``"m"``. Global attributes: ``Conventions``, ``title``, ``source``,
``heaptransient_format_version``, the grain diameter, gravity and grain density, the
status and its times, the closed form (``closed_form_<key>``, numbers) and, as JSON
text, ``scene`` and ``closed_form``.
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from heaptransient.output.files import FORMAT_VERSION
from heaptransient.theory.si import KINDS, Scales

if TYPE_CHECKING:
    from heaptransient.output.rundata import RunData

CONVENTIONS = "CF-1.10"

QUANTITIES: dict[str, tuple[str, str | None]] = {
    "u": ("downslope velocity u*", "velocity"),
    "closed_form_u": ("closed-form steady velocity profile V(z)", "velocity"),
    "v_surf": ("surface velocity V_surf*", "velocity"),
    "q": ("flux per unit width q* = integral of u dz", "flux"),
    "h": ("yield depth h* (|tau|/P = mu_s)", "length"),
    "kinetic_energy": ("kinetic energy per unit area, (phi/2) integral of u^2 dz", "energy"),
    "dissipation": ("dissipated power per unit area (stress and wall work)", "power"),
    "gravity_power": ("power of gravity per unit area, phi sin(theta) q", "power"),
    "residual": ("steady residual relative to phi sin(theta)", None),
    "theta": ("surface angle theta (degrees)", None),
    "tan_theta": ("tan theta of the surface", None),
    "surface": ("surface height H* at the column", "length"),
    "depth": ("depth of the computed column", "length"),
    "bottom_ratio": ("stress ratio |tau|/P on the bottom face", None),
    "feed": ("fed flux per unit width Q_in*", "flux"),
    "stored_mass": ("stored volume per unit width", "area"),
    "outflux": ("volume per unit width flowed out, integral of q dt", "area"),
    "fed_mass": ("volume per unit width fed, integral of Q_in dt", "area"),
    "mass_error": ("relative error of the volume balance", None),
    "peak": ("largest |u*| of the profile", "velocity"),
    "v_wall": ("surface velocity at the side wall (its slip), section", "velocity"),
    "h_wall": ("flowing depth at the side wall (velocity criterion), section", "length"),
    "h_yield": ("yield surface depth |tau|/P = mu_s on the centre line, section", "length"),
    "h_yield_wall": ("yield surface depth |tau|/P = mu_s at the side wall, section", "length"),
    "bulk_dissipation": ("power dissipated in the bulk per unit area, section", "power"),
    "wall_dissipation": ("power dissipated by wall friction per unit area, section", "power"),
    "wall_share": ("wall friction's share of the dissipation, section", None),
    "g": ("granular fluidity g* = shear rate / stress ratio, non-local", "rate"),
    "surface_shear_rate": ("shear rate |du/dz| at the free surface, non-local", "rate"),
    "creep_length": ("decay length -1/(d ln u/dz) of the creep tail 5 d below h, non-local", "length"),
    "max_fluidity": ("largest fluidity g* of the profile, non-local", "rate"),
}
"""Long name and kind (:data:`heaptransient.theory.si.KINDS`; None: dimensionless) of each variable."""
SECTION_QUANTITIES: dict[str, tuple[str, str | None]] = {
    **QUANTITIES,
    "h": ("flowing depth h* on the centre line (velocity criterion 2 z(5%) - z(20%) of V_surf)", "length"),
    "v_surf": ("surface velocity V_surf* on the centre line", "velocity"),
    "q": ("width-averaged flux q* = (1/W) double integral of u dy dz", "flux"),
    "closed_form_u": ("closed-form steady velocity profile V(z) of the 1-D column (Coulomb walls)", "velocity"),
}
"""A section run's variables: the names it shares with the column, with their section meaning."""


class Variable(NamedTuple):
    """One variable of the layout: its dimensions, values and attributes."""

    dims: tuple[str, ...]
    data: np.ndarray
    attrs: dict[str, Any]


class Layout(NamedTuple):
    """The whole file: dimension sizes, coordinates, data variables (both by name) and global attributes."""

    dims: dict[str, int]
    coords: dict[str, Variable]
    variables: dict[str, Variable]
    attrs: dict[str, Any]


def unit_attrs(kind: str | None, scales: Scales) -> dict[str, Any]:
    """The unit attributes of a quantity of ``kind`` (module docstring); ``units = "1"`` with no scale if None."""
    if kind is None:
        return {"units": "1"}
    k = KINDS[kind]
    return {"units": "1", "unit": k.unit, "si_units": k.si_unit, "si_per_unit": scales.factor(kind)}


def _variable(
    name: str, dims: tuple[str, ...], data: np.ndarray, scales: Scales, quantities: dict | None = None
) -> Variable:
    long_name, kind = (QUANTITIES if quantities is None else quantities).get(name, (name, None))
    return Variable(dims, np.asarray(data, dtype=float), {"long_name": long_name, **unit_attrs(kind, scales)})


def _number_attrs(prefix: str, values: dict[str, Any]) -> dict[str, Any]:
    """``{prefix + key: value}`` of the numbers and strings of ``values`` (netCDF has no null attribute)."""
    out: dict[str, Any] = {}
    for key, value in values.items():
        if value in ("inf", "-inf"):  # jsonable's infinities
            value = float(value)
        if isinstance(value, bool) or value is None:
            continue
        if isinstance(value, (int, float, str)):
            out[prefix + key] = value
    return out


def _fields_title(data: RunData) -> str:
    if data.y is not None:
        return "u(y, z, t)" if data.g is None else "u(y, z, t) and the fluidity g(y, z, t)"
    return "u(z, t)" if data.g is None else "u(z, t) and the fluidity g(z, t)"


def layout(data: RunData) -> Layout:
    """The layout of the run ``data`` (module docstring; ``z_bounds`` only when ``data.z_faces`` is known)."""
    from heaptransient import __version__

    scales = data.scales
    t, z = np.asarray(data.times, dtype=float), np.asarray(data.z, dtype=float)
    coords = {
        "t": Variable(("t",), t, {"long_name": "time t*", "axis": "T", **unit_attrs("time", scales)}),
        "z": Variable(
            ("z",),
            z,
            {
                "long_name": "depth below the free surface z*",
                "axis": "Z",
                "positive": "down",
                **({} if data.z_faces is None else {"bounds": "z_bounds"}),
                **unit_attrs("length", scales),
            },
        ),
        "t_s": Variable(("t",), t * scales.factor("time"), {"long_name": "time", "units": "s"}),
        "z_m": Variable(
            ("z",),
            z * scales.factor("length"),
            {"long_name": "depth below the free surface", "units": "m", "positive": "down"},
        ),
    }
    dims = {"t": t.size, "z": z.size, "nv": 2}
    if data.y is None:
        variables = {"u": _variable("u", ("t", "z"), data.u, scales)}
        if data.g is not None:  # a non-local run's fluidity beside its velocity
            variables["g"] = _variable("g", ("t", "z"), data.g, scales)
    else:  # a section: u(t, y, z), y across the channel from the wall
        y = np.asarray(data.y, dtype=float)
        dims = {"t": t.size, "y": y.size, "z": z.size, "nv": 2}
        coords["y"] = Variable(
            ("y",),
            y,
            {
                "long_name": "distance from the side wall y*",
                "axis": "Y",
                **({} if data.y_faces is None else {"bounds": "y_bounds"}),
                **unit_attrs("length", scales),
            },
        )
        coords["y_m"] = Variable(
            ("y",), y * scales.factor("length"), {"long_name": "distance from the wall", "units": "m"}
        )
        variables = {"u": _variable("u", ("t", "y", "z"), data.u, scales)}
        if data.g is not None:  # a non-local section's fluidity g(t, y, z)
            variables["g"] = _variable("g", ("t", "y", "z"), data.g, scales)
        if data.y_faces is not None:
            faces = np.asarray(data.y_faces, dtype=float)
            variables["y_bounds"] = Variable(("y", "nv"), np.column_stack([faces[:-1], faces[1:]]), {"units": "1"})
    if data.z_faces is not None:
        faces = np.asarray(data.z_faces, dtype=float)
        variables["z_bounds"] = Variable(("z", "nv"), np.column_stack([faces[:-1], faces[1:]]), {"units": "1"})
    quantities = QUANTITIES if data.y is None else SECTION_QUANTITIES
    if data.closed_form_u is not None:
        variables["closed_form_u"] = _variable("closed_form_u", ("z",), data.closed_form_u, scales, quantities)
    for name, values in data.diagnostics.items():
        variables[name] = _variable(name, ("t",), values, scales, quantities)
    summary = data.summary
    events = {key: summary.get(key) for key in ("t_steady", "t_arrest", "t_accel", "t_reached")}
    attrs = {
        "Conventions": CONVENTIONS,
        "title": f"heaptransient run {data.name}: {_fields_title(data)} of a dense granular flow between side walls",
        "source": f"heaptransient {__version__}",
        "references": "Jop, Forterre & Pouliquen, J. Fluid Mech. 541 (2005) 167-192",
        "heaptransient_format_version": FORMAT_VERSION,
        "scene_name": data.name,
        "status": data.status,
        "grain_diameter_m": scales.d,
        "gravity_m_per_s2": scales.gravity,
        "grain_density_kg_per_m3": scales.rho_s,
        **_number_attrs("", events),
        **_number_attrs("closed_form_", data.closed_form),
        "scene": json.dumps(data.scene),
        "closed_form": json.dumps(data.closed_form),
    }
    return Layout(dims, coords, variables, attrs)
