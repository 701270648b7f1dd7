"""The heap at W* = 57, Q* = 31.5 with the local μ(I) law and the non-local fluidity law side by side.

Physics (§6.3, issue #15): the local law's steady profile has a zero shear rate at the free
surface and stops dead at the yield depth h = W (tan θ − μs)/μw; the paper's measurements show a
finite surface shear rate and an exponential-looking creep tail. The non-local granular fluidity
model (Kamrin & Henann 2015, A = 0.48, not tuned; docs/nonlocal.md) gives both: with ∂g/∂z = 0
at the surface the surface shear rate is tan θ g(0), and below h the fluidity decays as Airy's
function over (A² W/μw)^(1/3) ≈ 4 d. Both runs start from rest at their own θ(Q*).

SCENE is the non-local heap; SCENES holds the local and the non-local run
(``heaptransient run nonlocal_heap --all`` draws both on linear and log-velocity axes).

Expected: both ``steady``. Local: θ = 25.003°, V_surf* = 2.947, h* = 26.24 (the closed form).
Non-local: θ = 25.077°, V_surf* = 2.547 (0.864 × the local), static depth 26.73, surface shear
rate 0.055, creep decay length 2.77 d at 5 d below h.

Run time: ≈ 0.2 s (local) and ≈ 1.5 s (non-local: five steady solves find θ(Q*), then the run).
"""

import sys

from heaptransient import Scene, simulate
from heaptransient.scenarios import plot_result, script

SCENE = Scene(name="nonlocal_heap").with_overrides(width=57, flux=31.5, rheology="nonlocal")

SCENES = [
    SCENE.with_overrides(name="nonlocal_heap-local", rheology="local"),
    SCENE.with_overrides(name="nonlocal_heap-nonlocal"),
]


def main(**overrides):
    """Run SCENE with flat overrides; returns the heaptransient Result."""
    return simulate(SCENE.with_overrides(**overrides))


def main_all(**overrides):
    """Run both SCENES; returns their Results (local first)."""
    return [simulate(s.with_overrides(**overrides)) for s in SCENES]


def rows(results):
    """The profile rows of :func:`heaptransient.viz.paper_figures.nonlocal_profiles` from the Results."""
    out = []
    for r in results:
        law = r.scene.rheology.law
        out.append(
            {
                "label": f"{law} (θ = {getattr(r.pde, 'theta_deg', r.closed_form.theta_deg):.3f}°)",
                "z": r.z,
                "u": r.u[-1],
                "u_cf": r.pde.closed_form(r.z) if law == "nonlocal" else None,
            }
        )
    return out


def plot(results, out_dir):
    """Local and non-local profiles on linear and log axes (or the single-run plots of one Result)."""
    from pathlib import Path

    from heaptransient.viz.paper_figures import nonlocal_profiles

    if not isinstance(results, (list, tuple)):
        return plot_result(results, out_dir)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [nonlocal_profiles(rows(results), out / "nonlocal_profiles.png", "W* = 57, Q* = 31.5: local and non-local")]


if __name__ == "__main__":
    sys.exit(script(__file__))
