r"""The closed-form steady state (heaptransient.theory.steady) against truths it does not compute.

Oracles, in order of independence:

* adaptive quadrature (scipy ``quad``, epsrel 1e-13) of the shear rate that eqs. (muI)
  and (tan) of Jop, Forterre & Pouliquen (2005) give, written here from the paper;
* the paper's own printed closed forms (eqs. formulv3, formulq2, Qmax, velocity3,
  velocity4, approxqh, approxhq) at angles where they are numerically sound;
* exact identities: scaling with W (eq. scaling), the plane profile V(z) − V(z_b)
  (§6.2), round trips θ → Q → θ, and the regime boundaries of §4.2.

Dimensionless units as in the paper: lengths in d, velocities in √(gd).
"""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as hst
from scipy.integrate import quad

from heaptransient.config.scene import Material
from heaptransient.theory import steady

M = Material()
THETA_S = math.atan(M.mu_s)
THETA_2 = math.atan(M.mu_2)
DELTA_MU = M.mu_2 - M.mu_s
WIDTHS = (19.0, 57.0, 570.0)
QUAD_RTOL = 1e-10  # code vs quadrature
PAPER_RTOL = 1e-12  # code vs the paper's printed closed forms

# (id, θ, reference form): near θs the raw form (tanθ − μw z/W) − μs cancels in
# the reference itself, so there the shear rate is written with a and b.
ANGLE_CASES = [
    pytest.param(THETA_S + 1e-7, "ab", id="thetas+1e-7"),
    pytest.param(THETA_S + 1e-6, "ab", id="thetas+1e-6"),
    pytest.param(THETA_S + 1e-3, "ab", id="thetas+1e-3"),
    pytest.param(math.radians(22.0), "raw", id="22deg"),
    pytest.param(math.radians(25.0), "raw", id="25deg"),
    pytest.param(math.radians(29.0), "raw", id="29deg"),
    pytest.param(math.radians(32.0), "raw", id="32deg"),
    pytest.param(THETA_2 - 1e-6, "raw", id="theta2-1e-6"),
    pytest.param(THETA_2 - 1e-7, "raw", id="theta2-1e-7"),
]


# ------------------------------------------------------------ references
def _c(tan_theta):
    """I0 √(φ cos θ)."""
    return M.i0 * math.sqrt(M.phi * math.cos(math.atan(tan_theta)))


def _rate_raw(tan_theta, width):
    """|γ̇(z)| from μ = tanθ − μw z/W (eq. tan) and I = I0(μ − μs)/(μ2 − μ) (eq. muI)."""
    cos = math.cos(math.atan(tan_theta))

    def rate(z):
        mu = tan_theta - M.mu_w * z / width
        return M.i0 * (mu - M.mu_s) / (M.mu_2 - mu) * math.sqrt(M.phi * cos * z)

    return rate


def _rate_ab(tan_theta, width):
    """|γ̇(z)| = c √z (a − z/W)/(b + z/W) (eq. formulgamlight), free of cancellation near θs."""
    a = (tan_theta - M.mu_s) / M.mu_w
    b = (M.mu_2 - tan_theta) / M.mu_w
    c = _c(tan_theta)
    return lambda z: c * math.sqrt(z) * (a - z / width) / (b + z / width)


def _rate(tan_theta, width, form):
    return (_rate_ab if form == "ab" else _rate_raw)(tan_theta, width)


def _quad(f, lo, hi):
    """∫ f from lo to hi, checking that the reference itself is good to 1e-12."""
    if hi <= lo:
        return 0.0
    value, err = quad(f, lo, hi, epsabs=0.0, epsrel=1e-13, limit=200)
    assert err <= 1e-12 * abs(value), f"reference quadrature not converged: {value} ± {err}"
    return value


def _yield_depth(tan_theta, width):
    return width * (tan_theta - M.mu_s) / M.mu_w


def _relerr(got, want):
    return abs(got - want) / abs(want)


# --------------------------------------------------------- vs quadrature
@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize(("theta", "form"), ANGLE_CASES)
def test_surface_velocity_matches_quadrature(theta, form, width):
    t = math.tan(theta)
    want = _quad(_rate(t, width, form), 0.0, _yield_depth(t, width))
    assert _relerr(steady.surface_velocity(t, width, M), want) <= QUAD_RTOL


