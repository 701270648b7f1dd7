r"""Closed forms for fed scenes: the steady state a feed leads to, the regime map, relaxation times.

All from :mod:`heaptransient.theory.steady` (the paper's eqs. formulq2, Qmax and §6.2):

- a heap with an end plate fed at :math:`Q` settles where the pile carries it,
  :math:`\tan\theta = f_1(Q^*/W^{*5/2})` (eq. scaling), for :math:`0 < Q \le Q_{max}`;
  above :math:`Q_{max}` (eq. Qmax) it steepens to :math:`\theta_2` and accelerates;
- on a rough incline at :math:`\theta_b` a plane flow (the whole layer sheared, surface
  parallel to the bottom) carries at most the flux of a pile at that angle,
  :math:`Q_b = Q(\theta_b, W)` (the plane flux :math:`q(\theta_b, H)` grows with the
  depth H up to the yield depth :math:`h(\theta_b)`, where it equals the pile's).
  Below :math:`Q_b` the steady state is the plane flow of depth :math:`H(Q)`, the root
  of :math:`q(\theta_b, H) = Q`; above it a static layer forms on the bottom and the
  surface steepens into a pile at :math:`\theta = f_1(Q^*/W^{*5/2}) > \theta_b`;
  above :math:`Q_{max}` it accelerates. Below :math:`\theta_s` any feed builds a pile
  (:math:`Q_b = 0`); above :math:`\theta_2` a plane flow has no steady state.

The quasi-static relaxation times follow from linearising the stored-mass balance
about the steady state with the flux slaved to the geometry:

.. math::

    \text{heap:}\ \frac{d\sigma}{dt} = \frac{2}{L^2}\,(Q_{in} - Q(\sigma))
    \ \Rightarrow\ \tau_\theta = \frac{L^2}{2\,dQ/d\sigma},
    \qquad
    \text{plane:}\ \frac{dH}{dt} = \frac{Q_{in} - q(H)}{L}
    \ \Rightarrow\ \tau_H = \frac{L}{dq/dH},

with :math:`\sigma = \tan(\theta - \theta_{base})` (:math:`\theta_{base} = 0` for the
end-plate heap). The velocity profile's own relaxation (time :math:`\tau_u`) makes
the slow mode of the coupled system slightly faster than this:
:math:`\tau \approx \tau_\theta/(1 + \tau_u/\tau_\theta)` (docs/model.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from heaptransient.theory import steady as st

if TYPE_CHECKING:
    import numpy.typing as npt

    from heaptransient.theory.protocols import FedScene, Material

REGIMES = ("plane", "pile", "accelerating", "arrested")


def threshold_flux(tan_b: float, width: float | None, material: Material) -> float:
    r""":math:`Q_b = Q(\theta_b, W)`: the largest flux of a plane flow on an incline at :math:`\theta_b` (inf without walls)."""
    if width is None:
        return math.inf if material.mu_s < tan_b < material.mu_2 else 0.0
    if tan_b <= material.mu_s:
        return 0.0
    if tan_b > material.mu_2:
        return math.inf  # no steady plane flow at all: the regime is 'accelerating'
    return st.flux(tan_b, width, material)


def plane_depth(q: float, tan_b: float, width: float | None, material: Material) -> float:
    r"""Depth H of the steady plane flow at :math:`\theta_b` carrying ``q``: the root of :math:`q(\theta_b, H) = q`.

    The plane flux :math:`q(H) = c W^{5/2}\mathcal B(H/W)` increases with H up to the
    yield depth, so the root is unique for :math:`0 < q < Q_b`; it is found by Brent's
    method on log H to round-off. Without walls it is Bagnold's
    :math:`H = (q / (0.4\,I_\theta\sqrt{\phi\cos\theta_b}))^{2/5}`.
    """
    m = material
    if not q > 0:
        raise ValueError(f"flux = {q!r}: a plane flow needs q > 0")
    q_b = threshold_flux(tan_b, width, m)
    if not q < q_b:
        raise ValueError(
            f"flux = {q:.6g} is not below the plane's largest flux Q(θ_b, W) = {q_b:.6g}: "
            "a static layer forms and the flow becomes a pile"
        )
    if width is None:
        return (q / st.flux(tan_b, None, m, bottom=1.0)) ** 0.4
    h = st.flowing_depth(tan_b, width, m.mu_s, m.mu_w)

    def g(log_h: float) -> float:
        return math.log(st.flux(tan_b, width, m, bottom=math.exp(log_h))) - math.log(q)

    hi = math.log(h)
    lo = hi - 1.0
    while g(lo) > 0:
        lo -= 2.0
    return math.exp(st._brentq(g, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200))


def regime(q: float, width: float | None, material: Material, tan_b: float | None = None) -> str:
    """Steady regime a feed ``q`` leads to: on a heap (``tan_b=None``) or an incline at ``tan_b``."""
    m = material
    if not q > 0:
        return "arrested"
    if tan_b is not None and tan_b > m.mu_2:
        return "accelerating"
    if tan_b is not None and q < threshold_flux(tan_b, width, m):
        return "plane"
    if width is None:
        return "accelerating"  # a pile without side walls has no steady state
    return "pile" if q <= st.max_flux(width, m) else "accelerating"


def regime_map(
    width: float | None, material: Material, angles_deg: Sequence[float], fluxes: Sequence[float]
) -> npt.NDArray[np.str_]:
    """Regime on the grid of incline angles (degrees, rows) and fluxes Q* (columns): an array of strings."""
    return np.array([[regime(q, width, material, math.tan(math.radians(a))) for q in fluxes] for a in angles_deg])


def steady_for_feed(q: float, width: float | None, material: Material, tan_b: float | None = None) -> st.SteadyState:
    """The closed-form :class:`~heaptransient.theory.steady.SteadyState` a constant feed ``q`` leads to."""
    m = material
    kind = regime(q, width, material, tan_b)
    if kind == "plane":
        depth = plane_depth(q, tan_b, width, m)  # type: ignore[arg-type]  # "plane" only with tan_b (regime)
        state = st.steady_state(m, width, tan_theta=tan_b, bottom=depth)
        return _with_flux(state, q)
    if kind == "arrested":
        tan = tan_b if tan_b is not None else m.mu_s
        return st.SteadyState(math.degrees(math.atan(tan)), tan, "arrested", 0.0, 0.0, 0.0, 0.0, width, None)
    if tan_b is not None and tan_b > m.mu_2:
        return st.steady_state(m, width, tan_theta=tan_b, bottom=None if width is not None else 1.0)
    return st.steady_state(m, width, q=q)


def _with_flux(state: st.SteadyState, q: float) -> st.SteadyState:
    from dataclasses import replace

    return replace(state, q=q)


def fed_steady_state(scene: FedScene) -> st.SteadyState:
    """The steady state of a fed scene: the closed form for the feed's final value."""
    from heaptransient.theory.feed import FeedSchedule

    feed = scene.feed
    if feed is None:  # Scene.steady calls this only when scene.feed is set
        raise ValueError("fed_steady_state: the scene has no feed (its steady state is steady.steady_state's)")
    tan_b = None if feed.incline is None else math.tan(math.radians(feed.incline))
    return steady_for_feed(
        FeedSchedule.from_feed(feed).final,
        scene.width,
        scene.material,
        tan_b,
    )


