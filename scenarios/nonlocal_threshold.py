"""The walled heap's flow threshold of the non-local model at W* = 19, 57, 142, 283, 570 (coarse bracket).

Physics (§6.3, issue #15, docs/nonlocal.md): the local law lets a heap flow at any θ > θs; the
experiment has a minimum flux, whose threshold states lie on the inclined plane's h_stop(θ) line,
h_c ∝ W^(1/2). In the non-local model the static heap (μ = tan θ − μw z/W) is unstable when
Airy's mode grows: the static depth z0 = W (tan θ − μs)/μw must exceed
h_c = |a'_1| (A² W/μw)^(1/3) ∝ W^(1/3) (Neumann surface). Each scene is a deep pile started
from rest at tan θ = μs + f (tan θ_c − μs), just below (f = 0.98) or just above (f = 1.03) the
Airy threshold. ``wall_eps = 1e-10``: a stopped pile creeps at the walls' regularisation
velocity, which must stay below the run's arrest level (benchmarks/fluidity_threshold.py).

SCENE is W* = 57 just above the threshold (θ = 21.598°); SCENES the ten piles
(``heaptransient run nonlocal_threshold --all`` draws them in the (tan θ, h) plane).
benchmarks/fluidity_threshold.py bisects the bracket to ±0.1 %.

Expected: SCENE ``steady`` with a small flow (V_surf ≈ 2.4e-3); in SCENES every f = 1.03 pile
``steady`` (flowing), every f = 0.98 pile stops (``arrested``, or ``steady`` at the creep level,
V_surf < 1e-7).

Run time: 2–10 s (flowing) and 5–40 s (stopping) per scene; ``--all`` ≈ 1–3 minutes (measured 190 s on a busy
2-core machine).
"""

import math
import sys

from heaptransient import Scene, simulate
from heaptransient.figures import PAPER_WIDTHS
from heaptransient.scenarios import plot_result, script
from heaptransient.theory.fluidity import FluidityLaw, heap_threshold

FACTORS = {"below": 0.98, "above": 1.03}
BASE = Scene(name="nonlocal_threshold").with_overrides(rheology="nonlocal", wall_eps=1e-10, t_end=1e7)


def threshold(width, scene=BASE):
    """The Airy threshold (:class:`heaptransient.theory.fluidity.HeapThreshold`) of ``scene``'s law at ``width``."""
    m, rh = scene.material, scene.rheology
    return heap_threshold(width, FluidityLaw.from_material(m, rh.a, rh.variant), m.mu_w, surface=rh.surface)


def pile(width, label):
    mu_s = BASE.material.mu_s
    tan = mu_s + FACTORS[label] * (threshold(width).tan_theta_c - mu_s)
    return BASE.with_overrides(
        name=f"nonlocal_threshold-W{width:g}-{label}", width=width, angle=math.degrees(math.atan(tan))
    )


SCENE = pile(57.0, "above").with_overrides(name="nonlocal_threshold")

SCENES = [pile(w, label) for w in PAPER_WIDTHS for label in FACTORS]


def main(**overrides):
    """Run SCENE with flat overrides; returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


def main_all(**overrides):
    """Run all SCENES; returns their Results."""
    return [simulate(s.with_overrides(**overrides)) for s in SCENES]


def flows(result):
    """True when the pile flows: steady with V_surf above 1000 creep velocities (a stopped pile creeps below 100)."""
    return result.status == "steady" and result.final["v_surf"] > 1e3 * result.pde.creep_velocity


def rows(results):
    """Per width: the Airy threshold and, where the two piles bracket it, the bracket's middle."""
    m = BASE.material
    out = []
    for w in sorted({float(r.scene.width) for r in results}):
        th = threshold(w)
        row = {"width": w, "tan_theta_airy": th.tan_theta_c, "h_c_airy": th.onset_depth}
        pair = {r.scene.name.rsplit("-", 1)[1]: r for r in results if float(r.scene.width) == w}
        if set(pair) == set(FACTORS) and flows(pair["above"]) and not flows(pair["below"]):
            tan = 0.5 * (pair["above"].pde.tan_theta + pair["below"].pde.tan_theta)
            row.update(tan_theta_run=tan, h_c_run=w * (tan - m.mu_s) / m.mu_w)
        out.append(row)
    return out


def plot(results, out_dir):
    """The (tan θ, h) plane with the model's thresholds (or the single-run plots of one Result)."""
    from pathlib import Path

    from heaptransient.theory.fluidity import FP_L0
    from heaptransient.viz.paper_figures import nonlocal_threshold

    if not isinstance(results, (list, tuple)):
        return plot_result(results, out_dir)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [nonlocal_threshold(rows(results), out / "nonlocal_threshold.png", BASE.material, FP_L0)]


if __name__ == "__main__":
    sys.exit(script(__file__))
