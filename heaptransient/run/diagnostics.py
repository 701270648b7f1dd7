r"""What a run reports at each stored time, and how it decides its status.

For a velocity profile u on the grid of a :class:`~heaptransient.column.model.HeapFlowPDE`:

- ``v_surf``: u at z = 0 (linear extrapolation in z from the two shallowest cells);
- ``q``: :math:`\int_0^D u\,dz` (midpoint rule);
- ``h``: the yield depth, the deepest depth where :math:`|\tau|/P` reaches
  :math:`\mu_s` (linear interpolation between faces) — a stress criterion, not a
  velocity cut-off;
- ``kinetic_energy``: :math:`\tfrac12\phi\int u^2 dz`;
- ``dissipation``: stress power :math:`\int\tau\dot\gamma\,dz` plus wall work
  :math:`\int (2\mu_w P/W)\,s(u)\,u\,dz`;
- ``gravity_power``: :math:`\phi\sin\theta\,q`; the discrete budget
  :math:`dE/dt = \text{gravity power} - \text{dissipation}` holds exactly in the
  semi-discrete equations;
- ``residual``: :math:`\max_i |F_i/\Delta z_i|/(\phi\sin\theta)`, the steady equation's residual.
"""

from __future__ import annotations

import math

import numpy as np
from pde.trackers.base import FinishedSimulation, TrackerBase

STATUSES = ("steady", "arrested", "accelerating", "unfinished", "interrupted")

FIELDS = ("v_surf", "q", "h", "kinetic_energy", "dissipation", "gravity_power", "residual")


def front_depth(eq, u):
    r"""Depth where the moving layer meets exactly static cells (exact mode).

    Near a yield front the profile is :math:`u \approx c(h-z)^2`, so :math:`\sqrt u` is
    linear in z: h is extrapolated from the two deepest moving cells (second order).
    Returns the grid depth when no cell is static and 0 when all are.
    """
    moving = np.nonzero(u != 0)[0]
    if moving.size == 0:
        return 0.0
    k = moving[-1]
    z = eq.grid.centres
    if k == u.size - 1:
        return float(eq.grid.depth)
    if k == 0 or u[k] <= 0 or u[k - 1] <= u[k]:
        return float(eq.grid.faces[k + 1])
    ra, rb = math.sqrt(u[k - 1]), math.sqrt(u[k])
    return float(z[k] + rb * (z[k] - z[k - 1]) / (ra - rb))


def _exact_stress_ratio(eq, u):
    """|τ|/P on the faces of an exact-mode profile: μs + ψ'(γ̇)/P where sheared, ≤ μs where rigid."""
    m = eq.scene.material
    padded = np.append(u, 0.0)
    gamma = np.abs(np.diff(padded)) / eq.stress.spacing
    scale = m.i0 * np.sqrt(eq.stress.pressure)
    return np.where(gamma > 0, m.mu_s + (m.mu_2 - m.mu_s) * gamma / (scale + gamma), 0.0)


def yield_depth(eq, u):
    """Deepest depth at which |τ|/P reaches μs (0 when the whole column is below it).

    Regularised modes: linear interpolation of |τ|/P − μs between faces. Exact mode:
    |τ|/P > μs exactly on the sheared faces; the depth where it falls to μs is
    extrapolated linearly from the two deepest sheared faces of the top flowing layer.
    """
    if eq.exact:
        ratio = _exact_stress_ratio(eq, u)
        sheared = np.nonzero(ratio > 0)[0]
        faces = eq.grid.faces[1:]
        if sheared.size == 0:
            return 0.0
        k = sheared[-1]
        if k == faces.size - 1 or k == 0:
            return float(faces[k])
        r0, r1 = ratio[k - 1], ratio[k]
        if r0 <= r1:
            return float(faces[k])
        mu_s = eq.scene.material.mu_s
        return float(faces[k] + (r1 - mu_s) / (r0 - r1) * (faces[k] - faces[k - 1]))
    _, tau, _ = eq.stress.face_stress(u)
    ratio = np.abs(tau) / eq.stress.pressure
    above = np.nonzero(ratio >= eq.scene.material.mu_s)[0]
    if above.size == 0:
        return 0.0
    j = above[-1]
    faces = eq.grid.faces[1:]
    if j == faces.size - 1:
        return float(faces[-1])
    r0, r1 = ratio[j], ratio[j + 1]
    frac = (r0 - eq.scene.material.mu_s) / (r0 - r1)
    return float(faces[j] + frac * (faces[j + 1] - faces[j]))


