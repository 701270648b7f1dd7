"""Cost of one Newton iteration of the section against the number of cells (assembly, SuperLU, AMG-GMRES).

    PYTHONPATH=. python3 benchmarks/section_newton_cost.py [--max-cells 100000] [--orderings]

At W* = 57 and the column's θ(Q* = 31.5), on a flowing state (the coarse steady section
interpolated), one backward-Euler Newton matrix M − hJ with h one flow-through time: the
time of F and J, of a SuperLU factorisation + solve, of an AMG set-up + GMRES solve and of a
GMRES solve reusing the hierarchy; then the fitted exponents of time against cells. With
``--orderings``, also SuperLU's factorisation time and fill nnz(L + U) of the same matrix under
each of its column orderings (:data:`ORDERINGS`; the package uses the first).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.interpolate import RegularGridInterpolator

from heaptransient import Scene
from heaptransient.column.grid import DepthGrid
from heaptransient.section import SectionGrid, SectionPDE
from heaptransient.section.steady import steady_section
from heaptransient.solvers.sparse_newton import NewtonMatrix

ORDERINGS = (("MMD_AT_PLUS_A", {"SymmetricMode": True}), ("COLAMD", {}), ("MMD_ATA", {}))
"""SuperLU's fill-reducing orderings compared by ``--orderings`` (the first is NewtonMatrix's)."""


def orderings(lu_matrix, h, jac):
    """'name time fill' of SuperLU's factorisation of M − hJ under each of :data:`ORDERINGS`."""
    from scipy.sparse import csc_matrix
    from scipy.sparse.linalg import splu

    a = lu_matrix.matrix(h, jac)
    op = lu_matrix.operator
    transposed = csc_matrix((a.data, op.indices, op.indptr), shape=a.shape)  # as NewtonMatrix factorises it
    out = []
    for spec, options in ORDERINGS:

        def factorise(spec=spec, options=options):
            return splu(transposed, permc_spec=spec, options=options)

        seconds = best(factorise, 2)
        lu = factorise()
        out.append(f"{spec} {seconds * 1e3:.1f} ms fill {lu.L.nnz + lu.U.nnz}")
    return "  ".join(out)


def best(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--max-cells", type=int, default=100_000)
    parser.add_argument("--amg-max-cells", type=int, default=20_000, help="measure AMG only up to this many cells")
    parser.add_argument("--orderings", action="store_true", help="also compare SuperLU's column orderings")
    args = parser.parse_args()
    scene = Scene().with_overrides(width=57.0, flux=31.5)
    steady = scene.steady()
    depth = 1.6 * steady.h

    def make(ny, nz):
        grid = SectionGrid(DepthGrid(depth, nz, "quadratic"), 57.0, ny, "coulomb", True, 0.5)
        return SectionPDE(grid, scene.material, steady.tan_theta, eps=1e-3, velocity_scale=steady.v_surf)

    coarse = make(24, 48)
    u, _ = steady_section(coarse)
    g = coarse.grid
    field = RegularGridInterpolator(
        (g.y_centres, g.depth.centres), u.reshape(g.shape), bounds_error=False, fill_value=None
    )
    rows = []
    ny = 16
    while 2 * ny * ny <= args.max_cells * 1.01:
        eq = make(ny, 2 * ny)
        gy, gz = np.meshgrid(eq.grid.y_centres, eq.grid.depth.centres, indexing="ij")
        state = field(np.stack([gy.ravel(), gz.ravel()], axis=1))
        op = eq.operator
        h = depth / steady.v_surf
        _, jac = op.force_and_jacobian(state)
        rhs = np.ones(eq.cells)
        t_fj = best(lambda: op.force_and_jacobian(state))  # noqa: B023
        lu = NewtonMatrix(op, eq.mass, "lu")
        t_lu = best(lambda: lu.solve(h, jac, rhs))  # noqa: B023
        amg = NewtonMatrix(op, eq.mass, "amg")

        def fresh(amg=amg, h=h, jac=jac, rhs=rhs):
            amg.new_solve()
            amg.solve(h, jac, rhs)

        measure_amg = eq.cells <= args.amg_max_cells
        t_amg = best(fresh) if measure_amg else math.nan
        t_reuse = best(lambda: amg.solve(h, jac, rhs)) if measure_amg else math.nan  # noqa: B023
        rows.append((eq.cells, t_fj, t_lu, t_amg, t_reuse))
        print(f"cells={eq.cells:7d}  F+J={t_fj * 1e3:8.2f} ms  LU={t_lu * 1e3:8.2f} ms  "
              f"AMG set-up+solve={t_amg * 1e3:8.2f} ms  AMG reused={t_reuse * 1e3:8.2f} ms")  # fmt: skip
        if args.orderings:
            print(f"             SuperLU orderings: {orderings(lu, h, jac)}")
        ny = int(round(ny * math.sqrt(2)))
    data = np.array(rows)
    for k, name in ((1, "F+J"), (2, "LU"), (3, "AMG set-up+solve"), (4, "AMG reused")):
        big = (data[:, 0] >= 4000) & np.isfinite(data[:, k])
        if big.sum() < 2:
            continue  # too few sizes of at least 4000 cells to fit
        slope = np.polyfit(np.log(data[big, 0]), np.log(data[big, k]), 1)[0]
        print(f"{name}: time ∝ cells^{slope:.2f} (cells ≥ 4000)")


if __name__ == "__main__":
    main()
