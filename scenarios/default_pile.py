"""Default pile: W* = 57 fed at Q* = 31.5 (θ ≈ 25.00°), glass beads, from rest to the paper's steady state.

Physics: a semi-infinite pile between smooth side walls 57 grain diameters apart,
the surface held at the angle whose steady flux is Q* = 31.5 (eq. scaling). The
layer starts at rest; gravity shears it from the surface down, the yield depth
deepens to h = W (tan θ − μs)/μw (eq. htheta) and the profile relaxes onto the
closed form V(z) (appendix B, eq. formulv3).

Expected: status ``steady`` near t* ≈ 1000; V_surf* = 2.947, q* = 31.5,
h* = 26.25, each within 1e-4 of the closed form.

Run time: about 0.3 s of solving (1–3 s with the run directory and plots).
"""

import sys

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_result, script

SCENE = Scene(name="default_pile").with_overrides(width=57, flux=31.5, initial="rest")


def main(**overrides):
    """Run SCENE with flat overrides (``width=19``, ``flux=1``, …); returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


plot = plot_result


if __name__ == "__main__":
    sys.exit(script(__file__))
