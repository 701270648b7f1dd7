"""Relaxation from rest: a wide channel (W* = 283, Q* = 31.5) set flowing from rest, stored at even times.

Physics: at t = 0 the pile is at rest with its surface at the steady angle
(θ ≈ 22.3°). Gravity first accelerates a thin surface layer; the shear front
then penetrates the static bed while the wall friction, growing with depth,
slows its advance, and the yield depth approaches h = W (tan θ − μs)/μw from
above the bed. The last stage is an exponential approach to the steady profile
whose slowest rate is set by the deep, weakly sheared part of the layer.
States are stored every t* = 20 (``t_store``) so the animation runs at an even
pace (``--animate``).

Expected: status ``steady`` at t* ≈ 1.6·10³; V_surf*, q*, h* within 1e-4 of the
closed form (V_surf* = 1.746, h* = 42.7).

Run time: about 0.5 s of solving; 1–2 s more for the plots, ~5 s for the animation.
"""

import sys

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_result, script

SCENE = Scene(name="relaxation_from_rest").with_overrides(width=283, flux=31.5, initial="rest", t_store=20)


def main(**overrides):
    """Run SCENE with flat overrides; returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


plot = plot_result


if __name__ == "__main__":
    sys.exit(script(__file__))
