"""Plane to pile (§6.2, figs. 16–17): a rough incline at θ_b = 25°, W* = 57, fed with a slow ramp Q* 25 → 38 across Q(θ_b, W) = 31.42.

Physics (docs/model.md, "Feeding the heap"): without an end plate the surface stays
parallel to the bottom while the whole layer flows, and the depth H(t) follows the
stored mass, dH/dt = (Q_in − q)/L (L = 1000 d), on a grid stretched with H. A plane
flow carries at most the flux of a pile at θ_b, reached when H = h(θ_b) = 26.23:
the feed ramps from 25 to 38 over t* = 4·10⁵, and once it exceeds 31.42 the layer
cannot keep up; the stress ratio |τ|/P on the bottom falls to μs and a static layer
nucleates. The run reports that moment and the feed then, and carries on as a pile
growing on the incline: its surface pivots about the downstream end and steepens
above θ_b until it carries the feed, at θ(38) = 25.211°. The feed at nucleation
exceeds Q(θ_b, W) by a lag that a slow passage through a saddle-node explains
(q(H) ≈ Q_b − k (h − H)² near h): it shrinks like (ramp rate)^(2/3).

Expected: nucleation at t* ≈ 2.04·10⁵ with Q_in = 31.63, 0.7 % above Q(θ_b, W);
then status ``steady`` at t* ≈ 4.1·10⁵, θ = 25.211° (pile; within 1e-4° of the
closed form); mass error ~1e-14.

Run time: about 1 s of solving.
"""

import sys

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_result, script

SCENE = Scene(name="fed_plane_to_pile").with_overrides(
    width=57, incline=25, feed=25, feed_to=38, feed_duration=4e5, length=1000, initial="steady", t_end=6e5
)


def main(**overrides):
    """Run SCENE with flat overrides; returns the FedResult (``result.nucleation`` holds the transition)."""
    return simulate(SCENE.with_overrides(**overrides))


plot = plot_result


if __name__ == "__main__":
    sys.exit(script(__file__))
