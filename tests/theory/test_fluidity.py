r"""The non-local fluidity theory (heaptransient.theory.fluidity) against truths it does not compute.

* the law: its root against the local μ(I) laws of heaptransient.theory.rheology (the
  saturating one exactly, the linear one as μ = μs + b I), its derivatives against
  central differences, its two linearisations against ±α;
* the stopping thickness against the largest eigenvalue of a finite-difference operator,
  extrapolated in the grid; the heap's threshold against the same for Airy's problem;
* the steady oracle: its own tolerance convergence, the local law as A → 0 (the closed
  form of local_linear_profile, and the paper's closed form of theory.steady for the
  saturating variant) with the predicted A^(4/3) scaling, rest below and flow above
  h_stop with the bifurcation's amplitude vanishing at h_stop, the heap's threshold angle,
  and the creep tail against Airy's function and its WKB length.
"""

import math

import numpy as np
import pytest
from scipy.linalg import eigh_tridiagonal
from scipy.special import airy

from heaptransient.config.scene import Material
from heaptransient.errors import InputError
from heaptransient.theory import fluidity as fl
from heaptransient.theory import steady
from heaptransient.theory.rheology import inertial_number

M = Material()
LINEAR = fl.FluidityLaw.from_material(M)
SATURATING = fl.FluidityLaw.from_material(M, variant="saturating")
LAWS = [pytest.param(LINEAR, id="linear"), pytest.param(SATURATING, id="saturating")]
ANGLES = (22.0, 23.0, 25.0, 28.0)


def _tan(deg: float) -> float:
    return math.tan(math.radians(deg))


# ---------------------------------------------------------------- the law
def test_glass_beads_b_is_the_published_value():
    # Henann & Kamrin (2013) quote b = 0.9377 for these beads; here b = (μ2 − μs)/I0 of the paper's μ(I).
    assert LINEAR.b == pytest.approx(0.9377, abs=5e-5)
    assert LINEAR.mu_s == pytest.approx(0.3819, abs=5e-5)


@pytest.mark.parametrize("law", LAWS)
def test_local_fluidity_is_the_local_law(law):
    mu = np.linspace(0.39, 0.62, 24)
    p = np.linspace(0.1, 30.0, 24)
    rate = mu * law.local_fluidity(mu, p) / np.sqrt(p)  # the inertial number of the homogeneous state
    if law.variant == "linear":
        expected = (mu - M.mu_s) / law.b
    else:
        expected = inertial_number(mu, M.mu_s, M.mu_2, M.i0)
    np.testing.assert_allclose(rate, expected, rtol=1e-13)
    np.testing.assert_allclose(law.source_at_friction(law.local_fluidity(mu, p), mu, p), 0.0, atol=1e-13)
    assert np.all(law.local_fluidity(np.array([0.0, 0.2, M.mu_s]), 1.0) == 0.0)


