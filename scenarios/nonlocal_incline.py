"""h_stop(θ) of the non-local model on an incline without walls: layers just thinner arrest, just thicker flow.

Physics (issue #15, docs/nonlocal.md): on a rigid rough bottom without side walls μ = tan θ
everywhere, and the layer at rest is linearly unstable when its slowest fluidity mode grows:
h > h_stop = c π A/√(tan θ − μs), c = ½ for ∂g/∂z = 0 at the surface and g = 0 at the bottom
(the default). The measured stopping line of the same glass beads (Forterre & Pouliquen 2003) is
h_stop = 1.65 (μ2 − tan θ)/(tan θ − μs): the model diverges as (tan θ − μs)^(−1/2), the fit as
(tan θ − μs)^(−1), so they cross (D–D near 24°) and differ 2–4× at 22°. Each scene starts at rest
with a uniform seed of fluidity g = 1e-4.

SCENE is the layer 2 % thicker than h_stop at 25°; SCENES the layers 2 % thinner and 2 % thicker at
22°, 23°, 25°, 28° (``heaptransient run nonlocal_incline --all`` draws them on the h_stop plane).

Expected: SCENE ``steady`` (h = 2.647 d, V_surf = 0.0028); in SCENES every thinner layer
``arrested``, every thicker one ``steady`` (h_stop = 5.065, 3.653, 2.595, 1.948 d).

Run time: 1–4 s (flowing) to 4–10 s (arresting) per scene; ``--all`` ≈ 40 s.
"""

import math
import sys

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_result, script
from heaptransient.theory.fluidity import FluidityLaw, stopping_thickness

ANGLES = (22.0, 23.0, 25.0, 28.0)
FACTORS = {"thinner": 0.98, "thicker": 1.02}
BASE = Scene(name="nonlocal_incline").with_overrides(rheology="nonlocal", cells=32, fluidity_seed=1e-4, t_end=20000.0)


def h_stop(angle, scene=BASE):
    """The model's stopping thickness at ``angle`` (degrees) for ``scene``'s law and boundary conditions."""
    rh = scene.rheology
    law = FluidityLaw.from_material(scene.material, rh.a, rh.variant)
    return stopping_thickness(math.tan(math.radians(angle)), law, surface=rh.surface, bottom=rh.bottom)


def layer(angle, label):
    return BASE.with_overrides(
        name=f"nonlocal_incline-{angle:g}deg-{label}",
        angle=angle,
        width=math.inf,
        bottom=FACTORS[label] * h_stop(angle),
    )


SCENE = layer(25.0, "thicker").with_overrides(name="nonlocal_incline")

SCENES = [layer(a, label) for a in ANGLES for label in FACTORS]


def main(**overrides):
    """Run SCENE with flat overrides; returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


def main_all(**overrides):
    """Run all SCENES; returns their Results."""
    return [simulate(s.with_overrides(**overrides)) for s in SCENES]


def points(results):
    """(θ, h, status) of each Result for :func:`heaptransient.viz.paper_figures.nonlocal_hstop`."""
    return [
        {"theta_deg": math.degrees(math.atan(r.pde.tan_theta)), "h": r.scene.bottom.depth, "status": r.status}
        for r in results
    ]


def curves(scene=BASE):
    """The model's h_stop (both surface conditions) and the measured fit as (θ in degrees, h) lines."""
    import numpy as np

    from heaptransient.theory.fluidity import forterre_pouliquen_hstop

    m = scene.material
    theta = np.linspace(math.degrees(math.atan(m.mu_s)) + 0.05, 30.0, 300)
    law = FluidityLaw.from_material(m, scene.rheology.a, scene.rheology.variant)
    tan = np.tan(np.radians(theta))
    out = {}
    for surface, c in (("neumann", "½"), ("dirichlet", "1")):
        h = [stopping_thickness(t, law, surface=surface) for t in tan]
        out[f"model, {surface} surface (c = {c})"] = (theta, np.array(h))
    out["Forterre–Pouliquen fit, 1.65 d"] = (theta, np.asarray(forterre_pouliquen_hstop(tan, m)))
    return out


def plot(results, out_dir):
    """The h_stop plane with the runs (or the single-run plots of one Result)."""
    from pathlib import Path

    from heaptransient.viz.paper_figures import nonlocal_hstop

    if not isinstance(results, (list, tuple)):
        return plot_result(results, out_dir)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [nonlocal_hstop(curves(), points(results), out / "nonlocal_hstop.png", BASE.material)]


if __name__ == "__main__":
    sys.exit(script(__file__))
