"""The deepest crossing of a level: exact on linear profiles, the edge cases of no crossing and the last point."""

import numpy as np

from heaptransient.tools.crossings import deepest_crossing


def test_a_linear_profile_crosses_where_the_line_does():
    x = np.array([0.0, 0.5, 1.5, 3.0, 4.0])
    rows = np.array([2.0 - x, 3.0 - 0.5 * x])  # reach 0.7 at x = 1.3 and 4.6 (past the last point)
    out = deepest_crossing(x, rows, [0.7, 0.7])
    assert abs(out[0] - 1.3) < 1e-15
    assert out[1] == 4.0  # still at or above the level at the last point: the last position


def test_the_deepest_of_several_crossings_and_a_row_that_never_reaches():
    x = np.linspace(0.0, 4.0, 9)
    bump = np.where(np.abs(x - 3.0) < 0.6, 1.0, 0.0)  # above 0.5 at x = 2.5, 3.0, 3.5 only
    low = np.full(9, 0.1)
    out = deepest_crossing(x, np.array([bump, low]), 0.5)
    assert out[0] == 3.5 + 0.5 * 0.5 and out[1] == 0.0
