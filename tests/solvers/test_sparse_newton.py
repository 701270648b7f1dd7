"""The sparse Newton matrix: its solves (SuperLU, banded LAPACK) agree; the banded one needs a banded ordering."""

import numpy as np
import pytest

from heaptransient.column.grid import DepthGrid
from heaptransient.solvers.sparse_newton import NewtonMatrix
from tests.fluidity.columns import heap, operator
from tests.section.sections import section


def test_banded_and_sparse_lu_solve_the_fluidity_system_alike():
    eq = heap(cells=60)
    y, _ = eq.steady_state()
    _, data = eq.operator.force_and_jacobian(y)
    rhs = np.random.default_rng(0).standard_normal(y.size)
    lu = NewtonMatrix(eq.operator, eq.mass, "lu").solve(0.3, data, rhs)
    banded = NewtonMatrix(eq.operator, eq.mass, "auto")
    assert banded.kind == "banded"
    x = banded.solve(0.3, data, rhs)
    a = NewtonMatrix(eq.operator, eq.mass, "lu").matrix(0.3, data)
    scale = np.abs(a).toarray() @ np.abs(x) + np.abs(rhs)
    assert np.max(np.abs(a @ x - rhs) / scale) < 1e-13  # a backward-stable solve, entry by entry
    assert np.max(np.abs(x - lu)) <= 1e-12 * np.max(np.abs(lu))  # rows span 12 decades: equilibrated, gbsv agrees


def test_the_bands_hold_every_entry_of_the_pattern():
    op = operator(DepthGrid(10.0, 9, "uniform"), 0.45)
    NewtonMatrix(op, np.ones(18), "banded")  # the pattern fits the declared (3, 3) bands
    op.bands = (2, 2)
    with pytest.raises(ValueError, match="wider"):
        NewtonMatrix(op, np.ones(18), "banded")


def test_banded_needs_a_banded_ordering():
    sec = section("coulomb")
    with pytest.raises(ValueError, match="banded ordering"):
        NewtonMatrix(sec.operator, sec.mass, "banded")
    assert NewtonMatrix(sec.operator, sec.mass, "auto").kind == "lu"
