"""A narrow channel reduces to the column: the section at W* = 5 between smooth walls with μw = 0.02 … 0.005, θ = 25°.

Physics: the paper's width-averaged model is exact when the velocity does not vary
across the channel. Across a channel of width W the walls' shear stress μw P is carried
by a cross-channel shear ∂u/∂y ≈ (μw/μ) |∂u/∂z| over W/2, so the velocity varies across
by a fraction ≈ (W/h)(μw/2μ) of itself, h the flowing depth: the section approaches the
column as W/h → 0, its centre-line and width-averaged values with a correction ∝ (W/h)².
On a pile h/W = (tan θ − μs)/μw, which between the paper's glass walls (μw = 0.18) is at
most (μ2 − μs)/μw = 1.4 — a pile between glass walls is never narrow in this sense (its
2-D correction is 1–30 %, docs/validation.md) — so the walls here are made smoother:
μw = 0.02, 0.01, 0.005 give h/W = 4.2, 8.4, 17 at θ = 25°.

SCENE is μw = 0.005 (h* = 84, W* = 5); SCENES holds the three μw
(``heaptransient run section_narrow_channel --all``; its :func:`plot` draws V_surf(y)
and the section's distance to the column against W/h).

Expected: all ``steady``; the section's V_surf(W/2) and q relative to the column's closed
form 5.4e-3, 1.3e-3, 3e-4 and 7e-3, 1.8e-3, 4e-4 for μw = 0.02, 0.01, 0.005 (∝ (W/h)²);
V_surf at the wall 1 − 1.2e-3, 2.1e-4, 3.8e-5 of the centre line's (uniform across).

Run time: 3–5 s of solving per scene (the deep layer of μw = 0.005 relaxes until t* ≈ 5600);
``--all`` ≈ 20 s with plots.
"""

import sys

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_result, script

WALL_FRICTIONS = (0.02, 0.01, 0.005)

SCENE = Scene(name="section_narrow_channel").with_overrides(
    model="section", width=5, angle=25, mu_w=0.005, cells=100, cells_y=16, eps=1e-6
)

SCENES = [SCENE.with_overrides(name=f"section_narrow_channel-muw{m:g}", mu_w=m) for m in WALL_FRICTIONS]


def main(**overrides):
    """Run SCENE with flat overrides; returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


def main_all(**overrides):
    """Run the three SCENES; returns their Results."""
    return [simulate(s.with_overrides(**overrides)) for s in SCENES]


def plot(results, out_dir):
    """V_surf(y)/V_col from the wall to the centre line, and |section/column − 1| of V_surf and q against W/h."""
    if not isinstance(results, (list, tuple)):
        return plot_result(results, out_dir)
    import numpy as np

    from heaptransient.viz.plotting import scenario_figure

    with scenario_figure(out_dir, "narrow_channel.png", 2, figsize=(10, 4), gridspec_kw={"wspace": 0.35}) as (
        fig,
        (ax_v, ax_e),
        path,
    ):
        ratio, err_v, err_q = [], [], []
        for k, r in enumerate(results):
            s = r.summary()
            cf = r.closed_form
            ax_v.plot(np.asarray(s["across"]["y"]) / r.scene.width, np.asarray(s["across"]["v_surf"]) / cf.v_surf,
                      marker=".", color=f"C{k}", label=f"μw = {r.scene.material.mu_w:g}, h/W = {cf.h / r.scene.width:.3g}")  # fmt: skip
            ratio.append(r.scene.width / cf.h)
            err_v.append(abs(s["errors"]["v_surf"]))
            err_q.append(abs(s["errors"]["q"]))
        ax_v.axhline(1.0, color="k", ls=":", lw=1)
        ax_v.set_xlabel("y/W (wall to centre line)")
        ax_v.set_ylabel("V_surf(y) / V_surf of the column")
        ax_v.legend(fontsize=7)
        ratio = np.asarray(ratio)
        ax_e.loglog(ratio, err_v, "o-", label="|V_surf(W/2)/V_col − 1|")
        ax_e.loglog(ratio, err_q, "s-", label="|q/q_col − 1|")
        ax_e.loglog(ratio, err_v[0] * (ratio / ratio[0]) ** 2, "k:", label="∝ (W/h)²")
        ax_e.set_xlabel("W/h (column)")
        ax_e.set_ylabel("section against the column")
        ax_e.legend(fontsize=7)
    return [path]


if __name__ == "__main__":
    sys.exit(script(__file__))