@pytest.mark.parametrize("law", LAWS)
def test_source_in_shear_rate_form_equals_the_fixed_friction_form(law):
    rng = np.random.default_rng(1)
    g = rng.uniform(1e-3, 0.5, 50)
    mu = rng.uniform(-0.6, 0.6, 50)
    p = rng.uniform(0.05, 20.0, 50)
    np.testing.assert_allclose(law.source(g, mu * g, p), law.source_at_friction(g, mu, p), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("law", LAWS)
def test_source_derivatives_against_central_differences(law):
    rng = np.random.default_rng(2)
    g = rng.uniform(1e-2, 0.5, 40)
    gd = rng.choice([-1.0, 1.0], 40) * rng.uniform(0.1, 0.6, 40) * g  # |μ| in (0.1, 0.6) < μ2
    p = rng.uniform(0.05, 20.0, 40)
    d_g, d_gd = law.source_derivatives(g, gd, p)
    h = 1e-6
    fd_g = (law.source(g * (1 + h), gd, p) - law.source(g * (1 - h), gd, p)) / (2 * h * g)
    fd_gd = (law.source(g, gd * (1 + h), p) - law.source(g, gd * (1 - h), p)) / (2 * h * gd)
    np.testing.assert_allclose(d_g, fd_g, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(d_gd, fd_gd, rtol=1e-7, atol=1e-9)


@pytest.mark.parametrize("law", LAWS)
def test_linearisations_about_rest_and_about_the_local_state_are_plus_minus_alpha(law):
    mu = np.array([0.40, 0.45, 0.55])
    p = np.array([0.3, 3.0, 12.0])
    alpha = law.growth_rate(mu)
    g_loc = law.local_fluidity(mu, p)
    h = 1e-7 * g_loc
    at_rest = (law.source_at_friction(h, mu, p) - law.source_at_friction(-h, mu, p)) / (2 * h)
    at_loc = (law.source_at_friction(g_loc + h, mu, p) - law.source_at_friction(g_loc - h, mu, p)) / (2 * h)
    np.testing.assert_allclose(at_rest, alpha, rtol=1e-8)
    np.testing.assert_allclose(at_loc, -alpha, rtol=1e-6)
    # the saturating variant's cooperativity length is the published ξ = A sqrt((μ2 − μ)/(Δμ|μ − μs|))
    if law.variant == "saturating":
        xi = law.a * np.sqrt((M.mu_2 - mu) / ((M.mu_2 - M.mu_s) * np.abs(mu - M.mu_s)))
        np.testing.assert_allclose(law.a / np.sqrt(alpha), xi, rtol=1e-14)


def test_bad_law_input_names_the_field():
    with pytest.raises(InputError, match="nonlocal_a"):
        fl.FluidityLaw.from_material(M, a=-0.1)
    with pytest.raises(InputError, match="variant"):
        fl.FluidityLaw.from_material(M, variant="quadratic")
    with pytest.raises(InputError, match="surface"):
        fl.stopping_thickness(0.45, LINEAR, surface="robin")


# ---------------------------------------------------------------- stopping thickness
def _largest_eigenvalue(alpha: np.ndarray, a: float, h: float, n: int, surface: str, bottom: str) -> float:
    """Largest eigenvalue of A² d²/dz² + α(z) on [0, h]: second-order finite differences on a cell-centred grid.

    Ghost cells give g' = 0 (mirror) or g = 0 (antimirror) on each face; error O(dz²).
    """
    dz = h / n
    diag = -2.0 * np.ones(n)
    diag[0] += 1.0 if surface == "neumann" else -1.0
    diag[-1] += 1.0 if bottom == "neumann" else -1.0
    diag = a * a * diag / dz**2 + alpha
    off = a * a * np.ones(n - 1) / dz**2
    return float(eigh_tridiagonal(diag, off, eigvals_only=True, select="i", select_range=(n - 1, n - 1))[0])


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize(
    ("surface", "bottom"), [("neumann", "dirichlet"), ("dirichlet", "neumann"), ("dirichlet", "dirichlet")]
)
def test_stopping_thickness_is_where_the_rest_state_loses_stability(law, surface, bottom):
    t = _tan(25.0)
    h = fl.stopping_thickness(t, law, surface, bottom)
    alpha = float(law.growth_rate(t))
    # Richardson over n, 2n: the growth rate at h_stop is zero to O(dz^4)
    lam = [_largest_eigenvalue(np.full(n, alpha), law.a, h, n, surface, bottom) for n in (400, 800)]
    assert abs((4 * lam[1] - lam[0]) / 3) < 1e-8 * alpha
    thicker = _largest_eigenvalue(np.full(800, alpha), law.a, 1.01 * h, 800, surface, bottom)
    thinner = _largest_eigenvalue(np.full(800, alpha), law.a, 0.99 * h, 800, surface, bottom)
    assert thicker > 0 > thinner


def test_stopping_thickness_limits():
    assert fl.stopping_thickness(M.mu_s - 0.01, LINEAR) == math.inf
    assert fl.stopping_thickness(0.45, LINEAR, "neumann", "neumann") == 0.0  # no threshold: every layer flows
    # c = 1/2 against c = 1: twice the thickness with two Dirichlet ends
    assert fl.stopping_thickness(0.45, LINEAR, "dirichlet", "dirichlet") == pytest.approx(
        2 * fl.stopping_thickness(0.45, LINEAR), rel=1e-15
    )


def test_forterre_pouliquen_fit_inverts_the_measured_stopping_angle():
    # tan θ_stop(h) = μs + Δμ/(1 + h/L0) with L0 = 1.65 d (JFP 2005 app. A)
    for deg in ANGLES:
        h = float(fl.forterre_pouliquen_hstop(_tan(deg), M))
        assert M.mu_s + (M.mu_2 - M.mu_s) / (1 + h / 1.65) == pytest.approx(_tan(deg), rel=1e-14)
    assert fl.forterre_pouliquen_hstop(M.mu_s, M) == np.inf
    assert fl.forterre_pouliquen_hstop(M.mu_2 + 0.01, M) == 0.0


# ---------------------------------------------------------------- the heap's threshold
def test_airy_zeros():
    assert fl.AIRY_A1 == pytest.approx(2.338107410459767, rel=1e-14)
    assert fl.AIRY_A1_PRIME == pytest.approx(1.018792971647471, rel=1e-14)


@pytest.mark.parametrize("surface", ["neumann", "dirichlet"])
@pytest.mark.parametrize("width", [19.0, 570.0])
def test_heap_threshold_is_the_marginal_airy_state(width, surface):
    th = fl.heap_threshold(width, LINEAR, M.mu_w, surface)
    depth = th.onset_depth + 14 * th.airy_length  # Ai(14) ~ 1e-23: the bottom does not matter
    lam = []
    for n in (1000, 2000):
        z = (np.arange(n) + 0.5) * depth / n
        mu = th.tan_theta_c - M.mu_w * z / width
        lam.append(_largest_eigenvalue(LINEAR.growth_rate(mu), LINEAR.a, depth, n, surface, "dirichlet"))
    scale = M.mu_w * th.airy_length / width  # the growth rate's scale over one Airy length
    assert abs((4 * lam[1] - lam[0]) / 3) < 1e-7 * scale
    assert th.tan_theta_c == pytest.approx(M.mu_s + M.mu_w * th.onset_depth / width, rel=1e-15)


def test_heap_threshold_exponents():
    h = [fl.heap_threshold(w, LINEAR, M.mu_w).onset_depth for w in (1e3, 1e6)]
    assert math.log(h[1] / h[0]) / math.log(1e3) == pytest.approx(1 / 3, rel=1e-12)
    line = [fl.heap_threshold(w, LINEAR, M.mu_w) for w in (57.0, 1e8, 1e10)]
    # the h_stop line: the yield depth equals the measured h_stop at that angle
    assert line[0].depth_line == pytest.approx(float(fl.forterre_pouliquen_hstop(line[0].tan_theta_line, M)), rel=1e-12)
    assert line[0].depth_line == pytest.approx(57.0 * (line[0].tan_theta_line - M.mu_s) / M.mu_w, rel=1e-12)
    assert math.log(line[2].depth_line / line[1].depth_line) / math.log(100.0) == pytest.approx(0.5, abs=1e-4)


def test_creep_length():
    assert float(fl.creep_length(0.3, LINEAR)) == pytest.approx(0.48 / math.sqrt(M.mu_s - 0.3), rel=1e-15)
    assert float(fl.creep_length(0.45, LINEAR)) == math.inf


# ---------------------------------------------------------------- the steady oracle
def test_local_linear_profile_against_quadrature():
    from scipy.integrate import quad

    t, w, depth = 0.45, 57.0, 30.0
    u, v, q = fl.local_linear_profile(t, LINEAR.b, M.mu_s, w, M.mu_w, M.phi, depth, z=np.array([0.0, 5.0]))
    cos = math.cos(math.atan(t))

    def rate(z: float) -> float:
        return max(t - M.mu_w * z / w - M.mu_s, 0.0) / LINEAR.b * math.sqrt(M.phi * cos * z)

    z0 = w * (t - M.mu_s) / M.mu_w
    assert v == pytest.approx(quad(rate, 0, z0, epsrel=1e-13)[0], rel=1e-12)
    assert u[1] == pytest.approx(quad(rate, 5.0, z0, epsrel=1e-13)[0], rel=1e-12)
    assert q == pytest.approx(quad(lambda z: z * rate(z), 0, z0, epsrel=1e-13)[0], rel=1e-12)


@pytest.mark.parametrize(("width", "surface"), [(57.0, "neumann"), (57.0, "dirichlet"), (None, "neumann")])
def test_oracle_converges_with_its_tolerance(width, surface):
    t = 0.45 if width else _tan(25.0)
    depth = 40.0 if width else 4 * fl.stopping_thickness(t, LINEAR)
    runs = [fl.steady_profile(LINEAR, t, width, M.mu_w, M.phi, depth, surface=surface, tol=tol) for tol in (1e-7, 1e-9)]
    for key in ("surface_velocity", "flux", "surface_shear_rate"):
        a, b = (getattr(r, key) for r in runs)
        assert abs(a - b) < 1e-7 * abs(b) or a == b == 0.0
    assert runs[1].flowing
    assert (runs[1].surface_shear_rate > 0) == (surface == "neumann")  # g(0) = 0: no shear at the surface


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("surface", ["neumann", "dirichlet"])
def test_oracle_tends_to_the_local_law_as_a_to_0(law, surface):
    """A → 0: the local law, the error ∝ A^(4/3) from the boundary layer (A²W/μw)^(1/3) at the yield depth.

    The shear rate vanishes linearly at the yield depth z0; the fluidity smooths it over
    ℓ ∝ A^(2/3), changing u by ~ slope·ℓ² ∝ A^(4/3). The local reference is exact: the
    b-linearised closed form for the linear variant, the paper's for the saturating one.
    """
    t, w = 0.45, 57.0
    depth = w * (t - M.mu_s) / M.mu_w + 20.0
    if law.variant == "linear":
        _, v_loc, q_loc = fl.local_linear_profile(t, law.b, M.mu_s, w, M.mu_w, M.phi, depth)
    else:
        v_loc, q_loc = steady.surface_velocity(t, w, M), steady.flux(t, w, M)
    errs = []
    for a in (0.01, 0.005):
        small = fl.FluidityLaw(a=a, mu_s=law.mu_s, mu_2=law.mu_2, i0=law.i0, variant=law.variant)
        p = fl.steady_profile(small, t, w, M.mu_w, M.phi, depth, surface=surface)
        errs.append((p.surface_velocity / v_loc - 1, p.flux / q_loc - 1))
    assert 0 < errs[1][0] < 3e-4 and 0 < errs[1][1] < 7e-4
    for k in (0, 1):
        assert math.log2(errs[0][k] / errs[1][k]) == pytest.approx(4 / 3, abs=0.2)


@pytest.mark.parametrize("law", LAWS)
def test_incline_rests_below_h_stop_and_flows_above(law):
    t = _tan(25.0)
    h = fl.stopping_thickness(t, law)
    below = fl.steady_profile(law, t, None, 0.0, M.phi, 0.97 * h)
    above = [fl.steady_profile(law, t, None, 0.0, M.phi, f * h) for f in (1.02, 1.04)]
    assert not below.flowing and all(p.flowing for p in above)
    assert below.max_fluidity < 1e-6 * above[0].max_fluidity
    # a supercritical bifurcation: the amplitude grows linearly from zero at h_stop
    (g1, g2) = (p.max_fluidity for p in above)
    h_zero = 1.02 * h - g1 * (0.02 * h) / (g2 - g1)
    assert h_zero == pytest.approx(h, rel=2e-3)


@pytest.mark.parametrize("law", LAWS)
def test_heap_threshold_from_the_oracle(law):
    """The largest tan θ without a flowing branch, by extrapolating the amplitude to zero.

    The linear variant's Airy problem is exact (α is linear in z): agreement to the
    extrapolation's O(ε²). The saturating one's α is linear only to O(z0/W), so its
    threshold approaches Airy's as W^(-2/3).
    """
    rel = []
    for width in (57.0, 570.0):
        th = fl.heap_threshold(width, law, M.mu_w)
        amp = []
        for eps in (0.01, 0.02):
            t = law.mu_s + (th.tan_theta_c - law.mu_s) * (1 + eps)
            amp.append(
                (t, fl.steady_profile(law, t, width, M.mu_w, M.phi, th.onset_depth + 12 * th.airy_length).max_fluidity)
            )
        (t1, g1), (t2, g2) = amp
        t_c = t1 - g1 * (t2 - t1) / (g2 - g1)
        rel.append((t_c - law.mu_s) / (th.tan_theta_c - law.mu_s) - 1)
    if law.variant == "linear":
        assert max(map(abs, rel)) < 5e-5
    else:
        assert rel[0] < 0 and rel[1] < 0
        assert rel[1] / rel[0] == pytest.approx(10 ** (-2 / 3), rel=0.1)


def test_creep_tail_is_airy_and_its_wkb_length():
    """Below the flowing layer the fluidity is c·Ai((z − z0)/ℓ), up to the quadratic term; WKB gives its log-slope.

    The linear variant's linearised equation in the walled pile is Airy's exactly; the
    quadratic term's relative size, b|μ|g/(√P|α|), is computed from the solution and
    bounds the departure. WKB: −ℓ_WKB d ln g/dz = 1 + 1/(4ζ^(3/2)) + O(ζ^(-3)).
    """
    t, w = 0.42, 570.0
    z0 = w * (t - M.mu_s) / M.mu_w
    ell = fl.heap_threshold(w, LINEAR, M.mu_w).airy_length
    p = fl.steady_profile(LINEAR, t, w, M.mu_w, M.phi, z0 + 20 * ell, points=8001)
    cos = math.cos(math.atan(t))
    for zeta in (4.0, 6.0):
        i = int(np.argmin(np.abs(p.z - (z0 + zeta * ell))))
        lg = np.log(p.g[i - 1 : i + 2])
        dlog = (lg[2] - lg[0]) / (p.z[i + 1] - p.z[i - 1])
        zeta_i = (p.z[i] - z0) / ell
        ai, aip, _, _ = airy(zeta_i)
        mu = t - M.mu_w * p.z[i] / w
        quadratic = LINEAR.b * mu * p.g[i] / (math.sqrt(M.phi * cos * p.z[i]) * abs(float(LINEAR.growth_rate(mu))))
        assert abs(dlog / (aip / (ell * ai)) - 1) < 2 * quadratic + 5e-5
        excess = -dlog * float(fl.creep_length(mu, LINEAR)) - 1
        assert 0 < excess < 1 / (4 * zeta_i**1.5)


def test_oracle_bad_input():
    with pytest.raises(InputError, match="nonlocal_a"):
        fl.steady_profile(fl.FluidityLaw.from_material(M, a=0.0), 0.45, 57.0, M.mu_w, M.phi, 30.0)
    with pytest.raises(InputError, match="mu_2"):
        fl.steady_profile(SATURATING, 0.7, None, 0.0, M.phi, 30.0)
    with pytest.raises(InputError, match="bottom"):
        fl.steady_profile(LINEAR, 0.45, 57.0, M.mu_w, M.phi, 30.0, bottom="slip")
