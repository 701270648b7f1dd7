r"""The steady section against the paper's measurements: converged values at equal Q*, beside the column's closed form.

    PYTHONPATH=. python3 benchmarks/section_validation.py [--out DIR] [--levels 0 1 2 3] [--eps 4e-3 1e-3 2.5e-4]
        [--only NAME ...] [--quick]

**Self-similarity.** At fixed θ the section is exactly self-similar (lengths ∝ W, velocities
∝ W^(3/2), fluxes ∝ W^(5/2)), discrete grids included, once the regularisation scales too:
γ̇ε ∝ W^(1/2) (a shear rate), uε ∝ W^(3/2) (a velocity; ``tests/physics/test_section_physics.py``).
So the regularisation is set relative to the column at the case's X, γ̇ε = ε̂ V_col/h_col and
uε = ε̂ V_col, and every case is solved at the reference width :data:`W_REF` = 57 at its own
X = Q*/W*^(5/2): the case (W*, ε̂) *is* the reference case (57, ε̂) with lengths × W*/57 and
velocities × (W*/57)^(3/2), exactly — W* = 570 costs what W* = 57 does. The values reported are
extrapolated to ε̂ → 0 (the continuous model).

**What is solved.** The half channel (symmetry plane at W/2), Coulomb walls μw = tan 10.4°,
the column's quadratic depth grid reaching ``depth`` (2 × the column's h, deepened ×1.5 until
the centre-line yield depth is < 70 % of it, then fixed for all grids and ε of the case), y
graded towards the wall (a = 0.5); level L has (12·2^L, 24·2^L) cells. At each (level, ε)
the section's own θ of q = Q* is found by the secant method in ln(tan θ − μs) on
ln q (q ∝ (tan θ − μs)^(7/2) at low flux), warm-started, to |q/Q* − 1| ≤ 1e-9.

**Diagnostics.** V_surf(W/2) (the surface values, extrapolated to z = 0 in each column and to
y = W/2 by the even quadratic through the two last centres), V_surf at the wall (linear in y
from the two first centres), h(y) the yield surface |τ| = μs P (``SectionPDE.yield_depths``,
on the centre line and at the wall extrapolated as V_surf), and the flowing depth by the
velocity criterion h = 2 z(5 %) − z(20 %) of the local V_surf (``SectionPDE.flowing_depths``,
:mod:`heaptransient.section.flowing_depth`, what a run reports as h; the column's closed form
through the same estimator: ``closed_form_flowing_depth``). The paper's h is a centre-line value from the erosion of a
blackened blade (its fig. 3: where the grains flow), and its model's h is the yield depth.

**Convergence.** At ε̂ = :data:`EPS_GRID` the levels give the observed order and the Richardson
value (grid error = finest − extrapolated); at the finest level the ε sequence gives the ε-order
and the ε̂ → 0 value (from the three smallest); the reported value is the grid-extrapolated one shifted by the ε → 0
correction of the finest level (the same correction one level coarser is recorded: it should agree).

Writes ``validation.json`` (every solve, the extrapolations, timing) and ``validation.csv``
(one row per case) in ``--out``.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from heaptransient.column.grid import DepthGrid
from heaptransient.config.scene import Material
from heaptransient.section import SectionGrid, SectionPDE
from heaptransient.section.flowing_depth import FRACTIONS, closed_form_flowing_depth
from heaptransient.section.steady import steady_section
from heaptransient.theory.steady import steady_state
from heaptransient.tools.jsonio import write_json
from heaptransient.tools.tables import write_table

W_REF = 57.0
"""The width every case is solved at (module docstring)."""
EPS_GRID = 2e-3
"""ε̂ of the grid study: γ̇ε = ε̂ V/h and uε = ε̂ V of the column at the case's X (module docstring)."""
WALL_EPS = 1.0
"""uε = WALL_EPS · ε̂ V_col (``--wall-eps-factor``: the limit ε̂ → 0 must not depend on it)."""
BASE = (12, 24)
"""(cells across the half channel, cells in depth) of level 0."""
MATERIAL = Material()
Y_PROFILE = (0.05, 0.1, 0.2, 0.3, 0.4)
"""y/W where V_surf(y)/V_max is reported (fig:vel a, c)."""
KEYS = ("tan_theta", "v_centre", "v_wall", "h_centre", "h_wall", "hy_centre", "hy_wall")


