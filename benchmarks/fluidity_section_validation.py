r"""The steady non-local section against the paper's measurements (docs/validation.md), at equal Q*.

    PYTHONPATH=. python3 benchmarks/fluidity_section_validation.py --only 'W*=19 ' 'Q*=16.5'   # two cases, ≈ 1 min
    PYTHONPATH=. python3 benchmarks/fluidity_section_validation.py [--json out.json]         # all 15, ≈ 6 min

(23 Dec 2026: 13–34 s a case. Before the sparse Newton's fix of that day, W* = 283 at Q* = 89 had
not finished its θ(Q*) search after 20 min and W* = 142, Q* = 16.5 raised SteadyFailure after
≈ 30 min, 300 pseudo-time steps: docs/nonlocal.md, "The section that solves it".)

The cross-channel section with the non-local fluidity law (``model=section``, ``rheology=nonlocal``:
A = 0.48, the linear variant, ∂g/∂n = 0 at the surface and the walls, Coulomb glass walls; nothing
tuned), the half channel, steady states only
(:meth:`heaptransient.fluidity.section_model.SectionFluidityPDE.steady_state`): each case's θ(Q*) is
the section's own (``flux=``: the secant of :class:`~heaptransient.fluidity.section_heap.HeapSectionFluidityPDE`
on steady solves), on the depth grid its rule sizes (deepened where the centre line flows deeper
than the column). The cases are those of benchmarks/section_validation.py (the paper's quoted ones: fig:vel Q* = 89
at W* = 19 … 570, W* = 142 Q* = 16.5, W* = 57 Q* = 31.5; h* = 75 at W* = 570; the floors in X =
Q*/W*^(5/2) at W* = 57, whose 12 cases with X ≤ 1e-2 give the exponents of V_surf and h against Q).

Reported: θ(Q*), V_surf on the centre line and at the wall, V_surf(y)/V_max at y/W = 0.05 … 0.4, h
on the centre line and at the wall from the velocity (:mod:`heaptransient.section.flowing_depth`,
2 z₅ − z₂₀) and the static depth (μ = μs), the centre line's surface shear rate γ̇(0) and its creep
length 5 d below h; the column's closed form beside them; V_max(19)/V_max(570).

**How close** (``--cells``, ``--cells-y``; default 200 × 32, i.e. 200 × 16 on the half channel): each
case is solved again at its θ on the grid halved each way (same depth); the relative difference
fine − coarse, divided by 3 (second order: tests/physics/test_section_fluidity_physics.py), estimates the
fine grid's error (``err``). At W* = 57, Q* = 31.5 the error of V_surf(W/2) and q on 200 × 32 against
the Richardson value of 4 grids is 2e-4 and 3e-4; the wall value converges more slowly (a layer
≈ 1 d wide at the wall's top, docs/validation.md).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import section_validation as sv  # noqa: E402  (the same cases, the column's closed form)

from heaptransient import Scene  # noqa: E402
from heaptransient.fluidity.section_heap import THETA_SOURCE, HeapSectionFluidityPDE  # noqa: E402
from heaptransient.section.across import centre_value, wall_value  # noqa: E402
from heaptransient.solvers.sparse import SteadyFailure  # noqa: E402
from heaptransient.tools.jsonio import write_json  # noqa: E402

BASE = Scene(name="fluidity_section_validation").with_overrides(model="section", rheology="nonlocal")
CASE_NAMES = tuple(case["name"] for case in sv.cases())
"""The cases run here: all of :func:`section_validation.cases` (the paper's quoted ones, h* = 75 at W* = 570, the floors in X)."""
COMPARED = ("v_centre", "v_wall", "q", "h_centre", "h_wall", "static_centre", "surface_shear_rate", "creep_length")
"""The values whose coarse-grid difference is reported."""
PROGRESS = ("theta_deg", "v_centre", "v_wall", "q", "h_centre", "h_wall", "static_centre", "static_wall", "profile",
            "surface_shear_rate", "creep_length", "err")  # fmt: skip
"""What each case prints when it is done (stderr)."""


def values(eq: HeapSectionFluidityPDE, y: np.ndarray) -> dict[str, Any]:
    """The diagnostics of one steady state (module docstring)."""
    grid = eq.grid
    v = eq.surface_velocity(y)
    vmax = eq.centre_surface_velocity(y)
    static = eq.static_depths(y)
    return {
        "theta_deg": eq.theta_deg, "q": eq.flux(y), "v_centre": vmax, "v_wall": eq.wall_surface_velocity(y),
        "profile": [float(p) for p in np.interp(np.array(sv.Y_PROFILE) * grid.width, grid.y_centres, v) / vmax],
        "h_centre": eq.centre_flowing_depth(y), "h_wall": eq.wall_flowing_depth(y),
        "static_centre": float(centre_value(grid, static)), "static_wall": float(wall_value(grid, static)),
        "surface_shear_rate": eq.centre_surface_shear_rate(y), "creep_length": eq.creep_length(y),
        "residual": eq.residual(y), "depth": grid.depth.depth, "grid": list(grid.shape),
    }  # fmt: skip


def run_case(case: dict[str, Any], cells: int, cells_y: int) -> dict[str, Any]:
    """The case at its own θ(Q*) on ``cells`` × ``cells_y``, and again at that θ on the grid halved each way."""
    w, q = case["width"], case["q"]
    scene = BASE.with_overrides(name=f"section-W{w:g}-Q{q:.6g}", width=w, flux=q, cells=cells, cells_y=cells_y)
    t = time.perf_counter()
    eq = HeapSectionFluidityPDE(scene)
    y, info = eq.steady_state()
    fine = values(eq, y)
    wall_time = time.perf_counter() - t
    coarse_scene = scene.with_overrides(
        flux=None, angle=eq.theta_deg, cells=cells // 2, cells_y=max(cells_y // 2, 8), grid_depth=eq.grid.depth.depth
    )
    ec = HeapSectionFluidityPDE(coarse_scene)
    yc, _ = ec.steady_state()
    coarse = values(ec, yc)
    err = {k: (fine[k] - coarse[k]) / 3.0 / fine[k] for k in COMPARED if math.isfinite(fine[k]) and fine[k] != 0}
    return {
        "name": case["name"], "width": w, "q": q, "measured": case["measured"], **fine, "err": err,
        "theta_source": eq.theta_source, "own_theta": eq.theta_source == THETA_SOURCE["flux"], "steady_solves": eq.steady_solves, "notes": eq.notes,
        "steps": info["steps"], "wall_time_s": wall_time, "column": sv.column_values(q, w),
    }  # fmt: skip


def measure(cells: int, cells_y: int, only: list[str] | None = None) -> dict[str, Any]:
    rows: list[dict[str, Any]] = []
    failed: list[dict[str, str]] = []
    for case in sv.cases():
        if case["name"] not in CASE_NAMES or (only and not any(s in case["name"] for s in only)):
            continue
        try:
            rows.append(run_case(case, cells, cells_y))
        except SteadyFailure as err:  # reported, not hidden: the case is listed as failed
            failed.append({"name": case["name"], "error": str(err)})
            print(f"{case['name']}: failed ({err})", file=sys.stderr, flush=True)
            continue
        r = rows[-1]
        print(f"{case['name']}: {r['wall_time_s']:.0f} s, {json.dumps({k: r[k] for k in PROGRESS})}", file=sys.stderr,
              flush=True)  # fmt: skip
    out: dict[str, Any] = {"cells": cells, "cells_y": cells_y, "rows": rows, "failed": failed}
    by = {r["name"]: r for r in rows}
    a, b = by.get("fig:vel W*=19 Q*=89"), by.get("fig:vel W*=570 Q*=89")
    if a and b:
        out["vmax_ratio_19_570"] = a["v_centre"] / b["v_centre"]
        out["vmax_ratio_19_570_column"] = a["column"]["v_surf"] / b["column"]["v_surf"]
    out.update(exponents(rows))
    return out


def exponents(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The slopes of ln(V*/W*^(3/2)) and ln(h*/W*) against ln X over the rows with X ≤ 1e-2 at their own θ(Q*)
    (:func:`section_validation.summary`, the local section's fit): h on the centre line from the velocity and
    the static depth, each beside the column's."""
    out: dict[str, Any] = {}
    for depth in ("h_centre", "static_centre"):
        pts = [
            {"name": r["name"], "width": r["width"], "x": r["q"] / r["width"] ** 2.5, "column": r["column"],
             "section": {"v_centre": r["v_centre"], "h_centre": r[depth]}}
            for r in rows if r["own_theta"]
        ]  # fmt: skip
        fit = sv.summary(pts, x_max=1e-2 * (1.0 + 1e-9))  # X = 1e-2 itself is a fit case (round-off in Q*/W*^(5/2))
        if "exponent_v_centre" in fit:
            out["exponent_v"] = fit["exponent_v_centre"]
            out[f"exponent_{depth}"] = fit["exponent_h_centre"]
    return out


def table(data: dict[str, Any]) -> str:
    out = [
        "| case | θ column | θ non-local section | V_surf centre (÷ column) | V_surf wall | V/V_max at y/W = "
        + ", ".join(f"{f:g}" for f in sv.Y_PROFILE)
        + " | h from u: centre, wall (column) | static depth: centre, wall | γ̇(0) | creep length | err V_c, q, h_c |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in data["rows"]:
        c, e = r["column"], r["err"]
        out.append(
            f"| {r['name']}{'' if r['own_theta'] else ' ‡'} | {c['theta_deg']:.3f}° | {r['theta_deg']:.3f}° | {r['v_centre']:.3f} "
            f"({r['v_centre'] / c['v_surf']:.3f}) | {r['v_wall']:.3f} | {', '.join(f'{p:.3f}' for p in r['profile'])} "
            f"| {r['h_centre']:.2f}, {r['h_wall']:.2f} ({c['h_velocity']:.2f}) "
            f"| {r['static_centre']:.2f}, {r['static_wall']:.2f} | {r['surface_shear_rate']:.4f} "
            f"| {r['creep_length']:.3f} | {e['v_centre']:.0e}, {e['q']:.0e}, {e['h_centre']:.0e} |"
        )
    out.append("")
    for f in data.get("failed", []):
        out.append(f"{f['name']}: failed — {f['error']}")
    out.append("‡: the section's θ(Q*) was not found; the local column's θ (the row does not carry Q*).")
    out.append(f"Grid: {data['cells']} × {data['cells_y']} cells (the half channel: {data['cells_y'] // 2} across).")
    if "exponent_v" in data:
        v, hu, hs = data["exponent_v"], data["exponent_h_centre"], data["exponent_static_centre"]
        out.append(
            f"Exponents over the {v['points']} cases with {v['x_range'][0]:.3g} ≤ X ≤ {v['x_range'][1]:.3g}: "
            f"V_surf centre {v['section']:.3f} (column {v['column']:.3f}); centre h from u {hu['section']:.3f}, "
            f"static depth {hs['section']:.3f} (column {hu['column']:.3f})."
        )
    if "vmax_ratio_19_570" in data:
        out.append(
            f"V_max(19)/V_max(570) at Q* = 89: non-local section {data['vmax_ratio_19_570']:.3f}, "
            f"column {data['vmax_ratio_19_570_column']:.3f}."
        )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cells", type=int, default=200, help="cells in depth")
    p.add_argument("--cells-y", type=int, default=32, help="cells across the whole channel (half of them solved)")
    p.add_argument("--only", nargs="*", help="run the cases whose name contains one of these strings")
    p.add_argument("--json", help="write the measurements here")
    args = p.parse_args(argv)
    data = measure(args.cells, args.cells_y, args.only)
    print(table(data))
    if args.json:
        write_json(args.json, data, indent=1)  # the package's one encoder: NaN as null, ±inf as "inf"
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
