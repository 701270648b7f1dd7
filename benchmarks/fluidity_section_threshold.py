r"""The non-local section's own flow threshold θ_c(W), h_c(W), from its steady flowing branch (issue #15).

    PYTHONPATH=. python3 benchmarks/fluidity_section_threshold.py [--cells 100] [--json out.json]   # ≈ 5 min

The fluidity column's threshold (benchmarks/fluidity_threshold.py) is Airy's, h_c = |a'_1| (A² W/μw)^(1/3)
at tan θ_c = μs + μw h_c/W; the section's centre line carries more than the width-averaged stress,
so its layer starts to flow at a lower slope. Found here as the column's steady threshold is: the
flowing branch's V_surf vanishes continuously at θ_c (a supercritical onset, as in the column), so
steady solves (:meth:`heaptransient.fluidity.section_model.SectionFluidityPDE.steady_state`, from the
seeded start) on the slopes tan θ = μs + f (tan θ_c^Airy − μs):

1. a scan f = 1, 0.9, 0.8, … down to the first slope whose centre-line V_surf is below
   :data:`STATIC_BELOW` creep velocities (the pile has not flowed: the fluidity decayed to the
   floor; :attr:`~heaptransient.fluidity.section_heap.HeapSectionFluidityPDE.creep_velocity`);
2. the three flowing slopes f₀ (the lowest of the scan with V_surf ≥ :data:`FLOWS_ABOVE` creep
   velocities), f₀ + 0.05, f₀ + 0.1, V_surf(f) through them extrapolated to 0 (quadratic): f_c,
   checked to lie between the static slope and f₀;
3. h_c: the centre line's static depth (μ first falls to μs) on the same three states, extrapolated
   to f_c (quadratic); the wall's the same way.

Nothing tuned (A = 0.48, Neumann surface and walls, Coulomb glass walls, the scene's own depth rule,
``cells`` × ``cells_y``; cells_y is raised to what the scene's wall-layer check asks near the
threshold). The column's Airy values and the paper's h_stop line are beside them.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fluidity_threshold as ft  # noqa: E402  (the column's Airy threshold and the exponent fit)

from heaptransient import Scene  # noqa: E402
from heaptransient.config.scene import wall_layer_cells_y  # noqa: E402
from heaptransient.fluidity.section_heap import HeapSectionFluidityPDE  # noqa: E402
from heaptransient.section.across import centre_value, wall_value  # noqa: E402
from heaptransient.tools.jsonio import write_json  # noqa: E402

WIDTHS = ft.WIDTHS
STATIC_BELOW = 1.0
"""A slope whose centre-line V_surf stays below the creep velocity has not flowed (W* = 57, f = 0.5: 0.28 of it;
W* = 19, f = 0.7, just above its f_c = 0.69: 8 times it)."""
FLOWS_ABOVE = 30.0
"""The three slopes of the extrapolation flow: V_surf above this many creep velocities (W* = 57: the lowest
flowing slope of the scan, f = 0.6, has 65; the first static one, f = 0.5, 0.28)."""
SCAN_STEP = 0.1
BRANCH = (0.0, 0.05, 0.1)
"""The flowing slopes f₀ + these of the extrapolation."""
BASE = Scene(name="fluidity_section_threshold").with_overrides(model="section", rheology="nonlocal")


def section(width: float, factor: float, cells: int, cells_y: int) -> HeapSectionFluidityPDE:
    """The non-local section at tan θ = μs + ``factor`` (tan θ_c^Airy − μs); cells_y raised to what the scene check asks."""
    th = ft.airy(width)
    mu_s = BASE.material.mu_s
    angle = math.degrees(math.atan(mu_s + factor * (th.tan_theta_c - mu_s)))
    h = Scene().with_overrides(width=width, angle=angle).steady().h  # the wall layer's scale (the check's)
    cells_y = max(cells_y, wall_layer_cells_y(width, h))  # near the threshold the closed form's layer is thin
    return HeapSectionFluidityPDE(BASE.with_overrides(width=width, angle=angle, cells=cells, cells_y=cells_y))


def state(width: float, factor: float, cells: int, cells_y: int) -> dict[str, Any]:
    """One steady solve's centre-line V_surf, static depths (centre, wall) and its creep velocity level."""
    t = time.perf_counter()
    eq = section(width, factor, cells, cells_y)
    y, info = eq.steady_state()
    static = eq.static_depths(y)
    out = {
        "f": factor, "theta_deg": eq.theta_deg, "v_centre": eq.centre_surface_velocity(y),
        "static_centre": float(centre_value(eq.grid, static)), "static_wall": float(wall_value(eq.grid, static)),
        "creep_velocity": eq.creep_velocity, "grid": list(eq.grid.shape), "depth": eq.grid.depth.depth,
        "steps": info["steps"], "seconds": time.perf_counter() - t,
    }  # fmt: skip
    print(f"W* = {width:g}: f = {factor:.3f} ({out['theta_deg']:.4f}°) V_c = {out['v_centre']:.4g}, static "
          f"{out['static_centre']:.3f} / {out['static_wall']:.3f}, {out['seconds']:.1f} s", file=sys.stderr, flush=True)  # fmt: skip
    return out


