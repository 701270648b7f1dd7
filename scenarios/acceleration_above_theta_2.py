"""Acceleration above θ2: W* = 57 at θ = θ2 + 2° = 34.76°, where no steady state exists.

Physics: μ(I) never exceeds μ2, so near the free surface — down to the depth
W (tan θ − μ2)/μw = 15.7 d where the wall friction makes up the difference —
friction cannot balance gravity and the layer accelerates without bound (§4.2;
the largest steady flux is Q_max, eq. Qmax). The simulator predicts this from the
scene (regime ``accelerating``), detects it in the transient (a surface
acceleration that stays near cos θ (tan θ − μ2) instead of decaying) and stays
finite while the velocity grows.

Expected: status ``accelerating`` well before t_end = 300, accel_depth = 15.7,
a surface acceleration above cos θ (tan θ − μ2) = 0.0415 (measured ≈ 0.12);
finite velocities throughout.

Run time: about 1.2 s of solving.
"""

import sys

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_result, script

THETA_2 = Scene().material.theta_2_deg

SCENE = Scene(name="acceleration_above_theta_2").with_overrides(width=57, angle=THETA_2 + 2.0, t_end=300)


def main(**overrides):
    """Run SCENE with flat overrides; returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


plot = plot_result


if __name__ == "__main__":
    sys.exit(script(__file__))
