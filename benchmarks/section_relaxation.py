"""Relaxation of the cross-channel section from rest to its steady state at W* = 57, θ(Q* = 31.5 of the column).

    PYTHONPATH=. python3 benchmarks/section_relaxation.py [--ny 24 --nz 48 --t-end 400]

Steps the section with ``solver="heap-section"`` (TR-BDF2, the column's step controller) from
rest to ``t_end`` and prints the wall time, steps and Newton iterations, the steady residual
and the distance to the steady section of :func:`heaptransient.section.steady.steady_section`.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from heaptransient import Scene
from heaptransient.column.grid import DepthGrid
from heaptransient.section import SectionGrid, SectionPDE
from heaptransient.section.steady import steady_section


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ny", type=int, default=24)
    parser.add_argument("--nz", type=int, default=48)
    parser.add_argument("--t-end", type=float, default=400.0)
    parser.add_argument("--rtol", type=float, default=1e-4)
    parser.add_argument("--wall", default="coulomb")
    parser.add_argument("--newton", default="exact", choices=("exact", "chord"))
    args = parser.parse_args()
    scene = Scene().with_overrides(width=57.0, flux=31.5)
    steady = scene.steady()
    grid = SectionGrid(DepthGrid(1.6 * steady.h, args.nz, "quadratic"), 57.0, args.ny, args.wall, True, 0.5)
    eq = SectionPDE(grid, scene.material, steady.tan_theta, eps=1e-3, velocity_scale=steady.v_surf)
    target, _ = steady_section(eq)
    t0 = time.perf_counter()
    end, info = eq.solve(
        eq.make_state(),
        t_range=args.t_end,
        dt=1e-3,
        solver="heap-section",
        tracker=None,
        ret_info=True,
        rtol=args.rtol,
        newton=args.newton,
    )
    elapsed = time.perf_counter() - t0
    s = info["solver"]
    u = end.data.ravel()
    print(
        f"cells={grid.cells} t_end={args.t_end:g} wall time={elapsed:.2f} s steps={s['steps']} rejected={s['rejected']} "
        f"newton={s['newton_iterations']} residual={eq.residual(u):.2e} "
        f"max|u - steady|/max u = {np.abs(u - target).max() / target.max():.2e}  q={eq.flux(u):.6g} (steady {eq.flux(target):.6g})"
    )
    history = np.array(s["history_residual"])
    times = np.array(s["history_t"])
    for level in (1e-2, 1e-4, 1e-6):
        below = np.nonzero(history < level)[0]
        if below.size:
            print(f"  residual < {level:g} from t = {times[below[0]]:.4g}")


if __name__ == "__main__":
    main()
