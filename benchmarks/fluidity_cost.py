r"""Cost floor of the non-local heap (issue #15): its steady state against the local law's run, at equal accuracy.

    PYTHONPATH=. python3 benchmarks/fluidity_cost.py [--repeats 3] [--json out.json]

The heap at W* = 57 at the local law's θ(Q* = 31.5) = 25.003° (both laws at the same fixed slope,
so that neither pays a θ(Q) search), on the scene's own grids with 50 … 800 cells:

* **local** — the local μ(I) column as the package runs it, ``simulate`` from rest to steady
  (the solver's wall time, ``Result.wall_time``); error: V_surf and q against the closed form
  (:mod:`heaptransient.theory.steady`; the regularisation's error included, as a user gets it);
* **non-local, steady** — :meth:`HeapFluidityPDE.steady_state` (pseudo-transient Newton), timed
  around the call; error against the collocation oracle
  (:func:`heaptransient.theory.fluidity.steady_profile`, tol 1e-10, on the same depth);
* **non-local, run** — ``simulate`` from rest to steady, as the local row.

Each time is the fastest of ``--repeats`` (the three kinds interleaved, so a busy machine slows
all alike). "At equal accuracy": the time at which each kind's work–precision line (log–log
interpolation between grids) reaches the error 1e-3 and 1e-4 in V_surf. The floor: the steady
non-local solve within 3× the local law's run. Timings are noisy (2–3× on the shared machine).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

import numpy as np

from heaptransient import Scene, simulate
from heaptransient.fluidity.heap import HeapFluidityPDE
from heaptransient.theory.fluidity import steady_profile

CELLS = (50, 100, 200, 400, 800)
TARGETS = (1e-3, 1e-4)
LOCAL = Scene(name="cost-local").with_overrides(width=57, flux=31.5)
THETA_DEG = LOCAL.steady().theta_deg


def scenes(cells: int) -> tuple[Scene, Scene]:
    """The local and the non-local heap at the same fixed slope on ``cells`` cells."""
    local = Scene(name="cost-local").with_overrides(width=57, angle=THETA_DEG, cells=cells)
    return local, local.with_overrides(name="cost-nonlocal", rheology="nonlocal")


def _oracle(eq: HeapFluidityPDE) -> Any:
    m = eq.scene.material
    return steady_profile(eq.law, eq.tan_theta, float(eq.scene.width), m.mu_w, m.phi, eq.grid.depth, tol=1e-10)


def measure(cells_list: tuple[int, ...] = CELLS, repeats: int = 3) -> dict[str, Any]:
    """Errors and fastest times of the three kinds on every grid (module docstring)."""
    for scene in scenes(cells_list[0]):  # compile and cache the kernels before anything is timed
        simulate(scene)
    rows = []
    for cells in cells_list:
        local, nonlocal_ = scenes(cells)
        eq = HeapFluidityPDE(nonlocal_)
        truth = _oracle(eq)
        times: dict[str, list[float]] = {"local": [], "steady": [], "run": []}
        for _ in range(repeats):
            r_local = simulate(local)
            times["local"].append(r_local.wall_time)
            eq = HeapFluidityPDE(nonlocal_)
            start = time.perf_counter()
            y, _ = eq.steady_state()
            times["steady"].append(time.perf_counter() - start)
            r_run = simulate(nonlocal_)
            times["run"].append(r_run.wall_time)
        cf = r_local.closed_form
        rows.append(
            {
                "cells": cells,
                "local_time": min(times["local"]),
                "local_err_v": abs(r_local.final["v_surf"] / cf.v_surf - 1.0),
                "local_err_q": abs(r_local.final["q"] / cf.q - 1.0),
                "local_steps": r_local.solver_info["steps"],
                "steady_time": min(times["steady"]),
                "steady_err_v": abs(eq.surface_velocity(y) / truth.surface_velocity - 1.0),
                "steady_err_q": abs(eq.flux(y) / truth.flux - 1.0),
                "run_time": min(times["run"]),
                "run_err_v": abs(r_run.final["v_surf"] / truth.surface_velocity - 1.0),
                "run_steps": r_run.solver_info["steps"],
            }
        )
    return {"theta_deg": THETA_DEG, "rows": rows, "at_equal_accuracy": equal_accuracy(rows)}


def _time_at(errors: list[float], times: list[float], target: float) -> float | None:
    """log–log interpolation of the time at which the error reaches ``target`` (None outside the range)."""
    e, t = np.log(errors), np.log(times)
    for i in range(len(e) - 1):
        lo, hi = sorted((e[i], e[i + 1]))
        if lo <= math.log(target) <= hi and e[i] != e[i + 1]:
            w = (math.log(target) - e[i]) / (e[i + 1] - e[i])
            return float(math.exp(t[i] + w * (t[i + 1] - t[i])))
    return None


def equal_accuracy(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    out = []
    for target in TARGETS:
        entry: dict[str, Any] = {"error": target}
        for kind in ("local", "steady", "run"):
            entry[kind] = _time_at([r[f"{kind}_err_v"] for r in rows], [r[f"{kind}_time"] for r in rows], target)
        if entry["local"] and entry["steady"]:
            entry["steady_over_local"] = entry["steady"] / entry["local"]
        if entry["local"] and entry["run"]:
            entry["run_over_local"] = entry["run"] / entry["local"]
        out.append(entry)
    return out


def _ms(x: float | None) -> str:
    return "—" if x is None else f"{1e3 * x:.0f} ms"


def table(data: dict[str, Any]) -> str:
    out = [
        "| cells | local run: V_surf err | time | non-local steady: V_surf err | time | non-local run: V_surf err | time |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in data["rows"]:
        out.append(
            f"| {r['cells']} | {r['local_err_v']:.1e} | {_ms(r['local_time'])} | {r['steady_err_v']:.1e} "
            f"| {_ms(r['steady_time'])} | {r['run_err_v']:.1e} | {_ms(r['run_time'])} |"
        )
    out += [
        "",
        "| V_surf error | local run | non-local steady | ratio | non-local run | ratio |",
        "|---|---|---|---|---|---|",
    ]
    for e in data["at_equal_accuracy"]:
        ratio = e.get("steady_over_local")
        run_ratio = e.get("run_over_local")
        out.append(
            f"| {e['error']:.0e} | {_ms(e['local'])} | {_ms(e['steady'])} | {'—' if ratio is None else f'{ratio:.2f}'} "
            f"| {_ms(e['run'])} | {'—' if run_ratio is None else f'{run_ratio:.2f}'} |"
        )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--cells", type=int, nargs="+", default=list(CELLS))
    p.add_argument("--json", help="write the measurements here")
    args = p.parse_args(argv)
    data = measure(tuple(args.cells), args.repeats)
    print(f"W* = 57, θ = {data['theta_deg']:.4f}° (the local θ(Q* = 31.5))")
    print(table(data))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(data, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
