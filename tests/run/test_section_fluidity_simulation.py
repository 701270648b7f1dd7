"""``simulate`` of a ``model=section rheology=nonlocal`` scene: the non-local section in the one fixed-surface run.

Truths: the steady state of the same PDE solved directly (:meth:`SectionFluidityPDE.steady_state`), the
discrete energy budget (gravity − bulk − wall = Σ u F^u = 0 at a steady state), the fluidity column's
run (a y-uniform section without wall stress steps exactly as the column), and t0's independence of
steady states.
"""

import math

import numpy as np
import pytest

from heaptransient import Scene, simulate
from heaptransient.fluidity.section_heap import HeapSectionFluidityPDE
from heaptransient.run.section_fluidity_diagnostics import FIELDS
from heaptransient.run.section_fluidity_result import SectionFluidityResult

# a rigid bottom 10 d down: no depth search, a few seconds from rest to steady
SECTION = Scene(name="nls").with_overrides(
    model="section", rheology="nonlocal", width=19, angle=24, bottom=10, cells=16, cells_y=8
)


@pytest.fixture(scope="module")
def section_run():
    return simulate(SECTION)


def test_from_rest_the_run_is_steady_at_the_steady_state(section_run):
    """Status steady; its last state is the steady solve's to what the steady stop (residual 1e-7) leaves, ≈ 1e-5."""
    result = section_run
    assert isinstance(result, SectionFluidityResult)
    assert result.status == "steady" and result.t_steady is not None
    eq = HeapSectionFluidityPDE(SECTION)
    y, _ = eq.steady_state()
    u = eq.velocity(y)
    assert result.u.shape == result.g.shape == (result.times.size, *eq.grid.shape)
    assert np.abs(result.u[-1] - u).max() <= 1e-4 * u.max()
    assert abs(result.final["v_surf"] / eq.centre_surface_velocity(y) - 1.0) < 1e-4
    assert abs(result.final["q"] / eq.flux(y) - 1.0) < 1e-4
    assert abs(result.final["surface_shear_rate"] / eq.centre_surface_shear_rate(y) - 1.0) < 1e-4
    assert result.final["residual"] <= SECTION.run.steady_tol


def test_the_steady_energy_budget_closes(section_run):
    """Gravity power = bulk + wall dissipation at the steady state (to its residual), as in the local section."""
    d = section_run.diagnostics
    gravity, dissipation = d["gravity_power"][-1], d["dissipation"][-1]
    assert abs(dissipation / gravity - 1.0) < 1e-5
    assert d["bulk_dissipation"][-1] + d["wall_dissipation"][-1] == pytest.approx(dissipation, rel=1e-14)
    assert 0 < d["wall_share"][-1] < 1
    s = section_run.summary()
    assert s["energy"]["gravity_power"] == gravity and s["energy"]["dissipation"] == dissipation


def test_the_summary_has_the_section_s_keys_and_the_non_local_ones(section_run):
    s = section_run.summary()
    assert s["status"] == "steady"
    section = ("theta_deg", "t_steady", "q", "v_surf", "h", "v_wall", "h_wall", "h_yield", "h_yield_wall")
    for key in (*section, "surface_shear_rate", "max_fluidity", "kinetic_energy", "residual"):
        assert isinstance(s[key], float) and math.isfinite(s[key]), key
    assert s["model"] == "section" and s["rheology"]["law"] == "nonlocal" and s["theta_source"] == "drive.angle"
    assert set(FIELDS) <= set(section_run.diagnostics)
    assert s["surface_shear_rate"] > 0  # the non-local correction (0 in the local law)
    # the layer flows down to the rigid bottom: 5 d below h lies beyond it, no creep tail to measure (a pile's:
    # tests/cli/test_run_nonlocal_section.py)
    assert s["h"] + 5.0 > 10.0 and s["creep_length"] is None
    assert 0 < s["v_wall"] < s["v_surf"] and 0 < s["h_yield_wall"] < s["h_yield"] <= 10
    assert len(s["across"]["v_surf"]) == len(s["across"]["h_yield"]) == 4  # the half channel, cells_y = 8
    # the section's centre-line V_surf and q against the column's closed form of the local law: the two corrections
    cf = section_run.pde.steady
    assert s["errors"]["q"] == pytest.approx(s["q"] / cf.q - 1.0)
    assert set(s["thresholds"]) == {"theta_c_deg", "h_c", "theta_on_h_stop_line_deg", "h_on_h_stop_line"}


