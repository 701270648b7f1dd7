"""Measure the regularisation error of transients for docs/numerics.md ("Regularisation error of transients").

Run:  python3 docs/scripts/make_transient_regularisation_table.py      (about a minute on 2 cores)

For a Bagnold layer on a rough bottom (no side walls, 20 d deep, θ = 24°) and the
default pile (W* = 57, Q* = 31.5), each started from rest, V_surf(t) of runs with
stress regularisation γ̇ε = 1e-5 … 1e-9 is compared with the run at γ̇ε = 1e-11 at
the same stored times, on the same grid (200 cells) and with converged time steps
(rtol = 1e-8): what is left is the regularisation error alone. Errors are
|ΔV_surf(t)| relative to the steady V_surf of the closed form, and (in brackets)
relative to V_surf(t) itself. Prints a markdown table.
"""

from __future__ import annotations

import time

import numpy as np

from heaptransient import Scene, simulate

SCENES = {
    "Bagnold layer, rough bottom (W = ∞, D = 20, θ = 24°)": dict(width=None, bottom=20, angle=24),
    "pile (W* = 57, Q* = 31.5)": dict(width=57, flux=31.5),
}
EPS = (1e-5, 1e-6, 1e-7, 1e-8, 1e-9)
REFERENCE_EPS = 1e-11
TIMES = (0.1, 1.0, 10.0, 100.0)
TIGHT = dict(rtol=1e-8, atol=1e-10, t_end=300.0)


def v_surf_at(result, times):
    """V_surf at the stored times nearest ``times`` (they are stored: the run's store times include them)."""
    idx = [int(np.argmin(np.abs(result.times - t))) for t in times]
    assert np.allclose(result.times[idx], times, rtol=0.03), (result.times[idx], times)
    return result.diagnostics["v_surf"][idx], result.times[idx]


def main() -> None:
    start = time.perf_counter()
    lines = []
    for label, scene in SCENES.items():
        ref = simulate(Scene().with_overrides(eps=REFERENCE_EPS, **scene, **TIGHT))
        v_ref, t_ref = v_surf_at(ref, TIMES)
        v_steady = ref.closed_form.v_surf
        lines += [
            f"\n**{label}**, |ΔV_surf(t)| / V_surf(steady) against γ̇ε = {REFERENCE_EPS:g} (relative to V_surf(t) in brackets)\n",
            "| γ̇ε | " + " | ".join(f"t* = {t:.3g}" for t in t_ref) + " | steady |",
            "|---:|" + "---:|" * (len(TIMES) + 1),
        ]
        for eps in EPS:
            run = simulate(Scene().with_overrides(eps=eps, **scene, **TIGHT))
            v, _ = v_surf_at(run, TIMES)
            err = np.abs(v - v_ref)
            cells = [f"{e / v_steady:.1e} ({e / abs(r):.1e})" for e, r in zip(err, v_ref)]
            steady = simulate(Scene().with_overrides(eps=eps, **scene)).errors()["v_surf"]
            lines.append(f"| {eps:g} | " + " | ".join(cells) + f" | {abs(steady):.1e} |")
    print("\n".join(lines))
    print(
        f"\n({time.perf_counter() - start:.0f} s; 'steady': |V_surf/closed form − 1| of the default run to steady state)"
    )


if __name__ == "__main__":
    main()
