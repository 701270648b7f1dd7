r"""Dimensional input and output (heaptransient.theory.units, SteadyState.to_dict).

Truths: the definitions of §2 of the paper (W* = W/d, Q* = Q/(d√(gd)), V* = V/√(gd),
Q = ṁ/(W ρs φ)), the widths it quotes (1 cm = 19 d, 30 cm = 570 d for d = 0.53 mm),
hand-computed values for the glass beads, and round trips through the dimensional
part of SteadyState.to_dict.
"""

import math

import pytest

from heaptransient.config.scene import Material, Scene
from heaptransient.theory import steady, units

M = Material()  # d = 0.53 mm, ρs = 2450 kg/m³, φ = 0.6
D = 0.53e-3  # m
SQRT_GD = math.sqrt(9.81 * D)  # m/s


def test_gravity_is_the_standard_value_used_for_the_paper():
    assert units.GRAVITY == 9.81


def test_scales_of_the_glass_beads():
    # √(g d) = √(9.81 · 5.3e-4) = 0.0721062 m/s ; √(d/g) = 7.35027e-3 s
    assert units.velocity_scale(0.53) == pytest.approx(0.0721062, rel=1e-6)
    assert units.time_scale(0.53) == pytest.approx(7.35027e-3, rel=1e-5)
    assert units.velocity_scale(0.53) * units.time_scale(0.53) == pytest.approx(D, rel=1e-15)


def test_widths_quoted_by_the_paper():
    # "from 1 cm (19 d) up to 30 cm (570 d)"
    assert round(units.width_from_cm(1.0, 0.53)) == 19
    assert units.width_from_cm(30.0, 0.53) == pytest.approx(570.0, rel=0.01)


def test_width_is_w_over_d():
    assert units.width_from_cm(3.0, 0.53) == pytest.approx(0.03 / D, rel=1e-15)


def test_flux_from_si_is_q_over_d_sqrt_gd():
    q_si = 1.2e-3  # m²/s
    assert units.flux_from_si(q_si, 0.53) == pytest.approx(q_si / (D * SQRT_GD), rel=1e-15)
    assert units.flux_from_si(q_si, 0.53) == pytest.approx(31.40, rel=1e-3)


def test_flux_from_mass_flow_is_mdot_over_w_rho_phi():
    # §2.2: Q = m/(T W ρs φ); 0.1 kg/s through 3 cm of beads at φ = 0.6
    q_si = 0.1 / (0.03 * 2450.0 * 0.6)
    got = units.flux_from_mass_flow(0.1, 3.0, 0.53, 2450.0, 0.6)
    assert got == pytest.approx(q_si / (D * SQRT_GD), rel=1e-15)


def test_mass_flow_and_si_flux_agree():
    width_cm, mass_flow = 5.0, 0.25
    q_si = mass_flow / (width_cm * 1e-2 * M.rho_s * M.phi)
    assert units.flux_from_mass_flow(mass_flow, width_cm, M.d_mm, M.rho_s, M.phi) == pytest.approx(
        units.flux_from_si(q_si, M.d_mm), rel=1e-15
    )


# --------------------------------------------------- SteadyState.to_dict
@pytest.fixture(scope="module")
def default_state():
    return steady.steady_state(M, 57.0, q=31.5)


@pytest.fixture(scope="module")
def dimensional(default_state):
    return default_state.to_dict(M)["dimensional"]


def test_to_dict_without_material_has_no_dimensional_part(default_state):
    out = default_state.to_dict()
    assert "dimensional" not in out
    assert out["q"] == 31.5 and out["regime"] == "pile"


def test_dimensional_values_of_the_default_scene(default_state, dimensional):
    assert dimensional["d_m"] == pytest.approx(D, rel=1e-15)
    assert dimensional["width_m"] == pytest.approx(57.0 * D, rel=1e-15)
    assert dimensional["h_m"] == pytest.approx(default_state.h * D, rel=1e-15)
    assert dimensional["v_surf_m_per_s"] == pytest.approx(default_state.v_surf * SQRT_GD, rel=1e-15)
    assert dimensional["q_m2_per_s"] == pytest.approx(31.5 * D * SQRT_GD, rel=1e-15)


def test_dimensional_flux_round_trips_to_q_star(dimensional):
    assert units.flux_from_si(dimensional["q_m2_per_s"], M.d_mm) == pytest.approx(31.5, rel=1e-15)


def test_dimensional_mass_flow_round_trips_to_q_star(dimensional):
    width_cm = dimensional["width_m"] * 100.0
    q = units.flux_from_mass_flow(dimensional["mass_flow_kg_per_s"], width_cm, M.d_mm, M.rho_s, M.phi)
    assert q == pytest.approx(31.5, rel=1e-14)


def test_dimensional_width_round_trips_to_w_star(dimensional):
    assert units.width_from_cm(dimensional["width_m"] * 100.0, M.d_mm) == pytest.approx(57.0, rel=1e-15)


def test_dimensional_velocity_and_depth_round_trip(default_state, dimensional):
    assert dimensional["v_surf_m_per_s"] / units.velocity_scale(M.d_mm) == pytest.approx(
        default_state.v_surf, rel=1e-15
    )
    assert dimensional["h_m"] / (M.d_mm * 1e-3) == pytest.approx(default_state.h, rel=1e-15)


def test_no_side_walls_has_no_width_or_mass_flow():
    state = steady.steady_state(M, None, tan_theta=math.tan(math.radians(25.0)), bottom=15.0)
    dim = state.to_dict(M)["dimensional"]
    assert dim["width_m"] is None and dim["mass_flow_kg_per_s"] is None
    assert units.flux_from_si(dim["q_m2_per_s"], M.d_mm) == pytest.approx(state.q, rel=1e-15)


def test_scene_dimensional_inputs_give_the_same_steady_state_as_q_star():
    # W = 3.021 cm is W* = 57; feed the same flux as a mass flow and as m²/s
    width_cm = 57.0 * M.d_mm / 10.0
    q_si = 31.5 * D * SQRT_GD
    mass_flow = q_si * width_cm * 1e-2 * M.rho_s * M.phi
    by_star = Scene().with_overrides(width=57.0, flux=31.5).steady()
    by_si = Scene().with_overrides(width_cm=width_cm, flux_m2s=q_si).steady()
    by_mass = Scene().with_overrides(width_cm=width_cm, mass_flow=mass_flow).steady()
    for state in (by_si, by_mass):
        assert state.width == pytest.approx(57.0, rel=1e-14)
        assert state.q == pytest.approx(31.5, rel=1e-14)
        assert state.tan_theta == pytest.approx(by_star.tan_theta, rel=1e-14)
