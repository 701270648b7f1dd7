"""Fig. vel (a, c): the surface velocity across the channel, V*_surf(y) against y/W, at Q* = 89 for W* = 19 … 570.

Physics (§3.2): the paper's model is uniform across the channel; the cross-channel
section (``model=section``) resolves u(y, z) between the smooth glass walls (Coulomb
friction μw P where the grains slide). In a narrow channel (W* = 19) the walls set the
velocity only in a thin band: a plug with a constant velocity fills the middle. In the
widest (W* = 570) the profile is curved all across the channel: the walls' friction
reaches the centre line through the deep, slowly sheared layer. At one flux the maximum
V*_max = V*_surf(W/2) falls by the factor ≈ 3 the paper quotes from W* = 19 to 570
(the column's closed form falls by 3.9, the converged section by 3.95: docs/validation.md).

Each scene finds the section's own θ(Q* = 89) (``flux=``) and runs from rest to steady.
The regularisation is scaled with the flow's shear rate, γ̇ε = 2·10⁻³ V_col/h_col (as
benchmarks/section_validation.py does: every width is then equally regularised), on a
coarse grid (48 × 24 cells; the grid 2.5 h_col deep, for the wide channels' deeper centre).
SCENE is W* = 570 (the curved profile); SCENES holds the five widths
(``heaptransient run section_surface_velocity --all``), whose :func:`plot` draws fig. vel
(a) and (c) beside the 1-D column's uniform value.

Expected: all five ``steady``; V*_surf(W/2) = 11.47, 6.42, 4.64, 3.66, 2.84 on these grids
(converged: 11.64, 6.53, 4.74, 3.77, 2.95, docs/validation.md; the coarse grid and γ̇ε put
them 1.5–3.6 % low), a ratio 4.0 from W* = 19 to 570 (converged 3.95, the paper "a factor
three"); V_surf(y)/V_max at y/W = 0.05, 0.1, 0.2 = 0.955, 0.966, 0.983 for W* = 19 (the plug)
and 0.71, 0.80, 0.90 for W* = 570 (curved all across), as converged.

Run time: 2–8 s of solving per scene (six to eight steady solves for θ(Q*), then the
transient; W* = 570 the longest); ``--all`` ≈ 40 s with plots.
"""

import sys

from heaptransient import simulate
from heaptransient.figures import PAPER_WIDTHS
from heaptransient.scenarios import plot_result, script, section_scene, surface_across

FLUX = 89.0


SCENE = section_scene("section_surface_velocity", 570.0, FLUX)

SCENES = [section_scene(f"section_surface_velocity-W{w:g}", w, FLUX) for w in PAPER_WIDTHS]


def main(**overrides):
    """Run SCENE with flat overrides (``width=19`` …); returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


def main_all(**overrides):
    """Run the five SCENES; returns their Results."""
    return [simulate(s.with_overrides(**overrides)) for s in SCENES]


def plot(results, out_dir):
    """Fig. vel (a) V*_surf(y) of every width and (c) V_surf/V_max for the narrowest and widest."""
    if not isinstance(results, (list, tuple)):
        return plot_result(results, out_dir)
    from heaptransient.viz.plotting import scenario_figure

    with scenario_figure(out_dir, "fig_vel_surface_velocity.png", 2, figsize=(10, 4)) as (fig, (ax_a, ax_c), path):
        for k, r in enumerate(results):
            y, v = surface_across(r)
            label = f"W* = {r.scene.width:g}"
            ax_a.plot(y, v, marker=".", color=f"C{k}", label=label)
            ax_a.axhline(r.closed_form.v_surf, color=f"C{k}", ls=":", lw=1)
            if r.scene.width in (min(x.scene.width for x in results), max(x.scene.width for x in results)):
                ax_c.plot(y, v / r.final["v_surf"], marker=".", color=f"C{k}", label=label)
        ax_a.set_xlabel("y/W")
        ax_a.set_ylabel("V*_surf")
        ax_a.set_title(f"(a) Q* = {results[0].scene.drive.flux:g}; dotted: 1-D column", fontsize=9)
        ax_a.legend(fontsize=7, loc="center right")
        ax_c.set_xlabel("y/W")
        ax_c.set_ylabel("V_surf / V_max")
        ax_c.set_title("(c) normalised: plug (narrow) against curved (wide)", fontsize=9)
        ax_c.legend(fontsize=7)
    return [path]


if __name__ == "__main__":
    sys.exit(script(__file__))
