r"""The non-local column against the paper's measurements (docs/validation.md), and t0 from transient runs.

    PYTHONPATH=. python3 benchmarks/fluidity_validation.py [--json out.json]      # ≈ 5 min
    PYTHONPATH=. python3 benchmarks/fluidity_validation.py --t0                   # the t0 table only
    PYTHONPATH=. python3 benchmarks/fluidity_validation.py --no-t0                # the cases only
    PYTHONPATH=. python3 benchmarks/fluidity_validation.py --tail                 # the creep tail

**Cases**: the quoted measurements of benchmarks/section_validation.py (the same (W*, Q*) pairs),
each run from rest through ``simulate`` with ``rheology=nonlocal`` (A = 0.48, linear variant,
Neumann surface; nothing tuned) at equal Q*: the run finds its own non-local θ(Q*). Reported beside
the column's closed form: θ, V_surf, h as the static depth (μ = μs; statics fix it at
W (tan θ − μs)/μw, so it moves only with θ) and h from the velocity as the section's benchmark
measures it (2 z₅ − z₂₀ from the depths where u is 5 % and 20 % of V_surf; the paper's blade
sees where grains move), the surface shear rate and the creep tail's decay length 5 d below h.
The exponents of V_surf and h against Q are fitted over the same 12 cases as the section's
(1e-5 ≤ X ≤ 1e-2): the non-local law is not self-similar in W (A is a length in d), so the
cases are run at their own widths, not scaled from W* = 57.

**t0** (``--t0``): the heap at W* = 57, θ = 25° run from rest with t0 = 0.1, 1, 10 to a steady
residual of 1e-11; the final V_surf, q against the steady solve.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import section_validation as sv  # noqa: E402  (the same cases and the same velocity estimator of h)

from heaptransient import Scene, simulate  # noqa: E402
from heaptransient.fluidity.heap import THETA_SOURCE, HeapFluidityPDE  # noqa: E402
from heaptransient.theory.flux_angle import secant_flux_angle  # noqa: E402
from heaptransient.tools.jsonio import write_json  # noqa: E402

BASE = Scene(name="fluidity_validation").with_overrides(rheology="nonlocal")
T0S = (0.1, 1.0, 10.0)


def velocity_depth(z: np.ndarray, u: np.ndarray, v_surf: float, fraction: float) -> float:
    """The deepest z with u ≥ ``fraction`` × V_surf (linear between centres)."""
    threshold = fraction * v_surf
    i = int(np.nonzero(u >= threshold)[0][-1])
    return float(z[i] + (u[i] - threshold) / (u[i] - u[i + 1]) * (z[i + 1] - z[i]))


def transient_flux_angle(scene: Scene, flux: float, tan0: float) -> Any:
    """The run at the angle whose *transient* run carries ``flux`` (secant on runs to steady, as the steady one)."""
    m = scene.material
    runs: dict[float, Any] = {}

    def run_flux(tan: float) -> float:
        runs[tan] = simulate(scene.with_overrides(flux=None, angle=math.degrees(math.atan(tan)), steady_tol=1e-11))
        return float(runs[tan].final["q"])

    tan, _ = secant_flux_angle(flux, tan0, run_flux, m.mu_s, m.mu_2)
    return runs[tan]


def run_case(case: dict[str, Any]) -> dict[str, Any]:
    """The non-local run of one quoted case and the column beside it.

    Where the run's own non-local θ(Q) search fails (its steady solve does not converge; the run then
    falls back to the local θ(Q) and does not carry Q*), θ(Q*) is found by a secant on transient runs.
    """
    w, q = case["width"], case["q"]
    scene = BASE.with_overrides(name=f"validation-W{w:g}-Q{q:.6g}", width=w, flux=q)
    result = simulate(scene)
    theta_search = "steady solves (the run's own)"
    if result.pde.theta_source != THETA_SOURCE["flux"]:
        result = transient_flux_angle(scene, q, result.pde.tan_theta)
        theta_search = "transient runs (the steady solve failed)"
    s = result.summary()
    z, u = result.z, result.u[-1]
    h_v = sv.support_depth(*(velocity_depth(z, u, s["v_surf"], f) for f in sv.FRACTIONS))
    col = sv.column_values(q, w)
    return {
        "name": case["name"], "width": w, "q": q, "x": q / w**2.5, "measured": case["measured"],
        "status": s["status"], "theta_deg": s["theta_deg"], "v_surf": s["v_surf"], "q_run": s["q"],
        "h_static": s["h"], "h_velocity": h_v, "surface_shear_rate": s["surface_shear_rate"],
        "creep_length": s["creep_length"], "cells": s["solver"]["cells"], "wall_time_s": s["wall_time_s"],
        "column": col, "theta_search": theta_search,
    }  # fmt: skip


def _slope(x: list[float], y: list[float]) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def measure() -> dict[str, Any]:
    rows = [run_case(c) for c in sv.cases()]
    fit = [r for r in rows if 1e-5 <= r["x"] * (1 + 1e-9) and r["x"] <= 1e-2 * (1 + 1e-9)]
    x = [r["x"] for r in fit]
    return {
        "rows": rows,
        "fit_cases": len(fit),
        "exponent_v": _slope(x, [r["v_surf"] / r["width"] ** 1.5 for r in fit]),
        "exponent_h_static": _slope(x, [r["h_static"] / r["width"] for r in fit]),
        "exponent_h_velocity": _slope(x, [r["h_velocity"] / r["width"] for r in fit]),
        "exponent_v_column": _slope(x, [r["column"]["v_surf"] / r["width"] ** 1.5 for r in fit]),
        "exponent_h_column": _slope(x, [r["column"]["h"] / r["width"] for r in fit]),
    }


def table(data: dict[str, Any]) -> str:
    out = [
        "| case | θ column | θ non-local | V_surf column | V_surf non-local (ratio) | h column (yield) "
        "| h non-local static (ratio) | h from u: column, non-local (ratio) | γ̇(0) non-local | creep length |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in data["rows"]:
        c = r["column"]
        out.append(
            f"| {r['name']}{' †' if r['theta_search'].startswith('transient') else ''} | {c['theta_deg']:.3f}° | {r['theta_deg']:.3f}° | {c['v_surf']:.3f} "
            f"| {r['v_surf']:.3f} ({r['v_surf'] / c['v_surf']:.3f}) | {c['h']:.2f} "
            f"| {r['h_static']:.2f} ({r['h_static'] / c['h']:.3f}) "
            f"| {c['h_velocity']:.2f}, {r['h_velocity']:.2f} ({r['h_velocity'] / c['h_velocity']:.3f}) "
            f"| {r['surface_shear_rate']:.4f} | {r['creep_length']:.3f} |"
        )
    out.append("")
    out.append("†: θ(Q*) by a secant on transient runs (the run's steady solve for θ(Q) did not converge).")
    out.append(
        f"Exponents over the {data['fit_cases']} cases with 1e-5 ≤ X ≤ 1e-2: V_surf {data['exponent_v']:.3f} "
        f"(column {data['exponent_v_column']:.3f}); h static {data['exponent_h_static']:.3f}, "
        f"h from u {data['exponent_h_velocity']:.3f} (column {data['exponent_h_column']:.3f})."
    )
    rows = {r["name"]: r for r in data["rows"]}
    a, b = rows["fig:vel W*=19 Q*=89"], rows["fig:vel W*=570 Q*=89"]
    out.append(
        f"V_max(19)/V_max(570) at Q* = 89: non-local {a['v_surf'] / b['v_surf']:.3f}, "
        f"column {a['column']['v_surf'] / b['column']['v_surf']:.3f}."
    )
    return "\n".join(out)


def t0_table(scene: Scene | None = None) -> dict[str, Any]:
    """V_surf, q of transient runs from rest at each t0 against the steady solve (module docstring)."""
    scene = scene or BASE.with_overrides(name="t0", width=57, angle=25.0, steady_tol=1e-11, t_end=1e6)
    eq = HeapFluidityPDE(scene)
    y, _ = eq.steady_state(tol=1e-12)
    ref = {"v_surf": eq.surface_velocity(y), "q": eq.flux(y)}
    runs = []
    for t0 in T0S:
        r = simulate(scene.with_overrides(t0=t0))
        runs.append(
            {
                "t0": t0, "status": r.status, "t_steady": r.t_steady, "v_surf": r.final["v_surf"], "q": r.final["q"],
                "residual": r.final["residual"], "steps": r.solver_info["steps"],
                "dv": r.final["v_surf"] / ref["v_surf"] - 1.0, "dq": r.final["q"] / ref["q"] - 1.0,
            }
        )  # fmt: skip
    return {"steady": ref, "runs": runs}


def t0_markdown(data: dict[str, Any]) -> str:
    ref = data["steady"]
    out = [
        f"Steady solve: V_surf = {ref['v_surf']:.10f}, q = {ref['q']:.10f}.",
        "",
        "| t0 | status | t_steady | steps | V_surf | V_surf/steady − 1 | q/steady − 1 | residual |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in data["runs"]:
        out.append(
            f"| {r['t0']:g} | {r['status']} | {r['t_steady']:.4g} | {r['steps']} | {r['v_surf']:.10f} "
            f"| {r['dv']:.1e} | {r['dq']:.1e} | {r['residual']:.1e} |"
        )
    return "\n".join(out)


TAIL_DEPTHS = (2.0, 5.0, 10.0, 15.0, 20.0)


def tail_table(width: float = 57.0, flux: float = 31.5, cells: int = 400) -> str:
    """The creep tail's local decay length −1/(d ln u/dz) at several depths below h, beside WKB's A/√(μs − μ)."""
    from heaptransient.theory.fluidity import creep_length

    eq = HeapFluidityPDE(BASE.with_overrides(name="tail", width=width, flux=flux, cells=cells))
    y, _ = eq.steady_state()
    h, m = eq.static_depth(y), eq.scene.material
    out = [
        f"W* = {width:g}, Q* = {flux:g} (θ = {eq.theta_deg:.3f}°, h = {h:.2f}, {cells} cells)",
        "",
        "| depth below h | decay length (run) | WKB A/√(μs − μ) |",
        "|---|---|---|",
    ]
    for dz in TAIL_DEPTHS:
        mu = eq.tan_theta - m.mu_w * (h + dz) / width
        out.append(f"| {dz:g} | {eq.decay_length(y, h + dz):.3f} | {float(creep_length(mu, eq.law)):.3f} |")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--t0", action="store_true", help="only the t0 table")
    p.add_argument("--no-t0", action="store_true", help="only the cases")
    p.add_argument("--tail", action="store_true", help="only the creep tail's decay lengths at W* = 57, Q* = 31.5")
    p.add_argument("--json", help="write the measurements here")
    args = p.parse_args(argv)
    data: dict[str, Any] = {}
    if args.tail:
        print(tail_table())
        return 0
    if not args.no_t0:
        data["t0"] = t0_table()
        print(t0_markdown(data["t0"]))
    if not args.t0:
        data["cases"] = measure()
        print()
        print(table(data["cases"]))
    if args.json:
        write_json(args.json, data, indent=1)  # the package's one encoder: NaN as null, ±inf as "inf"
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
