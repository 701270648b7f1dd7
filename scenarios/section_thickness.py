"""The flowing thickness across the channel, h(y), at W* = 142, Q* = 16.5 (§3.3), the cross-channel section.

Physics: the paper measured h = 26.5 d on the centre line (erosion of a blackened blade)
and only 17.5 d at the wall (§3.3); its width-averaged model has one h for the whole
channel (the closed form: 29.0). The section (``model=section``, u(y, z) between the smooth
Coulomb walls) has a yield surface h(y) that rises from the wall to the centre line: the
walls stick below their own flowing depth, and the centre line carries more than the
width-averaged shear stress (the walls' friction reaches it through the static pile), so
it flows deeper than the column — further from the measured 26.5 — while the wall depth
comes much closer to the measured 17.5 (docs/validation.md, "Where the section is closer").

The section finds its own θ(Q* = 16.5) (``flux=``) and runs from rest to steady, with
γ̇ε = 2·10⁻³ V_col/h_col (the flow's shear rate; as benchmarks/section_validation.py) on a
48 × 24-cell grid 2.5 h_col deep. ``section.png`` draws the cross-section with the
yield line h(y), V_surf(y) against the 1-D value and the centre and wall profiles.

Expected: ``steady`` at θ = 22.21° (the column's 22.75°); on this grid h* = 36.7 on the
centre line and 23.6 at the wall, V*_surf(W/2) = 1.34 (the summary's h is the flowing depth of
the velocity criterion, converged 35.1 and 20.1; its yield surface h_yield, |τ| = μs P, is 35.8
and 24.0 here, converged 35.35 and 22.15; docs/validation.md), against the paper's 26.5 and
17.5 and the column's 29.0 (29.3 by the velocity criterion).

Run time: about 4 s of solving (seven steady solves for θ(Q*), then the transient).
"""

import sys

from heaptransient import simulate
from heaptransient.scenarios import plot_result, script, section_scene

SCENE = section_scene("section_thickness", 142.0, 16.5)


def main(**overrides):
    """Run SCENE with flat overrides; returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


plot = plot_result


if __name__ == "__main__":
    sys.exit(script(__file__))