@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize(("theta", "form"), ANGLE_CASES)
def test_flux_matches_quadrature(theta, form, width):
    # q = ∫0^h V dz = ∫0^h z |γ̇| dz (by parts, V(h) = 0)
    t = math.tan(theta)
    rate = _rate(t, width, form)
    want = _quad(lambda z: z * rate(z), 0.0, _yield_depth(t, width))
    assert _relerr(steady.flux(t, width, M), want) <= QUAD_RTOL


@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize(("theta", "form"), ANGLE_CASES)
def test_velocity_profile_matches_quadrature(theta, form, width):
    t = math.tan(theta)
    h = _yield_depth(t, width)
    rate = _rate(t, width, form)
    z = h * np.array([0.0, 1e-6, 1e-3, 0.05, 0.2, 0.4, 0.6, 0.8, 0.95, 0.999, 1.0, 1.5])
    want = np.array([_quad(rate, zi, h) for zi in z])
    got = steady.velocity_profile(z, t, width, M)
    assert np.max(np.abs(got - want)) <= QUAD_RTOL * want[0]


# ------------------------------------------------- vs the printed formulas
def _printed_surface_velocity(tan_theta):
    """Eq. (formulv3) at z = 0, as printed: V_surf*/W*^{3/2}."""
    a = (tan_theta - M.mu_s) / M.mu_w
    b = (M.mu_2 - tan_theta) / M.mu_w
    bracket = DELTA_MU / M.mu_w * (math.sqrt(a) - math.sqrt(b) * math.atan(math.sqrt(a / b))) - a**1.5 / 3.0
    return 2.0 * _c(tan_theta) * bracket


def _printed_flux(tan_theta):
    """Eq. (formulq2) as printed: Q*/W*^{5/2}."""
    a = (tan_theta - M.mu_s) / M.mu_w
    b = (M.mu_2 - tan_theta) / M.mu_w
    r = a / b
    k = DELTA_MU / M.mu_w
    braces = 2.0 / 15.0 * b * r**2.5 - 2.0 / 3.0 * k * r**1.5 + k * ((r + 1.0) * math.atan(math.sqrt(r)) - math.sqrt(r))
    return _printed_surface_velocity(tan_theta) * a + 2.0 * _c(tan_theta) * b**1.5 * braces


MODERATE_DEG = (23.0, 25.0, 27.0, 29.0, 31.0, 32.5)


@pytest.mark.parametrize("deg", MODERATE_DEG)
def test_surface_velocity_matches_printed_eq_formulv3(deg):
    t = math.tan(math.radians(deg))
    assert _relerr(steady.surface_velocity(t, 1.0, M), _printed_surface_velocity(t)) <= PAPER_RTOL


@pytest.mark.parametrize("deg", MODERATE_DEG)
def test_flux_matches_printed_eq_formulq2(deg):
    t = math.tan(math.radians(deg))
    assert _relerr(steady.flux(t, 1.0, M), _printed_flux(t)) <= PAPER_RTOL


def test_printed_eq_formulq2_loses_digits_near_theta_s_where_the_code_does_not():
    # why steady.py does not evaluate the paper's arctangent forms near θs
    t = math.tan(THETA_S + 1e-6)
    rate = _rate_ab(t, 1.0)
    exact = _quad(lambda z: z * rate(z), 0.0, _yield_depth(t, 1.0))
    assert _relerr(_printed_flux(t), exact) > 1e-6
    assert _relerr(steady.flux(t, 1.0, M), exact) <= 1e-13


def test_appendix_a_gives_i0():
    # eq. (formulI0): I0 = (5/2) d β / (L0 √(φ cos θ)), L0/d = 1.65, β = 0.136, φ = 0.6, θ = 25°
    i0 = 2.5 * 0.136 / (1.65 * math.sqrt(0.6 * math.cos(math.radians(25.0))))
    assert round(i0, 3) == 0.279
    assert M.i0 == 0.279


# ------------------------------------------------------------ θ2 and Q_max
@pytest.mark.parametrize("width", WIDTHS)
def test_max_flux_is_eq_qmax(width):
    want = 4.0 / 15.0 * M.i0 * math.sqrt(M.phi * math.cos(THETA_2)) * (DELTA_MU / M.mu_w) ** 2.5 * width**2.5
    assert _relerr(steady.max_flux(width, M), want) <= 1e-14


@pytest.mark.parametrize("width", WIDTHS)
def test_max_flux_is_the_flux_at_theta_2(width):
    assert _relerr(steady.flux(M.mu_2, width, M), steady.max_flux(width, M)) <= 1e-14


