"""The regularised schemes' two forms: the compiled twin takes the Python form's step, operation for operation."""

import numpy as np
import pytest

import heaptransient.solvers.fed  # noqa: F401  (registers "heap-fed")
import heaptransient.solvers.implicit  # noqa: F401  (registers "heap-implicit")
from heaptransient.column.fed_setup import build_pde
from heaptransient.column.model import HeapFlowPDE
from heaptransient.config.scene import Scene
from heaptransient.solvers import schemes
from heaptransient.solvers.controller import ColumnSolver
from heaptransient.solvers.fed import FedHeapSolver
from heaptransient.solvers.implicit import ImplicitHeapSolver
from heaptransient.solvers.schemes import STOPPED
from heaptransient.tools import interrupt


def _fixed():
    return HeapFlowPDE(Scene().with_overrides(cells=40, width=57, angle=25))


def _fed():
    return build_pde(Scene().with_overrides(cells=40, width=57, feed=31.5))


def _solver(kind, eq, method):
    """A solver whose column has run from rest to t = 2 (a flowing state; the fed surface moving)."""
    solver = (ImplicitHeapSolver if kind == "fixed" else FedHeapSolver)(eq, method=method)
    state = eq.make_state()
    solver.make_stepper(state, dt=1e-3)(state, 0.0, 2.0)
    return solver, eq.pack(state.data)


@pytest.mark.parametrize("kind", ["fixed", "fed"])
@pytest.mark.parametrize("method", ["trbdf2", "euler"])
@pytest.mark.parametrize("dt", [1e-3, 0.5, 40.0])
def test_the_compiled_twin_takes_the_python_step(kind, method, dt):
    eq = _fixed() if kind == "fixed" else _fed()
    solver, y0 = _solver(kind, eq, method)
    t = 2.0
    piece = eq.piece_of_step(t, t + dt)
    f0 = eq.rate(y0, t, piece)
    solver.info.update(newton_iterations=0, rhs_evaluations=0, jacobian_evaluations=0)
    python = solver.scheme.step(y0, f0, t, dt, piece)
    counts_python = (solver.info["newton_iterations"], solver.info["rhs_evaluations"])
    solver.info.update(newton_iterations=0, rhs_evaluations=0, jacobian_evaluations=0)
    fused = solver.scheme.fused(y0, f0, t, dt, piece)
    counts_fused = (solver.info["newton_iterations"], solver.info["rhs_evaluations"])
    assert python is not None and fused is not None
    # the BDF2 stage starts where the trapezoidal one ended (same column; the fed one's feed is constant):
    # one F and J fewer
    saved = 1 if method == "trbdf2" else 0
    assert counts_fused == (counts_python[0], counts_python[1] - saved) and counts_python[0] > 0
    np.testing.assert_array_equal(fused[0], python[0])  # the same Newton iterates, bit for bit
    np.testing.assert_array_equal(fused[1], python[1])
    assert fused[2] == pytest.approx(python[2], rel=1e-13, abs=1e-300)  # the error norm sums in another order


def test_the_controller_takes_the_compiled_form_only_on_its_own_linear_algebra():
    class OwnNewton(ImplicitHeapSolver):
        name = ""

        def _newton(self, *args, **kwargs):
            return ColumnSolver._newton(self, *args, **kwargs)

    eq = _fixed()
    assert ImplicitHeapSolver(eq)._fused
    assert not OwnNewton(eq)._fused


def test_a_stop_request_between_the_compiled_stages_drops_the_step(monkeypatch):
    eq = _fixed()
    solver, y0 = _solver("fixed", eq, "trbdf2")
    monkeypatch.setattr(schemes, "SPLIT_ABOVE", 0)  # a large column: the stages are two calls
    monkeypatch.setattr(interrupt, "requested", True)
    assert solver.scheme.fused(y0, eq.rate(y0, 2.0), 2.0, 0.1, None) is STOPPED


@pytest.mark.parametrize("kind", ["fixed", "fed"])
@pytest.mark.parametrize("dt", [1e-3, 0.5, 40.0])
def test_the_one_call_step_is_the_two_call_step(monkeypatch, kind, dt):
    """Below SPLIT_ABOVE both TR-BDF2 stages run in one compiled call: the same step, bit for bit, the same counts."""
    steps = {}
    for split in (0, schemes.SPLIT_ABOVE):
        eq = _fixed() if kind == "fixed" else _fed()
        solver, y0 = _solver(kind, eq, "trbdf2")
        t = 2.0
        piece = eq.piece_of_step(t, t + dt)
        monkeypatch.setattr(schemes, "SPLIT_ABOVE", split)
        solver.info.update(newton_iterations=0, rhs_evaluations=0, jacobian_evaluations=0)
        out = solver.scheme.fused(y0, eq.rate(y0, t, piece), t, dt, piece)
        assert out is not None
        counts = tuple(solver.info[k] for k in ("newton_iterations", "rhs_evaluations", "jacobian_evaluations"))
        steps[split] = (out, counts)
    (one, counts_one), (two, counts_two) = steps[schemes.SPLIT_ABOVE], steps[0]
    assert counts_one == counts_two and counts_one[0] > 0
    np.testing.assert_array_equal(one[0], two[0])
    np.testing.assert_array_equal(one[1], two[1])
    assert one[2] == two[2]