# ---------------------------------------------------------------- time scales
def dflux_dsigma(
    tan_theta: float, width: float | None, material: Material, tan_base: float = 0.0, rel: float = 1e-6
) -> float:
    r""":math:`dQ/d\sigma` of the pile, :math:`\sigma = \tan(\theta - \theta_{base})` (central difference)."""
    base = math.atan(tan_base)
    sigma = math.tan(math.atan(tan_theta) - base)
    ds = rel * max(abs(sigma), 1e-3)

    def q(s: float) -> float:
        return st.flux(math.tan(base + math.atan(s)), width, material)

    return (q(sigma + ds) - q(sigma - ds)) / (2 * ds)


def heap_relaxation_time(
    q: float, width: float | None, material: Material, length: float, tan_base: float = 0.0
) -> float:
    r"""Quasi-static relaxation time of a fed heap, :math:`\tau_\theta = L^2/(2\,dQ/d\sigma)`."""
    tan_theta = st.angle_from_flux(q, width, material)
    return length**2 / (2.0 * dflux_dsigma(tan_theta, width, material, tan_base))


def plane_relaxation_time(
    q: float, tan_b: float, width: float | None, material: Material, length: float, rel: float = 1e-6
) -> float:
    r"""Quasi-static relaxation time of a fed plane flow, :math:`\tau_H = L/(dq/dH)`."""
    depth = plane_depth(q, tan_b, width, material)
    dh = rel * depth
    dq = (st.flux(tan_b, width, material, bottom=depth + dh) - st.flux(tan_b, width, material, bottom=depth - dh)) / (
        2 * dh
    )
    return length / dq
