r"""The μ(I) law and its regularised stresses (heaptransient.theory.rheology).

Truths: the paper's eq. (muI) written here, its limits μs (I → 0) and μ2 (I → ∞),
the midpoint μ(I0) = (μs + μ2)/2, central finite differences for every returned
derivative, and the exact law τ = μ(I) P sgn(γ̇) that each regularisation must
approach for |γ̇| ≫ γ̇ε.
"""

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as hst

from heaptransient.config.scene import Material
from heaptransient.theory import rheology
from heaptransient.theory.rheology import REGULARISATIONS

M = Material()
LAW = (M.mu_s, M.mu_2, M.i0)
EPS = 1e-3
PRESSURES = (0.01, 0.6, 30.0)  # P = φ cos θ z, shallow to deep


def _paper_mu(inertial):
    """Eq. (muI) as printed: μs + (μ2 − μs)/(I0/I + 1)."""
    return M.mu_s + (M.mu_2 - M.mu_s) / (M.i0 / inertial + 1.0)


def _exact_stress(gamma, pressure):
    """τ = μ(|γ̇|/√P) P sgn(γ̇), the unregularised law."""
    return _paper_mu(np.abs(gamma) / np.sqrt(pressure)) * pressure * np.sign(gamma)


def _central_difference(fun, x, rel_step=1e-6, abs_step=0.0):
    step = np.maximum(rel_step * np.abs(x), abs_step)
    return (fun(x + step) - fun(x - step)) / (2.0 * step)


# ------------------------------------------------------------------ μ(I)
def test_friction_is_mu_s_at_zero_and_mu_2_at_infinity():
    assert rheology.friction(0.0, *LAW) == M.mu_s
    assert rheology.friction(np.inf, *LAW) == M.mu_2


def test_friction_is_the_midpoint_at_i0():
    assert rheology.friction(M.i0, *LAW) == pytest.approx(0.5 * (M.mu_s + M.mu_2), rel=1e-15)


def test_friction_is_eq_mui():
    inertial = np.geomspace(1e-6, 1e4, 41)
    assert np.allclose(rheology.friction(inertial, *LAW), _paper_mu(inertial), rtol=1e-15, atol=0.0)


def test_friction_tends_to_its_limits_at_the_rates_of_eq_mui():
    # μ − μs ≈ Δμ I/I0 for I ≪ I0; μ2 − μ ≈ Δμ I0/I for I ≫ I0
    dmu = M.mu_2 - M.mu_s
    small, large = 1e-9, 1e9
    assert (rheology.friction(small, *LAW) - M.mu_s) / (dmu * small / M.i0) == pytest.approx(1.0, rel=1e-7)
    assert (M.mu_2 - rheology.friction(large, *LAW)) / (dmu * M.i0 / large) == pytest.approx(1.0, rel=1e-6)


def test_inertial_number_inverts_friction():
    mu = np.linspace(M.mu_s, M.mu_2, 51)[1:-1]
    assert np.allclose(rheology.friction(rheology.inertial_number(mu, *LAW), *LAW), mu, rtol=1e-15, atol=0.0)


@settings(max_examples=100, deadline=None)
@given(inertial=hst.floats(1e-10, 1e2))
@example(inertial=M.i0)
def test_friction_inverts_inertial_number(inertial):
    # μ2 − μ(I) = Δμ I0/(I0 + I): I = 1e2 leaves 3 of 16 digits in the denominator
    back = float(rheology.inertial_number(rheology.friction(inertial, *LAW), *LAW))
    assert back == pytest.approx(inertial, rel=1e-12)


def test_inertial_number_at_and_beyond_the_range():
    got = rheology.inertial_number(np.array([M.mu_s, M.mu_2, 0.9 * M.mu_s, 1.1 * M.mu_2]), *LAW)
    assert got[0] == 0.0
    assert got[1] == np.inf
    assert np.all(np.isnan(got[2:]))