def _at(f: np.ndarray, values: list[float], f_c: float) -> float:
    """The quadratic through (f, values) at f_c."""
    return float(np.polyval(np.polyfit(f, np.array(values), 2), f_c))


def threshold(width: float, cells: int, cells_y: int) -> dict[str, Any]:
    """f_c, θ_c and h_c (centre, wall) of the section at ``width`` (module docstring)."""
    scan = []
    factor = 1.0
    while factor > 0.0:
        s = state(width, factor, cells, cells_y)
        scan.append(s)
        if s["v_centre"] < STATIC_BELOW * s["creep_velocity"]:
            break
        factor = round(factor - SCAN_STEP, 10)
    else:
        raise RuntimeError(f"W* = {width:g}: flows down to f = {SCAN_STEP:g}")
    static = scan[-1]
    if len(scan) < 2:
        raise RuntimeError(f"W* = {width:g}: already static at f = 1")
    far = [s["f"] for s in scan if s["v_centre"] >= FLOWS_ABOVE * s["creep_velocity"]]  # far enough from f_c
    if not far:
        raise RuntimeError(f"W* = {width:g}: no slope of the scan flows at {FLOWS_ABOVE:g} creep velocities")
    f0 = min(far)
    known = {round(s["f"], 6): s for s in scan}
    branch = [known.get(round(f0 + df, 6)) or state(width, f0 + df, cells, cells_y) for df in BRANCH]
    f = np.array([b["f"] for b in branch])
    roots = np.roots(np.polyfit(f, np.array([b["v_centre"] for b in branch]), 2)).real
    f_c = float(roots[np.argmin(np.abs(roots - f0))])
    if not static["f"] < f_c < f0:
        raise RuntimeError(f"W* = {width:g}: f_c = {f_c:.4g} outside the bracket ({static['f']:g}, {f0:g})")
    th = ft.airy(width)
    mu_s = BASE.material.mu_s
    tan_c = mu_s + f_c * (th.tan_theta_c - mu_s)
    return {
        "width": width, "f_c": f_c, "theta_c_deg": math.degrees(math.atan(tan_c)),
        "h_c_centre": _at(f, [b["static_centre"] for b in branch], f_c),
        "h_c_wall": _at(f, [b["static_wall"] for b in branch], f_c),
        "h_c_heap_line": width * (tan_c - mu_s) / BASE.material.mu_w,
        "column_h_c": th.onset_depth, "column_theta_c_deg": th.theta_c_deg,
        "h_line": th.depth_line, "theta_line_deg": th.theta_line_deg,
        "grid": branch[0]["grid"], "scan": scan, "branch": branch,
        "seconds": sum(s["seconds"] for s in scan + branch),
    }  # fmt: skip


def measure(widths: tuple[float, ...], cells: int, cells_y: int) -> dict[str, Any]:
    rows = [threshold(w, cells, cells_y) for w in widths]
    ws = [r["width"] for r in rows]
    return {
        "cells": cells, "rows": rows,
        "exponent_centre": ft._slope(ws, [r["h_c_centre"] for r in rows]),
        "exponent_heap_line": ft._slope(ws, [r["h_c_heap_line"] for r in rows]),
        "exponent_column": ft._slope(ws, [r["column_h_c"] for r in rows]),
        "exponent_line": ft._slope(ws, [r["h_line"] for r in rows]),
    }  # fmt: skip


def table(data: dict[str, Any]) -> str:
    out = [
        "| W* | θ_c section | h_c centre (static depth) | h_c wall | W(tan θ_c − μs)/μw | θ_c column (Airy) | h_c column "
        "| θ on the h_stop line | h on the line | grid (N_y × N_z, half) | solves (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in data["rows"]:
        out.append(
            f"| {r['width']:g} | {r['theta_c_deg']:.3f}° | {r['h_c_centre']:.2f} | {r['h_c_wall']:.2f} "
            f"| {r['h_c_heap_line']:.2f} | {r['column_theta_c_deg']:.3f}° | {r['column_h_c']:.2f} "
            f"| {r['theta_line_deg']:.3f}° | {r['h_line']:.2f} | {r['grid'][0]} × {r['grid'][1]} "
            f"| {len(r['scan']) + len(r['branch'])} ({r['seconds']:.0f}) |"
        )
    out.append("")
    out.append(
        f"Exponents of h_c against W: section centre {data['exponent_centre']:.3f}, its W(tan θ_c − μs)/μw "
        f"{data['exponent_heap_line']:.3f}; column (Airy) {data['exponent_column']:.3f}; the h_stop line "
        f"{data['exponent_line']:.3f}."
    )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--cells", type=int, default=100, help="cells in depth")
    p.add_argument("--cells-y", type=int, default=32, help="cells across the whole channel (at least)")
    p.add_argument("--widths", type=float, nargs="*", default=list(WIDTHS))
    p.add_argument("--json", help="write the measurements here")
    args = p.parse_args(argv)
    data = measure(tuple(args.widths), args.cells, args.cells_y)
    print(table(data))
    if args.json:
        write_json(args.json, data, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
