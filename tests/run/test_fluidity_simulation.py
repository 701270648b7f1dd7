"""A ``rheology=nonlocal`` scene through :func:`heaptransient.simulate`: statuses, the steady state, the summary."""

import math

import numpy as np
import pytest

from heaptransient import Scene, simulate
from heaptransient.fluidity.heap import HeapFluidityPDE
from heaptransient.theory.fluidity import FluidityLaw, stopping_thickness

HEAP = Scene(name="nl").with_overrides(rheology="nonlocal", width=57, angle=25, cells=80)


@pytest.fixture(scope="module")
def heap_run():
    return simulate(HEAP)


def test_a_heap_from_rest_is_steady_at_the_steady_state(heap_run):
    eq = HeapFluidityPDE(HEAP)
    y, _ = eq.steady_state()
    assert heap_run.status == "steady" and heap_run.t_steady is not None
    assert abs(heap_run.final["v_surf"] / eq.surface_velocity(y) - 1.0) < 1e-4
    assert abs(heap_run.final["q"] / eq.flux(y) - 1.0) < 1e-4
    assert heap_run.u.shape == heap_run.g.shape == (heap_run.times.size, 80)


def test_the_steady_energy_budget_closes(heap_run):
    """Gravity power = bulk + wall dissipation in the steady state (to its residual)."""
    fin = heap_run.final
    assert abs(fin["dissipation"] / fin["gravity_power"] - 1.0) < 1e-5


def test_the_summary_carries_the_non_local_keys(heap_run):
    s = heap_run.summary()
    assert s["rheology"]["law"] == "nonlocal" and s["theta_source"] == "drive.angle"
    assert s["surface_shear_rate"] > 0 and 0 < s["creep_length"] < 10
    assert s["thresholds"]["theta_c_deg"] < 25.0  # the heap flows: above the model's threshold
    assert set(s["errors"]) == {"v_surf", "q", "h"}


@pytest.mark.parametrize(("factor", "status"), [(0.98, "arrested"), (1.02, "steady")])
def test_a_layer_on_an_incline_stops_below_h_stop_and_flows_above(factor, status):
    """No walls, a rigid bottom: the model's own stopping thickness decides (tests/fluidity for the 1 % floor)."""
    tan = math.tan(math.radians(25.0))
    law = FluidityLaw.from_material(Scene().material, Scene().rheology.a)
    h = stopping_thickness(tan, law)
    scene = Scene(name="incline").with_overrides(
        rheology="nonlocal", width=math.inf, angle=25.0, cells=32, bottom=factor * h, fluidity_seed=1e-4, t_end=20000.0
    )
    result = simulate(scene)
    assert result.status == status
    if status == "arrested":
        assert result.t_arrest is not None and result.t_arrest > 0
        assert np.max(result.g[-1]) < 1e-4
        assert "not thicker than its h_stop = 2.595" in result.notes[-1]


def test_steady_runs_from_rest_do_not_depend_on_t0():
    """t0 = 0.1 and 10 only change how fast the heap gets there: the steady V_surf and q equal the steady solve's to 1e-8."""
    scene = HEAP.with_overrides(cells=60, steady_tol=1e-11, t_end=1e6)
    eq = HeapFluidityPDE(scene)
    y, _ = eq.steady_state(tol=1e-12)
    t_steady = []
    for t0 in (0.1, 10.0):
        result = simulate(scene.with_overrides(t0=t0))
        assert result.status == "steady"
        assert abs(result.final["v_surf"] / eq.surface_velocity(y) - 1.0) < 1e-8
        assert abs(result.final["q"] / eq.flux(y) - 1.0) < 1e-8
        t_steady.append(result.t_steady)
    assert t_steady[1] > 2 * t_steady[0]  # the fluidity's time scale sets how fast, not where


def test_a_pile_below_the_threshold_arrests_from_rest_on_a_coarse_grid():
    """W* = 57 at 21.44° (below the model's θc = 21.58°), 80 cells: arrested (it failed at t = 0 when the
    absolute error scale was 1e-16 V: every u = 0 at the start)."""
    result = simulate(Scene(name="below").with_overrides(rheology="nonlocal", width=57, angle=21.4428, cells=80))
    assert result.status == "arrested" and result.t_arrest > 0
    assert result.summary()["thresholds"]["theta_c_deg"] > 21.4428
    # the reason is the model's threshold, not the local law's regularisation hiding a flow
    assert len(result.notes) == 1 and "below its flow threshold θc = 21.58°" in result.notes[0]
    assert "regularisation" not in result.notes[0]


def test_the_arrest_is_judged_by_the_flow_the_fluidity_allows():
    """A pile whose g has collapsed creeps only by the walls' regularisation (a few uε): arrested by
    min(max|u|, μ2 D max g₊), not by max|u| alone; a flowing state keeps its max|u|."""
    from heaptransient.run.fluidity_simulation import FluidityRunMonitor

    eq = HeapFluidityPDE(HEAP)
    n = eq.grid.cells
    creep = eq.creep_velocity
    stopped = np.concatenate([np.full(n, 5.0 * creep), np.full(n, 1e-15)])
    monitor = FluidityRunMonitor(eq, stopped)
    assert monitor.speed(stopped[:n]) < creep < 5.0 * creep
    flowing = np.concatenate([np.linspace(2.0, 0.0, n), np.full(n, 0.1)])
    monitor = FluidityRunMonitor(eq, flowing)
    assert monitor.speed(flowing[:n]) == pytest.approx(2.0)


def test_a_thin_walled_layer_on_a_rigid_bottom_arrests_above_the_heaps_threshold_for_its_thickness():
    """W* = 57, a 3 d layer on a rigid bottom at 23° (above the deep pile's θc = 21.58°, below what an
    incline without walls needs: h_stop = ½πA/√(tan θ − μs) = 3.65 d for these ends): arrested, and the
    note gives the thickness as the reason — not a "θ below θc" that the numbers contradict."""
    result = simulate(Scene(name="thin").with_overrides(rheology="nonlocal", width=57, bottom=3, angle=23, cells=40))
    assert result.status == "arrested"
    assert result.summary()["thresholds"]["theta_c_deg"] < 23.0
    note = result.notes[-1]
    assert "too thin to flow at θ = 23°" in note and "above the deep pile's threshold θc = 21.58°" in note
    assert "below its flow threshold" not in note
