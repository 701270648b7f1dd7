"""A fed step against a fixed one: the stepping cost per step attempt, per Newton iteration, and a whole run per step (docs/performance.md).

Times ``ColumnSolver._step`` (both stages, the error estimate: the solver's work) inside
``simulate``, and the whole ``simulate`` call, for a fixed-drive pile (W* = 57, Q* = 31.5) and
the fed heap of the fed-heap scenario at the same number of cells; CPU time, best of
``--rounds`` runs after a warm-up, the fixed and the fed run interleaved (this machine's speed
drifts by ±20 % over minutes).

    python3 docs/scripts/fed_vs_fixed_step.py [--cells 100 400 1600] [--rounds 8] [--parts]

``--parts``: instead, where a whole run's time goes, per accepted step (µs, best run of
``--rounds``): the stepping (``ColumnSolver._step``), the steady residual of accepted steps
(``Scheme.accept``), the event monitor, the recorder and steady stop at the stored times
(``StoredTimes.land``), the diagnostics left for the end (``Recorder.arrays``), the
controller's loop (the rest of the stepping loop) and the set-up (the rest of ``simulate``).
"""

from __future__ import annotations

import argparse
import importlib
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import Any

from heaptransient import Scene, simulate
from heaptransient.solvers.controller import ColumnSolver


def _scenes(n: int) -> dict[str, Scene]:
    """The fixed-drive pile and the fed heap compared, on n cells."""
    return {
        "fixed": Scene().with_overrides(cells=n, width=57, flux=31.5),
        "fed": Scene().with_overrides(cells=n, width=57, feed=31.5, length=1000, initial_angle=24.5, t_end=200),
    }


@contextmanager
def timing(targets: Iterable[tuple[str, Any, str]]) -> Iterator[dict[str, float]]:
    """While open, every call of ``owner.name`` adds its CPU seconds to the yielded dict under its label."""
    spent: dict[str, float] = {}
    originals = []
    for label, owner, name in targets:
        original = getattr(owner, name)

        def timed(*args: Any, _label: str = label, _original: Any = original, **kwargs: Any) -> Any:
            start = time.process_time()
            try:
                return _original(*args, **kwargs)
            finally:
                spent[_label] = spent.get(_label, 0.0) + time.process_time() - start

        originals.append((owner, name, original))
        setattr(owner, name, timed)
    try:
        yield spent
    finally:
        for owner, name, original in originals:
            setattr(owner, name, original)


def costs(scenes: dict[str, Scene], rounds: int) -> dict[str, dict[str, float]]:
    """Per scene: best CPU seconds in ColumnSolver._step and in the whole run, step attempts, steps, Newton iterations."""
    out = {name: {"step": float("inf"), "run": float("inf")} for name in scenes}
    with timing([("step", ColumnSolver, "_step")]) as spent:
        for scene in scenes.values():
            simulate(scene)  # warm-up
        for _ in range(rounds):
            for name, scene in scenes.items():
                spent.clear()
                start = time.process_time()
                info = simulate(scene).solver_info
                run = time.process_time() - start
                row = out[name]
                row["step"], row["run"] = min(row["step"], spent.get("step", 0.0)), min(row["run"], run)
                row["attempts"] = info["steps"] + info["rejected"] + info["newton_failures"]
                row["steps"], row["iterations"] = info["steps"], info["newton_iterations"]
    return out


PARTS = (
    ("stepping", "heaptransient.solvers.controller", "ColumnSolver", "_step"),
    ("steady residual", "heaptransient.solvers.schemes", "Scheme", "accept"),
    ("monitor", "heaptransient.run.events", "FixedRunMonitor", "__call__"),
    ("monitor", "heaptransient.run.fed_simulation", "PhaseMonitor", "__call__"),
    ("recorder and steady stop", "heaptransient.run.landings", "StoredTimes", "land"),
    ("diagnostics at the end", "heaptransient.run.recorder", "Recorder", "arrays"),
    ("phases", "heaptransient.run.driver", "", "solve_phase"),
)
INSIDE_PHASES = ("stepping", "steady residual", "monitor", "recorder and steady stop")


def parts(scenes: dict[str, Scene], rounds: int) -> dict[str, dict[str, float]]:
    """Per scene: µs per accepted step in each of :data:`PARTS` (exclusive of the parts inside it) and the set-up."""
    targets = []
    for label, module, cls, name in PARTS:
        owner = importlib.import_module(module)
        targets.append((label, getattr(owner, cls) if cls else owner, name))
    out: dict[str, dict[str, float]] = {}
    with timing(targets) as spent:
        for scene in scenes.values():
            simulate(scene)  # warm-up
        for name, scene in scenes.items():
            best: tuple[float, dict[str, float], int] | None = None
            for _ in range(rounds):
                spent.clear()
                start = time.process_time()
                steps = simulate(scene).solver_info["steps"]
                total = time.process_time() - start
                if best is None or total < best[0]:
                    best = (total, dict(spent), steps)
            assert best is not None
            total, row, steps = best
            phases = row.pop("phases")  # the whole of every solve_phase call
            inside = sum(row.get(label, 0.0) for label in INSIDE_PHASES)
            row["stepping loop"] = phases - inside
            row["set-up"] = total - phases - row.get("diagnostics at the end", 0.0)
            out[name] = {k: v / steps * 1e6 for k, v in {**row, "whole run": total}.items()}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cells", type=int, nargs="+", default=[100, 400, 1600])
    parser.add_argument("--rounds", type=int, default=8)
    parser.add_argument("--parts", action="store_true", help="where a whole run's time goes, per accepted step")
    args = parser.parse_args()
    if args.parts:
        for n in args.cells:
            rows = parts(_scenes(n), args.rounds)
            labels = list(rows["fixed"])
            print(f"\n{n} cells, µs per accepted step | fixed | fed")
            for label in labels:
                print(f"{label:28s} | {rows['fixed'].get(label, 0.0):7.1f} | {rows['fed'].get(label, 0.0):7.1f}")
        return
    print(
        "| N | µs / step attempt fixed, fed (fed/fixed) | µs / Newton it. fixed, fed | Newton it. / step fixed, fed "
        "| whole run µs / step fixed, fed (fed/fixed) |"
    )
    print("|---|---|---|---|---|")
    for n in args.cells:
        f, d = (costs(_scenes(n), args.rounds)[k] for k in ("fixed", "fed"))
        step_f, step_d = f["step"] / f["attempts"] * 1e6, d["step"] / d["attempts"] * 1e6
        run_f, run_d = f["run"] / f["steps"] * 1e6, d["run"] / d["steps"] * 1e6
        print(
            f"| {n} | {step_f:.0f}, {step_d:.0f} ({step_d / step_f:.2f}) "
            f"| {f['step'] / f['iterations'] * 1e6:.1f}, {d['step'] / d['iterations'] * 1e6:.1f} "
            f"| {f['iterations'] / f['attempts']:.1f}, {d['iterations'] / d['attempts']:.1f} "
            f"| {run_f:.0f}, {run_d:.0f} ({run_d / run_f:.2f}) |"
        )


if __name__ == "__main__":
    main()
