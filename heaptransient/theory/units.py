r"""Dimensional input and output.

heaptransient computes in the paper's units: lengths in grain diameters d,
velocities in :math:`\sqrt{g d}`, fluxes per unit width in :math:`d\sqrt{g d}`.
The experiment measured d in mm, W in cm, the flux per unit width Q in m²/s, or the
mass flow :math:`\dot m` in kg/s, related by :math:`Q = \dot m/(W \rho_s \phi)` (§2.2).
"""

from __future__ import annotations

import math

GRAVITY = 9.81
"""Gravitational acceleration in m/s²."""


def width_from_cm(width_cm: float, d_mm: float) -> float:
    """W* = W/d for W in cm and d in mm."""
    return width_cm * 10.0 / d_mm


def flux_from_si(q_m2_per_s: float, d_mm: float) -> float:
    r"""Q* = Q/(d√(g d)) for Q in m²/s."""
    d = d_mm * 1e-3
    return q_m2_per_s / (d * math.sqrt(GRAVITY * d))


def flux_from_mass_flow(mass_flow_kg_per_s: float, width_cm: float, d_mm: float, rho_s: float, phi: float) -> float:
    r"""Q* from a mass flow ṁ (kg/s) through a channel of width W (cm): Q = ṁ/(W ρs φ)."""
    q_si = mass_flow_kg_per_s / (width_cm * 1e-2 * rho_s * phi)
    return flux_from_si(q_si, d_mm)


def time_scale(d_mm: float) -> float:
    r"""The unit of time √(d/g) in seconds."""
    return math.sqrt(d_mm * 1e-3 / GRAVITY)


def velocity_scale(d_mm: float) -> float:
    r"""The unit of velocity √(g d) in m/s."""
    return math.sqrt(GRAVITY * d_mm * 1e-3)