def test_friction_derivative_matches_finite_differences():
    # step on the scale I0 + I over which μ bends: truncation ~1e-8, round-off < 1e-8
    inertial = np.geomspace(1e-4, 1e3, 29)
    fd = _central_difference(
        lambda i: rheology.friction(i, *LAW), inertial, rel_step=0.0, abs_step=1e-4 * (M.i0 + inertial)
    )
    assert np.allclose(rheology.friction_derivative(inertial, *LAW), fd, rtol=1e-7, atol=0.0)


# ------------------------------------------------------ regularised stress
def _stress(gamma, pressure, kind, eps=EPS):
    return rheology.stress(gamma, pressure, *LAW, eps, kind=kind)


@pytest.mark.parametrize("pressure", PRESSURES)
def test_sqrt_stress_tends_to_exact_law_as_eps_squared(pressure):
    # γ̇/√(γ̇² + ε²) = 1 − ε²/(2γ̇²) + …
    gamma = EPS * np.array([1e1, 1e2, 1e3, 1e4])
    rel = 1.0 - _stress(gamma, pressure, "sqrt")[0] / _exact_stress(gamma, pressure)
    assert np.allclose(rel, 0.5 * (EPS / gamma) ** 2, rtol=2e-2, atol=1e-15)


@pytest.mark.parametrize("pressure", PRESSURES)
def test_capped_stress_is_the_exact_law_above_the_cap(pressure):
    # uncapped once μ(I) ε ≤ μs |γ̇|, certainly for |γ̇| ≥ ε μ2/μs
    gamma = EPS * M.mu_2 / M.mu_s * np.array([1.0001, 3.0, 1e2, 1e4])
    tau = _stress(np.concatenate([gamma, -gamma]), pressure, "capped")[0]
    assert np.allclose(tau, _exact_stress(np.concatenate([gamma, -gamma]), pressure), rtol=1e-14, atol=0.0)


@pytest.mark.parametrize("pressure", PRESSURES)
def test_papanastasiou_stress_tends_to_exact_law_exponentially(pressure):
    gamma = EPS * np.array([2.0, 5.0, 10.0, 20.0])
    rel = 1.0 - _stress(gamma, pressure, "papanastasiou")[0] / _exact_stress(gamma, pressure)
    assert np.allclose(rel, np.exp(-gamma / EPS), rtol=1e-10, atol=1e-15)


@pytest.mark.parametrize("kind", REGULARISATIONS)
@pytest.mark.parametrize("pressure", PRESSURES)
def test_stress_is_odd_in_shear_rate(kind, pressure):
    gamma = EPS * np.geomspace(1e-3, 1e3, 25)
    tau_plus, dtau_plus = _stress(gamma, pressure, kind)
    tau_minus, dtau_minus = _stress(-gamma, pressure, kind)
    assert np.array_equal(tau_minus, -tau_plus)
    assert np.array_equal(dtau_minus, dtau_plus)
    assert _stress(0.0, pressure, kind)[0] == 0.0


@pytest.mark.parametrize("kind", REGULARISATIONS)
@pytest.mark.parametrize("pressure", PRESSURES)
def test_stress_increases_with_shear_rate(kind, pressure):
    gamma = EPS * np.concatenate([-np.geomspace(1e3, 1e-3, 40), [0.0], np.geomspace(1e-3, 1e3, 40)])
    tau, dtau = _stress(gamma, pressure, kind)
    assert np.all(np.diff(tau) > 0)
    assert np.all(dtau > 0)


def _off_the_cap_kink(gamma, pressure):
    """Shear rates safely inside one branch of the capped law: |γ̇| < ε/2 or |γ̇| > 2 ε μ2/μs."""
    g = np.abs(gamma)
    return (g < 0.5 * EPS) | (g > 2.0 * EPS * M.mu_2 / M.mu_s)


@pytest.mark.parametrize("kind", REGULARISATIONS)
@pytest.mark.parametrize("pressure", PRESSURES)
def test_stress_derivative_matches_finite_differences(kind, pressure):
    gamma = EPS * np.concatenate([-np.geomspace(1e3, 1e-2, 30), [0.0], np.geomspace(1e-2, 1e3, 30)])
    if kind == "capped":
        gamma = gamma[_off_the_cap_kink(gamma, pressure)]
    fd = _central_difference(lambda g: _stress(g, pressure, kind)[0], gamma, rel_step=1e-6, abs_step=1e-6 * EPS)
    dtau = _stress(gamma, pressure, kind)[1]
    assert np.allclose(dtau, fd, rtol=1e-6, atol=0.0)