def diagnose(eq, u, t=0.0):
    """All scalar diagnostics of profile ``u`` (a dict keyed by :data:`FIELDS`)."""
    grid = eq.grid
    q = grid.integrate(u)
    wall = sum(-e.power(u, t) for e in eq.effects if e.name == "wall friction")
    return {
        "v_surf": grid.surface_value(u),
        "q": q,
        "h": yield_depth(eq, u),
        "kinetic_energy": 0.5 * eq.scene.material.phi * grid.integrate(u * u),
        "dissipation": eq.stress.dissipation(u) + wall,
        "gravity_power": eq.scene.material.phi * eq.sin_theta * q,
        "residual": eq.residual(u, t),
    }


class DiagnosticsTracker(TrackerBase):
    """Collects :func:`diagnose` at every interrupt (simulation time) into ``self.data``."""

    def __init__(self, eq, interrupts):
        super().__init__(interrupts=interrupts)
        self.eq = eq
        self.times = []
        self.data = {name: [] for name in FIELDS}

    def handle(self, field, t):
        self.times.append(t)
        for key, value in diagnose(self.eq, field.data, t).items():
            self.data[key].append(value)

    def arrays(self):
        return np.array(self.times), {k: np.array(v) for k, v in self.data.items()}


class SteadyStop(TrackerBase):
    """Stops the run once the steady residual is below ``tol`` (checked at its interrupts)."""

    def __init__(self, eq, tol, interrupts):
        super().__init__(interrupts=interrupts)
        self.eq, self.tol = eq, tol
        self.t_steady = None

    def handle(self, field, t):
        if self.eq.residual(field.data, t) < self.tol:
            self.t_steady = t
            raise FinishedSimulation(f"steady at t = {t:g}")


def creep_velocity(eq):
    """Velocity below which the regularised flow counts as arrested (creep of the static bed)."""
    num = eq.scene.numerics
    if eq.exact:
        return 0.0  # exactly static
    return num.creep_velocity(eq.grid.depth)


def late_acceleration(times, v_surf, fraction=0.2):
    """Mean surface acceleration over the last ``fraction`` of the run's duration (None if too short)."""
    times, v_surf = np.asarray(times), np.asarray(v_surf)
    if times.size < 3:
        return None
    window = times >= times[-1] - fraction * (times[-1] - times[0])
    if window.sum() < 2:
        window[-2:] = True
    return float(np.polyfit(times[window], v_surf[window], 1)[0])


def first_time(times, mask):
    """First time from which ``mask`` holds to the end (``None`` if it does not hold at the end)."""
    mask = np.asarray(mask, dtype=bool)
    if mask.size == 0 or not mask[-1]:
        return None
    bad = np.nonzero(~mask)[0]
    return float(times[0] if bad.size == 0 else times[bad[-1] + 1])


def predicted_surface_acceleration(eq):
    r"""Asymptotic surface acceleration of an unbalanced layer, :math:`\cos\theta(\tan\theta - \mu_2)` (0 below θ2).

    At the surface P → 0, so I → ∞ and μ → μ2 from below: the surface accelerates
    at least this fast, and tends to it as the layer speeds up.
    """
    m = eq.scene.material
    return max(0.0, eq.cos_theta * (eq.tan_theta - m.mu_2))


def relative_error(value, reference):
    if reference is None or not math.isfinite(reference) or reference == 0:
        return None
    return float(value / reference - 1.0)


def solver_summary(info, numerics, grid_depth):
    """The ``"solver"`` entry of a run summary: counts of the solver's ``info`` and the numerics used."""
    return {
        "method": info.get("method"),
        "steps": info.get("steps"),
        "rejected": info.get("rejected"),
        "newton_failures": info.get("newton_failures"),
        "newton_iterations": info.get("newton_iterations"),
        "mean_newton_per_step": info.get("newton_iterations", 0) / max(1, info.get("steps", 0)),
        "cells": numerics.cells,
        "grid_depth": float(grid_depth),
        "regularisation": numerics.regularisation,
        "eps": numerics.eps,
        "dt_max": info.get("dt_max_accepted"),
    }
