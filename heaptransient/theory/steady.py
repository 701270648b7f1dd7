r"""The paper's closed-form steady state (Jop, Forterre & Pouliquen 2005, §4.2, §6.2, appendices B–C).

Dimensionless units throughout (lengths in d, velocities in :math:`\sqrt{gd}`).
The steady force balance of a slice of depth z between two walls a width W apart
(eq. tan) is :math:`\mu(I(z)) = \tan\theta - \mu_w z/W`; it holds the material
static below the yield depth (eq. htheta)

.. math::  h/W = a = (\tan\theta - \mu_s)/\mu_w,  \qquad  b = h_2/W = (\mu_2 - \tan\theta)/\mu_w,

and, with :math:`I = I_0 (\mu-\mu_s)/(\mu_2-\mu)` and :math:`P = \phi\cos\theta\,z`,
gives the shear rate (eq. formulgamlight)

.. math::  |\dot\gamma|/W^{1/2} = c\,\sqrt{s}\,\frac{a - s}{b + s}, \qquad s = z/W,\ c = I_0\sqrt{\phi\cos\theta}.

Integrating once (V = 0 at the yield depth) and twice (the flux, by parts
:math:`q = \int_0^h z\,|\dot\gamma|\,dz`) needs the two integrals

.. math::

    \mathcal A(x) = \int_0^x \sqrt{s}\,\frac{a-s}{b+s}\,ds, \qquad
    \mathcal B(x) = \int_0^x s^{3/2}\,\frac{a-s}{b+s}\,ds,

so that :math:`V(z)/W^{3/2} = c\,[\mathcal A(a) - \mathcal A(z/W)]` (eq. formulv3) and
:math:`Q/W^{5/2} = c\,\mathcal B(a)` (eq. formulq2). A rigid no-slip bottom at
:math:`z_b < h` (§6.2) cuts the profile: :math:`V(z) = c W^{3/2}[\mathcal A(z_b/W) -
\mathcal A(z/W)]` and :math:`q = c W^{5/2}\mathcal B(z_b/W)`.

Why not the paper's printed formulas: written with arctangents, :math:`\mathcal A`
and :math:`\mathcal B` are differences of terms that agree to leading order when
:math:`a \ll b`, i.e. close to :math:`\theta_s`, and lose all digits there. Here
:math:`\mathcal A, \mathcal B` use the geometric series of :math:`1/(b+s)` when
:math:`x \le b/2` — every term of it is a positive multiple of
:math:`a/p - x/(p+1) > 0`, free of cancellation — and the closed form only where
:math:`b < 2x`, where its terms no longer cancel. The result is accurate to a few
ulps from :math:`\theta_s` (any distance) to :math:`\theta_2` (where b = 0).

Without side walls (W = None) the balance is :math:`\mu(I) = \tan\theta` at every
depth: a rigid bottom at :math:`z_b` is then required and the profile is Bagnold's
(appendix A, eq. velocity3): :math:`V = \tfrac23 I_\theta\sqrt{\phi\cos\theta}\,(z_b^{3/2} - z^{3/2})`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
import numpy.typing as npt

from heaptransient.errors import InputError
from heaptransient.theory.rheology import inertial_number
from heaptransient.theory.units import GRAVITY

if TYPE_CHECKING:
    from heaptransient.theory.protocols import Material


class FluxAboveMaximum(InputError):
    """No steady flow carries the flux: above Q_max the surface steepens past θ2 and the layer accelerates."""

    def __init__(self, q: float, q_max: float, width: float | None) -> None:
        where = "without side walls" if width is None else f"for W* = {width:g}"
        super().__init__(
            f"flux = {q:.6g} exceeds the largest steady flux Q_max = {q_max:.6g} {where}: no surface angle "
            "carries it in a steady state (above Q_max the heap steepens past θ2 and the surface layer "
            "accelerates); give a smaller flux, an angle above θ2 (angle=…) to watch that acceleration, "
            "or feed=… for a fed heap"
        )
        self.q, self.q_max = q, q_max


_SERIES_TERMS = 64  # ratio x/b <= 1/2: 0.5**64 ~ 5e-20


# ---------------------------------------------------------------- integrals
Value = TypeVar("Value", float, npt.NDArray[np.float64])


def _series(x: Value, a: float, b: float) -> tuple[Value, Value]:
    r"""(A, B) by their series in :math:`(-x/b)^j` (:math:`p = j + 3/2` for A, :math:`j + 5/2` for B): x ≤ b/2.

    The same operations on a float or elementwise on an array (x = 0 gives 0).
    """
    bs = b if b > 0 else 1.0
    ratio = -x / bs
    power = x * 0.0 + 1.0
    sum_a = x * 0.0
    sum_b = x * 0.0
    for j in range(_SERIES_TERMS):
        pa = j + 1.5
        pb = j + 2.5
        sum_a += power * (a / pa - x / (pa + 1.0))
        sum_b += power * (a / pb - x / (pb + 1.0))
        power = power * ratio
    pref = x**1.5 / bs
    return pref * sum_a, pref * x * sum_b


def _closed(u: Value, a: float, b: float) -> tuple[Value, Value]:
    r"""(A, B) in closed form at :math:`u = \sqrt x` (:math:`(a - s)/(b + s) = (a + b)/(b + s) - 1`): b < 2x."""
    sb = math.sqrt(b)
    at = np.arctan2(u, sb)
    return (
        (a + b) * (2.0 * u - 2.0 * sb * at) - (2.0 / 3.0) * u**3,
        (a + b) * 2.0 * (u**3 / 3.0 - b * u + b * sb * at) - 0.4 * u**5,
    )


def _integrals(x: npt.ArrayLike, a: float, b: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    r"""Return :math:`(\mathcal A(x), \mathcal B(x))` for arrays ``x`` in [0, a], scalars a > 0, b >= 0.

    The series where x ≤ b/2, the closed form elsewhere (each where it does not cancel).
    One x (the flux, the root of θ(Q)) is computed on floats: no array passes.
    """
    x = np.asarray(x, dtype=float)
    if x.ndim == 0:
        xv = float(x)
        va, vb = _series(xv, a, b) if xv <= 0.5 * b else _closed(math.sqrt(xv), a, b)
        return np.array(va, dtype=float), np.array(vb, dtype=float)
    use_series = x <= 0.5 * b
    ser_a, ser_b = _series(np.where(use_series, x, 0.0), a, b)
    cl_a, cl_b = _closed(np.sqrt(np.where(use_series, 0.0, x)), a, b)
    return np.where(use_series, ser_a, cl_a), np.where(use_series, ser_b, cl_b)


# ------------------------------------------------------------ elementary laws
def flowing_depth(tan_theta: float, width: float, mu_s: float, mu_w: float) -> float:
    r"""Yield depth of a pile, eq. (htheta): :math:`h = W(\tan\theta - \mu_s)/\mu_w` (0 below θs)."""
    return max(0.0, width * (tan_theta - mu_s) / mu_w)


def acceleration_depth(tan_theta: float, width: float | None, mu_2: float, mu_w: float) -> float:
    r"""Depth of the unbalanced surface layer above θ2: :math:`W(\tan\theta - \mu_2)/\mu_w` (0 below θ2, inf without walls)."""
    if tan_theta <= mu_2:
        return 0.0
    return math.inf if width is None else width * (tan_theta - mu_2) / mu_w


def max_flux(width: float, material: Material) -> float:
    r"""Largest flux with a steady state on a pile, eq. (Qmax).

    :math:`Q^*_{max} = \tfrac{4}{15} I_0\sqrt{\phi\cos\theta_2}\,(\Delta\mu/\mu_w)^{5/2}\,W^{*5/2}`.
    """
    m = material
    cos2 = 1.0 / math.sqrt(1.0 + m.mu_2**2)
    return 4.0 / 15.0 * m.i0 * math.sqrt(m.phi * cos2) * ((m.mu_2 - m.mu_s) / m.mu_w) ** 2.5 * width**2.5


# -------------------------------------------------------------- the profiles
def _shape(tan_theta: float, width: float, material: Material) -> tuple[float, float, float]:
    """(a, b, c) of the module docstring for a walled channel."""
    m = material
    a = (tan_theta - m.mu_s) / m.mu_w
    b = max(0.0, (m.mu_2 - tan_theta) / m.mu_w)
    cos = 1.0 / math.sqrt(1.0 + tan_theta**2)
    c = m.i0 * math.sqrt(m.phi * cos)
    return a, b, c


def _bagnold_rate(tan_theta: float, material: Material) -> float:
    r""":math:`I_\theta\sqrt{\phi\cos\theta}` of the wall-free (Bagnold) profile."""
    m = material
    i_theta = float(inertial_number(tan_theta, m.mu_s, m.mu_2, m.i0))
    return i_theta * math.sqrt(m.phi / math.sqrt(1.0 + tan_theta**2))


def velocity_profile(
    z: npt.ArrayLike, tan_theta: float, width: float | None, material: Material, bottom: float | None = None
) -> npt.NDArray[np.float64]:
    r"""Steady velocity :math:`V(z)` for μs < tanθ ≤ μ2 (eqs. formulv3, velocity3, §6.2).

    ``width=None`` is the wall-free channel and needs ``bottom``. Zero below the
    yield depth and below a rigid bottom.
    """
    z = np.asarray(z, dtype=float)
    if width is None:
        if bottom is None:
            raise InputError("bottom: a channel without side walls needs a rigid bottom for a steady state")
        rate = _bagnold_rate(tan_theta, material)
        zc = np.clip(z, 0.0, bottom)
        return 2.0 / 3.0 * rate * (bottom**1.5 - zc**1.5)
    a, b, c = _shape(tan_theta, width, material)
    if a <= 0:
        return np.zeros_like(z)
    top = a if bottom is None else min(a, bottom / width)
    x = np.clip(z / width, 0.0, top)
    a_top, _ = _integrals(np.array(top), a, b)
    a_x, _ = _integrals(x, a, b)
    return c * width**1.5 * (a_top - a_x)


def surface_velocity(tan_theta: float, width: float | None, material: Material, bottom: float | None = None) -> float:
    """Steady surface velocity V(0)."""
    return float(velocity_profile(0.0, tan_theta, width, material, bottom))


def flux(tan_theta: float, width: float | None, material: Material, bottom: float | None = None) -> float:
    r"""Steady flux :math:`q = \int V dz` (eq. formulq2; §6.2 with a bottom; Bagnold without walls)."""
    if width is None:
        if bottom is None:
            raise InputError("bottom: a channel without side walls needs a rigid bottom for a steady state")
        return 0.4 * _bagnold_rate(tan_theta, material) * bottom**2.5
    a, b, c = _shape(tan_theta, width, material)
    if a <= 0:
        return 0.0
    top = a if bottom is None else min(a, bottom / width)
    _, b_top = _integrals(np.array(top), a, b)
    return float(c * width**2.5 * b_top)


def angle_from_flux(q: float, width: float | None, material: Material, bottom: float | None = None) -> float:
    r"""Inverse of :func:`flux`: the tan θ at which the steady flux is ``q``.

    The paper's control parameter is Q (eq. scaling: tanθ = f1(Q*/W*^{5/2})).
    Solved for :math:`a = h/W` on a log scale, so tiny fluxes (θ → θs, where
    :math:`Q \propto a^{7/2}`) keep full relative precision. Raises :class:`FluxAboveMaximum` (an :class:`InputError`)
    for q above the largest steady flux (that flow accelerates).
    """
    m = material
    if not q > 0:
        raise InputError(f"flux = {q!r}: must be > 0")
    if width is None:
        if bottom is None:
            raise InputError("bottom: a channel without side walls needs a rigid bottom for a steady state")
        a_max, fun = m.mu_2 - m.mu_s, lambda t: flux(t, None, m, bottom)
        to_tan = lambda a: m.mu_s + a  # noqa: E731
    else:
        a_max = (m.mu_2 - m.mu_s) / m.mu_w
        fun = lambda t: flux(t, width, m, bottom)  # noqa: E731
        to_tan = lambda a: m.mu_s + m.mu_w * a  # noqa: E731
    q_top = fun(to_tan(a_max) if width is not None else to_tan(a_max * (1 - 1e-15)))
    if q > q_top:
        raise FluxAboveMaximum(q, q_top, width)
    if q == q_top:
        return to_tan(a_max)

    def g(log_a: float) -> float:
        return math.log(fun(to_tan(math.exp(log_a)))) - math.log(q)

    hi = math.log(a_max) if width is not None else math.log(a_max * (1 - 1e-15))
    # the smallest a for which tan θ = μs + μw a still differs from μs in floating point
    step = math.nextafter(m.mu_s, math.inf) - m.mu_s
    log_a_min = math.log(step / (m.mu_w if width is not None else 1.0))
    lo = hi - 1.0
    while g(lo) > 0:
        if lo <= log_a_min:
            raise InputError(
                f"flux = {q:.6g} is too small: its angle would lie within a few ulps of θs, "
                "below what double precision resolves; use a flux ≥ "
                f"{fun(to_tan(math.exp(log_a_min))):.3g}"
            )
        lo = max(lo - 2.0 * (hi - lo), log_a_min)
    root = _brentq(g, lo, hi, xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
    return to_tan(math.exp(root))


def _brentq(f: Callable[[float], float], xa: float, xb: float, xtol: float, rtol: float, maxiter: int) -> float:
    """Root of ``f`` bracketed by [xa, xb]: Brent's method, step for step as scipy.optimize.brentq.

    The same algorithm and floating-point operations as scipy's C routine
    (``scipy/optimize/Zeros/brentq.c``, C. Harris): inverse quadratic or secant
    steps, safeguarded by bisection so the bracket always shrinks. Written here
    because importing scipy.optimize costs ~0.3 s, more than the whole
    ``heaptransient steady`` command should.
    """
    xpre, xcur = float(xa), float(xb)
    fpre, fcur = f(xpre), f(xcur)
    xblk = fblk = spre = scur = 0.0
    if fpre == 0:
        return xpre
    if fcur == 0:
        return xcur
    if (fpre < 0) == (fcur < 0):
        raise ValueError("f(a) and f(b) must have different signs")
    for _ in range(maxiter):
        if fpre != 0 and fcur != 0 and (fpre < 0) != (fcur < 0):
            xblk, fblk = xpre, fpre
            spre = scur = xcur - xpre
        if abs(fblk) < abs(fcur):
            xpre, xcur, xblk = xcur, xblk, xcur
            fpre, fcur, fblk = fcur, fblk, fcur
        delta = (xtol + rtol * abs(xcur)) / 2
        sbis = (xblk - xcur) / 2
        if fcur == 0 or abs(sbis) < delta:
            return xcur
        if abs(spre) > delta and abs(fcur) < abs(fpre):
            if xpre == xblk:  # interpolate
                stry = -fcur * (xcur - xpre) / (fcur - fpre)
            else:  # extrapolate
                dpre = (fpre - fcur) / (xpre - xcur)
                dblk = (fblk - fcur) / (xblk - xcur)
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
            if 2 * abs(stry) < min(abs(spre), 3 * abs(sbis) - delta):  # good short step
                spre, scur = scur, stry
            else:  # bisect
                spre = scur = sbis
        else:  # bisect
            spre = scur = sbis
        xpre, fpre = xcur, fcur
        xcur += scur if abs(scur) > delta else (delta if sbis > 0 else -delta)
        fcur = f(xcur)
    raise RuntimeError(f"root finding did not converge in {maxiter} iterations")


# --------------------------------------------------- scaling functions (eq. f1)
def f1(X: float, material: Material) -> float:
    r"""tan θ as a function of :math:`X = Q^*/W^{*5/2}` (eq. scalingapp)."""
    return angle_from_flux(X, 1.0, material)


def f3(X: float, material: Material) -> float:
    r""":math:`h^*/W^*` as a function of :math:`X = Q^*/W^{*5/2}`."""
    return (f1(X, material) - material.mu_s) / material.mu_w


def f2(x: npt.ArrayLike, X: float, material: Material) -> npt.NDArray[np.float64]:
    r""":math:`V^*/W^{*3/2}` at :math:`x = z^*/W^*` as a function of X (eq. scalingapp)."""
    return velocity_profile(np.asarray(x, dtype=float), f1(X, material), 1.0, material)


def lowflux_surface_velocity(X: npt.ArrayLike, material: Material) -> npt.NDArray[np.float64]:
    r"""Low-flux power law for :math:`V^*_{surf}/W^{*3/2}` (appendix C, eq. approxvq, corrected).

    .. math:: \tfrac{4}{15}\left(\tfrac{35}{4}\right)^{5/7}\left(I_0\sqrt{\phi\cos\theta_s}\,\mu_w/\Delta\mu\right)^{2/7} X^{5/7}

    The paper prints :math:`\Delta\mu/\mu_w` in eqs. (approxvh) and (approxvq); the
    expansion of eq. (formulv3) gives :math:`\mu_w/\Delta\mu` (see docs/theory.md).
    """
    k = _lowflux_coefficient(material)
    return 4.0 / 15.0 * (35.0 / 4.0) ** (5.0 / 7.0) * k ** (2.0 / 7.0) * np.asarray(X, dtype=float) ** (5.0 / 7.0)


def lowflux_depth(X: npt.ArrayLike, material: Material) -> npt.NDArray[np.float64]:
    r"""Low-flux power law :math:`h^*/W^* \approx (\tfrac{4}{35} I_0\sqrt{\phi\cos\theta_s}\,\mu_w/\Delta\mu)^{-2/7} X^{2/7}` (eq. approxhq)."""
    k = _lowflux_coefficient(material)
    return (4.0 / 35.0 * k) ** (-2.0 / 7.0) * np.asarray(X, dtype=float) ** (2.0 / 7.0)


def _lowflux_coefficient(material: Material) -> float:
    m = material
    cos_s = 1.0 / math.sqrt(1.0 + m.mu_s**2)
    return m.i0 * math.sqrt(m.phi * cos_s) * m.mu_w / (m.mu_2 - m.mu_s)


# ------------------------------------------------------------------- regime
REGIMES = ("pile", "plane", "arrested", "accelerating")


@dataclass(frozen=True)
class SteadyState:
    """The closed-form steady state of a scene (dimensionless, as the paper reports).

    ``h`` is the flowing thickness (the yield depth on a pile, the whole layer z_b on
    a plane); ``yield_depth`` is the pile's h(θ) in both cases. Quantities without a
    steady value (arrested: zero; accelerating: ``nan``) follow the regime.
    """

    theta_deg: float
    tan_theta: float
    regime: str
    h: float
    yield_depth: float
    v_surf: float
    q: float
    width: float | None
    bottom: float | None
    accel_depth: float = 0.0
    reason: str = ""
    """Why there is no steady flow (arrested, accelerating); empty when there is one."""

    @property
    def theta(self) -> float:
        return math.radians(self.theta_deg)

    @property
    def scaled_flux(self) -> float:
        r""":math:`Q^*/W^{*5/2}` (nan without walls)."""
        return math.nan if self.width is None else self.q / self.width**2.5

    def to_dict(self, material: Material | None = None) -> dict[str, Any]:
        """Plain dict; with ``material``, dimensional values are added (SI)."""
        out = asdict(self)
        out["scaled_flux"] = self.scaled_flux
        if material is not None:
            d = material.d_mm * 1e-3
            vel = math.sqrt(GRAVITY * d)
            out["dimensional"] = {
                "d_m": d,
                "width_m": None if self.width is None else self.width * d,
                "h_m": self.h * d,
                "v_surf_m_per_s": self.v_surf * vel,
                "q_m2_per_s": self.q * d * vel,
                "mass_flow_kg_per_s": (
                    None if self.width is None else self.q * d * vel * self.width * d * material.rho_s * material.phi
                ),
            }
        return out


def steady_state(
    material: Material,
    width: float | None,
    tan_theta: float | None = None,
    q: float | None = None,
    bottom: float | None = None,
) -> SteadyState:
    """Closed-form steady state for a fixed angle (``tan_theta``) or a fixed flux (``q``)."""
    m = material
    if (tan_theta is None) == (q is None):
        raise ValueError("give exactly one of tan_theta and q")
    if q is not None:
        try:
            tan_theta = angle_from_flux(q, width, m, bottom)
        except FluxAboveMaximum as err:
            # no steady state: the feed drives the surface beyond θ2
            return SteadyState(
                math.degrees(math.atan(m.mu_2)),
                m.mu_2,
                "accelerating",
                math.nan,
                math.nan,
                math.nan,
                q,
                width,
                bottom,
                accel_depth=0.0,
                reason=str(err),
            )
    assert tan_theta is not None  # for mypy: given, or set from q just above
    theta_deg = math.degrees(math.atan(tan_theta))
    if width is None:
        h_yield = math.inf if tan_theta > m.mu_s else 0.0
    else:
        h_yield = flowing_depth(tan_theta, width, m.mu_s, m.mu_w)
    if tan_theta <= m.mu_s:
        reason = (
            f"θ = {theta_deg:.6g}° is not above θs = {math.degrees(math.atan(m.mu_s)):.6g}°: friction "
            "holds the whole pile, nothing flows (a flow started above θs stops)"
        )
        return SteadyState(theta_deg, tan_theta, "arrested", 0.0, 0.0, 0.0, 0.0, width, bottom, reason=reason)
    # without walls μ(I) = tan θ at every depth: tan θ = μ2 needs I = ∞
    beyond = tan_theta > m.mu_2 or (width is None and tan_theta >= m.mu_2)
    if beyond or (width is None and bottom is None):
        depth = acceleration_depth(tan_theta, width, m.mu_2, m.mu_w)
        if width is None and bottom is None and tan_theta <= m.mu_2:
            depth = math.inf  # no walls, no bottom: the flowing layer has no bottom
        if bottom is not None:
            depth = min(depth, bottom)
        theta_2 = math.degrees(math.atan(m.mu_2))
        if width is None and bottom is None and not beyond:
            reason = (
                "without side walls or a rigid bottom nothing balances the weight of a layer above θs: "
                "the flowing layer has no bottom and accelerates"
            )
        elif width is None:
            reason = (
                f"θ = {theta_deg:.6g}° is not below θ2 = {theta_2:.6g}°: without side walls μ(I) cannot "
                "reach tan θ, so the layer accelerates without a steady state"
            )
        else:
            reason = (
                f"θ = {theta_deg:.6g}° is above θ2 = {theta_2:.6g}°: μ(I) ≤ μ2 cannot balance the weight "
                f"of the top {depth:.6g} d, where the side walls press too little; that layer accelerates "
                "without a steady state"
            )
        return SteadyState(
            theta_deg,
            tan_theta,
            "accelerating",
            math.nan,
            h_yield,
            math.nan,
            math.nan,
            width,
            bottom,
            accel_depth=depth,
            reason=reason,
        )
    on_plane = bottom is not None and bottom < h_yield
    return SteadyState(
        theta_deg,
        tan_theta,
        "plane" if on_plane else "pile",
        bottom if on_plane else h_yield,  # type: ignore[arg-type]  # on_plane means bottom is not None
        h_yield,
        surface_velocity(tan_theta, width, m, bottom),
        flux(tan_theta, width, m, bottom) if q is None else q,
        width,
        bottom,
    )