def cases() -> list[dict[str, Any]]:
    """The quoted measurements (each at its W*, Q*) and the floors' X = Q*/W*^(5/2)."""
    out = [
        {"name": f"fig:vel W*={w:g} Q*=89", "width": w, "q": 89.0, "measured": {}}
        for w in (19.0, 57.0, 142.0, 283.0, 570.0)
    ]
    out.append({"name": "W*=142 Q*=16.5", "width": 142.0, "q": 16.5, "measured": {"h_centre": 26.5, "h_wall": 17.5}})
    out.append({"name": "W*=57 Q*=31.5", "width": 57.0, "q": 31.5, "measured": {}})
    # h* ≈ 75 in the widest channel: the Q* at which the column's h reaches 75 at W* = 570
    a = 75.0 / 570.0
    q75 = steady_state(MATERIAL, 570.0, tan_theta=MATERIAL.mu_s + MATERIAL.mu_w * a).q
    out.append({"name": "W*=570 column h*=75", "width": 570.0, "q": q75, "measured": {"h_centre": 75.0}})
    for x in (1e-5, 1e-4, 1e-3, 3e-3, 1e-2, 3e-2, 5e-2):
        out.append({"name": f"floor X={x:g}", "width": W_REF, "q": x * W_REF**2.5, "measured": {}})
    return out


# ----------------------------------------------------------------- column
def column_values(q: float, width: float) -> dict[str, float]:
    """The column's closed form at Q* = q, W* = width."""
    st = steady_state(MATERIAL, width, q=q)
    return {
        "tan_theta": st.tan_theta, "theta_deg": st.theta_deg, "v_surf": st.v_surf, "h": st.h,
        "h_velocity": closed_form_flowing_depth(st.tan_theta, width, MATERIAL),
    }  # fmt: skip


# ---------------------------------------------------------------- section
def even_centre(y: np.ndarray, v: np.ndarray, at: float) -> float:
    """Value at the symmetry plane ``at`` of the even quadratic A + B(y − at)² through the two last points."""
    d1, d2 = (y[-1] - at) ** 2, (y[-2] - at) ** 2
    return float((v[-1] * d2 - v[-2] * d1) / (d2 - d1))


def wall_value(y: np.ndarray, v: np.ndarray) -> float:
    """Value at y = 0, linear through the two first points."""
    return float(v[0] - (v[1] - v[0]) * y[0] / (y[1] - y[0]))


def build(level: int, eps: float, depth: float, tan_theta: float, v_ref: float, h_ref: float) -> SectionPDE:
    """The half section of ``level`` at W_REF with γ̇ε = eps·v_ref/h_ref and uε = eps·v_ref (eps is ε̂)."""
    ny, nz = BASE[0] * 2**level, BASE[1] * 2**level
    grid = SectionGrid(DepthGrid(depth, nz, "quadratic"), W_REF, ny, "coulomb", True, 0.5)
    wall_eps = WALL_EPS * eps * v_ref
    return SectionPDE(grid, MATERIAL, tan_theta, eps=eps * v_ref / h_ref, wall_eps=wall_eps, velocity_scale=v_ref)


def diagnostics(eq: SectionPDE, u: np.ndarray) -> dict[str, Any]:
    g = eq.grid
    yc, half = g.y_centres, g.span
    v = eq.surface_velocity(u)
    hy = eq.yield_depths(u)
    h = eq.flowing_depths(u)
    vmax = even_centre(yc, v, half)
    profile = np.interp(np.array(Y_PROFILE) * W_REF, yc, v) / vmax
    return {
        "tan_theta": eq.tan_theta, "q": eq.flux(u), "v_centre": vmax, "v_wall": wall_value(yc, v),
        "h_centre": even_centre(yc, h, half), "h_wall": wall_value(yc, h),
        "hy_centre": even_centre(yc, hy, half), "hy_wall": wall_value(yc, hy),
        "profile": [float(p) for p in profile], "h_max_cell": float(h.max()),
    }  # fmt: skip


