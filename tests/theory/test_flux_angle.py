"""A model's θ(Q): the secant on its steady solves."""

import pytest

from heaptransient.theory.flux_angle import FluxAngleFailure, secant_flux_angle


@pytest.mark.parametrize("tan0", [0.45, 0.5, 0.6])
def test_secant_finds_the_root_of_a_power_law(tan0):
    """q = 40 (x − μs)^{3/2} carries Q = 5 at x = μs + (1/8)^{2/3} exactly."""
    mu_s, mu_2 = 0.38, 0.64
    x, solves = secant_flux_angle(5.0, tan0, lambda x: 40.0 * (x - mu_s) ** 1.5, mu_s, mu_2)
    assert x == pytest.approx(mu_s + 0.125 ** (2 / 3), rel=1e-8)
    assert solves <= 10


def test_secant_gives_up_on_an_unreachable_flux():
    with pytest.raises(FluxAngleFailure, match="flux"):
        secant_flux_angle(5.0, 0.5, lambda x: 1.0, 0.38, 0.64)  # flat: no angle carries it
