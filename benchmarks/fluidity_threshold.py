r"""The walled heap's flow threshold θ_c(W), h_c(W) of the non-local model, from transient runs (issue #15).

    PYTHONPATH=. python3 benchmarks/fluidity_threshold.py [--halvings 4] [--json out.json]

For each width W* = 19, 57, 142, 283, 570 a deep pile between the walls (the scene's own grid:
1.5 z0 + 6 Airy lengths deep, 200 cells) is started from rest (g = the local law's fluidity of the
static stress ratio plus the seed) at slopes tan θ = μs + f (tan θ_c^Airy − μs), and run until it
arrests or is steady (``simulate``). The *transient threshold* is bracketed by bisection on f
(from [0.98, 1.03]):
the largest f whose pile stops, the smallest whose pile flows (:func:`outcome`).

Beside it, the *steady threshold*: the flowing branch's V_surf vanishes linearly at θ_c
(a supercritical onset), so the steady solves at f = 1.005, 1.01, 1.02 extrapolated to V_surf = 0
(quadratic through the three) give f_c without any run near the threshold.

Definitions. h_c is the static depth at the threshold, z0 = W (tan θ_c − μs)/μw: the depth where
the static stress ratio tan θ − μw z/W reaches μs. In a steady heap statics fix μ(z) whatever A, so
this is also the static depth of the last flowing state (its flowing amplitude vanishes at θ_c;
"the flowing depth" has no other meaning there). The Airy prediction
(:func:`heaptransient.theory.fluidity.heap_threshold`) is h_c = |a'_1| (A² W/μw)^(1/3) for a
Neumann surface; the paper's finding puts the threshold states on the h_stop(θ) line of the
inclined plane (Forterre & Pouliquen 2003), h ∝ W^(1/2) for wide channels.

Why ``wall_eps = 1e-10``: a pile that stops still creeps at the walls' regularisation velocity uε
(the regularised Coulomb sign needs u ~ uε to carry the weight), and near θ_c that creep rises to
≈ 24 uε — above the run's arrest level 10 (g_ε μ2 D + uε), so a stopped pile can end "steady"
(with the default uε = 1e-7: V_surf ≈ 1e-6 at f = 0.98, W* = 57). :func:`outcome` therefore classifies by the final V_surf against
the creep velocity, not by the status alone.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from heaptransient import Scene, simulate
from heaptransient.fluidity.heap import HeapFluidityPDE
from heaptransient.theory.fluidity import FluidityLaw, heap_threshold

WIDTHS = (19.0, 57.0, 142.0, 283.0, 570.0)
WALL_EPS = 1e-10
T_END = 1e7
"""Long enough to decide at |f − 1| ≥ 1e-3 at W* = 570 (growth rate (f − 1)(tan θ_c − μs)/t0 ≈ 3e-6)."""
FLOWS_ABOVE = 1e3
"""A pile flows when its final V_surf exceeds this many creep velocities …"""
STOPS_BELOW = 1e2
"""… and has stopped when it is below this many (the creep near θ_c reaches ≈ 2 creep velocities)."""
STEADY_FACTORS = (1.005, 1.01, 1.02)

BASE = Scene(name="fluidity_threshold").with_overrides(rheology="nonlocal", wall_eps=WALL_EPS, t_end=T_END)


def airy(width: float, surface: str = "neumann", scene: Scene = BASE) -> Any:
    """The Airy threshold of ``scene``'s law at ``width`` (:func:`heaptransient.theory.fluidity.heap_threshold`)."""
    m = scene.material
    law = FluidityLaw.from_material(m, scene.rheology.a, scene.rheology.variant)
    return heap_threshold(width, law, m.mu_w, surface=surface)


def threshold_scene(width: float, factor: float, surface: str = "neumann", **overrides: Any) -> Scene:
    """The pile at tan θ = μs + factor (tan θ_c^Airy − μs) (module docstring)."""
    mu_s = BASE.material.mu_s
    tan = mu_s + factor * (airy(width, surface).tan_theta_c - mu_s)
    return BASE.with_overrides(
        name=f"threshold-W{width:g}-f{factor:.6g}",
        width=width,
        angle=math.degrees(math.atan(tan)),
        fluidity_surface=surface,
        **overrides,
    )


def outcome(result: Any) -> str:
    """``"flows"``, ``"stops"`` or ``"undecided"`` from the final V_surf against the creep velocity."""
    creep = result.pde.creep_velocity
    v = abs(result.final["v_surf"])
    if result.status == "steady" and v > FLOWS_ABOVE * creep:
        return "flows"
    if result.status in ("arrested", "steady") and v < STOPS_BELOW * creep:
        return "stops"
    return "undecided"


@dataclass
class Run:
    factor: float
    outcome: str
    status: str
    v_surf: float
    t_decided: float | None
    wall_time_s: float


def run(width: float, factor: float, surface: str = "neumann", **overrides: Any) -> Run:
    """One transient run from rest at ``factor`` (:func:`threshold_scene`)."""
    start = time.perf_counter()
    result = simulate(threshold_scene(width, factor, surface, **overrides))
    t = result.t_arrest if result.status == "arrested" else result.t_steady
    return Run(factor, outcome(result), result.status, float(result.final["v_surf"]), t, time.perf_counter() - start)


