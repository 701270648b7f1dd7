"""A fed step against a fixed one: the stepping cost per step attempt and per Newton iteration (docs/performance.md).

Times ``ColumnSolver._step`` (both stages, the error estimate: the solver's work) inside
``simulate`` for a fixed-drive pile (W* = 57, Q* = 31.5) and the fed heap of the fed-heap
scenario at the same number of cells; CPU time, best of 5 runs after a warm-up.

    python3 docs/scripts/fed_vs_fixed_step.py [--cells 100 400 1600]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

from heaptransient import Scene, simulate
from heaptransient.solvers.controller import ColumnSolver


def stepping_cost(scene: Scene, runs: int = 5) -> tuple[float, int, int]:
    """(best CPU seconds spent in ColumnSolver._step, step attempts, Newton iterations) over ``runs`` runs."""
    spent = [0.0]
    original: Callable[..., Any] = ColumnSolver._step

    def timed(self: ColumnSolver, *args: Any, **kwargs: Any) -> Any:
        start = time.process_time()
        try:
            return original(self, *args, **kwargs)
        finally:
            spent[0] += time.process_time() - start

    ColumnSolver._step = timed  # type: ignore[method-assign]
    try:
        simulate(scene)  # warm-up
        best = float("inf")
        for _ in range(runs):
            spent[0] = 0.0
            info = simulate(scene).solver_info
            best = min(best, spent[0])
    finally:
        ColumnSolver._step = original  # type: ignore[method-assign]
    attempts = info["steps"] + info["rejected"] + info["newton_failures"]
    return best, attempts, info["newton_iterations"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, nargs="+", default=[100, 400, 1600])
    args = parser.parse_args()
    print(
        "| N | fixed µs / step | fed µs / step | fixed µs / Newton it. | fed µs / Newton it. | Newton it. / step fixed, fed |"
    )
    print("|---|---|---|---|---|---|")
    for n in args.cells:
        fixed = Scene().with_overrides(cells=n, width=57, flux=31.5)
        fed = Scene().with_overrides(cells=n, width=57, feed=31.5, length=1000, initial_angle=24.5, t_end=200)
        (tf, sf, nf), (td, sd, nd) = stepping_cost(fixed), stepping_cost(fed)
        print(
            f"| {n} | {tf / sf * 1e6:.0f} | {td / sd * 1e6:.0f} | {tf / nf * 1e6:.1f} | {td / nd * 1e6:.1f} "
            f"| {nf / sf:.1f}, {nd / sd:.1f} |"
        )


if __name__ == "__main__":
    main()