def test_angle_just_above_theta_2_is_not_steady():
    state = steady.steady_state(M, 57.0, tan_theta=M.mu_2 * (1.0 + 1e-12))
    assert state.regime == "accelerating"
    assert math.isnan(state.q) and math.isnan(state.v_surf)


def test_flux_just_above_max_flux_is_not_steady():
    state = steady.steady_state(M, 57.0, q=steady.max_flux(57.0, M) * (1.0 + 1e-9))
    assert state.regime == "accelerating"


def test_max_flux_itself_is_a_steady_pile_at_theta_2():
    state = steady.steady_state(M, 57.0, q=steady.max_flux(57.0, M))
    assert state.regime == "pile"
    assert state.tan_theta == M.mu_2


# ------------------------------------------------------ rigid bottom, §6.2
T25 = math.tan(math.radians(25.0))
H25 = _yield_depth(T25, 57.0)  # ≈ 26.2


@pytest.mark.parametrize("bottom", [10.0, 15.0, 20.0])
def test_plane_profile_is_pile_profile_minus_its_value_at_the_bottom(bottom):
    z = np.linspace(0.0, 1.2 * bottom, 25)
    pile = steady.velocity_profile(z, T25, 57.0, M)
    pile_at_bottom = steady.velocity_profile(bottom, T25, 57.0, M)
    want = np.where(z <= bottom, pile - pile_at_bottom, 0.0)
    got = steady.velocity_profile(z, T25, 57.0, M, bottom=bottom)
    assert np.max(np.abs(got - want)) <= 1e-13 * pile[0]


@pytest.mark.parametrize("bottom", [10.0, 15.0, 20.0])
def test_plane_flux_matches_quadrature(bottom):
    # q = ∫0^zb (V(z) − V(zb)) dz = ∫0^zb z |γ̇| dz
    rate = _rate_raw(T25, 57.0)
    want = _quad(lambda z: z * rate(z), 0.0, bottom)
    assert _relerr(steady.flux(T25, 57.0, M, bottom=bottom), want) <= QUAD_RTOL


@pytest.mark.parametrize("bottom", [10.0, 15.0, 20.0])
def test_bottom_above_yield_depth_is_a_plane(bottom):
    state = steady.steady_state(M, 57.0, tan_theta=T25, bottom=bottom)
    assert state.regime == "plane"
    assert state.h == bottom
    assert state.yield_depth == pytest.approx(H25, rel=1e-14)


@pytest.mark.parametrize("bottom", [H25, 30.0, 1e4])
def test_bottom_below_yield_depth_leaves_the_pile_unchanged(bottom):
    z = np.linspace(0.0, 1.5 * H25, 31)
    assert np.array_equal(
        steady.velocity_profile(z, T25, 57.0, M, bottom=bottom), steady.velocity_profile(z, T25, 57.0, M)
    )
    assert steady.flux(T25, 57.0, M, bottom=bottom) == steady.flux(T25, 57.0, M)
    state = steady.steady_state(M, 57.0, tan_theta=T25, bottom=bottom)
    assert state.regime == "pile"
    assert state.h == state.yield_depth


# ------------------------------------------- no side walls: Bagnold (app. A)
def _bagnold_rate(tan_theta):
    """I(θ) √(φ cos θ): μ(I) = tanθ at every depth."""
    i_theta = M.i0 * (tan_theta - M.mu_s) / (M.mu_2 - tan_theta)
    return i_theta * math.sqrt(M.phi * math.cos(math.atan(tan_theta)))


@pytest.mark.parametrize("deg", [21.0, 25.0, 32.0])
def test_bagnold_profile_is_eq_velocity3(deg):
    t, zb = math.tan(math.radians(deg)), 15.0
    z = np.linspace(0.0, 1.2 * zb, 19)
    want = 2.0 / 3.0 * _bagnold_rate(t) * (zb**1.5 - np.minimum(z, zb) ** 1.5)
    got = steady.velocity_profile(z, t, None, M, bottom=zb)
    assert np.max(np.abs(got - want)) <= 1e-14 * want[0]


@pytest.mark.parametrize("deg", [21.0, 25.0, 32.0])
def test_bagnold_profile_matches_quadrature(deg):
    t, zb = math.tan(math.radians(deg)), 15.0
    r = _bagnold_rate(t)
    z = np.linspace(0.0, zb, 7)
    want = np.array([_quad(lambda s: r * math.sqrt(s), zi, zb) for zi in z])
    got = steady.velocity_profile(z, t, None, M, bottom=zb)
    assert np.max(np.abs(got - want)) <= QUAD_RTOL * want[0]


