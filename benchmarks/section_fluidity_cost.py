"""The steady cross-channel section with the local μ(I) law and with the non-local fluidity law: cost and values.

W* = 57, Q* = 31.5 (glass beads), the half channel. Two measurements, the laws interleaved, fastest of
``--repeats``:

* **one steady solve at a fixed slope** on the same grid (``--cells`` × ``--cells-y`` cells, ``grid_depth``
  ``--depth``), at the local column's θ(Q*): the local section continued in γ̇ε from 1e-3 to the scene's
  (:func:`heaptransient.section.heap.continuation_eps`), the non-local one continued in the walls' uε
  (:meth:`heaptransient.fluidity.section_model.SectionFluidityPDE.steady_state`);
* **each law's own θ(Q*)** (``flux=31.5``, the secant on steady solves; the grids each law's own rule
  sizes), beside the fluidity column's.

Values: V_surf on the centre line and at the wall, the flowing depth h there (from the velocity), q, the
centre line's surface shear rate and the creep length 5 d below its h (non-local).

    PYTHONPATH=. python3 benchmarks/section_fluidity_cost.py [--repeats 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from heaptransient import Scene
from heaptransient.column.model import HeapFlowPDE
from heaptransient.fluidity.heap import HeapFluidityPDE
from heaptransient.fluidity.section_heap import HeapSectionFluidityPDE
from heaptransient.run.section_diagnostics import diagnose_state
from heaptransient.section.heap import HeapSectionPDE, _section_grid, continuation_eps
from heaptransient.section.model import SectionPDE
from heaptransient.section.steady import steady_section

WIDTH, FLUX = 57.0, 31.5


def local_steady(scene: Scene, tan: float) -> tuple[SectionPDE, np.ndarray, dict]:
    """The local section's steady state at tan θ on the scene's grid, continued in γ̇ε (as HeapSectionPDE does)."""
    column = HeapFlowPDE(scene)
    grid = _section_grid(scene, column)
    num, u, total = scene.numerics, None, {"steps": 0, "newton_iterations": 0, "rhs_evaluations": 0}
    for eps in continuation_eps(num.eps):
        eq = SectionPDE(grid, scene.material, tan, eps=eps, kind=num.regularisation,
                        wall_eps=eps if num.wall_eps is None else num.wall_eps, velocity_scale=column.velocity_scale)  # fmt: skip
        u, info = steady_section(eq, u0=u)
        total = {k: total[k] + info[k] for k in total}
    assert u is not None
    return eq, u, total


def local_values(eq: SectionPDE, u: np.ndarray) -> dict:
    d = diagnose_state(eq, u)
    return {"v_centre": d["v_surf"], "v_wall": d["v_wall"], "h_centre": d["h"], "h_wall": d["h_wall"], "q": d["q"],
            "surface_shear_rate": 0.0, "creep_length": None}  # fmt: skip


def nonlocal_values(eq: HeapSectionFluidityPDE, y: np.ndarray) -> dict:
    return {
        "v_centre": eq.centre_surface_velocity(y), "v_wall": eq.wall_surface_velocity(y),
        "h_centre": eq.centre_flowing_depth(y), "h_wall": eq.wall_flowing_depth(y), "q": eq.flux(y),
        "surface_shear_rate": eq.centre_surface_shear_rate(y), "creep_length": eq.creep_length(y),
    }  # fmt: skip


def fixed_slope(cells: int, cells_y: int, depth: float, repeats: int) -> dict:
    base = Scene().with_overrides(width=WIDTH, flux=FLUX, cells=cells, cells_y=cells_y, grid_depth=depth)
    tan = base.steady().tan_theta
    angle = float(np.degrees(np.arctan(tan)))
    out: dict = {"theta_deg": angle, "grid": [cells_y // 2, cells], "depth": depth}
    times: dict[str, list[float]] = {"local": [], "nonlocal": []}
    for _ in range(repeats):
        scene = base.with_overrides(model="section", angle=angle)
        t = time.perf_counter()
        eq, u, info = local_steady(scene, tan)
        times["local"].append(time.perf_counter() - t)
        out["local"] = {**local_values(eq, u), **info}
        nl = HeapSectionFluidityPDE(scene.with_overrides(rheology="nonlocal"))
        t = time.perf_counter()
        y, info = nl.steady_state()
        times["nonlocal"].append(time.perf_counter() - t)
        out["nonlocal"] = {**nonlocal_values(nl, y), **info, "residual": nl.residual(y)}
    for law in times:
        out[law]["time_s"] = min(times[law])
    return out


def own_angles(repeats: int) -> dict:
    out: dict = {}
    base = Scene().with_overrides(width=WIDTH, flux=FLUX)
    times: dict[str, list[float]] = {"local": [], "nonlocal": [], "column": []}
    for _ in range(repeats):
        t = time.perf_counter()
        eq = HeapSectionPDE(base.with_overrides(model="section"))
        u, _ = steady_section(eq)
        times["local"].append(time.perf_counter() - t)
        out["local"] = {"theta_deg": eq.theta_deg, "steady_solves": eq.steady_solves, "grid": list(eq.grid.shape),
                        "depth": eq.grid.depth.depth, **local_values(eq, u)}  # fmt: skip
        t = time.perf_counter()
        nl = HeapSectionFluidityPDE(base.with_overrides(model="section", rheology="nonlocal"))
        y, _ = nl.steady_state()
        times["nonlocal"].append(time.perf_counter() - t)
        out["nonlocal"] = {"theta_deg": nl.theta_deg, "steady_solves": nl.steady_solves, "grid": list(nl.grid.shape),
                           "depth": nl.grid.depth.depth, "notes": nl.notes, **nonlocal_values(nl, y)}  # fmt: skip
        t = time.perf_counter()
        col = HeapFluidityPDE(base.with_overrides(rheology="nonlocal"))
        yc, _ = col.steady_state()
        times["column"].append(time.perf_counter() - t)
        out["column"] = {
            "theta_deg": col.theta_deg, "v_surf": col.surface_velocity(yc), "static_depth": col.static_depth(yc),
            "q": col.flux(yc), "surface_shear_rate": col.surface_shear_rate(yc),
            "creep_length": col.decay_length(yc, col.static_depth(yc) + 5.0),
        }  # fmt: skip
    for law in times:
        out[law]["time_s"] = min(times[law])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cells", type=int, default=200)
    parser.add_argument("--cells-y", type=int, default=24)
    parser.add_argument("--depth", type=float, default=80.0)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    result = {"fixed_slope": fixed_slope(args.cells, args.cells_y, args.depth, args.repeats),
              "own_angle": own_angles(args.repeats)}  # fmt: skip
    text = json.dumps(result, indent=2, default=float)
    print(text)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            fh.write(text)


if __name__ == "__main__":
    main()
