"""``heap-section``: the column's schemes and step controller on the section; the width-independent limit."""

import numpy as np
import pytest

import heaptransient.solvers.implicit  # noqa: F401  (registers heap-implicit)
from heaptransient.column.model import HeapFlowPDE
from heaptransient.config.scene import Scene
from heaptransient.section import SectionGrid, SectionPDE, SectionSolver


def _column_and_section(symmetric, initial, method, wall="coulomb"):
    scene = Scene().with_overrides(width=None, angle=24.0, bottom=12.0, cells=30, eps=1e-3)
    col = HeapFlowPDE(scene)
    grid = SectionGrid(col.grid, 10.0, 4, wall=wall, symmetric=symmetric, grading=0.2)
    sec = SectionPDE(
        grid, scene.material, col.tan_theta, eps=scene.numerics.eps, mu_w=0.0, velocity_scale=col.velocity_scale
    )
    u0 = initial * col.closed_form()
    return col, sec, u0


@pytest.mark.parametrize(("symmetric", "initial", "method"), [(False, 0.0, "trbdf2"), (True, 1.6, "euler")])
def test_frictionless_walls_give_the_column(symmetric, initial, method):
    """μw = 0, rigid bottom: from a y-uniform start the section stays uniform and is the column, step for step."""
    col, sec, u0 = _column_and_section(symmetric, initial, method)
    kwargs = {"dt": 1e-3, "tracker": None, "ret_info": True, "method": method}
    end_c, info_c = col.solve(col.make_state(u0), t_range=4.0, solver="heap-implicit", **kwargs)
    end_s, info_s = sec.solve(sec.make_state(np.tile(u0, (4, 1))), t_range=4.0, solver="heap-section", **kwargs)
    for key in ("steps", "rejected", "newton_iterations"):
        assert info_s["solver"][key] == info_c["solver"][key], key
    assert np.abs(end_s.data - end_c.data[None, :]).max() <= 1e-10 * np.abs(end_c.data).max()
    assert np.abs(end_c.data).max() > 0.1  # it flows


@pytest.mark.parametrize("linear", ["lu", "amg"])
def test_newton_matrix_solves(linear):
    """Both linear solves give (M − hJ)⁻¹ b to round-off on a flowing state (against a dense solve)."""
    _, sec, _ = _column_and_section(False, 0.0, "trbdf2", wall="noslip")
    u = np.outer(np.sin(np.pi * sec.grid.y_centres / 10.0), 1.0 - sec.grid.depth.centres / 12.0).ravel()
    _, data = sec.operator.force_and_jacobian(u)
    solver = SectionSolver(sec, linear=linear)
    b = np.random.default_rng(0).standard_normal(sec.cells)
    x = solver.solve_newton_matrix(data, 0.05, b)
    dense = np.diag(sec.mass) - 0.05 * sec.operator.jacobian_matrix(data).toarray()
    np.testing.assert_allclose(dense @ x, b, rtol=0, atol=1e-9 * np.abs(b).max())


def test_solver_refuses_a_column():
    col = HeapFlowPDE(Scene().with_overrides(cells=10))
    with pytest.raises(TypeError, match="heap-section"):
        SectionSolver(col)


def test_exact_yield_is_refused_with_a_reason():
    _, sec, _ = _column_and_section(False, 0.0, "trbdf2")
    with pytest.raises(NotImplementedError, match="heap-section"):
        sec.yield_problem()


def test_chord_newton_steps_to_the_same_flow():
    """The chord Newton (factorisation kept while h is unchanged) solves the same stages: equal to the tolerance."""
    _, sec, _ = _column_and_section(True, 0.0, "trbdf2", wall="noslip")
    kwargs = {"dt": 1e-3, "tracker": None, "ret_info": True, "rtol": 1e-6, "atol": 1e-6}
    exact, info_e = sec.solve(sec.make_state(), t_range=3.0, solver="heap-section", **kwargs)
    chord, info_c = sec.solve(sec.make_state(), t_range=3.0, solver="heap-section", newton="chord", **kwargs)
    assert np.abs(chord.data - exact.data).max() <= 1e-5 * np.abs(exact.data).max()
    assert info_c["solver"]["steps"] <= 1.2 * info_e["solver"]["steps"]


def test_unknown_newton_is_refused():
    _, sec, _ = _column_and_section(False, 0.0, "trbdf2")
    with pytest.raises(ValueError, match="newton"):
        SectionSolver(sec, newton="broyden")
