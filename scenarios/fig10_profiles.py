"""Fig. 10: velocity profiles for Q* = 31.5 at W* = 19, 57 and 283, from rest.

Physics: at one flux per unit width, a narrow channel holds a thin fast layer
and a wide one a thick slow layer: the side walls carry the weight of the deep
layers (eq. tan), so the yield depth h = W (tan θ − μs)/μw and the angle both
follow the width (the paper's fig. 10: dashed W* = 19, dotted 57, solid 283).

SCENE is W* = 283 (the solid curve); SCENES holds the three widths
(``heaptransient run fig10_profiles --all``). :func:`plot` draws the three
simulated profiles over the closed forms, as ``heaptransient figures`` does.

Expected: all three ``steady``; V_surf* = 4.73, 2.95, 1.75 and h* = 18.0, 26.2,
42.7 (closed form), each simulated value within 1e-4 relative.

Run time: about 0.3 s (W* = 19, 57) to 0.8 s (W* = 283) of solving per scene.
"""

import sys

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_panel, script

WIDTHS = (19, 57, 283)

SCENE = Scene(name="fig10_profiles").with_overrides(width=283, flux=31.5)

SCENES = [SCENE.with_overrides(name=f"fig10_profiles-W{w}", width=w) for w in WIDTHS]


def main(**overrides):
    """Run SCENE with flat overrides; returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


def main_all(**overrides):
    """Run the three SCENES; returns their Results."""
    return [simulate(s.with_overrides(**overrides)) for s in SCENES]


def plot(results, out_dir):
    """The fig. 10 panel from a list of Results (or the single-run plots of one Result)."""
    from heaptransient import figures

    return plot_panel(results, out_dir, figures.fig10, "fig10_profiles.png")


if __name__ == "__main__":
    sys.exit(script(__file__))
