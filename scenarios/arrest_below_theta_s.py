"""Spin-down and arrest below θs: the steady flow at 25° (W* = 57) with the surface lowered to 20° < θs = 20.9°.

Physics: the initial profile is the closed-form steady profile at 25°
(``initial_angle=25``); at t = 0 the surface angle drops to 20°. Below θs = atan μs
no depth can be sheared steadily: gravity φ sin θ is smaller than the least
friction μs φ cos θ the grains can offer, so the layer decelerates everywhere and
the kinetic energy decays monotonically until the flow stops. The pile has no
flowing layer to size its grid from, so the grid depth is given
(``grid_depth=40``, below the 26 d deep initial layer).

Expected: status ``arrested`` at t* ≈ 35.26 (the crossing of peak|u| below the creep velocity, located inside the step); the final velocity below 1e-4 of the
initial one; the closed-form regime ``arrested``.

Run time: about 3 s of solving (the creeping static bed takes many small steps).
"""

import sys

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_result, script

SCENE = Scene(name="arrest_below_theta_s").with_overrides(
    width=57, angle=20, initial_angle=25, grid_depth=40, t_end=2000
)


def main(**overrides):
    """Run SCENE with flat overrides; returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


plot = plot_result


if __name__ == "__main__":
    sys.exit(script(__file__))