@pytest.mark.parametrize("deg", [21.0, 25.0, 32.0])
def test_bagnold_flux_is_eq_velocity4_and_quadrature(deg):
    # eq. (velocity4): <V> = (2/5) I √(φ cos θ) zb^{3/2}, q = <V> zb
    t, zb = math.tan(math.radians(deg)), 15.0
    r = _bagnold_rate(t)
    q = steady.flux(t, None, M, bottom=zb)
    assert _relerr(q, 0.4 * r * zb**2.5) <= 1e-14
    assert _relerr(q, _quad(lambda s: s * r * math.sqrt(s), 0.0, zb)) <= QUAD_RTOL


def test_walled_plane_tends_to_bagnold_as_width_grows():
    zb = 15.0
    bagnold = steady.surface_velocity(T25, None, M, bottom=zb)
    dev = [abs(steady.surface_velocity(T25, w, M, bottom=zb) / bagnold - 1.0) for w in (1e3, 1e4, 1e5, 1e6)]
    # the wall term μw z/W is O(zb/W): the deviation falls tenfold per decade of W
    assert np.allclose(np.array(dev[:-1]) / np.array(dev[1:]), 10.0, rtol=0.02)


def test_no_walls_needs_a_bottom():
    with pytest.raises(ValueError, match="bottom"):
        steady.velocity_profile(0.0, T25, None, M)
    with pytest.raises(ValueError, match="bottom"):
        steady.flux(T25, None, M)


def test_no_walls_no_bottom_has_no_steady_state():
    state = steady.steady_state(M, None, tan_theta=T25)
    assert state.regime == "accelerating"
    assert state.accel_depth == math.inf


def test_no_walls_with_bottom_is_a_plane():
    state = steady.steady_state(M, None, tan_theta=T25, bottom=15.0)
    assert state.regime == "plane"
    assert state.h == 15.0


def test_no_walls_at_theta_2_is_not_steady():
    state = steady.steady_state(M, None, tan_theta=M.mu_2, bottom=15.0)
    assert state.regime == "accelerating"


# ------------------------------------------------ low-flux limit, app. C
LOW_X = 10.0 ** np.arange(-3.0, -22.0, -3.0)  # X = Q*/W*^{5/2}, from 1e-3 to 1e-21


def _log_slope(fun, x, step=0.1):
    """d ln fun / d ln x by a central difference in ln x."""
    return (math.log(fun(x * math.exp(step))) - math.log(fun(x * math.exp(-step)))) / (2.0 * step)


def _shrinks_like_x_to_2_7(dev):
    """Deviations over LOW_X fall monotonically, as X^{2/7} once X ≤ 1e-9 (the first
    correction is O(h/W) and h/W ∝ X^{2/7}), down to below 1e-6."""
    dev = np.abs(np.asarray(dev))
    tail = LOW_X <= 1e-9
    slope = np.polyfit(np.log(LOW_X[tail]), np.log(dev[tail]), 1)[0]
    return bool(np.all(np.diff(dev) < 0) and abs(slope - 2.0 / 7.0) < 0.02 and dev[-1] < 1e-6)


def test_surface_velocity_log_slope_tends_to_5_7():
    dev = [_log_slope(lambda x: steady.f2(0.0, x, M), x) - 5.0 / 7.0 for x in LOW_X]
    assert _shrinks_like_x_to_2_7(dev), dev


def test_depth_log_slope_tends_to_2_7():
    dev = [_log_slope(lambda x: steady.f3(x, M), x) - 2.0 / 7.0 for x in LOW_X]
    assert _shrinks_like_x_to_2_7(dev), dev


def test_lowflux_surface_velocity_matches_f2_as_flux_vanishes():
    dev = [steady.lowflux_surface_velocity(x, M) / steady.f2(0.0, x, M) - 1.0 for x in LOW_X]
    assert _shrinks_like_x_to_2_7(dev), dev


def test_lowflux_depth_matches_f3_as_flux_vanishes():
    dev = [steady.lowflux_depth(x, M) / steady.f3(x, M) - 1.0 for x in LOW_X]
    assert _shrinks_like_x_to_2_7(dev), dev