def flux_root(
    q_target: float, level: int, eps: float, depth: float, guess: float, col: dict[str, float], u0: np.ndarray | None
) -> tuple[dict[str, Any], np.ndarray]:
    """The section's θ of q = q_target (secant in ln(tan θ − μs) on ln q), its diagnostics and u."""
    mu_s = MATERIAL.mu_s
    t0 = time.perf_counter()
    solves, newton = 0, 0
    last: dict[str, Any] = {}

    def q_at(x: float, start: np.ndarray | None) -> tuple[float, np.ndarray, SectionPDE]:
        nonlocal solves, newton
        eq = build(level, eps, depth, mu_s + math.exp(x), col["v_surf"], col["h"])
        if start is not None and start.size != eq.cells:
            start = None
        u, info = steady_section(eq, start)
        solves += 1
        newton += info["newton_iterations"]
        return eq.flux(u), u, eq

    x0 = math.log(guess - mu_s)
    f0, u, eq = q_at(x0, u0)
    f0 = math.log(f0 / q_target)
    x1 = x0 - f0 / 3.5
    for _ in range(40):
        q1, u1, eq = q_at(x1, u * math.exp(2.5 * (x1 - x0)))
        f1 = math.log(q1 / q_target)
        if abs(f1) <= 1e-9:
            break
        x0, f0, u, (x1) = x1, f1, u1, x1 - f1 * (x1 - x0) / (f1 - f0)
    else:
        raise RuntimeError(f"the flux root did not converge ({q_target=}, {level=}, {eps=})")
    last = diagnostics(eq, u1)
    last.update(level=level, eps=eps, cells=eq.cells, solves=solves, newton=newton, seconds=time.perf_counter() - t0)
    return last, u1


def flux_at_column_angle(level: int, eps: float, depth: float, col: dict[str, float]) -> float:
    """The section's q at the column's θ of the case (the 2-D correction at equal slope)."""
    eq = build(level, eps, depth, col["tan_theta"], col["v_surf"], col["h"])
    u, _ = steady_section(eq)
    return eq.flux(u)


def richardson(values: list[float], ratio: float) -> dict[str, float]:
    """Observed order and extrapolated value of the last three of a sequence refined by ``ratio``."""
    v = np.asarray(values, dtype=float)
    if v.size < 3:
        return {"order": math.nan, "value": float(v[-1]), "error": math.nan}
    d1, d2 = v[-2] - v[-3], v[-1] - v[-2]
    if d2 == 0 or d1 * d2 <= 0:  # not monotone: no order; the last difference is the error
        return {"order": math.nan, "value": float(v[-1]), "error": float(abs(d2))}
    order = math.log(abs(d1 / d2)) / math.log(ratio)
    value = v[-1] + d2 / (ratio**order - 1)
    return {"order": order, "value": float(value), "error": float(v[-1] - value)}


