"""benchmarks/fluidity_threshold.py: the non-local heap's flow threshold against Airy's prediction.

The truth is :func:`heaptransient.theory.fluidity.heap_threshold` (the marginal Airy mode of the
static heap, exact for the linear variant in a deep pile); f = (tan θ − μs)/(tan θ_c^Airy − μs).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

import fluidity_threshold as ft  # noqa: E402  (benchmarks/ is not a package)


@pytest.mark.parametrize("width", [19.0, 570.0])
def test_steady_threshold_converges_to_airys_at_second_order(width):
    """The flowing branch's V_surf extrapolated to 0: f_c − 1 = 6.1e-4, 1.5e-4, 3.8e-5 on 100, 200, 400 cells."""
    offsets = np.array([ft.steady_threshold(width, cells=n) - 1.0 for n in (100, 200, 400)])
    orders = np.log2(np.abs(offsets[:-1] / offsets[1:]))
    assert np.all(orders > 1.8), (offsets, orders)
    assert abs(offsets[-1]) < 1e-4


@pytest.mark.slow
@pytest.mark.parametrize("width", [19.0, 570.0])
def test_transient_threshold_is_airys_to_half_a_percent(width):
    """Piles from rest 0.5 % below the Airy threshold (in tan θ − μs, hence in h_c = z0) stop, 0.5 % above flow.

    The bracket the numerics allow is much tighter (the steady threshold is 1.5e-4 above Airy's on 200
    cells), but a run at |f − 1| = δ decides only after ~10/(δ (tan θ_c − μs)) time units: ±0.5 % keeps
    these four runs at 10–40 s.
    """
    below, above = ft.run(width, 0.995), ft.run(width, 1.005)
    assert below.outcome == "stops", below
    assert above.outcome == "flows", above
