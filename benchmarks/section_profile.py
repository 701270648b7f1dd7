"""Where the section's stepping time goes: heap-section against py-pde's BDF on one work–precision row each.

    PYTHONPATH=. python3 benchmarks/section_profile.py [--ny 24 --nz 48 --heap-rtol 1e-4 --stock-rtol 1e-3]

The rows of ``benchmarks/work_precision.py --sections section`` (``harness.section_problem``,
``harness.section_stepper``; transient from rest to t* = 100), each run once under cProfile
after a warm-up: the time in SuperLU's factorisation, its solves, the compiled F (and J), and
the rest (Python: the step controller and Newton, scipy's BDF and its finite-difference
Jacobian), with the counts of steps and factorisations; then solve_ivp's own counts (F
evaluations, Jacobians, LU factorisations, steps) for the same BDF run.
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import harness  # noqa: E402  (beside this file)

PARTS = (("gstrf", "LU factorisation"), ("'solve' of 'SuperLU'", "LU solves"), ("section_force", "F (and J)"))


def profile(eq, v_scale, solver, rtol, t_end):
    """One run of ``solver`` at ``rtol`` under cProfile: (wall s, {part: s}, the py-pde solver)."""
    _, stepper, state = harness.section_stepper(eq, solver, rtol, v_scale)
    stepper(state, 0.0, 1.0)  # warm-up: compiled kernels and scipy's first calls
    py_pde, stepper, state = harness.section_stepper(eq, solver, rtol, v_scale)
    prof = cProfile.Profile()
    start = time.perf_counter()
    prof.enable()
    stepper(state, 0.0, t_end)
    prof.disable()
    wall = time.perf_counter() - start
    parts: dict[str, float] = {}
    for (_, _, name), (_, _, own, _, _) in pstats.Stats(prof).stats.items():  # type: ignore[attr-defined]
        part = next((label for key, label in PARTS if key in name), "rest (Python, numpy, scipy)")
        parts[part] = parts.get(part, 0.0) + own
    return wall, parts, py_pde


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ny", type=int, default=24)
    parser.add_argument("--nz", type=int, default=48)
    parser.add_argument("--t-end", type=float, default=100.0)
    parser.add_argument("--heap", default="heap-section-chord-ntol0.1", choices=sorted(harness.SECTION_SOLVERS))
    parser.add_argument("--heap-rtol", type=float, default=1e-4)
    parser.add_argument("--stock-rtol", type=float, default=1e-3)
    args = parser.parse_args()
    eq, v_scale = harness.section_problem(args.ny, args.nz)
    for solver, rtol in ((args.heap, args.heap_rtol), ("pde-scipy-sparse", args.stock_rtol)):
        wall, parts, py_pde = profile(eq, v_scale, solver, rtol, args.t_end)
        info = {k: py_pde.info.get(k) for k in ("steps", "newton_iterations", "rhs_evaluations")}
        lu = getattr(getattr(py_pde, "newton_matrix", None), "factorisations", None)
        shares = ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in sorted(parts.items()))
        print(f"{solver} rtol={rtol:g}, {eq.cells} cells: {wall:.3f} s under cProfile: {shares}; {info}, LU {lu}")
    from scipy.integrate import solve_ivp
    from scipy.sparse import csr_matrix

    op, mass = eq.operator, eq.mass
    pattern = csr_matrix((np.ones(op.nonzeros), op.indices, op.indptr), shape=(eq.cells, eq.cells))
    sol = solve_ivp(
        lambda t, y: op.force(y) / mass, (0.0, args.t_end), np.zeros(eq.cells), method="BDF",
        rtol=args.stock_rtol, atol=args.stock_rtol * v_scale, jac_sparsity=pattern, first_step=1e-3,
    )  # fmt: skip
    print(f"solve_ivp BDF rtol={args.stock_rtol:g}: steps {sol.t.size - 1}, F evaluations {sol.nfev}, "
          f"Jacobians {sol.njev}, LU factorisations {sol.nlu}")  # fmt: skip


if __name__ == "__main__":
    main()