def run_case(case: dict[str, Any], levels: list[int], eps_list: list[float], depth_factor: float) -> dict[str, Any]:
    x = case["q"] / case["width"] ** 2.5
    q_ref = x * W_REF**2.5
    col = column_values(q_ref, W_REF)
    depth = depth_factor * col["h"]
    # the domain: deep enough on the coarsest grid at the smallest ε (the deepest flow), fixed thereafter
    guess = col["tan_theta"]
    while True:
        first, u = flux_root(q_ref, levels[0], min(eps_list), depth, guess, col, None)
        if first["h_max_cell"] < 0.7 * depth:
            break
        depth *= 1.5
    guess = first["tan_theta"]
    by_level, u_prev = [], None
    for level in levels:
        row, u_prev = flux_root(q_ref, level, EPS_GRID, depth, guess, col, None)
        guess = row["tan_theta"]
        by_level.append(row)
        print(f"  level {level} eps {EPS_GRID:g}: " + _fmt(row), flush=True)
    by_eps = []
    for eps in eps_list:
        if eps == EPS_GRID:
            by_eps.append(by_level[-1])
            continue
        row, _ = flux_root(q_ref, levels[-1], eps, depth, by_level[-1]["tan_theta"], col, u_prev)
        by_eps.append(row)
        print(f"  level {levels[-1]} eps {eps:g}: " + _fmt(row), flush=True)
    by_eps.sort(key=lambda r: -r["eps"])
    # the same ε sequence one level coarser: is the ε → 0 correction independent of the grid?
    coarser = []
    if len(levels) > 1:
        for eps in [r["eps"] for r in by_eps]:
            if eps == EPS_GRID:
                coarser.append(by_level[-2])
                continue
            row, _ = flux_root(q_ref, levels[-2], eps, depth, by_level[-2]["tan_theta"], col, None)
            coarser.append(row)
    eps_ratio = by_eps[-2]["eps"] / by_eps[-1]["eps"] if len(by_eps) > 1 else 4.0
    # the section's q at the column's θ: the same levels and ε
    q_levels = [flux_at_column_angle(level, EPS_GRID, depth, col) for level in levels]
    q_eps = [
        q_levels[-1] if r["eps"] == EPS_GRID else flux_at_column_angle(levels[-1], r["eps"], depth, col) for r in by_eps
    ]
    for row, q in zip(by_level, q_levels, strict=True):
        row["q_at_column_theta"] = q
    for row, q in zip(by_eps, q_eps, strict=True):
        row["q_at_column_theta"] = q
    result: dict[str, Any] = {}
    for key in (*KEYS, "q_at_column_theta"):
        grid = richardson([r[key] for r in by_level], 2.0)
        eps_fit = richardson([r[key] for r in by_eps], eps_ratio)
        at_grid_eps = by_level[-1][key]
        value = grid["value"] + (eps_fit["value"] - at_grid_eps)
        result[key] = {
            "value": value, "grid_order": grid["order"], "grid_error": grid["error"],
            "eps_order": eps_fit["order"], "eps_correction": eps_fit["value"] - at_grid_eps,
            "eps_error": eps_fit["error"],
        }  # fmt: skip
        if coarser and all(key in r for r in coarser):
            fit = richardson([r[key] for r in coarser], eps_ratio)
            result[key]["eps_correction_coarser"] = fit["value"] - by_level[-2][key]
    s = case["width"] / W_REF  # scale back to the case's width
    scaled = {
        "tan_theta": result["tan_theta"]["value"],
        "theta_deg": math.degrees(math.atan(result["tan_theta"]["value"])),
        "v_centre": result["v_centre"]["value"] * s**1.5, "v_wall": result["v_wall"]["value"] * s**1.5,
        "h_centre": result["h_centre"]["value"] * s, "h_wall": result["h_wall"]["value"] * s,
        # the yield-stress depth does not converge as ε → 0 (docs/validation.md): its smallest-ε value
        "hy_centre": by_eps[-1]["hy_centre"] * s, "hy_wall": by_eps[-1]["hy_wall"] * s,
        "q_ratio_at_column_theta": result["q_at_column_theta"]["value"] / q_ref,
        "profile": by_eps[-1]["profile"],
    }  # fmt: skip
    column = column_values(case["q"], case["width"])
    return {
        "name": case["name"], "width": case["width"], "q": case["q"], "x": x, "depth_ref": depth,
        "measured": case["measured"], "column": column, "section": scaled, "extrapolation": result,
        "levels": by_level, "eps": by_eps, "eps_coarser": coarser,
        "seconds": sum(r["seconds"] for r in by_level)
        + sum(r["seconds"] for r in by_eps + coarser if r["eps"] != EPS_GRID),
    }  # fmt: skip


def _fmt(row: dict[str, Any]) -> str:
    keys = (
        "cells",
        "tan_theta",
        "v_centre",
        "v_wall",
        "h_centre",
        "h_wall",
        "hy_centre",
        "hy_wall",
        "solves",
        "seconds",
    )
    return "  ".join(f"{k}={row[k]:.7g}" if isinstance(row[k], float) else f"{k}={row[k]}" for k in keys)


def csv_row(r: dict[str, Any]) -> dict[str, Any]:
    c, s, e = r["column"], r["section"], r["extrapolation"]
    return {
        "case": r["name"], "W": r["width"], "Q": r["q"], "X": r["x"],
        "theta_col": c["theta_deg"], "theta_sec": s["theta_deg"],
        "V_col": c["v_surf"], "Vc_sec": s["v_centre"], "Vw_sec": s["v_wall"],
        "h_col": c["h"], "hc_sec": s["h_centre"], "hw_sec": s["h_wall"],
        "hv_col": c["h_velocity"], "hyc_sec": s["hy_centre"], "hyw_sec": s["hy_wall"],
        "Vc_ratio": s["v_centre"] / c["v_surf"], "hc_ratio": s["h_centre"] / c["h_velocity"],
        "Vc_grid_err": e["v_centre"]["grid_error"] / e["v_centre"]["value"],
        "Vc_eps_corr": e["v_centre"]["eps_correction"] / e["v_centre"]["value"],
        "hc_grid_err": e["h_centre"]["grid_error"] / e["h_centre"]["value"],
        "hc_eps_corr": e["h_centre"]["eps_correction"] / e["h_centre"]["value"],
        "seconds": r["seconds"],
    }  # fmt: skip


