"""The steady cross-channel section at W* = 57 and the column's θ(Q* = 31.5): values, grid convergence, cost.

    PYTHONPATH=. python3 benchmarks/section_steady.py [--wall coulomb|noslip] [--eps 1e-3] [--levels 4]

Prints, per grid (half width, symmetry plane; z on the column's quadratic grid reaching
``depth_factor`` × the column's h): cells, V_surf(W/2), V_surf at the wall, h on the centre line
and at the wall, the width-averaged q, Newton iterations and solver time; then the observed orders
and Richardson-extrapolated values, and the column's closed form beside them.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from heaptransient import Scene
from heaptransient.column.grid import DepthGrid
from heaptransient.section import SectionGrid, SectionPDE
from heaptransient.section.steady import steady_section


def solve(scene, steady, ny, nz, wall, eps, depth_factor, grading, linear="auto", u0=None):
    depth = depth_factor * steady.h
    grid = SectionGrid(DepthGrid(depth, nz, "quadratic"), scene.width, ny, wall, True, grading)
    eq = SectionPDE(grid, scene.material, steady.tan_theta, eps=eps, velocity_scale=steady.v_surf)
    t0 = time.perf_counter()
    u, info = steady_section(eq, u0, linear=linear)
    elapsed = time.perf_counter() - t0
    v = eq.surface_velocity(u)
    h = eq.yield_depths(u)
    return eq, u, {
        "cells": grid.cells, "v_centre": float(v[-1]), "v_wall": float(v[0]), "h_centre": float(h[-1]),
        "h_wall": float(h[0]), "q": eq.flux(u), "newton": info["newton_iterations"], "seconds": elapsed,
    }  # fmt: skip


def match_flux(scene, steady, args):
    """The column's steady state with tan θ replaced by the section's tan θ of q = Q* (on the coarsest grid × 2)."""
    from dataclasses import replace

    def q_at(tan_theta):
        trial = replace(steady, tan_theta=tan_theta)
        return solve(scene, trial, 2 * args.ny, 2 * args.nz, args.wall, args.eps, args.depth_factor, args.grading)[2][
            "q"
        ]

    a, b = steady.tan_theta, steady.tan_theta - 0.2 * (steady.tan_theta - scene.material.mu_s)
    qa, qb = q_at(a), q_at(b)
    for _ in range(30):
        c = b + (scene.drive.flux - qb) * (b - a) / (qb - qa)
        a, qa, b, qb = b, qb, c, q_at(c)
        if abs(qb / scene.drive.flux - 1) < 1e-9:
            break
    print(f"section: q = {scene.drive.flux:g} at theta = {math.degrees(math.atan(b)):.6f} deg "
          f"(column: {steady.theta_deg:.6f} deg)")  # fmt: skip
    return replace(steady, tan_theta=b)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--wall", default="coulomb")
    parser.add_argument("--eps", type=float, default=1e-3)
    parser.add_argument("--levels", type=int, default=4)
    parser.add_argument("--ny", type=int, default=12)
    parser.add_argument("--nz", type=int, default=24)
    parser.add_argument("--depth-factor", type=float, default=1.6)
    parser.add_argument("--grading", type=float, default=0.5)
    parser.add_argument("--match-flux", action="store_true", help="find the section's θ of q = Q* first (secant)")
    args = parser.parse_args()
    scene = Scene().with_overrides(width=57.0, flux=31.5)
    steady = scene.steady()
    if args.match_flux:
        steady = match_flux(scene, steady, args)
    print(
        f"column: theta = {steady.theta_deg:.6f} deg, V_surf = {steady.v_surf:.6g}, h = {steady.h:.6g}, q = {steady.q:.6g}"
    )
    rows = []
    for level in range(args.levels):
        k = 2**level
        _, _, row = solve(scene, steady, args.ny * k, args.nz * k, args.wall, args.eps, args.depth_factor, args.grading)
        rows.append(row)
        print(
            "  ".join(
                f"{key}={value:.7g}" if isinstance(value, float) else f"{key}={value}" for key, value in row.items()
            )
        )
    for key in ("v_centre", "v_wall", "h_centre", "q"):
        values = np.array([r[key] for r in rows])
        if values.size >= 3:
            d1, d2 = values[-2] - values[-3], values[-1] - values[-2]
            order = math.log2(abs(d1 / d2)) if d2 != 0 else math.inf
            extrapolated = values[-1] + d2 / (2**order - 1) if math.isfinite(order) else values[-1]
            print(
                f"{key}: order {order:.3f}, extrapolated {extrapolated:.7g}, error of the finest {values[-1] - extrapolated:.2e}"
            )


if __name__ == "__main__":
    main()
