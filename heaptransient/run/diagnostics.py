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
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from heaptransient.tools.crossings import deepest_crossing

if TYPE_CHECKING:
    from heaptransient.column.model import HeapFlowPDE as ColumnPDE  # a fixed column: its angle is known
    from heaptransient.config.scene import Numerics

STATUSES = ("steady", "arrested", "accelerating", "unfinished", "interrupted")

FIELDS = ("v_surf", "q", "h", "kinetic_energy", "dissipation", "gravity_power", "residual")


def front_depth(eq: ColumnPDE, u: np.ndarray) -> float:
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


def _exact_stress_ratio(eq: ColumnPDE, u: np.ndarray) -> np.ndarray:
    """|τ|/P on the faces of an exact-mode profile: μs + ψ'(γ̇)/P where sheared, ≤ μs where rigid."""
    m = eq.scene.material
    padded = np.append(u, 0.0)
    gamma = np.abs(np.diff(padded)) / eq.stress.spacing
    scale = m.i0 * np.sqrt(eq.stress.pressure)
    return np.where(gamma > 0, m.mu_s + (m.mu_2 - m.mu_s) * gamma / (scale + gamma), 0.0)


def yield_depth(eq: ColumnPDE, u: np.ndarray) -> float:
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
    _, tau, _ = eq.stress.face_stress(u, derivative=False)
    return float(_yield_depth_rows(eq, tau[None, :])[0])


def diagnose(eq: ColumnPDE, u: npt.ArrayLike, t: float = 0.0) -> dict[str, float]:
    """All scalar diagnostics of profile ``u`` (a dict keyed by :data:`FIELDS`)."""
    rows = diagnose_rows(eq, np.asarray(u)[None, :], np.array([t]))
    return {key: float(values[0]) for key, values in rows.items()}


def _row_forces(
    eq: ColumnPDE, profiles: np.ndarray, times: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    r"""F of every row of ``profiles`` (count, cells), the dissipation of each row, and the face stresses τ.

    Each effect adds its numpy form (:meth:`~heaptransient.column.effects.base.Effect.contribute`)
    in the model's order into one array, as :meth:`~heaptransient.column.model.ColumnPDE.rate`
    does for one state (the same values), on all rows at once; an effect with an explicit time
    dependence (a forcing) row by row at its time. The μ(I) stress adds its divergence from the
    face stresses it returns (:meth:`~heaptransient.column.effects.stress.MuIStress.add_divergence`,
    what its ``contribute`` does): the yield depth reads them (None in the exact mode). The dissipation is
    :math:`-\sum_i u_i F^e_i` summed over the dissipative effects (for the stress this is
    :math:`\sum_j\tau_j\dot\gamma_j\Delta_j`, by summation by parts with :math:`\tau_0 = 0` and
    u = 0 below the last face): the discrete budget dE/dt = gravity power − dissipation is exact.
    """
    force = np.zeros_like(profiles)
    dissipation = np.zeros(profiles.shape[0])
    tau = None
    for effect in eq.effects:
        before = force.copy() if effect.dissipative else None
        if effect is eq.stress and not eq.exact:
            tau = effect.face_stress(profiles, effect.reference, derivative=False)[1]
            effect.add_divergence(tau, force)
        elif effect.explicit_time:
            for i, t in enumerate(times):
                effect.contribute(profiles[i], effect.reference, t, force[i])
        else:
            effect.contribute(profiles, effect.reference, 0.0, force)
        if before is not None:
            dissipation -= np.einsum("ij,ij->i", profiles, force - before)
    return force, dissipation, tau


def _yield_depth_rows(eq: ColumnPDE, tau: np.ndarray) -> np.ndarray:
    """:func:`yield_depth` of every row from its face stresses (regularised modes)."""
    ratio = np.abs(tau) / eq.stress.pressure
    return deepest_crossing(eq.grid.faces[1:], ratio, eq.scene.material.mu_s)


def diagnose_rows(
    eq: ColumnPDE, profiles: npt.ArrayLike, times: npt.ArrayLike, residuals: Sequence[float] | None = None
) -> dict[str, np.ndarray]:
    """:func:`diagnose` of every row of ``profiles`` (count, cells) at ``times``, as arrays keyed by :data:`FIELDS`.

    ``residuals`` are the steady residuals of the rows when already known (the
    exact mode's are those of its steps: :meth:`HeapFlowPDE.residual`).
    """
    profiles = np.asarray(profiles, dtype=float)
    times = np.asarray(times, dtype=float)
    grid, m = eq.grid, eq.scene.material
    force, dissipation, tau = _row_forces(eq, profiles, times)
    q = np.asarray(grid.integrate(profiles))
    if tau is None:  # the exact mode
        h = np.array([yield_depth(eq, u) for u in profiles])
    else:
        h = _yield_depth_rows(eq, tau)
    if residuals is None and eq.exact:
        residuals = [eq.residual(u, t) for u, t in zip(profiles, times)]
    elif residuals is None:
        residuals = np.sqrt(np.sum(force * force / grid.widths, axis=-1) / grid.depth) / (eq.phi * eq.sin_theta)
    return {
        "v_surf": np.asarray(grid.surface_value(profiles)),
        "q": q,
        "h": h,
        "kinetic_energy": 0.5 * m.phi * np.asarray(grid.integrate(profiles * profiles)),
        "dissipation": dissipation,
        "gravity_power": m.phi * eq.sin_theta * q,
        "residual": np.asarray(residuals, dtype=float),
    }


def creep_velocity(eq: ColumnPDE) -> float:
    """Velocity below which the regularised flow counts as arrested (creep of the static bed)."""
    num = eq.scene.numerics
    if eq.exact:
        return 0.0  # exactly static
    return num.creep_velocity(eq.grid.depth)


def late_acceleration(times: npt.ArrayLike, v_surf: npt.ArrayLike, fraction: float = 0.2) -> float | None:
    """Mean surface acceleration over the last ``fraction`` of the run's duration (None if too short)."""
    times, v_surf = np.asarray(times), np.asarray(v_surf)
    if times.size < 3:
        return None
    window = times >= times[-1] - fraction * (times[-1] - times[0])
    if window.sum() < 2:
        window[-2:] = True
    return float(np.polyfit(times[window], v_surf[window], 1)[0])


def first_time(times: npt.ArrayLike, mask: npt.ArrayLike) -> float | None:
    """First time from which ``mask`` holds to the end (``None`` if it does not hold at the end)."""
    times, mask = np.asarray(times, dtype=float), np.asarray(mask, dtype=bool)
    if mask.size == 0 or not mask[-1]:
        return None
    bad = np.nonzero(~mask)[0]
    return float(times[0] if bad.size == 0 else times[bad[-1] + 1])


def predicted_surface_acceleration(eq: ColumnPDE) -> float:
    r"""Asymptotic surface acceleration of an unbalanced layer, :math:`\cos\theta(\tan\theta - \mu_2)` (0 below θ2).

    At the surface P → 0, so I → ∞ and μ → μ2 from below: the surface accelerates
    at least this fast, and tends to it as the layer speeds up.
    """
    m = eq.scene.material
    return max(0.0, eq.cos_theta * (eq.tan_theta - m.mu_2))


def relative_error(value: float, reference: float | None) -> float | None:
    if reference is None or not math.isfinite(reference) or reference == 0:
        return None
    return float(value / reference - 1.0)


def solver_summary(info: Mapping[str, Any], numerics: Numerics, grid_depth: float) -> dict[str, Any]:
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
