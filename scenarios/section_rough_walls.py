"""Rough against smooth side walls: the cross-channel section at W* = 57, Q* = 31.5 with no-slip and with Coulomb walls.

Physics: the paper's channel has smooth glass walls, on which the grains slide against
a Coulomb friction μw P (``wall=coulomb``). Rough walls (grains glued on, as in Jop,
Forterre & Pouliquen 2006, Nature) hold the grains in contact: no slip, u = 0 at the wall
(``wall=noslip``), so the drag of the wall is the shear of the granular layer beside it,
up to μ(I) P, larger than μw P. At the same flux the rough channel must therefore be
steeper, its surface velocity falls to zero at the wall instead of sliding at ≈ 0.85 of
the centre line's, and the flow is concentrated near the centre. The 1-D closed form the
paper uses (Coulomb walls) is printed beside both (``closed_form``).

SCENE is the rough channel; SCENES holds both walls
(``heaptransient run section_rough_walls --all``; :func:`plot` draws V_surf(y) and h(y)
from the wall to the centre line for both). Each finds its own θ(Q* = 31.5) (``flux=``) and
runs from rest to steady on 48 × 24 cells, γ̇ε = 10⁻⁴ (≈ 10⁻³ of V_col/h_col).

Expected: both ``steady``; Coulomb walls θ = 24.42°, V*_surf(W/2) = 2.98 and 2.48 at the
wall, h_yield* = 30.6 on the centre line and 24.9 at the wall; no-slip walls θ = 25.88° (steeper
than the column's 25.00°), V*_surf(W/2) = 3.96 and 0 at the wall, h_yield* = 27.9 and 17.6 (the yield surface; the summary's h is the velocity criterion's flowing depth). Beside
the no-slip wall the first cell column carries a surface jet (V_surf 4.7 at y* = 0.6, faster
than the centre line, within z* < 1): the tensorial law spends the strength μ(I) P, small near
the free surface, on the shear across the wall layer and leaves little to hold the surface
grains. It stays in the first cell column under refinement (4.6 at y* = 0.3 on 96 × 48
cells), and the no-slip q at fixed θ moves 2.6 % between 48 × 24 and 96 × 48 cells: the
wall–surface corner is below the grain scale and not resolved — read the rough channel's
values as ± a few per cent.

Run time: about 8 s of solving per scene (six steady solves for θ(Q*), then the
transient); ``--all`` ≈ 30 s with plots.
"""

import sys

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_result, script

WALLS = ("noslip", "coulomb")

SCENE = Scene(name="section_rough_walls").with_overrides(
    model="section", width=57, flux=31.5, wall="noslip", cells=48, cells_y=24, eps=1e-4, depth_factor=2
)

SCENES = [SCENE.with_overrides(name=f"section_rough_walls-{w}", wall=w) for w in WALLS]


def main(**overrides):
    """Run SCENE with flat overrides; returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


def main_all(**overrides):
    """Run both SCENES; returns their Results."""
    return [simulate(s.with_overrides(**overrides)) for s in SCENES]


def plot(results, out_dir):
    """V_surf(y) and h(y) from the wall to the centre line for each wall, with the 1-D column's values."""
    if not isinstance(results, (list, tuple)):
        return plot_result(results, out_dir)
    import numpy as np

    from heaptransient.viz.plotting import scenario_figure

    with scenario_figure(out_dir, "rough_walls.png", 2, figsize=(10, 4)) as (fig, (ax_v, ax_h), path):
        for k, r in enumerate(results):
            s = r.summary()
            y = np.asarray(s["across"]["y"]) / r.scene.width
            label = f"{r.scene.channel.wall} walls, θ = {s['theta_deg']:.2f}°"
            ax_v.plot(y, s["across"]["v_surf"], marker=".", color=f"C{k}", label=label)
            ax_h.plot(y, s["across"]["h"], marker=".", color=f"C{k}", label=label)
        cf = results[0].closed_form
        ax_v.axhline(cf.v_surf, color="k", ls=":", lw=1, label=f"1-D column (Coulomb), θ = {cf.theta_deg:.2f}°")
        ax_h.axhline(cf.yield_depth, color="k", ls=":", lw=1, label="1-D column (Coulomb)")
        for ax, name in ((ax_v, "V*_surf"), (ax_h, "h*")):
            ax.set_xlabel("y/W (wall to centre line)")
            ax.set_ylabel(name)
            ax.legend(fontsize=7)
        ax_h.invert_yaxis()
    return [path]


if __name__ == "__main__":
    sys.exit(script(__file__))
