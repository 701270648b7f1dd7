"""Fed above Q_max: a W* = 19 heap fed at Q* = 300 > Q_max = 201.7 steepens past θ2 and its surface layer accelerates.

Physics (eq. Qmax): the largest flux a steady flow carries on a pile between walls
W* = 19 apart is Q_max = 201.7, at θ2 = 32.76°. Fed more than that the heap keeps
steepening; past θ2 the layer above W (tan θ − μ2)/μw has no balance and
accelerates. The angle settles a little above θ2 (33.2°) where the thin, ever faster
surface layer carries the feed, while V_surf grows without bound.

Expected: status ``accelerating``; θ passes θ2 at t* ≈ 4·10² (``t_accel``); V_surf
keeps growing (≈ 45 at t* = 10³, ≈ 175 at t* = 2·10⁴); mass error ~1e-14.

Run time: about 1 s of solving.
"""

import sys

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_result, script

SCENE = Scene(name="fed_above_q_max").with_overrides(width=19, feed=300, initial_angle=30, length=1000, t_end=2e4)


def main(**overrides):
    """Run SCENE with flat overrides; returns the FedResult."""
    return simulate(SCENE.with_overrides(**overrides))


plot = plot_result


if __name__ == "__main__":
    sys.exit(script(__file__))
