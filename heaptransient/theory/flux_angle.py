r"""The slope at which a model's steady flow carries a given flux: a secant on its steady solves.

The closed form's θ(Q) (:func:`heaptransient.theory.steady.angle_from_flux`) is the paper's
column's. A model that differs from it (the cross-channel section, the non-local fluidity
column) finds its own θ(Q) from its steady solves, starting at the closed form's angle: the
models differ by a few per cent, so the secant takes a handful of solves.
"""

from __future__ import annotations

import math
from collections.abc import Callable

FLUX_RTOL = 1e-8
"""The angle is found when the steady q is within this of the flux (relative)."""
MAX_SECANT = 30
"""Secant steps before the search gives up."""


class FluxAngleFailure(RuntimeError):
    """The secant found no angle carrying the flux."""


def secant_flux_angle(
    flux: float,
    tan0: float,
    steady_flux: Callable[[float], float],
    mu_s: float,
    mu_2: float,
    *,
    what: str = "state",
    low_hint: str = "",
) -> tuple[float, int]:
    r"""tan θ at which ``steady_flux(tan θ)`` (a model's steady q) equals ``flux``; (tan θ, steady solves).

    A secant on :math:`g(x) = \ln q(x) - \ln Q` in :math:`x = \tan\theta`, from the column's
    :math:`x_0` (``tan0``) and a second point 5 % of :math:`x_0 - \mu_s` towards the flux, kept in
    (μs, μ2): q grows monotonically with the slope there, and ln q is nearly linear in x over the
    few per cent the models differ by. Raises :class:`FluxAngleFailure` when it does not converge,
    saying why when a bound of the bracket is the reason: at θs the steady ``what`` already carries
    more than ``flux`` (``low_hint`` says why and what to change), or at θ2 still less (no steady
    state carries it).
    """
    x0, g0 = tan0, math.log(steady_flux(tan0) / flux)
    solves = 1
    if abs(g0) <= FLUX_RTOL:
        return x0, solves
    lo, hi = mu_s + 1e-9 * (mu_2 - mu_s), mu_2 - 1e-9 * (mu_2 - mu_s)
    x1 = min(max(x0 - math.copysign(0.05 * (x0 - mu_s), g0), lo), hi)
    for _ in range(MAX_SECANT):
        q1 = steady_flux(x1)
        g1 = math.log(q1 / flux)
        solves += 1
        if abs(g1) <= FLUX_RTOL:
            return x1, solves
        if x1 == lo and g1 > 0:  # q grows with the slope: no angle in (θs, θ2) carries less than q(θs)
            hint = f": {low_hint}" if low_hint else ""
            raise FluxAngleFailure(f"at θs the steady {what} already carries q = {q1:.4g} > flux = {flux:.4g}{hint}")
        if x1 == hi and g1 < 0:
            raise FluxAngleFailure(
                f"at θ2 the steady {what} carries only q = {q1:.4g} < flux = {flux:.4g}: no steady {what} carries it"
            )
        if g1 == g0:
            break
        x0, g0, x1 = x1, g1, min(max(x1 - g1 * (x1 - x0) / (g1 - g0), lo), hi)
    raise FluxAngleFailure(f"the secant on θ found no angle carrying flux = {flux:.6g} in {solves} steady solves")
