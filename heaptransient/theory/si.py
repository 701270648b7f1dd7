r"""SI values beside the dimensionless ones: the scales of the paper's units for a grain size.

heaptransient computes in the units of the paper: lengths in grain diameters d, times in
:math:`\sqrt{d/g}`, velocities in :math:`\sqrt{g d}`. A quantity of kind ``k`` is, in SI,
its dimensionless value times the scale of :data:`KINDS`:

=============  ====================  ==========================================  ==========
kind           unit (dimensionless)  scale                                       SI unit
=============  ====================  ==========================================  ==========
length         d                     :math:`d`                                   m
time           √(d/g)                :math:`\sqrt{d/g}`                          s
velocity       √(g d)                :math:`\sqrt{g d}`                          m/s
acceleration   g                     :math:`g`                                   m/s²
rate           √(g/d)                :math:`\sqrt{g/d}`                          1/s
flux           d √(g d)              :math:`d\sqrt{g d}` (per unit width)        m²/s
area           d²                    :math:`d^2` (a volume per unit width)       m²
energy         ρs g d²               :math:`\rho_s g d^2` (per unit area)        J/m²
power          ρs g^(3/2) d^(3/2)    :math:`\rho_s g^{3/2} d^{3/2}` (per area)   W/m²
=============  ====================  ==========================================  ==========

(The energy :math:`\tfrac12\phi\int u^2 dz` and the powers of the diagnostics are per unit
mass density: :math:`\rho_s` makes them per unit area of the surface.) Angles, ratios and
residuals have no scale. :func:`si_summary` converts the dimensional entries of a run's
summary; the keys it writes name their units (``h_m``, ``v_surf_m_per_s``, ``t_steady_s``),
as the ``dimensional`` entry of ``heaptransient steady --json`` does.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

from heaptransient.theory.protocols import Material
from heaptransient.theory.units import GRAVITY


class Kind(NamedTuple):
    """A kind of dimensional quantity: its unit in the paper's scaling, its SI unit and the suffix of its SI keys."""

    unit: str  # the dimensionless unit, as a physicist writes it
    si_unit: str  # the SI unit, in UDUNITS syntax (what netCDF tools read)
    suffix: str  # the suffix of an SI key in a summary: h -> h_m


KINDS = {
    "length": Kind("d", "m", "_m"),
    "time": Kind("sqrt(d/g)", "s", "_s"),
    "velocity": Kind("sqrt(g d)", "m s-1", "_m_per_s"),
    "acceleration": Kind("g", "m s-2", "_m_per_s2"),
    "rate": Kind("sqrt(g/d)", "s-1", "_per_s"),  # a shear rate, the fluidity of rheology=nonlocal
    "flux": Kind("d sqrt(g d)", "m2 s-1", "_m2_per_s"),
    "area": Kind("d2", "m2", "_m2"),
    "energy": Kind("rho_s g d2", "J m-2", "_J_per_m2"),
    "power": Kind("rho_s g^(3/2) d^(3/2)", "W m-2", "_W_per_m2"),
}
"""The dimensional kinds (module docstring)."""


class Scales(NamedTuple):
    """The SI value of one unit of each kind, for grains of diameter ``d`` (m) and density ``rho_s`` (kg/m³)."""

    d: float
    gravity: float = GRAVITY
    rho_s: float = 2450.0

    @classmethod
    def of(cls, material: Material, gravity: float = GRAVITY) -> Scales:
        """The scales of a scene's material (its ``d_mm`` and ``rho_s``) under ``gravity`` (m/s²)."""
        return cls(material.d_mm * 1e-3, gravity, material.rho_s)

    def factor(self, kind: str) -> float:
        """The SI value of one dimensionless unit of ``kind`` (one of :data:`KINDS`)."""
        d, g = self.d, self.gravity
        return {
            "length": d,
            "time": math.sqrt(d / g),
            "velocity": math.sqrt(g * d),
            "acceleration": g,
            "rate": math.sqrt(g / d),
            "flux": d * math.sqrt(g * d),
            "area": d * d,
            "energy": self.rho_s * g * d * d,
            "power": self.rho_s * (g * d) ** 1.5,
        }[kind]