def test_a_y_uniform_section_runs_as_the_fluidity_column():
    """μw → 0 (1e-300) on a rigid bottom: the section from rest stays y-uniform and takes the column's steps."""
    scene = Scene().with_overrides(rheology="nonlocal", width=10, angle=24, bottom=8, mu_w=1e-300, cells=16, t_end=30)
    column = simulate(scene)
    section = simulate(scene.with_overrides(model="section", cells_y=8))
    assert section.status == column.status
    np.testing.assert_array_equal(section.times, column.times)
    assert section.solver_info["steps"] == column.solver_info["steps"]
    scale = np.abs(column.u).max()
    assert scale > 0.1  # it flows
    assert np.abs(section.u - column.u[:, None, :]).max() <= 1e-10 * scale
    assert np.abs(section.g - column.g[:, None, :]).max() <= 1e-10 * np.abs(column.g).max()
    # like with like: the section's static depth (h_yield) is the column's h (both μ = μs)
    pairs = {key: key for key in ("v_surf", "q", "kinetic_energy", "gravity_power", "surface_shear_rate")}
    pairs |= {"h_yield": "h", "max_fluidity": "max_fluidity"}
    for key, ref_key in pairs.items():
        ref = column.diagnostics[ref_key]
        assert np.abs(section.diagnostics[key] - ref).max() <= 1e-9 * max(np.abs(ref).max(), 1e-30), key


def test_steady_runs_do_not_depend_on_t0():
    """t0 = 0.3 and 3 change how fast the section gets there, not where: the same steady V_surf and q to 1e-8."""
    scene = SECTION.with_overrides(steady_tol=1e-11, t_end=1e6)
    eq = HeapSectionFluidityPDE(scene)
    y, _ = eq.steady_state(tol=1e-12)
    t_steady = []
    for t0 in (0.3, 3.0):
        result = simulate(scene.with_overrides(t0=t0))
        assert result.status == "steady"
        assert abs(result.final["v_surf"] / eq.centre_surface_velocity(y) - 1.0) < 1e-8
        assert abs(result.final["q"] / eq.flux(y) - 1.0) < 1e-8
        t_steady.append(result.t_steady)
    assert t_steady[1] > 2 * t_steady[0]


def test_the_arrest_is_judged_by_the_flow_the_fluidity_allows_on_the_centre_line():
    """The fluidity column's arrest test on the section's state; its acceleration is the centre line's."""
    from heaptransient.run.section_fluidity_simulation import SectionFluidityRunMonitor
    from heaptransient.section.across import centre_value

    eq = HeapSectionFluidityPDE(SECTION)
    n = eq.cells // 2
    creep = eq.creep_velocity
    stopped = np.concatenate([np.full(n, 5.0 * creep), np.full(n, 1e-15)])
    assert SectionFluidityRunMonitor(eq, stopped).speed(stopped[:n]) < creep
    flowing = np.concatenate([np.tile(np.linspace(2.0, 0.0, eq.grid.cells_z), eq.grid.cells_y), np.full(n, 1.0)])
    monitor = SectionFluidityRunMonitor(eq, flowing)
    assert monitor.speed(flowing[:n]) == pytest.approx(2.0)
    rate = eq.rate(flowing)[:n] / eq.mass[:n]
    expected = centre_value(eq.grid, eq.grid.surface_values(rate.reshape(eq.grid.shape)))
    assert monitor.surface_acceleration(flowing[:n], 0.0) == pytest.approx(expected, rel=1e-14)


def test_a_pile_below_the_threshold_arrests_with_the_fluidity_s_note():
    """W* = 19 at 21.8° from rest (the local law flows there; the fluidity column's θc = 22.3°): the seed's fluidity
    decays, the run ends arrested, and the note says why in the non-local law's terms (not the regularisation's)."""
    # uε = 1e-7: a stopped pile's walls creep at a few uε, and the fluidity that creep needs stays (1e-3 of the seed's
    # at the section's default uε = 1e-5); the collapse by 1e5 below is the law's, seen when the walls' sign is sharp
    scene = Scene(name="below").with_overrides(
        model="section", rheology="nonlocal", width=19, angle=21.8, cells=16, cells_y=12, grid_depth=15, wall_eps=1e-7
    )
    result = simulate(scene)
    assert result.status == "arrested" and result.t_arrest > 0 and result.t_steady is None
    assert result.pde.steady.regime == "pile" and result.pde.steady.v_surf > 0
    assert result.final["max_fluidity"] < 1e-5 * result.g[0].max()
    assert result.summary()["thresholds"]["theta_c_deg"] > 21.8
    assert len(result.notes) == 1 and "below its flow threshold θc = 22.3°" in result.notes[0]
    assert "regularisation" not in result.notes[0]
