"""Crossings of a level: exact on linear profiles, the edge cases of no crossing and the last point; the deepest
and the first fall differ where a profile comes back above the level (the fluidity law's deep regularised bed)."""

import numpy as np

from heaptransient.tools.crossings import deepest_crossing, first_fall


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


def test_the_first_fall_is_the_shallowest_and_ignores_a_return_above_the_level():
    x = np.linspace(0.0, 8.0, 17)
    dip = 1.0 - 0.25 * x + np.where(x > 5.0, 0.6 * (x - 5.0), 0.0)  # falls to 0.5 at x = 2, back above from x ≈ 7.1
    never = np.full(17, 0.9)
    from_top = np.full(17, 0.1)
    out = first_fall(x, np.array([dip, never, from_top]), 0.5)
    assert abs(out[0] - 2.0) < 1e-15
    assert out[1] == 8.0 and out[2] == 0.0  # never below: the last position; below from the first: 0
    assert deepest_crossing(x, dip[None, :], 0.5)[0] == 8.0  # the deepest one follows the return to the bottom
    monotone = 1.0 - 0.25 * x
    assert first_fall(x, monotone[None, :], 0.5)[0] == deepest_crossing(x, monotone[None, :], 0.5)[0]
