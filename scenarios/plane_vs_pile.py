"""Plane versus pile (fig. 16): θ = 25°, W* = 57 with no bottom, a bottom below h, and a bottom above h.

Physics (§6.2): a rigid rough bottom at depth z_b is a no-slip wall. Below the
yield depth h = 26.2 (z_b = 35 > h) it changes nothing: a static layer rests on it
under the pile's profile (fig. 16b). Above it (z_b = 15 < h) the whole layer flows
and the steady profile is the upper part of the pile's, V(z) − V(z_b) (fig. 16c):
a plane flow, slower and thinner than the pile at the same angle.

SCENE is the plane flow (z_b = 15); SCENES holds the three cases of fig. 16
(``heaptransient run plane_vs_pile --all``); ``bottom=none`` gives the pile.

Expected: all ``steady``; regimes pile, pile, plane; profiles within 1e-4 of the
closed forms (V_surf* = 2.941, 2.941, 2.183).

Run time: about 0.3 s of solving per scene.
"""

import sys

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_panel, script

BOTTOMS = {"no_bottom": None, "bottom_below_h": 35.0, "bottom_above_h": 15.0}

SCENE = Scene(name="plane_vs_pile").with_overrides(width=57, angle=25, bottom=15)

SCENES = [SCENE.with_overrides(name=f"plane_vs_pile-{label}", bottom=b) for label, b in BOTTOMS.items()]


def main(**overrides):
    """Run SCENE with flat overrides; returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


def main_all(**overrides):
    """Run the three SCENES; returns their Results."""
    return [simulate(s.with_overrides(**overrides)) for s in SCENES]


def plot(results, out_dir):
    """The fig. 16 panels from the three Results (or the single-run plots of one Result)."""
    from heaptransient import figures

    return plot_panel(results, out_dir, figures.fig16, "fig16_plane_vs_pile.png")


if __name__ == "__main__":
    sys.exit(script(__file__))
