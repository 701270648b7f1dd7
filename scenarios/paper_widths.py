"""The paper's five channel widths W* = 19, 57, 142, 283, 570, each at the experiment's fluxes Q* = 1–89.

Physics: the experiment of §2 (figs. 5–7, 11–14): at a given flux per unit width
the surface angle, the surface velocity and the flowing thickness are set by the
side walls, through the scaling X = Q*/W*^{5/2} (eq. scaling): a wide channel
flows thicker and slower, at an angle closer to θs. Each scene is a semi-infinite
pile started from rest at the angle whose steady flux is Q*.

SCENE is one point the paper quotes (§3.3: W* = 142, Q* = 16.5, where h = 26.5 d was
measured at the centre line; the model predicts h* = 29.0). SCENES holds all
5 × 8 (W*, Q*) pairs of :data:`heaptransient.figures.PAPER_WIDTHS` and
``PAPER_FLUXES``; pick any other with ``width=… flux=…``.

Expected: every scene ends ``steady`` with V_surf*, q*, h* within 1e-3 (in fact
≈ 1e-4) of the closed form; ``heaptransient figures`` plots them as figs. 11–14.

Run time: 0.2–0.4 s of solving per scene; ``--all`` (40 scenes) ≈ 1–2 minutes with plots.
"""

import sys

from heaptransient import Scene, simulate
from heaptransient.figures import PAPER_FLUXES, PAPER_WIDTHS
from heaptransient.scenarios import plot_result, script

SCENE = Scene(name="paper_widths").with_overrides(width=142, flux=16.5)

SCENES = [
    SCENE.with_overrides(name=f"paper_widths-W{w:g}-Q{q:g}", width=w, flux=q)
    for w in PAPER_WIDTHS
    for q in PAPER_FLUXES
]


def main(**overrides):
    """Run SCENE with flat overrides (``width=570``, ``flux=89``, …); returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


def main_all(**overrides):
    """All SCENES (through the sweep runner, in parallel); returns one summary row per scene."""
    from heaptransient.sweep import run_sweep

    return run_sweep([s.with_overrides(**overrides) for s in SCENES])


plot = plot_result


if __name__ == "__main__":
    sys.exit(script(__file__))