# the dimensional entries of a run's summary (heaptransient.run: Result.summary, FedResult.summary), by kind
SUMMARY_KINDS: dict[str, str] = {
    "t_end": "time",
    "t_steady": "time",
    "t_arrest": "time",
    "t_accel": "time",
    "t_reached": "time",
    "width": "length",
    "bottom": "length",
    "h": "length",
    "accel_depth": "length",
    "v_surf": "velocity",
    "q": "flux",
    "kinetic_energy": "energy",
    "surface_acceleration": "acceleration",
    "v_wall": "velocity",  # a section run's values at the side wall
    "h_wall": "length",
    "h_yield": "length",  # a section run's yield surface beside its flowing depth h
    "h_yield_wall": "length",
    "surface_shear_rate": "rate",  # a non-local run's (rheology=nonlocal)
    "creep_length": "length",
    "max_fluidity": "rate",
}
NESTED_KINDS: dict[str, dict[str, str]] = {
    "closed_form": {"v_surf": "velocity", "q": "flux", "h": "length", "yield_depth": "length", "h_velocity": "length"},
    "feed": {
        "q_in_final": "flux",
        "length": "length",
        "position": "length",
        "surface": "length",
        "fed_mass": "area",
        "stored_mass_change": "area",
        "outflux": "area",
        "q_threshold": "flux",
        "q_max": "flux",
    },
    "nucleation": {"t": "time", "q": "flux", "q_threshold": "flux"},
    "energy": {  # a section run's energy budget
        "gravity_power": "power",
        "dissipation": "power",
        "bulk_dissipation": "power",
        "wall_dissipation": "power",
    },
}


def _convert(values: Mapping[str, Any], kinds: Mapping[str, str], scales: Scales) -> dict[str, float | None]:
    """``{key + suffix: value × scale}`` of the entries of ``values`` named in ``kinds`` (None stays None)."""
    out: dict[str, float | None] = {}
    for key, kind in kinds.items():
        if key not in values:
            continue
        value = values[key]
        is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if value is None or is_number:
            out[key + KINDS[kind].suffix] = None if value is None else float(value) * scales.factor(kind)
    return out


def si_summary(summary: Mapping[str, Any], material: Material, gravity: float = GRAVITY) -> dict[str, Any]:
    r"""The SI values of a run's ``summary`` for the scene's ``material`` (the ``si`` entry of a summary).

    ``{"grain_diameter_m", "gravity_m_per_s2", "grain_density_kg_per_m3"}``, then each
    dimensional entry of :data:`SUMMARY_KINDS` present in ``summary`` under its name with
    the suffix of its unit (``h`` → ``h_m``), the nested ``closed_form``, ``feed``,
    ``nucleation`` and ``energy`` (a section run's) the same way, and — with side walls — the mass flow
    :math:`\dot m = \rho_s\phi\,Q W` of the final flux, ``mass_flow_kg_per_s``. An entry
    that is None stays None; one that is absent is absent.
    """
    scales = Scales.of(material, gravity)
    out: dict[str, Any] = {
        "grain_diameter_m": scales.d,
        "gravity_m_per_s2": scales.gravity,
        "grain_density_kg_per_m3": scales.rho_s,
    }
    out.update(_convert(summary, SUMMARY_KINDS, scales))
    q, width = out.get("q_m2_per_s"), out.get("width_m")
    if q is not None and width is not None:
        out["mass_flow_kg_per_s"] = scales.rho_s * material.phi * q * width
    for key, kinds in NESTED_KINDS.items():
        if isinstance(summary.get(key), Mapping):
            out[key] = _convert(summary[key], kinds, scales)
    return out
