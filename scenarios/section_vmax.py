"""Fig. vel (b): the maximum surface velocity V*_max = V*_surf(W/2) against Q* for W* = 19 … 570, the cross-channel section.

Physics (§3.2): at a given flux per unit width the centre-line surface velocity falls
as the channel widens (the walls' friction holds a thicker, slower layer) and rises with
the flux roughly as Q*^0.72 (measured; 5/7 predicted at low flux). The section
(``model=section``, u(y, z) between the smooth Coulomb walls) finds its own θ(Q*) and
gives V_surf(W/2) directly; the column's closed form is the width-averaged model's. At
equal Q* the two differ by −1.6 … +2.5 % over X = Q*/W*^{5/2} = 1e-5 … 0.05
(docs/validation.md): resolving the cross-section hardly moves the centre-line velocity.

SCENE is one point (W* = 142, Q* = 16.5); SCENES holds the 5 × 8 (W*, Q*) pairs of
:data:`heaptransient.figures.PAPER_WIDTHS` and ``PAPER_FLUXES``
(``heaptransient run section_vmax --all``; :func:`plot` draws V*_max against Q* with the
closed form). Every scene has γ̇ε = 2·10⁻³ V_col/h_col (the flow's own shear rate, as
benchmarks/section_validation.py), 48 × 32 cells (32 across: the wall cell within half the
thinnest layer, h* = 19.7 at W* = 570, Q* = 1) on a grid 2.5 h_col deep.

Expected: every scene ``steady``; V*_max on these grids within −5 … +0.3 % of the column's
closed form for X ≥ 1e-5 (the converged 2-D correction is −1.6 … +2.5 %, docs/validation.md;
the coarse grid and γ̇ε put V 1.5–3.6 % low), falling with W* at each Q*; the fitted
exponent of V*_max/W*^{3/2} against X over 1e-5 … 1e-2 0.740 (converged 0.739, measured
0.722), of the centre-line h*/W* 0.251 (0.246; measured 0.295). Below X = 1e-5 (W* = 142 at
Q* ≤ 2, W* ≥ 283 at Q* ≤ 16), outside the validated range, the section falls 6–24 % below
the column; at W* = 570, Q* = 1 (X = 1.3e-7) V*_max = 0.0910, 0.0905, 0.0913 on 48 × 32,
48 × 64 and 96 × 128 cells (column 0.119): the centre line is grid-converged to 1 %, the
wall's h (9.8, 8.6, 7.3) is not.

Run time: 5–10 s of solving per scene; ``--all`` (40 scenes) ≈ 9 minutes with plots.
"""

import sys

from heaptransient import simulate
from heaptransient.figures import PAPER_FLUXES, PAPER_WIDTHS
from heaptransient.scenarios import plot_result, script, section_scene

SCENE = section_scene("section_vmax", 142.0, 16.5, cells_y=32)

SCENES = [section_scene(f"section_vmax-W{w:g}-Q{q:g}", w, q, cells_y=32) for w in PAPER_WIDTHS for q in PAPER_FLUXES]


def main(**overrides):
    """Run SCENE with flat overrides (``width=570 flux=89`` …); returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


def main_all(**overrides):
    """Run all SCENES; returns their Results (for :func:`plot`)."""
    return [simulate(s.with_overrides(**overrides)) for s in SCENES]


def plot(results, out_dir):
    """V*_max against Q* for each width (points: the section; lines: the column's closed form)."""
    if not isinstance(results, (list, tuple)):
        return plot_result(results, out_dir)
    from heaptransient.viz.plotting import scenario_figure

    with scenario_figure(out_dir, "fig_vel_vmax.png", 1, figsize=(5.5, 4.5)) as (fig, ax, path):
        for k, w in enumerate(PAPER_WIDTHS):
            runs = sorted((r for r in results if r.scene.width == w), key=lambda r: r.scene.drive.flux)
            if not runs:
                continue
            q = [r.scene.drive.flux for r in runs]
            ax.loglog(q, [r.final["v_surf"] for r in runs], "o", color=f"C{k}", label=f"W* = {w:g}")
            ax.loglog(q, [r.closed_form.v_surf for r in runs], "-", color=f"C{k}", lw=1)
        ax.set_xlabel("Q*")
        ax.set_ylabel("V*_max = V*_surf(W/2)")
        ax.set_title("points: section; lines: 1-D column (closed form)", fontsize=9)
        ax.legend(fontsize=7)
    return [path]


if __name__ == "__main__":
    sys.exit(script(__file__))
