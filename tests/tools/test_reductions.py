"""The compiled reductions equal their numpy forms (to the round-off of the summation order)."""

import numpy as np
import pytest

from heaptransient.tools.reductions import peak, weighted_squares


@pytest.mark.parametrize("size", [1, 7, 200, 4097])
def test_weighted_squares_is_the_weighted_sum_of_squares(size):
    rng = np.random.default_rng(size)
    values, weights = rng.normal(size=size + 2), rng.uniform(0.1, 10.0, size=size)
    # only the first weights.size values count (a moving column's state has two surface unknowns after them)
    expected = float(np.dot(values[:size] ** 2, weights))
    assert weighted_squares(values, weights) == pytest.approx(expected, rel=1e-13)


def test_weighted_squares_of_nothing_is_zero():
    assert weighted_squares(np.ones(3), np.empty(0)) == 0.0


@pytest.mark.parametrize("shape", [(5,), (3, 4), (2, 3, 2)])
def test_peak_is_the_largest_magnitude(shape):
    u = np.random.default_rng(1).normal(size=shape)
    assert peak(u) == np.max(np.abs(u))
    assert peak(-np.abs(u)) == np.max(np.abs(u))  # all negative: the minimum decides