@dataclass
class Bracket:
    """The transient threshold's bracket in f = (tan θ − μs)/(tan θ_c^Airy − μs)."""

    width: float
    stops: float
    flows: float
    runs: list[Run] = field(default_factory=list)


def transient_bracket(
    width: float, lo: float = 0.98, hi: float = 1.03, halvings: int = 4, surface: str = "neumann", **overrides: Any
) -> Bracket:
    """Check that f = ``lo`` stops and ``hi`` flows, then bisect ``halvings`` times (module docstring).

    The default bracket is asymmetric so that no midpoint falls on f = 1, where the growth rate
    vanishes and no run decides. A midpoint that does not decide by ``t_end`` ends the bisection:
    it is within the runs' resolution of the threshold (recorded in ``runs``).
    """
    runs = [run(width, lo, surface, **overrides), run(width, hi, surface, **overrides)]
    if (runs[0].outcome, runs[1].outcome) != ("stops", "flows"):
        raise RuntimeError(f"W* = {width:g}: f = {lo} {runs[0].outcome}, f = {hi} {runs[1].outcome}; not a bracket")
    for _ in range(halvings):
        mid = 0.5 * (lo + hi)
        r = run(width, mid, surface, **overrides)
        runs.append(r)
        print(f"W* = {width:g}: f = {mid:.6f} {r.outcome} ({r.status}, {r.wall_time_s:.1f} s)", file=sys.stderr)
        if r.outcome == "undecided":
            break
        lo, hi = (mid, hi) if r.outcome == "stops" else (lo, mid)
    return Bracket(width, lo, hi, runs)


def steady_threshold(width: float, surface: str = "neumann", **overrides: Any) -> float:
    """f_c from the steady flowing branch: V_surf(f) at :data:`STEADY_FACTORS` extrapolated to 0 (quadratic)."""
    f = np.array(STEADY_FACTORS)
    v = []
    for factor in f:
        eq = HeapFluidityPDE(threshold_scene(width, factor, surface, **overrides))
        y, _ = eq.steady_state(tol=1e-12, max_steps=600)
        v.append(eq.surface_velocity(y))
    roots = np.roots(np.polyfit(f - 1.0, np.array(v), 2))
    return 1.0 + float(roots[np.argmin(np.abs(roots))].real)


def _slope(x: list[float], y: list[float]) -> float:
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def measure(widths: tuple[float, ...] = WIDTHS, halvings: int = 4, surface: str = "neumann") -> dict[str, Any]:
    """Every width's Airy threshold, transient bracket and steady threshold, and the fitted exponents."""
    mu_s, mu_w = BASE.material.mu_s, BASE.material.mu_w
    rows = []
    for w in widths:
        th = airy(w, surface)
        dc = th.tan_theta_c - mu_s
        br = transient_bracket(w, halvings=halvings, surface=surface)
        f_mid = 0.5 * (br.stops + br.flows)
        f_steady = steady_threshold(w, surface)
        rows.append(
            {
                "width": w,
                "airy_length": th.airy_length,
                "h_c_airy": th.onset_depth,
                "theta_c_airy_deg": th.theta_c_deg,
                "f_stops": br.stops,
                "f_flows": br.flows,
                "h_c_transient": w * f_mid * dc / mu_w,
                "theta_c_transient_deg": math.degrees(math.atan(mu_s + f_mid * dc)),
                "f_steady": f_steady,
                "h_line": th.depth_line,
                "theta_line_deg": th.theta_line_deg,
                "runs": [asdict(r) for r in br.runs],
            }
        )
    ws = [r["width"] for r in rows]
    return {
        "surface": surface,
        "rows": rows,
        "exponent_transient": _slope(ws, [r["h_c_transient"] for r in rows]),
        "exponent_airy": _slope(ws, [r["h_c_airy"] for r in rows]),
        "exponent_line": _slope(ws, [r["h_line"] for r in rows]),
    }


def table(data: dict[str, Any]) -> str:
    out = [
        "| W* | Airy ℓ | h_c Airy | θ_c Airy | transient: f stops / flows | h_c transient | θ_c transient "
        "| steady f_c − 1 | h on the h_stop line | θ on the line | runs (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in data["rows"]:
        secs = sum(x["wall_time_s"] for x in r["runs"])
        out.append(
            f"| {r['width']:g} | {r['airy_length']:.3f} | {r['h_c_airy']:.3f} | {r['theta_c_airy_deg']:.3f}° "
            f"| {r['f_stops']:.4f} / {r['f_flows']:.4f} | {r['h_c_transient']:.3f} | {r['theta_c_transient_deg']:.3f}° "
            f"| {r['f_steady'] - 1:.1e} | {r['h_line']:.3f} | {r['theta_line_deg']:.3f}° | {secs:.0f} |"
        )
    out.append(
        f"| fitted exponent of h(W) | | {data['exponent_airy']:.4f} | | | {data['exponent_transient']:.4f} | | "
        f"| {data['exponent_line']:.4f} | | |"
    )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--halvings", type=int, default=4, help="bisections of the bracket [0.98, 1.03] (default 4)")
    p.add_argument("--surface", choices=("neumann", "dirichlet"), default="neumann")
    p.add_argument("--widths", type=float, nargs="+", default=list(WIDTHS))
    p.add_argument("--json", help="write the measurements here")
    args = p.parse_args(argv)
    data = measure(tuple(args.widths), args.halvings, args.surface)
    print(table(data))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(data, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