def summary(results: list[dict[str, Any]], x_max: float = 1e-2) -> dict[str, Any]:
    """The fitted exponents of V_surf and h against Q (over the cases with X ≤ ``x_max``) and V_max(19)/V_max(570)."""
    out: dict[str, Any] = {}
    pts = [r for r in results if r["x"] <= x_max]
    if len(pts) >= 2:
        x = np.log([r["x"] for r in pts])
        for key, col_key, power in (("v_centre", "v_surf", 1.5), ("h_centre", "h", 1.0)):
            sec = np.log([r["section"][key] / r["width"] ** power for r in pts])
            col = np.log([r["column"][col_key] / r["width"] ** power for r in pts])
            out[f"exponent_{key}"] = {
                "section": float(np.polyfit(x, sec, 1)[0]), "column": float(np.polyfit(x, col, 1)[0]),
                "x_range": [float(np.exp(x.min())), float(np.exp(x.max()))], "points": len(pts),
            }  # fmt: skip
    by_name = {r["name"]: r for r in results}
    narrow, wide = by_name.get("fig:vel W*=19 Q*=89"), by_name.get("fig:vel W*=570 Q*=89")
    if narrow and wide:
        out["vmax_19_over_570"] = {
            "section": narrow["section"]["v_centre"] / wide["section"]["v_centre"],
            "column": narrow["column"]["v_surf"] / wide["column"]["v_surf"],
        }
    return out


COMMAND = "PYTHONPATH=. python3 benchmarks/section_validation.py"


