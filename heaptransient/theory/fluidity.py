r"""The non-local granular fluidity model: its law, its closed forms and an independent steady oracle.

Dimensionless units throughout (lengths in d, times in :math:`\sqrt{d/g}`, stresses in
:math:`\rho_s g d`, so :math:`\rho_s = d = 1`); docs/nonlocal.md gives the sources and
the choices. The shear rate follows the fluidity g, :math:`\dot\gamma = \mu g`, and
(Kamrin & Henann 2015, the dynamic form)

.. math::  t_0\,\partial_t g = A^2\,\partial_z^2 g + s, \qquad
           s = \alpha(\mu)\,g - b\,|\mu|\,g^2/\sqrt{P}, \qquad b = (\mu_2 - \mu_s)/I_0,

at fixed :math:`\mu`. Both variants share the quadratic term; they differ in the linear
growth rate :math:`\alpha`, which is also the inverse square of the cooperativity length,
:math:`\xi^{-2} = |\alpha|/A^2`:

``"linear"`` (Kamrin & Henann 2015)
    :math:`\alpha = |\mu| - \mu_s`; the homogeneous root is
    :math:`g_{loc} = \sqrt P\,(1 - \mu_s/|\mu|)/b`, i.e. local μ(I) linearised,
    :math:`\mu = \mu_s + b I`.
``"saturating"`` (the μ2 variant of the steady model, consistent with
:math:`\mu(I) = \mu_s + \Delta\mu/(I_0/I + 1)`)
    :math:`\alpha = \Delta\mu\,(|\mu| - \mu_s)/(\mu_2 - |\mu|)`, whose cooperativity
    length is the published :math:`\xi = A\sqrt{(\mu_2-\mu)/(\Delta\mu\,|\mu-\mu_s|)}`;
    the root is :math:`g_{loc} = I_0\sqrt P\,(|\mu|-\mu_s)/(|\mu|(\mu_2-|\mu|))`, the
    saturating μ(I) exactly. Defined for :math:`|\mu| < \mu_2`.

In both, :math:`s = \alpha g\,(1 - g/g_{loc})` where :math:`g_{loc} > 0`: the two
linearisations, about :math:`g = 0` and about :math:`g_{loc}`, have the rates
:math:`\pm\alpha`, as the steady model :math:`\nabla^2 g = (g - g_{loc})/\xi^2` has.
With :math:`\mu = \dot\gamma/g` the linear variant is a polynomial in
:math:`(g, \dot\gamma)`, :math:`s = -\mu_s g + |\dot\gamma| - b|\dot\gamma| g/\sqrt P`;
the saturating one is rational,
:math:`s = \Delta\mu\,g(|\dot\gamma| - \mu_s g)/(\mu_2 g - |\dot\gamma|) - b|\dot\gamma|g/\sqrt P`.

What is here: :class:`FluidityLaw` (the law and its partial derivatives, against which a
compiled operator is tested); the model's stopping thickness on an incline
(:func:`stopping_thickness`) beside the measured fit (:func:`forterre_pouliquen_hstop`);
the walled heap's flow threshold from Airy's equation (:func:`heap_threshold`) and the
creep tail's decay length (:func:`creep_length`); the local law's b-linearised closed form
(:func:`local_linear_profile`); and :func:`steady_profile`, a collocation solution of the
steady column (scipy's ``solve_bvp``), independent of any finite-volume scheme.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np
import numpy.typing as npt
from scipy.integrate import solve_bvp
from scipy.special import ai_zeros

from heaptransient.errors import InputError

if TYPE_CHECKING:
    from heaptransient.theory.protocols import Material

VARIANTS = ("linear", "saturating")
"""The two forms of the growth rate α(μ): see the module docstring."""

BOUNDARIES = ("neumann", "dirichlet")
"""Conditions on g at an end: zero gradient or g = 0."""

GLASS_BEADS_A = 0.48
"""Non-local amplitude A of glass beads (Henann & Kamrin 2013; not refitted)."""

FP_L0 = 1.65
"""Forterre & Pouliquen (2003), glass beads: h_stop = L0 d (μ2 − tan θ)/(tan θ − μs), L0 = 1.65 (JFP 2005 app. A)."""

_AI_ZEROS = ai_zeros(1)
AIRY_A1 = float(-_AI_ZEROS[0][0])
"""|a_1| = 2.33810741…, the first zero of Ai."""
AIRY_A1_PRIME = float(-_AI_ZEROS[1][0])
"""|a'_1| = 1.01879297…, the first zero of Ai'."""


class FrictionBounds(Protocol):
    """What the measured stopping law reads: μs and μ2 (a Material or a FluidityLaw)."""

    @property
    def mu_s(self) -> float: ...

    @property
    def mu_2(self) -> float: ...


def _boundary(name: str, value: str) -> str:
    if value not in BOUNDARIES:
        raise InputError(f"{name} = {value!r} is not known; choose one of {', '.join(BOUNDARIES)}")
    return value


@dataclass(frozen=True)
class FluidityLaw:
    """The fluidity law: amplitude ``a`` (A), μs, μ2, I0 and the ``variant`` of α(μ).

    Every method is a vectorised pure function of numpy arrays (scalars broadcast).
    """

    a: float
    mu_s: float
    mu_2: float
    i0: float
    variant: str = "linear"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.a) and self.a >= 0):
            raise InputError(f"nonlocal_a = {self.a!r} must be a finite number >= 0 (glass beads: 0.48)")
        if self.variant not in VARIANTS:
            raise InputError(f"variant = {self.variant!r} is not known; choose one of {', '.join(VARIANTS)}")
        if not (0 < self.mu_s < self.mu_2 and self.i0 > 0):
            raise InputError(
                f"material: need 0 < mu_s < mu_2 and i0 > 0 (got mu_s = {self.mu_s}, mu_2 = {self.mu_2}, i0 = {self.i0})"
            )

    @classmethod
    def from_material(cls, material: Material, a: float = GLASS_BEADS_A, variant: str = "linear") -> FluidityLaw:
        """The law of a material's μ(I) (μs, μ2, I0) with the non-local amplitude ``a``."""
        return cls(a=a, mu_s=material.mu_s, mu_2=material.mu_2, i0=material.i0, variant=variant)

    @property
    def b(self) -> float:
        """:math:`b = (\\mu_2 - \\mu_s)/I_0`, the slope of the linearised μ(I) = μs + b I."""
        return (self.mu_2 - self.mu_s) / self.i0

    def growth_rate(self, mu: npt.ArrayLike) -> npt.NDArray[np.float64]:
        r"""α(μ) = ∂s/∂g at g = 0 and fixed μ: :math:`|\mu| - \mu_s` or :math:`\Delta\mu(|\mu|-\mu_s)/(\mu_2-|\mu|)`.

        Positive where the material yields locally (a layer at rest there is unstable
        without diffusion), negative below the yield stress. For the saturating variant
        ``nan`` where :math:`|\mu| \ge \mu_2` (outside its domain).
        """
        m = np.abs(np.asarray(mu, dtype=float))
        if self.variant == "linear":
            return m - self.mu_s
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(m < self.mu_2, (self.mu_2 - self.mu_s) * (m - self.mu_s) / (self.mu_2 - m), np.nan)

    def local_fluidity(self, mu: npt.ArrayLike, p: npt.ArrayLike) -> npt.NDArray[np.float64]:
        r""":math:`g_{loc}(\mu, P)`, the root of s = 0 with g > 0; 0 where :math:`|\mu| \le \mu_s`.

        Linear: :math:`\sqrt P\,(1-\mu_s/|\mu|)/b`. Saturating:
        :math:`I_0\sqrt P\,(|\mu|-\mu_s)/(|\mu|(\mu_2-|\mu|))` (``inf`` at and above μ2).
        In both :math:`\mu g_{loc} = \sqrt P\, I_{loc}(\mu)`, the local law's shear rate.
        """
        m = np.abs(np.asarray(mu, dtype=float))
        sqrt_p = np.sqrt(np.asarray(p, dtype=float))
        excess = np.maximum(m - self.mu_s, 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.variant == "linear":
                out = np.where(excess > 0, sqrt_p * excess / (m * self.b), 0.0)
            else:
                out = np.where(
                    excess > 0,
                    np.where(m < self.mu_2, self.i0 * sqrt_p * excess / (m * (self.mu_2 - m)), np.inf),
                    0.0,
                )
        return np.asarray(out, dtype=float)

    def source_at_friction(self, g: npt.ArrayLike, mu: npt.ArrayLike, p: npt.ArrayLike) -> npt.NDArray[np.float64]:
        r""":math:`s = \alpha(\mu)\,g - b|\mu|g^2/\sqrt P` at fixed μ (the steady oracle's form). Needs P > 0."""
        g = np.asarray(g, dtype=float)
        m = np.abs(np.asarray(mu, dtype=float))
        return self.growth_rate(m) * g - self.b * m * g * g / np.sqrt(np.asarray(p, dtype=float))

    def growth_rate_derivative(self, mu: npt.ArrayLike) -> npt.NDArray[np.float64]:
        r"""α'(μ) for μ ≥ 0: 1 (linear) or :math:`\Delta\mu(\mu_2 - \mu_s)/(\mu_2 - \mu)^2` (saturating; ``nan`` at and above μ2)."""
        m = np.asarray(mu, dtype=float)
        if self.variant == "linear":
            return np.ones_like(m)
        dmu = self.mu_2 - self.mu_s
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(m < self.mu_2, dmu * dmu / (self.mu_2 - m) ** 2, np.nan)

    def friction_source_and_derivatives(
        self, g: npt.ArrayLike, mu: npt.ArrayLike, p: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        r"""(s, ∂s/∂g, ∂s/∂μ) of the fluidity column's cells, μ ≥ 0:
        :math:`s = \alpha(\mu)\,g - b\mu\,g_+^2/\sqrt P` with :math:`g_+ = \max(g, 0)`.

        For g ≥ 0 it is :meth:`source_at_friction`. A negative g (a Newton iterate's, never a
        solution's) keeps only the linear term: without the positive part the quadratic term gave
        a spurious root :math:`g = \alpha\sqrt P/(b\mu) < 0` in the static bed (α < 0), a false
        steady state with negative fluidity there. :math:`\partial_g s = \alpha - 2b\mu g_+/\sqrt P`,
        :math:`\partial_\mu s = \alpha'(\mu)\,g - b g_+^2/\sqrt P` (:meth:`growth_rate_derivative`).
        """
        g = np.asarray(g, dtype=float)
        m = np.asarray(mu, dtype=float)
        gp = np.maximum(g, 0.0)
        quad = self.b * gp / np.sqrt(np.asarray(p, dtype=float))
        alpha = self.growth_rate(m)
        return alpha * g - quad * m * gp, alpha - 2.0 * quad * m, self.growth_rate_derivative(m) * g - quad * gp

    def source(self, g: npt.ArrayLike, gamma_dot: npt.ArrayLike, p: npt.ArrayLike) -> npt.NDArray[np.float64]:
        r"""The source s(g, γ̇, P) with μ = γ̇/g eliminated. Needs P > 0 and g ≥ 0.

        Linear: :math:`s = -\mu_s g + |\dot\gamma| - b|\dot\gamma|g/\sqrt P`.
        Saturating: :math:`s = \Delta\mu\,g(|\dot\gamma| - \mu_s g)/(\mu_2 g - |\dot\gamma|) - b|\dot\gamma|g/\sqrt P`,
        defined for :math:`|\dot\gamma| < \mu_2 g` (``nan`` elsewhere); at g = γ̇ = 0 it is 0.
        """
        g, m, rp = self._args(g, gamma_dot, p)
        quad = self.b * m * g / rp
        if self.variant == "linear":
            return -self.mu_s * g + m - quad
        den = self.mu_2 * g - m
        dmu = self.mu_2 - self.mu_s
        with np.errstate(divide="ignore", invalid="ignore"):
            lin = np.where(den > 0, dmu * g * (m - self.mu_s * g) / den, np.nan)
        lin = np.where((g == 0) & (m == 0), 0.0, lin)
        return lin - quad

    def source_derivatives(
        self, g: npt.ArrayLike, gamma_dot: npt.ArrayLike, p: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        r"""(∂s/∂g, ∂s/∂γ̇) of :meth:`source` at fixed P.

        Linear: :math:`\partial_g s = -\mu_s - b|\dot\gamma|/\sqrt P`,
        :math:`\partial_{\dot\gamma} s = \mathrm{sgn}(\dot\gamma)(1 - b g/\sqrt P)`.
        Saturating, with :math:`D = \mu_2 g - |\dot\gamma|`, :math:`N = g(|\dot\gamma| - \mu_s g)`:
        :math:`\partial_g s = \Delta\mu\,[(|\dot\gamma| - 2\mu_s g)D - \mu_2 N]/D^2 - b|\dot\gamma|/\sqrt P`,
        :math:`\partial_{\dot\gamma} s = \mathrm{sgn}(\dot\gamma)(\Delta\mu^2 g^2/D^2 - b g/\sqrt P)`
        (``nan`` where D ≤ 0: the limit at g = γ̇ = 0 depends on the direction).
        """
        g, m, rp = self._args(g, gamma_dot, p)
        sign = np.sign(np.asarray(gamma_dot, dtype=float)) * np.ones_like(g)
        if self.variant == "linear":
            return -self.mu_s - self.b * m / rp, sign * (1.0 - self.b * g / rp)
        den = self.mu_2 * g - m
        dmu = self.mu_2 - self.mu_s
        num = g * (m - self.mu_s * g)
        with np.errstate(divide="ignore", invalid="ignore"):
            ok = den > 0
            d_g = np.where(ok, dmu * ((m - 2.0 * self.mu_s * g) * den - self.mu_2 * num) / den**2, np.nan)
            d_m = np.where(ok, dmu * dmu * g * g / den**2, np.nan)
        return d_g - self.b * m / rp, sign * (d_m - self.b * g / rp)

    @staticmethod
    def _args(
        g: npt.ArrayLike, gamma_dot: npt.ArrayLike, p: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        g_arr, m, rp = np.broadcast_arrays(
            np.asarray(g, dtype=float), np.abs(np.asarray(gamma_dot, dtype=float)), np.sqrt(np.asarray(p, dtype=float))
        )
        return g_arr, m, rp


# ---------------------------------------------------------------- stopping thickness on an incline
def stopping_thickness(
    tan_theta: float, law: FluidityLaw, surface: str = "neumann", bottom: str = "dirichlet"
) -> float:
    r"""The model's stopping thickness: the thinnest layer at rest on an incline that is unstable.

    On an incline without walls :math:`\mu = \tan\theta` at every depth, so the layer at
    rest, g ≡ 0, perturbed by :math:`\delta g`, obeys the linearised
    :math:`t_0\,\partial_t\delta g = A^2\partial_z^2\delta g + \alpha\,\delta g` with the constant
    :math:`\alpha = \alpha(\tan\theta)` (the quadratic term drops out, and with it P). Its
    modes are :math:`\delta g \propto e^{\sigma t/t_0}\,\{\sin, \cos\}(kz)` with
    :math:`\sigma = \alpha - A^2 k^2`, the wavenumbers fixed by the ends of [0, h]:

    * one Dirichlet end (g = 0) and one Neumann end (g' = 0): :math:`k = (n + \tfrac12)\pi/h`;
    * two Dirichlet ends: :math:`k = n\pi/h`, n ≥ 1.

    The rest state is stable while the slowest mode decays, :math:`A^2k_1^2 > \alpha`; the
    threshold :math:`A^2 k_1^2 = \alpha` gives

    .. math::  h_{stop} = c\,\pi A/\sqrt{\alpha(\tan\theta)}, \qquad c = \tfrac12 \text{ or } 1,

    which is :math:`c\pi A/\sqrt{\tan\theta - \mu_s}` for the linear variant and
    :math:`c\pi A\sqrt{(\mu_2 - \tan\theta)/(\Delta\mu(\tan\theta-\mu_s))}` for the saturating one.
    It does not depend on t0, P or b. Two Neumann ends admit k = 0, a uniform mode that grows
    whenever α > 0: there is no threshold, every layer above θs flows, and this returns 0.
    Returns ``inf`` for :math:`\tan\theta \le \mu_s` (no layer flows).
    """
    ends = (_boundary("surface", surface), _boundary("bottom", bottom))
    alpha = float(law.growth_rate(tan_theta))
    if not alpha > 0:
        return math.inf
    if ends == ("neumann", "neumann"):
        return 0.0
    c = 1.0 if ends == ("dirichlet", "dirichlet") else 0.5
    return c * math.pi * law.a / math.sqrt(alpha)


def forterre_pouliquen_hstop(tan_theta: npt.ArrayLike, material: FrictionBounds) -> npt.NDArray[np.float64]:
    r"""The measured stopping thickness of glass beads (Forterre & Pouliquen 2003), in d.

    :math:`h_{stop} = L_0 (\mu_2 - \tan\theta)/(\tan\theta - \mu_s)`, :math:`L_0 = 1.65`: the
    inverse of :math:`\tan\theta_{stop}(h) = \mu_s + \Delta\mu/(1 + h/L_0)`, whose
    L0/d = 1.65 Jop, Forterre & Pouliquen (2005, appendix A) quote. ``inf`` at and below
    θs, 0 at and above θ2.
    """
    t = np.asarray(tan_theta, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = FP_L0 * (material.mu_2 - t) / (t - material.mu_s)
    return np.where(t <= material.mu_s, np.inf, np.maximum(out, 0.0))


# ---------------------------------------------------------------- the walled heap's threshold
@dataclass(frozen=True)
class HeapThreshold:
    """The walled heap's flow threshold at one width, from the model and from the h_stop line.

    ``tan_theta_c``, ``onset_depth`` (h_c = z0, in d) and ``airy_length``
    (:math:`(A^2W/\\mu_w)^{1/3}`) are the model's; ``tan_theta_line`` and ``depth_line`` the
    state where the local yield depth W(tan θ − μs)/μw meets the measured h_stop(θ).
    """

    width: float
    tan_theta_c: float
    onset_depth: float
    airy_length: float
    tan_theta_line: float
    depth_line: float

    @property
    def theta_c_deg(self) -> float:
        return math.degrees(math.atan(self.tan_theta_c))

    @property
    def theta_line_deg(self) -> float:
        return math.degrees(math.atan(self.tan_theta_line))


def heap_threshold(width: float, law: FluidityLaw, mu_w: float, surface: str = "neumann") -> HeapThreshold:
    r"""The onset of flow of the static walled heap (deep pile, g → 0 at depth) from Airy's equation.

    In the static heap :math:`\mu(z) = \tan\theta - \mu_w z/W`, and the layer at rest
    is marginally stable when :math:`A^2 g'' + \alpha(\mu(z))\,g = 0` has a solution
    decaying at depth. Near the local yield depth :math:`z_0 = W(\tan\theta-\mu_s)/\mu_w`,
    :math:`\alpha = \alpha'(\mu_s)(\mu - \mu_s) = (\mu_w/W)(z_0 - z)` — exactly for the
    linear variant, and to leading order in :math:`z_0/W` for the saturating one, whose
    :math:`\alpha'(\mu_s) = 1` too. With :math:`\zeta = (z - z_0)/\ell`,
    :math:`\ell = (A^2 W/\mu_w)^{1/3}`, this is Airy's :math:`g_{\zeta\zeta} = \zeta g`,
    decaying as :math:`g = \mathrm{Ai}(\zeta)`. The surface, :math:`\zeta = -z_0/\ell`,
    fixes z0: :math:`\mathrm{Ai}'(-z_0/\ell) = 0` (Neumann) gives :math:`z_0 = |a'_1|\,\ell`,
    :math:`\mathrm{Ai}(-z_0/\ell) = 0` (Dirichlet) :math:`z_0 = |a_1|\,\ell`. A thinner
    yield depth (smaller θ) leaves every mode decaying, so

    .. math::  h_c = z_0 = |a'_1|\,(A^2 W/\mu_w)^{1/3} \propto W^{1/3}, \qquad
               \tan\theta_c = \mu_s + \mu_w h_c/W.

    The paper's finding instead puts threshold states on the measured stopping line,
    :math:`W(\tan\theta-\mu_s)/\mu_w = h_{stop}^{FP}(\theta)`: with :math:`x = \tan\theta-\mu_s`,
    :math:`W x^2 + \mu_w L_0 x - \mu_w L_0\Delta\mu = 0`, so
    :math:`h = Wx/\mu_w \to \sqrt{W L_0 \Delta\mu/\mu_w} \propto W^{1/2}` for wide channels.
    """
    if not (math.isfinite(width) and width > 0):
        raise InputError(f"width = {width!r} must be a finite number > 0 for a walled heap")
    if not mu_w > 0:
        raise InputError(f"material.mu_w = {mu_w!r} must be > 0 for a walled heap")
    zero = AIRY_A1_PRIME if _boundary("surface", surface) == "neumann" else AIRY_A1
    ell = (law.a * law.a * width / mu_w) ** (1.0 / 3.0)
    z0 = zero * ell
    dmu = law.mu_2 - law.mu_s
    k = mu_w * FP_L0
    x = 2.0 * k * dmu / (k + math.sqrt(k * k + 4.0 * width * k * dmu))  # the positive root, cancellation-free
    return HeapThreshold(
        width=width,
        tan_theta_c=law.mu_s + mu_w * z0 / width,
        onset_depth=z0,
        airy_length=ell,
        tan_theta_line=law.mu_s + x,
        depth_line=width * x / mu_w,
    )


def creep_length(mu: npt.ArrayLike, law: FluidityLaw) -> npt.NDArray[np.float64]:
    r"""The creep tail's local decay length :math:`\ell = A/\sqrt{-\alpha(\mu)}` (WKB), in d.

    Below the flowing layer g is small, the quadratic term negligible, and
    :math:`A^2 g'' = -\alpha(\mu(z))\,g` with α < 0; where α varies slowly on the scale ℓ
    (WKB), :math:`d\ln g/dz \approx -1/\ell(z)`, and so for u. For the linear variant
    :math:`\ell = A/\sqrt{\mu_s - |\mu|}`; in the walled heap pass
    :math:`\mu(z) = \tan\theta - \mu_w z/W`. ``inf`` where α ≥ 0 (no decay).
    """
    alpha = law.growth_rate(mu)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(alpha < 0, law.a / np.sqrt(-alpha), np.inf)


# ---------------------------------------------------------------- steady columns
@dataclass(frozen=True)
class FluidityProfile:
    """A steady column: z, g, γ̇ = μ g and u on ``points`` depths, with its scalars.

    ``flowing`` is False when the solution found is the layer at rest (max g below
    ``rest_tol`` of the local fluidity's scale); ``nodes`` the collocation mesh size.
    """

    z: npt.NDArray[np.float64]
    g: npt.NDArray[np.float64]
    gamma_dot: npt.NDArray[np.float64]
    u: npt.NDArray[np.float64]
    surface_velocity: float
    flux: float
    surface_shear_rate: float
    max_fluidity: float
    flowing: bool
    nodes: int


def static_friction(
    tan_theta: float, width: float | None, mu_w: float, z: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """τ/P = tan θ − μw z/W from statics (tan θ without walls)."""
    if width is None:
        return np.full_like(z, tan_theta)
    return tan_theta - mu_w * z / width


def local_linear_profile(
    tan_theta: float,
    b: float,
    mu_s: float,
    width: float | None,
    mu_w: float,
    phi: float,
    depth: float,
    z: npt.ArrayLike | None = None,
) -> tuple[npt.NDArray[np.float64], float, float]:
    r"""The local law μ = μs + b I in a steady column, exactly: (u(z), V_surf, q).

    Statics gives :math:`\mu(z) = \tan\theta - \mu_w z/W`, hence
    :math:`I = (\mu-\mu_s)/b` where μ > μs and :math:`\dot\gamma = I\sqrt{\phi\cos\theta\,z}`.
    The material flows above :math:`z_b = \min(D, z_0)`, :math:`z_0 = W(\tan\theta-\mu_s)/\mu_w`
    (z0 = ∞ without walls), with u(z_b) = 0. With :math:`c = \sqrt{\phi\cos\theta}/b`:

    * walls: :math:`\dot\gamma = c\,(\mu_w/W)\sqrt z\,(z_0 - z)`,
      :math:`u(z) = c\,(\mu_w/W)[F(z_b) - F(z)]`, :math:`F(z) = \tfrac23 z_0 z^{3/2} - \tfrac25 z^{5/2}`,
      :math:`q = \int_0^{z_b} z\dot\gamma\,dz = c\,(\mu_w/W)[\tfrac25 z_0 z_b^{5/2} - \tfrac27 z_b^{7/2}]`;
    * no walls: :math:`\dot\gamma = c(\tan\theta-\mu_s)\sqrt z`,
      :math:`u = \tfrac23 c(\tan\theta-\mu_s)(D^{3/2} - z^{3/2})`, :math:`q = \tfrac25 c(\tan\theta-\mu_s) D^{5/2}`.

    ``z`` defaults to 201 points on [0, D]; u is 0 below z_b.
    """
    zz = np.linspace(0.0, depth, 201) if z is None else np.asarray(z, dtype=float)
    c = math.sqrt(phi * math.cos(math.atan(tan_theta))) / b
    if width is None:
        excess = max(tan_theta - mu_s, 0.0)
        u = 2.0 / 3.0 * c * excess * (depth**1.5 - zz**1.5)
        return u, 2.0 / 3.0 * c * excess * depth**1.5, 0.4 * c * excess * depth**2.5
    z0 = width * (tan_theta - mu_s) / mu_w
    if z0 <= 0:
        return np.zeros_like(zz), 0.0, 0.0
    zb = min(depth, z0)
    k = c * mu_w / width

    def big_f(x: npt.NDArray[np.float64] | float) -> npt.NDArray[np.float64]:
        x = np.asarray(x, dtype=float)
        return 2.0 / 3.0 * z0 * x**1.5 - 0.4 * x**2.5

    u = np.where(zz < zb, k * (big_f(zb) - big_f(np.minimum(zz, zb))), 0.0)
    return u, float(k * big_f(zb)), k * (0.4 * z0 * zb**2.5 - 2.0 / 7.0 * zb**3.5)


def _integral_from_bottom(z: npt.NDArray[np.float64], f: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Trapezoidal :math:`\\int_z^D f\\,dz'` on the points z (an initial guess only)."""
    pieces = 0.5 * np.diff(z) * (f[1:] + f[:-1])
    return np.concatenate((np.cumsum(pieces[::-1])[::-1], [0.0]))


def steady_profile(
    law: FluidityLaw,
    tan_theta: float,
    width: float | None,
    mu_w: float,
    phi: float,
    depth: float,
    surface: str = "neumann",
    bottom: str = "dirichlet",
    points: int = 401,
    tol: float = 1e-9,
    max_nodes: int = 200_000,
    rest_tol: float = 1e-4,
) -> FluidityProfile:
    r"""The steady non-local column by collocation (scipy ``solve_bvp``), independent of a finite-volume scheme.

    In a steady column the stress ratio is known from statics,
    :math:`\mu(z) = \tan\theta - \mu_w z/W` (tan θ without walls, ``width=None``), so the
    steady fluidity equation is the scalar boundary-value problem

    .. math::  A^2 g'' + \alpha(\mu)\,g - b|\mu|\,g^2/\sqrt{P} = 0 \text{ on } [0, D],
               \qquad P = \phi\cos\theta\,z,

    with g' = 0 or g = 0 at each end (``surface``, ``bottom``; g(D) = 0 deep in a pile),
    then :math:`\dot\gamma = \mu g`, :math:`u(z) = \int_z^D\dot\gamma\,dz'` (no slip at D) and
    :math:`q = \int_0^D u\,dz`.

    *The surface singularity.* The quadratic term is :math:`\propto z^{-1/2} g^2`, so g is not
    smooth at z = 0 (:math:`g - g(0) \propto z^{3/2}` with a Neumann surface). The change of
    variable :math:`z = \sigma^2` with the flux :math:`f = A^2 g_z` as second unknown removes it:

    .. math::  g_\sigma = 2\sigma f/A^2, \quad
               f_\sigma = -2\sigma\alpha(\mu)\,g + 2b|\mu|\,g^2/\sqrt{\phi\cos\theta}, \quad
               u_\sigma = -2\sigma\mu g, \quad q_\sigma = 2\sigma u,

    a smooth system (u and q are carried along, so V_surf = u(0) and q = q(√D) have the
    collocation's accuracy), with f(0) = 0 or g(0) = 0, f(√D) = 0 or g(√D) = 0, u(√D) = 0,
    q(0) = 0. ``tol`` is solve_bvp's relative residual tolerance.

    *The branch.* g ≡ 0 (rest) always solves the problem; the flowing branch, where it
    exists, is found from the local law's g_loc as the initial guess (a small uniform g
    where the local law is static everywhere). ``flowing`` reports which was found.
    """
    if not law.a > 0:
        raise InputError("nonlocal_a must be > 0 for the non-local steady column (A = 0 is the local law)")
    if not (math.isfinite(depth) and depth > 0):
        raise InputError(f"depth = {depth!r} must be a finite number > 0")
    if law.variant == "saturating" and not tan_theta < law.mu_2:
        raise InputError(
            f"angle: tan θ = {tan_theta:.6g} must be below mu_2 = {law.mu_2:.6g} for the saturating variant"
        )
    _boundary("surface", surface)
    _boundary("bottom", bottom)
    a2 = law.a * law.a
    rc = math.sqrt(phi * math.cos(math.atan(tan_theta)))
    b = law.b

    def rhs(s: npt.NDArray[np.float64], y: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        g, f, u, _ = y
        mu = static_friction(tan_theta, width, mu_w, s * s)
        m = np.abs(mu)
        return np.vstack(
            (
                2.0 * s * f / a2,
                -2.0 * s * law.growth_rate(m) * g + 2.0 * b * m * g * g / rc,
                -2.0 * s * mu * g,
                2.0 * s * u,
            )
        )

    def bc(ya: npt.NDArray[np.float64], yb: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        top = ya[1] if surface == "neumann" else ya[0]
        bot = yb[1] if bottom == "neumann" else yb[0]
        return np.array([top, bot, yb[2], ya[3]])

    s_end = math.sqrt(depth)
    s0 = np.linspace(0.0, s_end, 401)
    z0 = s0 * s0
    mu0 = static_friction(tan_theta, width, mu_w, z0)
    scale = float(np.max(law.local_fluidity(mu0, phi * math.cos(math.atan(tan_theta)) * np.maximum(z0, 1e-12))))
    if not scale > 0:
        scale = 1.0
    g_guess = law.local_fluidity(mu0, rc * rc * z0)
    if not np.any(g_guess > 0):
        g_guess = np.full_like(z0, 0.1 * scale)
    if bottom == "dirichlet":
        g_guess = g_guess * (1.0 - (s0 / s_end) ** 8)
    if surface == "dirichlet":
        g_guess = g_guess * (1.0 - np.exp(-z0 / max(law.a, 1e-3)))
    f_guess = a2 * np.gradient(g_guess, z0, edge_order=1) if len(z0) > 2 else np.zeros_like(z0)
    f_guess = np.where(np.isfinite(f_guess), f_guess, 0.0)
    u_guess = _integral_from_bottom(z0, mu0 * g_guess)
    q_guess = np.concatenate(([0.0], np.cumsum(0.5 * np.diff(z0) * (u_guess[1:] + u_guess[:-1]))))
    y0 = np.vstack((g_guess, f_guess, u_guess, q_guess))

    sol = solve_bvp(rhs, bc, s0, y0, tol=tol, max_nodes=max_nodes, bc_tol=tol)
    if not sol.success:
        raise RuntimeError(
            f"steady_profile: solve_bvp did not converge ({sol.message}); try a smaller tol or more nodes"
        )
    z = np.linspace(0.0, depth, points)
    y = sol.sol(np.sqrt(z))
    mu = static_friction(tan_theta, width, mu_w, z)
    g = y[0]
    max_g = float(np.max(np.abs(sol.y[0])))
    return FluidityProfile(
        z=z,
        g=g,
        gamma_dot=mu * g,
        u=y[2],
        surface_velocity=float(sol.y[2][0]),
        flux=float(sol.y[3][-1]),
        surface_shear_rate=0.0 if surface == "dirichlet" else float(tan_theta * sol.y[0][0]),
        max_fluidity=max_g,
        flowing=max_g > rest_tol * scale,
        nodes=int(sol.x.size),
    )
