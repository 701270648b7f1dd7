r"""The local μ(I) rheology and its regularised stresses.

All quantities are dimensionless (lengths in grain diameters d, times in
:math:`\sqrt{d/g}`, stresses in :math:`\rho_s g d`), so the inertial number is

.. math::  I = |\dot\gamma| / \sqrt{P},

and the friction law of Jop, Forterre & Pouliquen (2005, eq. muI) reads

.. math::  \mu(I) = \mu_s + \frac{\mu_2 - \mu_s}{I_0/I + 1}.

The shear stress of the exact law, :math:`\tau = \mu(I)\,P\,\dot\gamma/|\dot\gamma|`,
is multivalued at :math:`\dot\gamma = 0` (any :math:`|\tau| \le \mu_s P`). The
regularisations below replace the sign by a smooth or capped function of
:math:`\dot\gamma` with one parameter :math:`\dot\gamma_\varepsilon` (``eps``);
each returns the stress and its derivative :math:`\partial\tau/\partial\dot\gamma`
at fixed pressure, which the implicit solver needs for its Jacobian.

Every function here is a vectorised pure function of numpy arrays.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import numpy.typing as npt

REGULARISATIONS = ("sqrt", "capped", "papanastasiou")
"""Names of the regularised stresses offered by :func:`stress`."""


def friction(inertial: npt.ArrayLike, mu_s: float, mu_2: float, i0: float) -> npt.NDArray[np.float64]:
    r"""Friction coefficient :math:`\mu(I) = \mu_s + \Delta\mu\, I/(I_0 + I)`.

    Written with :math:`I/(I_0+I)` rather than :math:`1/(I_0/I+1)` so that
    :math:`I = 0` gives exactly :math:`\mu_s` and :math:`I = \infty` gives
    :math:`\mu_2`.
    """
    inertial = np.asarray(inertial, dtype=float)
    with np.errstate(invalid="ignore"):
        frac = np.where(np.isinf(inertial), 1.0, inertial / (i0 + inertial))
    return mu_s + (mu_2 - mu_s) * frac


def friction_derivative(inertial: npt.ArrayLike, mu_s: float, mu_2: float, i0: float) -> npt.NDArray[np.float64]:
    r""":math:`d\mu/dI = \Delta\mu\, I_0 / (I_0 + I)^2`."""
    inertial = np.asarray(inertial, dtype=float)
    return (mu_2 - mu_s) * i0 / (i0 + inertial) ** 2


def inertial_number(mu: npt.ArrayLike, mu_s: float, mu_2: float, i0: float) -> npt.NDArray[np.float64]:
    r"""Inverse of the friction law, :math:`I(\mu) = I_0 (\mu - \mu_s)/(\mu_2 - \mu)`.

    Defined for :math:`\mu_s \le \mu < \mu_2`; gives 0 at :math:`\mu_s` and
    ``inf`` at :math:`\mu_2`. Values outside that range give ``nan``.
    """
    mu = np.asarray(mu, dtype=float)
    num = mu - mu_s
    den = mu_2 - mu
    with np.errstate(divide="ignore", invalid="ignore"):
        out = i0 * num / den
    out = np.where((num < 0) | (den < 0), np.nan, out)
    return np.where(den == 0, np.inf, out)


def _mu_and_dmu_dgamma(
    gamma_abs: npt.NDArray[np.float64],
    pressure: npt.NDArray[np.float64],
    mu_s: float,
    mu_2: float,
    i0: float,
    derivative: bool = True,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64] | None]:
    r""":math:`\mu(|\dot\gamma|/\sqrt P)` and :math:`\sqrt P\,d\mu/dI` (None unless ``derivative``).

    The second factor is :math:`P\,\partial\mu/\partial|\dot\gamma|`, the piece of
    :math:`\partial\tau/\partial\dot\gamma` that comes from the rate dependence.
    Written as :math:`\Delta\mu I_0 P^{3/2}/(I_0\sqrt P + |\dot\gamma|)^2` so that
    it stays finite (zero) at :math:`P = 0`.
    """
    sqrt_p = np.sqrt(pressure)
    den = i0 * sqrt_p + gamma_abs
    p_dmu = None
    with np.errstate(invalid="ignore", divide="ignore"):
        frac = np.where(den > 0, gamma_abs / den, 1.0)
        if derivative:
            p_dmu = np.where(den > 0, (mu_2 - mu_s) * i0 * sqrt_p * pressure / den**2, 0.0)
    return mu_s + (mu_2 - mu_s) * frac, p_dmu


def stress(
    gamma: npt.ArrayLike,
    pressure: npt.ArrayLike,
    mu_s: float,
    mu_2: float,
    i0: float,
    eps: float,
    kind: str = "sqrt",
    derivative: bool = True,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64] | None]:
    r"""Regularised shear stress :math:`\tau(\dot\gamma, P)` and :math:`\partial\tau/\partial\dot\gamma`.

    With :math:`\mu = \mu(|\dot\gamma|/\sqrt P)` and :math:`\varepsilon = \dot\gamma_\varepsilon`:

    ``"sqrt"``
        :math:`\tau = \mu P\,\dot\gamma/\sqrt{\dot\gamma^2 + \varepsilon^2}`.
        Below :math:`|\dot\gamma| \sim \varepsilon` the material is a viscous
        fluid of viscosity :math:`\mu_s P/\varepsilon`: a static zone creeps.
    ``"capped"``
        :math:`\tau = \eta\,\dot\gamma` with
        :math:`\eta = \min(\mu P/|\dot\gamma|,\ \eta_{max})` and
        :math:`\eta_{max} = \mu_s P/\varepsilon` (Lagrée, Staron & Popinet 2011,
        with the cap scaled by the pressure so that it takes over at the same
        shear rate :math:`\varepsilon` at every depth).
    ``"papanastasiou"``
        :math:`\tau = \mu P\,\mathrm{sgn}(\dot\gamma)\,(1 - e^{-|\dot\gamma|/\varepsilon})`.

    Returns
    -------
    tau, dtau : arrays broadcast from ``gamma`` and ``pressure`` (dtau None unless ``derivative``:
        a run's diagnostics need τ alone, and ∂τ/∂γ̇ cost half the evaluation).
    """
    gamma = np.asarray(gamma, dtype=float)
    pressure = np.asarray(pressure, dtype=float)
    g_abs = np.abs(gamma)
    mu, p_dmu = _mu_and_dmu_dgamma(g_abs, pressure, mu_s, mu_2, i0, derivative)
    dtau = None
    if kind == "sqrt":
        root = np.sqrt(gamma * gamma + eps * eps)
        sign = gamma / root
        tau = mu * pressure * sign
        if p_dmu is not None:
            dtau = p_dmu * g_abs / root + mu * pressure * eps * eps / root**3
    elif kind == "capped":
        eta_max = mu_s * pressure / eps
        # mu(I) P / |g| > eta_max  <=>  mu(I) |g|^{-1} > mu_s / eps
        capped = mu * eps > mu_s * g_abs
        tau = np.where(capped, eta_max * gamma, mu * pressure * np.sign(gamma))
        if p_dmu is not None:
            dtau = np.where(capped, eta_max, p_dmu)
    elif kind == "papanastasiou":
        decay = np.exp(-g_abs / eps)
        tau = mu * pressure * np.sign(gamma) * (1.0 - decay)
        if p_dmu is not None:
            dtau = p_dmu * (1.0 - decay) + mu * pressure * decay / eps
    else:
        raise ValueError(f"regularisation = {kind!r} is not known; choose one of {', '.join(REGULARISATIONS)}")
    return tau, dtau


def wall_sign(
    u: npt.ArrayLike, eps_u: float, derivative: bool = True
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64] | None]:
    r"""Regularised sign of the velocity for Coulomb wall friction and its derivative (None unless ``derivative``).

    :math:`s(u) = u/\sqrt{u^2 + u_\varepsilon^2}`, :math:`s'(u) = u_\varepsilon^2/(u^2+u_\varepsilon^2)^{3/2}`.
    """
    u = np.asarray(u, dtype=float)
    root = np.sqrt(u * u + eps_u * eps_u)
    return u / root, (eps_u * eps_u / root**3 if derivative else None)
