r"""The flowing depth h from the velocity: the definition that converges as the regularisation ε → 0.

Above the base of a flowing layer on a static bed the velocity vanishes quadratically,
:math:`u \propto (h - z)^2` (the shear rate falls linearly to zero at the yield surface; the
closed form's V(z) does so), so :math:`\sqrt u` is linear in z there. Take the depths
:math:`z_{5}` and :math:`z_{20}` where u has fallen to 5 % and 20 % of the local surface
velocity V_surf (:data:`FRACTIONS`; the deepest depth with u at or above the fraction, linear
between cell centres) and extrapolate :math:`\sqrt u` to zero through them
(:func:`support_depth`):

.. math:: h = z_{5} + (z_{5} - z_{20})\,\frac{\sqrt{0.05}}{\sqrt{0.2} - \sqrt{0.05}} = 2 z_{5} - z_{20}.

On the column's closed form this lands within 1.4 % of its exact yield depth
(:func:`closed_form_flowing_depth`, the column's value of the same estimator), and on the
section it converges under grid refinement and as ε → 0 (docs/section.md). The stress
criterion |τ| = μs P (:meth:`~heaptransient.section.model.SectionPDE.yield_depths`) does not:
in the creeping bed below the flow |τ|/P hovers near μs over a band of depths, so the depth
where it crosses μs drifts with ε.

A column with no surface velocity has h = 0. h never exceeds the layer (``bottom``, the
grid's depth): where the flow reaches a rigid or grid bottom, u falls linearly there and the
√u extrapolation would overshoot it; h is then that bottom, as the column's h on a plane is
the whole layer.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

from heaptransient.theory.steady import flowing_depth, velocity_profile
from heaptransient.tools.crossings import deepest_crossing

FRACTIONS = (0.05, 0.2)
"""The fractions of the local V_surf whose depths locate the base (module docstring)."""


def support_depth(z_lo: npt.ArrayLike, z_hi: npt.ArrayLike) -> np.ndarray:
    r"""The base of the flow from the depths of :data:`FRACTIONS` (``z_lo`` the deeper one): √u linear in z there."""
    lo, hi = (math.sqrt(f) for f in FRACTIONS)
    z_lo, z_hi = np.asarray(z_lo, dtype=float), np.asarray(z_hi, dtype=float)
    return np.asarray(z_lo + (z_lo - z_hi) * lo / (hi - lo))


def fraction_depths(z: npt.ArrayLike, rows: npt.ArrayLike, tops: npt.ArrayLike, fraction: float) -> np.ndarray:
    """Per row, the deepest z with u ≥ ``fraction`` × its ``top`` (linear between the centres ``z``; 0 if nowhere).

    ``rows`` has shape (n, N_z) (u at the centres ``z`` of each column), ``tops`` (n,).
    """
    threshold = fraction * np.asarray(tops, dtype=float).reshape(-1)
    return deepest_crossing(z, rows, threshold)


def flowing_depths(z: npt.ArrayLike, rows: npt.ArrayLike, tops: npt.ArrayLike, bottom: float) -> np.ndarray:
    """h of each column (``rows`` (n, N_z) at centres ``z``, surface velocities ``tops``), the module's estimator.

    0 where the surface velocity is not positive, at most ``bottom`` (the layer's depth).
    """
    tops = np.asarray(tops, dtype=float).reshape(-1)
    lo, hi = (fraction_depths(z, rows, tops, f) for f in FRACTIONS)
    h = np.clip(support_depth(lo, hi), 0.0, bottom)
    return np.where(tops > 0.0, h, 0.0)


def _closed_form_depth_at(
    tan_theta: float, width: float, material: Any, bottom: float | None, fraction: float
) -> float:
    """The depth where the closed form's V(z) falls to ``fraction`` × V(0) (bisection on the monotone profile)."""
    top = float(velocity_profile(np.array([0.0]), tan_theta, width, material, bottom)[0])
    lo, hi = 0.0, flowing_depth(tan_theta, width, material.mu_s, material.mu_w)
    if bottom is not None:
        hi = min(hi, bottom)
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if velocity_profile(np.array([mid]), tan_theta, width, material, bottom)[0] > fraction * top:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def closed_form_flowing_depth(tan_theta: float, width: float, material: Any, bottom: float | None = None) -> float:
    """The column's closed form through the same estimator (its depths of :data:`FRACTIONS` exact, then capped by ``bottom``).

    What a section's h is compared with (like with like); within 1.4 % of the closed form's yield depth on a pile.
    """
    z_lo, z_hi = (_closed_form_depth_at(tan_theta, width, material, bottom, f) for f in FRACTIONS)
    h = float(support_depth(z_lo, z_hi))
    return h if bottom is None else min(h, bottom)
