"""The 2-D correction to the column: the section against the column's closed form across Q*/W*^(5/2).

    PYTHONPATH=. python3 benchmarks/section_correction.py [--width 57 --ny 24 --nz 48 --wall coulomb]

For each Q*, the column's steady state (θ, V_surf, h) and the section's at the same Q*
(its own θ, found by the secant method on q): the section's θ, its centre-line V_surf and h and
its wall values, as ratios to the column's. The model is self-similar, so the ratios depend on
Q*/W*^(5/2) alone (up to the regularisation, γ̇ε = 10⁻³ here).
"""

from __future__ import annotations

import argparse
import math

from heaptransient import Scene
from heaptransient.column.grid import DepthGrid
from heaptransient.section import SectionGrid, SectionPDE
from heaptransient.section.steady import steady_section


def section_at(scene, tan_theta, depth, v_ref, args):
    """The steady section, on a grid deepened ×1.5 until its centre-line yield depth is above 80 % of it."""
    while True:
        grid = SectionGrid(DepthGrid(depth, args.nz, "quadratic"), scene.width, args.ny, args.wall, True, 0.5)
        eq = SectionPDE(grid, scene.material, tan_theta, eps=args.eps, velocity_scale=v_ref)
        u, _ = steady_section(eq)
        if eq.yield_depths(u).max() < 0.8 * depth:
            return eq, u
        depth *= 1.5


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--width", type=float, default=57.0)
    parser.add_argument("--ny", type=int, default=24)
    parser.add_argument("--nz", type=int, default=48)
    parser.add_argument("--wall", default="coulomb")
    parser.add_argument("--eps", type=float, default=1e-3)
    parser.add_argument("--depth-factor", type=float, default=2.0)
    parser.add_argument("--ratios", type=float, nargs="+", default=[1e-5, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 5e-2])
    args = parser.parse_args()
    w = args.width
    print("Q*/W*^2.5   Q*      theta_col  theta_sec  Vc_sec/V_col  Vw_sec/V_col  hc_sec/h_col  hw_sec/h_col")
    for ratio in args.ratios:
        q_target = ratio * w**2.5
        scene = Scene().with_overrides(width=w, flux=q_target)
        col = scene.steady()
        depth = args.depth_factor * col.h

        def flux(tan_theta, col=col, depth=depth, scene=scene):
            eq, u = section_at(scene, tan_theta, depth, col.v_surf, args)
            return eq.flux(u)

        a, b = col.tan_theta, col.tan_theta - 0.1 * (col.tan_theta - scene.material.mu_s)
        qa, qb = flux(a), flux(b)
        for _ in range(40):
            if abs(qb / q_target - 1) < 1e-8 or qb == qa:
                break
            c = b + (q_target - qb) * (b - a) / (qb - qa)
            c = max(c, scene.material.mu_s + 1e-6)
            a, qa, b, qb = b, qb, c, flux(c)
        eq, u = section_at(scene, b, depth, col.v_surf, args)
        v, h = eq.surface_velocity(u), eq.yield_depths(u)
        print(
            f"{ratio:9.0e}  {q_target:8.4g}  {col.theta_deg:9.5f}  {math.degrees(math.atan(b)):9.5f}  "
            f"{v[-1] / col.v_surf:12.4f}  {v[0] / col.v_surf:12.4f}  {h[-1] / col.h:12.4f}  {h[0] / col.h:12.4f}"
            + f"  (grid depth {eq.grid.depth.depth:.4g})"
        )


if __name__ == "__main__":
    main()