A_SMALL = 1e-7  # h/W close to θs
T_SMALL = M.mu_s + M.mu_w * A_SMALL
C_S = M.i0 * math.sqrt(M.phi * math.cos(THETA_S))


def test_appendix_c_eq_approxqh_as_printed_is_right():
    printed = 4.0 / 35.0 * C_S * M.mu_w / DELTA_MU * A_SMALL**3.5
    assert _relerr(steady.flux(T_SMALL, 1.0, M), printed) < 1e-6


def test_appendix_c_eq_approxvh_misprint():
    # printed: V/W^{3/2} ≈ (4/15) I0 √(φ cos θs) (Δμ/μw) (h/W)^{5/2}; the expansion of
    # eq. (formulv3), γ̇ ≈ c √z (a − z/W)/(Δμ/μw), gives μw/Δμ: printed is off by (Δμ/μw)^2
    exact = steady.surface_velocity(T_SMALL, 1.0, M)
    printed = 4.0 / 15.0 * C_S * DELTA_MU / M.mu_w * A_SMALL**2.5
    corrected = 4.0 / 15.0 * C_S * M.mu_w / DELTA_MU * A_SMALL**2.5
    assert _relerr(printed / exact, (DELTA_MU / M.mu_w) ** 2) < 1e-6
    assert _relerr(corrected, exact) < 1e-6


def test_appendix_c_eq_approxvq_misprint():
    # printed (Δμ/μw)^{2/7}, correct (μw/Δμ)^{2/7}: off by (Δμ/μw)^{4/7}
    x = steady.flux(T_SMALL, 1.0, M)
    exact = steady.surface_velocity(T_SMALL, 1.0, M)
    printed = (
        4.0
        / 15.0
        * (35.0 / 4.0) ** (5.0 / 7.0)
        * C_S ** (2.0 / 7.0)
        * (DELTA_MU / M.mu_w) ** (2.0 / 7.0)
        * x ** (5.0 / 7.0)
    )
    assert _relerr(printed / exact, (DELTA_MU / M.mu_w) ** (4.0 / 7.0)) < 1e-6
    assert _relerr(steady.lowflux_surface_velocity(x, M), exact) < 1e-6


def test_appendix_c_eq_approxhq_as_printed_is_right():
    x = steady.flux(T_SMALL, 1.0, M)
    printed = (4.0 / 35.0 * C_S * M.mu_w / DELTA_MU) ** (-2.0 / 7.0) * x ** (2.0 / 7.0)
    assert _relerr(printed, A_SMALL) < 1e-6
    assert _relerr(steady.lowflux_depth(x, M), printed) <= 1e-14


# ------------------------------------------------------------ round trips
def _round_trip_error_ok(t_back, t):
    """|Δ tanθ| ≤ 1e-13 (tanθ − μs), or 2 ulp of tanθ: the result is a float near μs."""
    return abs(t_back - t) <= max(1e-13 * (t - M.mu_s), 2.0 * np.spacing(t))


ROUND_TRIP_THETAS = [THETA_S + 1e-9, THETA_S + 1e-6, THETA_S + 1e-3, math.radians(25.0), THETA_2 - 1e-3, THETA_2 - 1e-7]


@pytest.mark.parametrize("theta", ROUND_TRIP_THETAS)
@pytest.mark.parametrize(("width", "bottom"), [(19.0, None), (570.0, None), (57.0, 15.0), (None, 15.0)])
def test_angle_from_flux_inverts_flux(theta, width, bottom):
    t = math.tan(theta)
    assert _round_trip_error_ok(steady.angle_from_flux(steady.flux(t, width, M, bottom), width, M, bottom), t)


@pytest.mark.parametrize("offset", [1e-13, float(np.spacing(M.mu_s))])
@pytest.mark.parametrize(("width", "bottom"), [(57.0, None), (None, 10.0)])
def test_angle_from_flux_inverts_flux_within_5e_13_of_mu_s(offset, width, bottom):
    t = M.mu_s + offset
    assert _round_trip_error_ok(steady.angle_from_flux(steady.flux(t, width, M, bottom), width, M, bottom), t)


@pytest.mark.parametrize("width", WIDTHS)
def test_angle_from_flux_at_max_flux_is_theta_2(width):
    assert steady.angle_from_flux(steady.max_flux(width, M), width, M) == M.mu_2


