"""Fed heap: the experiment's control — a hopper feeds Q* = 31.5 into a W* = 57 channel closed by an end plate; the heap finds its own angle.

Physics (docs/model.md, "Feeding the heap"): the heap starts 1° below its steady
angle, at 24°, with the closed-form profile of that angle. It carries less than it
is fed (q ≈ 11 < 31.5), so the stored mass grows: the surface pivots about the lip
of the end plate, d(tan θ)/dt = 2 (Q_in − q)/L² with L = 2000 d, and the static bed
under the column (X = 1000 d from the lip) is buried at w = X d(tan θ)/dt. The
flux rises with the angle until q = Q_in: the steady state is the paper's, θ with
Q(θ, W) = Q* (eq. scaling), h and V_surf of eqs. htheta and formulv3. The approach is
exponential with the time L²/(2 dQ/dσ) ≈ 1.5·10³ (σ = tan θ).

Expected: status ``steady`` at t* ≈ 2.5·10⁴; θ = 25.0029° (within 1e-4°), h* = 26.24,
V_surf* = 2.947 (within 1e-4 of the closed form); mass error ~1e-13 of the fed mass.

Run time: about 0.5 s of solving (2–3 s with the run directory and plots).
"""

import sys

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_result, script

SCENE = Scene(name="fed_heap").with_overrides(width=57, feed=31.5, length=2000, initial_angle=24, t_end=1e5)


def main(**overrides):
    """Run SCENE with flat overrides (``feed=10``, ``length=1000``, …); returns the FedResult."""
    return simulate(SCENE.with_overrides(**overrides))


plot = plot_result


if __name__ == "__main__":
    sys.exit(script(__file__))
