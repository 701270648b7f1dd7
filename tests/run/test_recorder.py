"""The one recorder (heaptransient.run.recorder): blocks diagnosed as each state alone, the state before its row."""

import numpy as np
import pytest
from pde import MemoryStorage

from heaptransient import Scene
from heaptransient.column.model import HeapFlowPDE
from heaptransient.run import diagnostics as diag
from heaptransient.run.fed_simulation import FedRecorder, prepare
from heaptransient.run.recorder import FixedRecorder

SCENE = Scene().with_overrides(cells=24)


def _states(eq, count=5):
    base = eq.make_state().data
    return [(0.5 * k, base * (1.0 + 0.1 * k)) for k in range(count)]


@pytest.mark.parametrize("block_values", [24, 48, 1 << 16])  # a row a block, two rows, all rows at once
def test_a_fixed_recorder_gives_the_diagnostics_of_each_state_alone_and_stores_every_state(block_values):
    eq = HeapFlowPDE(SCENE)
    storage = MemoryStorage()
    recorder = FixedRecorder(eq, 1.0, storage, block_values=block_values)
    recorder.initialize(eq.make_state())
    states = _states(eq)
    for t, u in states:
        recorder.record(eq, u, t)
    recorder.finalize()
    times, series = recorder.arrays()
    np.testing.assert_array_equal(times, [t for t, _ in states])
    for i, (t, u) in enumerate(states):
        alone = diag.diagnose(eq, u, t)
        for key in diag.FIELDS:
            assert series[key][i] == pytest.approx(alone[key], rel=1e-12, abs=1e-15), key
        np.testing.assert_array_equal(storage.data[i], u)
    assert len(storage) == len(states) and recorder.profiles == []  # profiles are read back from the storage


def test_a_fed_recorder_stores_a_state_before_its_row_once_per_time_and_zero_below_the_layer():
    scene = Scene().with_overrides(width=57, feed=31.5, length=1000, initial_angle=24.5, cells=30)
    _, eq, out_grid = prepare(scene)
    storage = MemoryStorage()
    seen = []
    recorder = FedRecorder(out_grid, 1.0, storage, on_record=lambda t, values, **flags: seen.append((t, len(storage))))
    u = eq.make_state().data
    recorder.record(eq, u, 0.0)
    recorder.record(eq, u, 0.0)  # the same time again: not a second row
    recorder.record(eq, 0.5 * u, 1.0, phase_change=True)
    assert seen == [(0.0, 1), (1.0, 2)]  # each row written after its state
    times, series = recorder.arrays()
    np.testing.assert_array_equal(times, [0.0, 1.0])
    assert series["v_surf"][1] == pytest.approx(0.5 * series["v_surf"][0], rel=1e-12)
    bottom = eq.geometry.scale(eq.surface)[0] * eq.grid.depth
    profile = recorder.profiles[0]
    assert np.all(profile[out_grid.centres >= bottom] == 0.0)
    np.testing.assert_array_equal(storage.data[1], recorder.profiles[1])
    recorder.close()


# a ramp onto an incline: a plane phase, nucleation, a pile phase (each state diagnosed on its own column)
PLANE_TO_PILE = dict(
    width=57, incline=25, feed=25, feed_to=38, feed_duration=4e5, length=1000, initial="steady", t_end=6e5, cells=60
)


def test_a_fed_recorder_without_rows_to_report_diagnoses_in_blocks_the_values_of_each_state_alone():
    from heaptransient import simulate

    scene = Scene().with_overrides(**PLANE_TO_PILE)
    _, _, out_grid = prepare(scene)
    assert FedRecorder(out_grid, 1.0).block > 1 and FedRecorder(out_grid, 1.0, on_record=print).block == 1
    rows = []
    one_by_one = simulate(scene, on_record=lambda t, values: rows.append((t, values)))
    blocks = simulate(scene)
    assert [p["kind"] for p in blocks.phases] == ["plane", "pile"]
    np.testing.assert_array_equal(blocks.times, one_by_one.times)
    assert [t for t, _ in rows] == list(one_by_one.times)
    for key, values in one_by_one.diagnostics.items():
        np.testing.assert_array_equal(blocks.diagnostics[key], values, err_msg=key)
        assert [row[key] for _, row in rows] == list(values), key  # the rows reported are the values kept


def test_a_fed_states_residual_is_the_one_the_solver_recorded_for_its_step_and_the_states_own():
    from heaptransient import simulate

    result = simulate(Scene().with_overrides(width=57, feed=31.5, length=1000, initial_angle=24.5, cells=40, t_end=50))
    state = result.pde.solver_state  # where the last step ended: the last stored time
    assert state["t"] == result.times[-1]
    again = result.pde.residual(state["y"], state["t"])  # the compiled force of that state, evaluated anew
    assert result.diagnostics["residual"][-1] == pytest.approx(again, rel=1e-9)
    assert result.diagnostics["residual"][-1] == result.solver_info["history_residual"][-1]


HEAP = dict(width=57, feed=31.5, length=1000, initial_angle=24.5, cells=30)


@pytest.mark.parametrize("overrides", [HEAP, PLANE_TO_PILE])
def test_a_fed_profile_is_the_state_interpolated_onto_the_output_depths_to_the_last_bit(overrides):
    """A heap's profile on its own grid is u itself; a plane's (ℓ = H) the interpolation in z, zero below the layer."""
    _, eq, out_grid = prepare(Scene().with_overrides(**overrides))
    recorder = FedRecorder(out_grid, 1.0)
    u = 1.0 + eq.make_state().data
    ell = eq.geometry.scale(eq.surface)[0]
    z = np.r_[ell * eq.grid.centres, ell * eq.grid.depth]
    ref = np.interp(out_grid.centres, z, np.r_[u, 0.0], right=0.0)
    np.testing.assert_array_equal(recorder.profile(eq, u), ref)
    assert (ell == 1.0) == (eq.grid is out_grid)  # the two cases: a heap on the output grid, a plane beneath it
    if ell != 1.0:
        assert np.all(ref[out_grid.centres > ell * eq.grid.depth] == 0.0) and np.any(ref == 0.0)


def test_a_fed_state_the_solver_reached_is_recorded_as_the_solvers_own_state_vector(monkeypatch):
    """At a stored time a step ended at, the recorder takes the solver's y (not u packed again: l*(v/l) may differ
    from v in the last bit on a plane); at the initial state, u packed with the surface unknowns."""
    from heaptransient import simulate

    seen = []
    measure = FedRecorder.measure

    def watched(self, eq, u, t):
        out = measure(self, eq, u, t)
        reached = eq.solver_state
        solver_y = None if reached is None or reached["t"] != t else np.array(reached["y"])
        seen.append((t, out[1], solver_y, eq.pack(u)))
        return out

    monkeypatch.setattr(FedRecorder, "measure", watched)
    result = simulate(Scene().with_overrides(**{**PLANE_TO_PILE, "t_end": 2e3}))
    assert result.phases[0]["kind"] == "plane" and len(seen) == len(result.times)
    assert seen[0][2] is None
    np.testing.assert_array_equal(seen[0][1], seen[0][3])  # the initial state: u packed
    reached = [(y, solver_y) for _, y, solver_y, _ in seen[1:]]
    assert reached and all(solver_y is not None for _, solver_y in reached)
    for y, solver_y in reached:
        np.testing.assert_array_equal(y, solver_y)