@settings(max_examples=60, deadline=None)
@given(
    frac=hst.floats(1e-9, 1.0),
    width=hst.floats(5.0, 1000.0),
    bottom=hst.one_of(hst.none(), hst.floats(1.0, 300.0)),
)
@example(frac=1e-9, width=19.0, bottom=None)  # deepest in the series branch, θ → θs
@example(frac=1.0, width=57.0, bottom=20.0)  # θ2 exactly, plane
def test_round_trip_over_random_angles_widths_and_bottoms(frac, width, bottom):
    t = M.mu_s + frac * DELTA_MU
    assert _round_trip_error_ok(steady.angle_from_flux(steady.flux(t, width, M, bottom), width, M, bottom), t)


# ------------------------------------------------------ scaling (eq. scaling)
@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize("deg", [21.0, 25.0, 32.0])
def test_flux_scales_as_width_to_5_2(width, deg):
    t = math.tan(math.radians(deg))
    assert _relerr(steady.flux(t, width, M) / width**2.5, steady.flux(t, 1.0, M)) <= 1e-13


@pytest.mark.parametrize("width", WIDTHS)
@pytest.mark.parametrize("deg", [21.0, 25.0, 32.0])
def test_velocity_profile_scales_as_width_to_3_2(width, deg):
    t = math.tan(math.radians(deg))
    x = np.linspace(0.0, 1.0, 21)
    unit = steady.velocity_profile(x, t, 1.0, M)
    scaled = steady.velocity_profile(x * width, t, width, M) / width**1.5
    assert np.max(np.abs(scaled - unit)) <= 1e-13 * unit[0]


@pytest.mark.parametrize("width", [19.0, 57.0, 283.0])
def test_f_functions_give_the_steady_state_at_any_width(width):
    q = 31.5
    x_scaled = q / width**2.5
    t = steady.angle_from_flux(q, width, M)
    assert _relerr(steady.f1(x_scaled, M), t) <= 1e-14
    assert _relerr(steady.f3(x_scaled, M) * width, _yield_depth(t, width)) <= 1e-12
    depths = np.array([0.0, 0.1, 0.3])
    assert np.allclose(
        steady.f2(depths, x_scaled, M) * width**1.5,
        steady.velocity_profile(depths * width, t, width, M),
        rtol=1e-12,
        atol=0.0,
    )


# ---------------------------------------------------------------- regimes
@pytest.mark.parametrize("tan_theta", [0.0, 0.3, M.mu_s])
def test_at_or_below_mu_s_is_arrested(tan_theta):
    state = steady.steady_state(M, 57.0, tan_theta=tan_theta)
    assert state.regime == "arrested"
    assert (state.h, state.v_surf, state.q) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("deg", [33.0, 36.0, 45.0])
def test_above_mu_2_accelerates_down_to_eq_depth(deg):
    t = math.tan(math.radians(deg))
    state = steady.steady_state(M, 57.0, tan_theta=t)
    assert state.regime == "accelerating"
    assert _relerr(state.accel_depth, 57.0 * (t - M.mu_2) / M.mu_w) <= 1e-14


def test_between_mu_s_and_mu_2_is_a_pile():
    state = steady.steady_state(M, 57.0, tan_theta=T25)
    assert state.regime == "pile"
    assert _relerr(state.h, H25) <= 1e-14


@pytest.mark.parametrize("bottom", [None, 20.0])
def test_angle_from_flux_raises_above_max_flux(bottom):
    q_top = steady.flux(M.mu_2, 57.0, M, bottom)
    with pytest.raises(ValueError, match="exceeds the largest steady flux"):
        steady.angle_from_flux(q_top * (1.0 + 1e-9), 57.0, M, bottom)


@pytest.mark.parametrize("q", [0.0, -1.0])
def test_angle_from_flux_rejects_non_positive_flux(q):
    with pytest.raises(ValueError, match="must be > 0"):
        steady.angle_from_flux(q, 57.0, M)


def test_steady_state_needs_exactly_one_of_angle_and_flux():
    with pytest.raises(ValueError, match="exactly one"):
        steady.steady_state(M, 57.0)
    with pytest.raises(ValueError, match="exactly one"):
        steady.steady_state(M, 57.0, tan_theta=T25, q=1.0)


def test_steady_state_from_flux_carries_that_flux():
    state = steady.steady_state(M, 57.0, q=31.5)
    assert state.regime == "pile"
    assert _relerr(steady.flux(state.tan_theta, 57.0, M), 31.5) <= 1e-13
    assert _relerr(state.v_surf, steady.surface_velocity(state.tan_theta, 57.0, M)) <= 1e-15