def test_a_whole_run_is_the_same_by_either_form():
    """Steps, Newton iterations and the final state of a relaxation from rest, compiled against Python."""
    runs = {}
    for fused in (True, False):
        eq = _fixed()
        state = eq.make_state()
        solver = ImplicitHeapSolver(eq)
        solver._fused = fused
        stepper = solver.make_stepper(state, dt=1e-3)
        stepper(state, 0.0, 200.0)
        runs[fused] = (solver.info["steps"], solver.info["newton_iterations"], state.data.copy())
    assert runs[True][:2] == runs[False][:2]
    # each step is the same to the last bit but for the error norm (summed in another order, 1e-16):
    # over ~90 adaptive steps that round-off feeds back through the step sizes to ~1e-10
    np.testing.assert_allclose(runs[True][2], runs[False][2], rtol=1e-9, atol=0)


@pytest.mark.parametrize("kind", ["fixed", "fed"])
@pytest.mark.parametrize("method", ["trbdf2", "euler"])
def test_a_step_that_starts_where_the_last_ended_reuses_its_f_and_j_to_the_last_bit(kind, method, monkeypatch):
    """The F and J a step ended with are the next step's first evaluation (ColumnSolver.jacobian_holds): the same
    states and Newton iterations as evaluating them again, one F and one J fewer per step (a rejected or failed
    step evaluates anew: the spin-up from rest below rejects steps). A fed column too, its feed constant."""

    def run(reuse):
        eq = _fixed() if kind == "fixed" else _fed()
        solver = (ImplicitHeapSolver if kind == "fixed" else FedHeapSolver)(eq, method=method)
        if not reuse:
            monkeypatch.setattr(solver, "jacobian_holds", lambda system, y, q_in=0.0: False)
        state = eq.make_state()
        solver.make_stepper(state, dt=1e-3)(state, 0.0, 50.0)
        return eq.pack(state.data), dict(solver.info)

    u_new, new = run(True)
    u_old, old = run(False)
    np.testing.assert_array_equal(u_new, u_old)
    assert (new["steps"], new["rejected"], new["newton_iterations"]) == (
        old["steps"],
        old["rejected"],
        old["newton_iterations"],
    )
    assert old["rejected"] + old["newton_failures"] > 0  # the run has steps that must evaluate anew
    saved = old["jacobian_evaluations"] - new["jacobian_evaluations"]
    assert saved == old["rhs_evaluations"] - new["rhs_evaluations"]
    # every accepted step after the first hands its F and J on; a rejection or a failure breaks the chain
    assert new["steps"] - 1 - old["rejected"] - old["newton_failures"] <= saved <= new["steps"] - 1


@pytest.mark.parametrize("kind", ["fixed", "fed"])
@pytest.mark.parametrize("scale", [1e-3, 0.5, 40.0])
def test_the_filtered_error_is_the_dense_solve_of_the_newton_matrix_at_the_steps_end(kind, scale):
    """The filter (M − hJ)⁻¹ raw by the compiled Thomas sweep, against numpy's dense solve (then the RMS on the scales)."""
    eq = _fixed() if kind == "fixed" else _fed()
    solver, y1 = _solver(kind, eq, "trbdf2")
    n, m = eq.cells, y1.size
    _, jac = eq.rate_and_jacobian(y1, 2.0)
    if kind == "fixed":
        tri, parts, kappa, weights = jac, (np.empty(0), np.empty(0)), 0.0, np.empty(0)
        dense = np.diag(jac[1]) + np.diag(jac[0, 1:], 1) + np.diag(jac[2, :-1], -1)
    else:
        tri, parts, kappa, weights = jac.tri, (jac.a, jac.c), jac.kappa, jac.weights
        dense = jac.dense()
    raw = np.random.default_rng(5).standard_normal(m) * 1e-4
    base = eq.error_scale(y1, None, solver.atol, 0.0)
    y0 = 0.9 * y1
    status, err = schemes._filtered_norm(
        eq.mass, scale, np.ascontiguousarray(tri), parts, kappa, weights, raw, base, solver.rtol, y0, y1,
        np.empty(5 * n),
    )  # fmt: skip
    filtered = np.linalg.solve(np.diag(eq.mass) - scale * dense, raw)
    sc = eq.error_scale(y0, y1, solver.atol, solver.rtol)
    controlled = n if kind == "fixed" else n + 1  # the outflux A is not error-controlled
    expected = np.sqrt(np.mean((filtered[:controlled] / sc[:controlled]) ** 2))
    assert status == schemes.OK and err == pytest.approx(expected, rel=1e-10)
