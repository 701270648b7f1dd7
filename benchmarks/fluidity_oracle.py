r"""The non-local fluidity model's closed-form tables (docs/nonlocal.md), and the oracle's cost and accuracy.

    PYTHONPATH=. python3 benchmarks/fluidity_oracle.py [--table hstop|heap|oracle|all]

``hstop``: the model's stopping thickness h_stop = c π A/√α(tan θ) at 22°, 23°, 25°, 28°
(c = ½: Neumann surface, Dirichlet bottom; c = 1: two Dirichlet ends), both variants,
beside the Forterre–Pouliquen fit 1.65 (μ2 − tan θ)/(tan θ − μs).

``heap``: the walled heap's threshold from Airy's equation (h_c = |a'_1| (A²W/μw)^(1/3),
Neumann surface; |a_1| for Dirichlet) beside the state on the h_stop line, at W* = 19, 57,
142, 283, 570, with the exponents of h_c(W) fitted by least squares in log–log.

``oracle``: the steady oracle (theory.fluidity.steady_profile) at W* = 57, tan θ = 0.45:
V_surf, q, γ̇(0) at tol 1e-7, 1e-9 and its wall time (one core, noisy 2–3×).
All from the theory alone: nothing here runs a transient solver.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from heaptransient.config.scene import Material
from heaptransient.theory import fluidity as fl

ANGLES = (22.0, 23.0, 25.0, 28.0)
WIDTHS = (19.0, 57.0, 142.0, 283.0, 570.0)


def hstop_table(material: Material) -> str:
    laws = {v: fl.FluidityLaw.from_material(material, variant=v) for v in fl.VARIANTS}
    rows = [
        "| θ | tan θ | linear, N–D (c = ½) | linear, D–D (c = 1) | saturating, N–D | saturating, D–D | Forterre–Pouliquen fit |",
        "|---|---|---|---|---|---|---|",
    ]
    for deg in ANGLES:
        t = math.tan(math.radians(deg))
        cells = [
            f"{fl.stopping_thickness(t, laws[v], s, 'dirichlet'):.3f}"
            for v in fl.VARIANTS
            for s in ("neumann", "dirichlet")
        ]
        rows.append(
            f"| {deg:g}° | {t:.4f} | "
            + " | ".join(cells)
            + f" | {float(fl.forterre_pouliquen_hstop(t, material)):.3f} |"
        )
    return "\n".join(rows)


def _slope(x: list[float], y: list[float]) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def heap_table(material: Material) -> str:
    law = fl.FluidityLaw.from_material(material)
    rows = [
        "| W* | Airy ℓ | h_c (N) | θ_c (N) | h_c (D) | θ_c (D) | h on the h_stop line | θ on the h_stop line |",
        "|---|---|---|---|---|---|---|---|",
    ]
    hn, hd, hl = [], [], []
    for w in WIDTHS:
        n = fl.heap_threshold(w, law, material.mu_w, "neumann")
        d = fl.heap_threshold(w, law, material.mu_w, "dirichlet")
        hn.append(n.onset_depth)
        hd.append(d.onset_depth)
        hl.append(n.depth_line)
        rows.append(
            f"| {w:g} | {n.airy_length:.3f} | {n.onset_depth:.3f} | {n.theta_c_deg:.3f}° | {d.onset_depth:.3f} | "
            f"{d.theta_c_deg:.3f}° | {n.depth_line:.3f} | {n.theta_line_deg:.3f}° |"
        )
    rows.append(
        f"| fitted exponent of h(W) | | {_slope(list(WIDTHS), hn):.4f} | | {_slope(list(WIDTHS), hd):.4f} | | "
        f"{_slope(list(WIDTHS), hl):.4f} | |"
    )
    return "\n".join(rows)


def oracle_table(material: Material) -> str:
    law = fl.FluidityLaw.from_material(material)
    rows = ["| tol | V_surf | q | γ̇(0) | nodes | wall time |", "|---|---|---|---|---|---|"]
    for tol in (1e-7, 1e-9):
        t0 = time.perf_counter()
        p = fl.steady_profile(law, 0.45, 57.0, material.mu_w, material.phi, 40.0, tol=tol)
        dt = time.perf_counter() - t0
        rows.append(
            f"| {tol:g} | {p.surface_velocity:.10f} | {p.flux:.10f} | {p.surface_shear_rate:.10f} | {p.nodes} | {dt:.3f} s |"
        )
    return "\n".join(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--table", choices=("hstop", "heap", "oracle", "all"), default="all")
    args = parser.parse_args()
    material = Material()
    for name, make in (("hstop", hstop_table), ("heap", heap_table), ("oracle", oracle_table)):
        if args.table in (name, "all"):
            print(f"### {name}\n\n{make(material)}\n")


if __name__ == "__main__":
    main()
