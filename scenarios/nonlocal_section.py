"""The cross-channel section at W* = 57, Q* = 31.5 with the local μ(I) law and the non-local fluidity law side by side.

Physics (§3.2, §6.3, issue #15): the section (``model=section``) resolves u(y, z) between the
smooth glass walls (Coulomb friction μw P); the non-local granular fluidity law (Kamrin & Henann
2015, A = 0.48, not tuned; docs/nonlocal.md) adds what the local law cannot give: a finite
surface shear rate (∂g/∂z = 0 at the surface) and a creep tail below the flowing layer,
decaying over the Airy length (A² W/μw)^(1/3) ≈ 4 d. Each scene finds its own θ(Q*) (``flux=``;
the non-local by the secant on the section's steady solves) and runs from rest to steady on the
same coarse grid (48 cells in depth, 16 across the channel: the half channel's 8 columns).

SCENE is the non-local section; SCENES holds the local and the non-local one
(``heaptransient run nonlocal_section --all``), whose :func:`plot` draws V*_surf(y) across the
channel and the centre-line profiles u(z) on linear and log-velocity axes
(``nonlocal_section_surface.png``, ``nonlocal_section_profiles.png``).

Expected (measured on these grids, 23 Dec 2026): both ``steady``. Local: θ = 24.403°, V_surf* =
2.954 on the centre line and 2.455 at the wall (the column's closed form 2.947), h* = 30.16
(flowing depth). Non-local: θ = 24.521°, V_surf* = 2.614 on the centre line (0.885 × the local
section's) and 2.185 at the wall, h* = 34.97 (the creep deepens the layer), static depth 29.44 on
the centre line, surface shear rate 0.0491, creep decay length 2.48 d at 5 d below h; its grid is
deepened once (64.3 → 77.1 d, noted). The energy budget closes to 2e-7 in both. On the log axis the
local section's "tail" is its regularisation's creep (γ̇ε scaled with the flow), not physics: the
non-local tail falls by eight decades to the grid's static bottom.

Run time: ≈ 6 s (local) and ≈ 12 s (non-local: a dozen steady solves find θ(Q*) and size the grid,
then the run), on the shared 2-core machine.
"""

import sys

from heaptransient import simulate
from heaptransient.scenarios import plot_result, script, section_scene, surface_across

WIDTH, FLUX = 57.0, 31.5
GRID = {"cells": 48, "cells_y": 16}

SCENE = section_scene("nonlocal_section", WIDTH, FLUX).with_overrides(rheology="nonlocal", **GRID)

SCENES = [
    section_scene("nonlocal_section-local", WIDTH, FLUX).with_overrides(**GRID),
    SCENE.with_overrides(name="nonlocal_section-nonlocal"),
]


def main(**overrides):
    """Run SCENE with flat overrides; returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


def main_all(**overrides):
    """Run both SCENES; returns their Results (local first)."""
    return [simulate(s.with_overrides(**overrides)) for s in SCENES]


def centre_line(result):
    """(z, u(z)) of the last state on the centre line y = W/2 (:func:`heaptransient.section.across.centre_value`)."""
    import numpy as np

    from heaptransient.section.across import centre_value

    return np.asarray(result.z), np.asarray(centre_value(result.pde.grid, result.u[-1]))


def label(result):
    """The law and the angle of a Result."""
    return f"{result.scene.rheology.law} (θ = {result.pde.theta_deg:.3f}°)"


def plot(results, out_dir):
    """V*_surf(y) of both laws across the channel, and their centre-line profiles on linear and log axes."""
    if not isinstance(results, (list, tuple)):
        return plot_result(results, out_dir)
    from pathlib import Path

    from heaptransient.viz.paper_figures import nonlocal_profiles
    from heaptransient.viz.plotting import scenario_figure

    with scenario_figure(out_dir, "nonlocal_section_surface.png", 1, figsize=(5.5, 4)) as (fig, ax, path):
        for k, r in enumerate(results):
            y, v = surface_across(r)
            ax.plot(y, v, marker=".", color=f"C{k}", label=label(r))
        ax.axhline(results[0].closed_form.v_surf, color="k", ls=":", lw=1, label="1-D column, local law (closed form)")
        ax.set_xlabel("y/W  (across the channel)")
        ax.set_ylabel("V*_surf  (√(gd))")
        ax.set_title(f"W* = {WIDTH:g}, Q* = {FLUX:g}: surface velocity across the channel", fontsize=9)
        ax.legend(fontsize=7)
    rows = []
    for r in results:
        z, u = centre_line(r)
        rows.append({"label": f"{label(r)}, centre line", "z": z, "u": u})
    out = Path(out_dir) / "nonlocal_section_profiles.png"
    title = f"W* = {WIDTH:g}, Q* = {FLUX:g}: the section's centre line, local and non-local"
    return [path, nonlocal_profiles(rows, out, title)]


if __name__ == "__main__":
    sys.exit(script(__file__))
