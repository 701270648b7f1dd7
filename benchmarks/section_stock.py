"""The section's stepping against py-pde's fastest stock solver on the same 2-D semi-discrete equation.

    PYTHONPATH=. python3 benchmarks/section_stock.py [--ny 24 --nz 48 --t-end 100]

Relaxation from rest at W* = 57, θ of the column's Q* = 31.5 (half width, Coulomb walls,
γ̇ε = 10⁻³) to ``t_end``: ``heap-section`` (TR-BDF2) and py-pde's ``"scipy"`` solver (solve_ivp
BDF) given the section's 3×3-block ``jac_sparsity`` (what a careful user would pass; the stock
solver gets ``SectionPDE.evolution_rate``, i.e. the same compiled F divided by the mass). The
error of each run is max|u − u_ref|/max u_ref at ``t_end`` against ``heap-section`` (chord Newton) at rtol = 1e-9.
Prints the stepping wall time and the error of each tolerance.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pde.solvers.base import SolverBase
from scipy.sparse import csr_matrix

from heaptransient import Scene
from heaptransient.column.grid import DepthGrid
from heaptransient.section import SectionGrid, SectionPDE


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ny", type=int, default=24)
    parser.add_argument("--nz", type=int, default=48)
    parser.add_argument("--t-end", type=float, default=100.0)
    parser.add_argument(
        "--stock-limit", type=float, default=300.0, help="skip stock tolerances after a run this long (s)"
    )
    args = parser.parse_args()
    scene = Scene().with_overrides(width=57.0, flux=31.5)
    steady = scene.steady()
    grid = SectionGrid(DepthGrid(1.6 * steady.h, args.nz, "quadratic"), 57.0, args.ny, "coulomb", True, 0.5)
    eq = SectionPDE(grid, scene.material, steady.tan_theta, eps=1e-3, velocity_scale=steady.v_surf)

    def heap(rtol, newton="exact"):
        solver = SolverBase.from_name("heap-section", pde=eq, rtol=rtol, atol=rtol, newton=newton)
        stepper = solver.make_stepper(eq.make_state(), 1e-3)
        state = eq.make_state()
        t0 = time.perf_counter()
        stepper(state, 0.0, args.t_end)
        return state.data.ravel().copy(), time.perf_counter() - t0, solver.info["steps"]

    def stock(rtol):
        op = eq.operator
        pattern = csr_matrix((np.ones(op.nonzeros), op.indices, op.indptr), shape=(eq.cells, eq.cells))
        solver = SolverBase.from_name(
            "scipy", pde=eq, backend="numpy", method="BDF", rtol=rtol, atol=rtol * steady.v_surf, jac_sparsity=pattern
        )
        state = eq.make_state()
        stepper = solver.make_stepper(state, 1e-3)
        t0 = time.perf_counter()
        stepper(state, 0.0, args.t_end)
        return state.data.ravel().copy(), time.perf_counter() - t0, solver.info.get("steps", -1)

    reference, _, _ = heap(1e-9, "chord")
    scale = np.abs(reference).max()
    print(f"cells={grid.cells} t_end={args.t_end:g}")
    for newton in ("exact", "chord"):
        for rtol in (1e-3, 1e-4, 1e-5, 1e-6):
            u, seconds, steps = heap(rtol, newton)
            error = np.abs(u - reference).max() / scale
            print(
                f"heap-section trbdf2 {newton} Newton rtol={rtol:g}: {seconds:.3f} s, {steps} steps, error {error:.2e}"
            )
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6):
        u, seconds, steps = stock(rtol)
        print(
            f"py-pde scipy BDF + jac_sparsity rtol={rtol:g}: {seconds:.3f} s, error {np.abs(u - reference).max() / scale:.2e}"
        )
        if seconds > args.stock_limit:
            break


if __name__ == "__main__":
    main()