@pytest.mark.parametrize("kind", REGULARISATIONS)
def test_stress_slope_at_rest_is_the_yield_viscosity(kind):
    # every regularisation is a viscous fluid μs P/ε at γ̇ = 0
    pressure = 0.6
    assert _stress(0.0, pressure, kind)[1] == pytest.approx(M.mu_s * pressure / EPS, rel=1e-15)


@pytest.mark.parametrize("kind", REGULARISATIONS)
def test_stress_vanishes_at_the_free_surface(kind):
    gamma = np.array([-1.0, -EPS, 0.0, EPS, 1.0])
    tau, dtau = _stress(gamma, 0.0, kind)
    assert np.array_equal(tau, np.zeros_like(gamma))
    assert np.all(np.isfinite(dtau))


@pytest.mark.parametrize("pressure", PRESSURES)
def test_capped_stress_is_the_smaller_of_the_law_and_the_capped_viscosity(pressure):
    # η = min(μ(I)P/|γ̇|, μs P/ε)  ⇔  |τ| = min(μ(I) P, μs P |γ̇|/ε), on both sides of the kink
    gamma = EPS * np.linspace(-3.0, 3.0, 600)  # even count: skips γ̇ = 0, where eq. (muI) is 0/0
    want = np.sign(gamma) * np.minimum(
        _paper_mu(np.abs(gamma) / math.sqrt(pressure)) * pressure, M.mu_s * pressure * np.abs(gamma) / EPS
    )
    assert np.allclose(_stress(gamma, pressure, "capped")[0], want, rtol=1e-14, atol=0.0)


@pytest.mark.parametrize("pressure", PRESSURES)
def test_capped_stress_is_continuous_across_its_kink(pressure):
    # no step anywhere: neighbouring values differ by at most the largest slope η_max Δγ̇
    gamma = EPS * np.linspace(0.5, 2.0 * M.mu_2 / M.mu_s, 20001)
    jumps = np.diff(_stress(gamma, pressure, "capped")[0])
    assert np.max(jumps) <= (1.0 + 1e-9) * M.mu_s * pressure / EPS * (gamma[1] - gamma[0])


def test_unknown_regularisation_is_rejected():
    with pytest.raises(ValueError, match="regularisation = 'bingham' is not known; choose one of sqrt"):
        _stress(1.0, 1.0, "bingham")


# -------------------------------------------------------------- wall sign
def test_wall_sign_limits_and_oddness():
    u = np.array([-1e6, -1.0, 0.0, 1.0, 1e6])
    s, ds = rheology.wall_sign(u, 1e-3)
    assert s[2] == 0.0 and ds[2] == pytest.approx(1e3, rel=1e-15)
    assert s[0] == pytest.approx(-1.0, abs=1e-15) and s[-1] == pytest.approx(1.0, abs=1e-15)
    assert np.array_equal(s[::-1], -s)
    assert np.array_equal(ds[::-1], ds)


def test_wall_sign_is_u_over_root_of_u2_plus_eps2():
    u = np.linspace(-0.01, 0.01, 21)
    assert np.allclose(rheology.wall_sign(u, 1e-3)[0], u / np.hypot(u, 1e-3), rtol=1e-15, atol=0.0)


def test_wall_sign_derivative_matches_finite_differences():
    eps_u = 1e-3
    u = eps_u * np.concatenate([-np.geomspace(1e2, 1e-2, 20), [0.0], np.geomspace(1e-2, 1e2, 20)])
    fd = _central_difference(lambda v: rheology.wall_sign(v, eps_u)[0], u, rel_step=1e-6, abs_step=1e-6 * eps_u)
    assert np.allclose(rheology.wall_sign(u, eps_u)[1], fd, rtol=1e-6, atol=0.0)
