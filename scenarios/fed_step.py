"""Step in the feed: a steady W* = 57 heap fed at Q* = 20 gets Q* = 31.5 from t* = 2000 on; its angle relaxes to the new one.

Physics (docs/model.md, "Feeding the heap"): before the step the heap is steady at
θ(20) = 24.536°. After it the column carries less than it is fed, the surface
pivots about the lip (L = 2000 d) and steepens until the flux matches again, at
θ(31.5) = 25.003°. Linearised about the final state, d(tan θ)/dt = 2 (Q_in − q)/L²
with q slaved to the angle gives an exponential approach with the quasi-static time
τ_qs = L²/(2 dQ/dσ) = 1463 (σ = tan θ, dQ/dσ = 1367 from eq. formulq2). The
measured tail of tan θ decays with τ = 1552 ≈ 1.06 τ_qs: the column at X = 1000 d is
buried while it steepens, and the buried grains keep their speed for a while, which
adds flux and slows the approach (with the column at the lip, X → 0, the flow's own
lag instead shortens it: τ = 0.95 τ_qs at L = 2000, → τ_qs as L grows). The time
series are stored every t* = 50.

Expected: status ``steady`` at t* ≈ 2.6·10⁴; θ = 25.0029°, h*, V_surf* within 1e-4 of
the closed form; relaxation time 1.55·10³ (``relaxation_time(result)``); mass error
~1e-13.

Run time: about 1 s of solving.
"""

import sys

import numpy as np

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_result, script

STEP_TIME = 2000.0

SCENE = Scene(name="fed_step").with_overrides(
    width=57, feed=20, feed_to=31.5, feed_time=STEP_TIME, length=2000, initial="steady", t_store=50, t_end=1e5
)


def main(**overrides):
    """Run SCENE with flat overrides; returns the FedResult."""
    return simulate(SCENE.with_overrides(**overrides))


def relaxation_time(result, window=(1e-2, 1e-4)):
    """e-folding time of the tail of tan θ(t) − tan θ(∞), fitted where it is between ``window`` of the step."""
    t, tan = result.times, result.diagnostics["tan_theta"]
    dev = np.abs(tan - tan[-1])
    total = dev[np.searchsorted(t, result.scene.feed.time)]
    tail = (t > result.scene.feed.time) & (dev < window[0] * total) & (dev > window[1] * total)
    return -1.0 / np.polyfit(t[tail], np.log(dev[tail]), 1)[0]


plot = plot_result


if __name__ == "__main__":
    sys.exit(script(__file__))