def report(record: dict[str, Any]) -> str:
    """The tables of docs/validation.md from a ``validation.json`` record (markdown)."""
    cases = {r["name"]: r for r in record["cases"]}
    lines: list[str] = []

    def rel(r: dict[str, Any], key: str, part: str) -> float:
        e = r["extrapolation"][key]  # nan is stored as null
        return math.nan if e[part] is None else abs(e[part]) / abs(e["value"])

    def err(r: dict[str, Any], key: str) -> str:
        return f"{rel(r, key, 'grid_error'):.1e} / {rel(r, key, 'eps_correction'):.1e}"

    lines += [
        "| quoted measurement | column (closed form) | section (converged) | grid err. / ε̂→0 corr. (section) | `--only` |",
        "|---|---|---|---|---|",
    ]
    n19, n570 = cases.get("fig:vel W*=19 Q*=89"), cases.get("fig:vel W*=570 Q*=89")
    sm = record.get("summary", {})
    if "vmax_19_over_570" in sm:
        v = sm["vmax_19_over_570"]
        lines.append(
            f"| V*max(W*=19)/V*max(W*=570) at Q* = 89: ≈ 3 | {v['column']:.3f} | {v['section']:.3f} | "
            f"{err(n19, 'v_centre')}; {err(n570, 'v_centre')} | `fig:vel` |"
        )
    for w in (19, 57, 142, 283, 570):
        r = cases.get(f"fig:vel W*={w} Q*=89")
        if r:
            c, sec = r["column"], r["section"]
            lines.append(
                f"| V*max at W* = {w}, Q* = 89 (fig:vel b; no number quoted) | {c['v_surf']:.4g} | "
                f"{sec['v_centre']:.4g} (wall {sec['v_wall']:.4g}) | {err(r, 'v_centre')} | `'W*={w} '` |"
            )
    for r, label in ((n19, "plug at W* = 19"), (n570, "curved all across at W* = 570")):
        if r:
            prof = ", ".join(f"{p:.3f}" for p in r["section"]["profile"])
            ys = ", ".join(f"{y:g}" for y in Y_PROFILE)
            lines.append(
                f"| V_surf(y)/V_max, {label} (fig:vel c) | 1 at every y | {prof} at y/W = {ys} | finest grid, "
                f"smallest ε̂ | `fig:vel` |"
            )
    r = cases.get("W*=142 Q*=16.5")
    if r:
        c, sec = r["column"], r["section"]
        for key, label, meas in (("h_centre", "centre line", 26.5), ("h_wall", "wall", 17.5)):
            lines.append(
                f"| h* = {meas} on the {label}, W* = 142, Q* = 16.5 | {c['h']:.4g} (velocity criterion "
                f"{c['h_velocity']:.4g}) | {sec[key]:.4g} (yield stress {sec['hy' + key[1:]]:.4g}) | "
                f"{err(r, key)} | `'W*=142 Q*=16.5'` |"
            )
    r = cases.get("W*=570 column h*=75")
    if r:
        c, sec = r["column"], r["section"]
        lines.append(
            f"| h* up to ≈ 75 in the widest channel (W* = 570; Q* not quoted) | 75 at Q* = {r['q']:.4g} | "
            f"{sec['h_centre']:.4g} at that Q* (wall {sec['h_wall']:.4g}) | {err(r, 'h_centre')} | `'h*=75'` |"
        )
    for key, meas, pred in (("v_centre", 0.722, "5/7 = 0.714"), ("h_centre", 0.295, "2/7 = 0.286")):
        e = sm.get(f"exponent_{key}")
        if e:
            lo, hi = e["x_range"]
            lines.append(
                f"| exponent of {'V_surf' if key[0] == 'v' else 'h'} against Q: {meas} (low-flux {pred}) | "
                f"{e['column']:.3f} | {e['section']:.3f} | fit over {e['points']} cases, X = {lo:.1e}–{hi:.1e} | all |"
            )
    lines += ["", "| X = Q*/W*^(5/2) | case | θ column | θ section | q_sec/q_col at the column's θ | "
              "Vc_sec/V_col | Vw_sec/V_col | hc_sec/h_col | hw_sec/h_col | grid err. Vc, hc | ε̂→0 corr. Vc, hc |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for r in sorted(record["cases"], key=lambda r: r["x"]):
        c, sec = r["column"], r["section"]
        hv = c["h_velocity"]
        lines.append(
            f"| {r['x']:.3g} | {r['name']} | {c['theta_deg']:.3f}° | {sec['theta_deg']:.3f}° | "
            f"{sec['q_ratio_at_column_theta']:.3f} | {sec['v_centre'] / c['v_surf']:.4f} | "
            f"{sec['v_wall'] / c['v_surf']:.4f} | {sec['h_centre'] / hv:.4f} | {sec['h_wall'] / hv:.4f} | "
            f"{rel(r, 'v_centre', 'grid_error'):.1e}, {rel(r, 'h_centre', 'grid_error'):.1e} | "
            f"{rel(r, 'v_centre', 'eps_correction'):.1e}, {rel(r, 'h_centre', 'eps_correction'):.1e} |"
        )
    return "\n".join(lines)


def main() -> None:
    global WALL_EPS
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", type=Path, default=Path("section_validation"))
    parser.add_argument("--levels", type=int, nargs="+", default=[0, 1, 2, 3])
    parser.add_argument("--eps", type=float, nargs="+", default=[2e-3, 5e-4, 1.25e-4], help="the ε̂ sequence")
    parser.add_argument("--depth-factor", type=float, default=2.0, help="grid depth / the column's h at first")
    parser.add_argument("--only", nargs="*", help="case names containing one of these strings")
    parser.add_argument("--wall-eps-factor", type=float, default=WALL_EPS, help="uε / (ε̂ V_col)")
    parser.add_argument("--report", type=Path, help="print the markdown tables of this validation.json and stop")
    args = parser.parse_args()
    if args.report:
        import json

        print(report(json.loads(args.report.read_text())))
        return
    WALL_EPS = args.wall_eps_factor
    args.out.mkdir(parents=True, exist_ok=True)
    results = []
    for case in cases():
        if args.only and not any(s in case["name"] for s in args.only):
            continue
        print(f"{case['name']}  (X = {case['q'] / case['width'] ** 2.5:.4g})", flush=True)
        results.append(run_case(case, args.levels, args.eps, args.depth_factor))
        rows = [csv_row(r) for r in results]
        write_table(rows, args.out / "validation.csv", list(rows[0]))
        record = {
            "w_ref": W_REF,
            "base": BASE,
            "wall_eps_factor": WALL_EPS,
            "depth_factor": args.depth_factor,
            "fractions": FRACTIONS,
            "cases": results,
            "summary": summary(results),
        }
        write_json(args.out / "validation.json", record)
        print("  -> " + "  ".join(f"{k}={v:.5g}" if isinstance(v, float) else f"{k}={v}" for k, v in rows[-1].items()))

    print(summary(results))


if __name__ == "__main__":
    main()
