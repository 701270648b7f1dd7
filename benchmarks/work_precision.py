"""Work–precision benchmarks: heaptransient against py-pde's stock solvers on the same heap flow.

Runs, in one process and side by side on the same scenes (a pile at W* = 57 fed at
Q* = 31.5 from rest; a rigid-bottom plane), heaptransient's implicit solver (TR-BDF2
and backward Euler, each regularisation) and py-pde's explicit adaptive, implicit
and scipy (BDF) solvers, on the same semi-discrete equation (the stock solvers get
the numba right-hand side of heaptransient.column.stock_rhs). What is measured and how:
see the docstrings of heaptransient/bench.py (one measurement, the quick mode) and
benchmarks/harness.py (the full benchmark's plan and sections), and docs/performance.md.

Usage (from the repository root)::

    python3 benchmarks/work_precision.py --quick            # < 30 s, same as `heaptransient bench`
    python3 benchmarks/work_precision.py                    # everything (~45 min on 2 cores)
    python3 benchmarks/work_precision.py --sections scaling,physical
    python3 benchmarks/work_precision.py --report-only      # figures + docs tables from the CSVs
    python3 benchmarks/work_precision.py --sections section # the cross-channel section (~5 min)

Results: benchmarks/results/*.csv|json (not committed); figures: docs/figures/*.png;
tables: the marked blocks of docs/performance.md.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE) not in sys.path:
    sys.path.insert(0, str(HERE))  # harness.py beside this file, also when loaded by path (tests)

ROOT = HERE.parent
RESULTS = ROOT / "benchmarks" / "results"
FIGURES = ROOT / "docs" / "figures"
DOC = ROOT / "docs" / "performance.md"
POOL = ("solvers", "tolerance", "scaling", "fair", "best")  # pile sweeps compared at equal accuracy
SECTIONS = (
    "solvers",
    "plane",
    "regularisation",
    "tolerance",
    "scaling",
    "fair",
    "best",
    "physical",
    "fed",
    "coldstart",
    "e2e",
    "section",
)


# ------------------------------------------------------------------ running
def run(sections, out, limit, repeats, solvers=None):
    import harness

    from heaptransient import bench
    from heaptransient.tools.jsonio import write_json
    from heaptransient.tools.tables import write_table

    def log(msg):
        print(msg, flush=True)

    out.mkdir(parents=True, exist_ok=True)
    summary_path = out / "summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    summary["machine"] = bench.machine_info()
    summary["limit_s"] = limit
    summary["repeats"] = repeats
    sweeps = [
        s for s in sections if s in ("solvers", "plane", "regularisation", "tolerance", "scaling", "fair", "best")
    ]
    if sweeps:
        # warm numba up once, so that the first stock solver does not pay numba's own start-up
        warm = bench.Config("pile", "pde-euler", "sqrt", 25, 1e-1, 1e-3, "warm-up")
        bench.run_config(warm, t_end=1.0, limit=limit, repeats=1)
        configs = [c for c in harness.full_plan() if c.sweep in sweeps and (solvers is None or c.solver in solvers)]
        start = time.perf_counter()
        runs, targets, series, t_ends = bench.run_plan(
            configs, limit=limit, repeats=repeats, log=log, t_ends=summary.get("t_end"), skip=harness.dominated
        )
        summary["t_end"] = t_ends
        summary["sweep_wall_s"] = time.perf_counter() - start
        _merge_csv(out / "runs.csv", runs, bench.RUN_FIELDS)
        _merge_csv(out / "targets.csv", targets, bench.TARGET_FIELDS)
        old = json.loads((out / "series.json").read_text()) if (out / "series.json").exists() else {}
        old.update(series)
        write_json(out / "series.json", old, indent=None)
    write_json(summary_path, summary, indent=1)
    if "physical" in sections:
        rows = harness.physical_times(log=log)
        write_table(rows, out / "physical.csv", list(rows[0]))
    if "fed" in sections:
        rows = harness.fed_work_precision(log=log)
        write_table(rows, out / "fed.csv", list(rows[0]))
    if "section" in sections:
        rows = harness.section_work_precision(repeats=repeats, limit=limit, log=log)
        write_table(rows, out / "section.csv", list(rows[0]))
    if "coldstart" in sections:
        cs = harness.cold_start(repeats=max(5, repeats))
        write_json(out / "coldstart.json", cs, indent=1)
        log(json.dumps({k: round(v["median_s"], 3) for k, v in cs.items()}))
    if "e2e" in sections:
        write_json(summary_path, summary, indent=1)
        summary["e2e"] = end_to_end(out, repeats, log)
    write_json(summary_path, summary, indent=1)


KEY = ("sweep", "scene", "solver", "regularisation", "cells", "eps", "rtol")


def _merge_csv(path, rows, fields):
    """Write ``rows`` into ``path``, replacing the rows of the same configurations (others are kept)."""
    from heaptransient.tools.tables import write_table

    def key(r):
        return tuple(str(_num(str(r[k]))) for k in KEY)

    new = {key(r) for r in rows}
    kept = [r for r in _read(path) if key(r) not in new] if path.exists() else []
    write_table(kept + [{k: r.get(k) for k in fields} for r in rows], path, fields)


def end_to_end(out, repeats, log):
    """A user's whole process (import → answer) at equal accuracy, for the fastest configuration of each solver."""
    import harness

    from heaptransient import bench

    targets = _read(out / "targets.csv")
    result, done = {}, {}
    for quantity, tol in (("v_surf_stays", 1e-3), ("all_stays", 1e-4)):
        best = {}
        for name in harness.E2E_SOLVERS:
            rows = [
                r
                for r in targets
                if r["scene"] == "pile"
                and r["quantity"] == quantity
                and r["tol"] == tol
                and r["solver"] == name
                and r["status"] == "reached"
                and r["stepping_wall_s"] is not None
            ]
            if rows:
                best[name] = min(rows, key=lambda r: r["stepping_wall_s"])
        # every heaptransient method, and the three stock solvers fastest in stepping
        stock = sorted((n for n in best if n.startswith("pde")), key=lambda n: best[n]["stepping_wall_s"])[:3]
        entry = {}
        for name in [n for n in best if n.startswith("heap")] + stock:
            row = best[name]
            cfg = bench.Config("pile", name, row["regularisation"], int(row["cells"]), row["eps"], row["rtol"], "e2e")
            key = (cfg, row["t_target"])
            if key not in done:
                done[key] = harness.end_to_end(cfg, row["t_target"], repeats=repeats)
            e2e = done[key]
            entry[name] = {
                "config": {k: row[k] for k in ("regularisation", "cells", "eps", "rtol", "t_target")},
                "stepping_wall_s": row["stepping_wall_s"],
                **e2e,
            }
            log(f"e2e {quantity} {tol:g} {name}: {e2e['wall_s']:.3f} s (stepping {row['stepping_wall_s']:.4g} s)")
        result[f"{quantity}@{tol:g}"] = entry
    return result


# ------------------------------------------------------------------ reading
def _num(text):
    if text == "":
        return None
    try:
        value = float(text)
    except ValueError:
        return text
    return int(value) if value.is_integer() and "." not in text and "e" not in text.lower() else value


def _read(path):
    with Path(path).open() as fh:
        rows = [{k: _num(v) for k, v in row.items()} for row in csv.DictReader(fh)]
    if rows and "quantity" in rows[0]:
        from heaptransient import bench

        for row in rows:
            bench.verify_target(row)
    return rows


# ------------------------------------------------------------------ figures
COLORS = {
    "heap-trbdf2": "C0",
    "heap-euler": "C9",
    "pde-euler": "C3",
    "pde-rk45": "C1",
    "pde-implicit": "C5",
    "pde-scipy": "C2",
    "pde-scipy-sparse": "C4",
    "heap-exact": "C6",
}


def _err(r):
    vals = [r[k] for k in ("err_v_surf", "err_q", "err_h") if r[k] is not None]
    return max(vals) if vals else None


def figures(out, fig_dir=FIGURES):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from heaptransient import bench

    fig_dir = Path(fig_dir)
    fig_dir.mkdir(parents=True, exist_ok=True)
    runs, targets = _read(out / "runs.csv"), _read(out / "targets.csv")
    made = []
    for scene, sweep in (("pile", "solvers"), ("plane", "plane")):
        fig, axes = plt.subplots(1, 2, figsize=(9.5, 3.8))
        for name, spec in bench.SOLVERS.items():
            # (a) error at steady state vs stepping time to steady state, all configurations, Pareto front
            pts = sorted(
                (r["stepping_wall_s"], _err(r))
                for r in runs
                if r["scene"] == scene
                and r["sweep"] == sweep
                and r["solver"] == name
                and r["status"] == "ok"
                and r["t_steady"] is not None
                and _err(r)
            )
            if pts:
                xs, ys = zip(*pts)
                axes[0].scatter(xs, ys, s=8, color=COLORS[name], alpha=0.35)
                front, best = [], math.inf
                for x, y in pts:
                    if y < best:
                        front.append((x, y))
                        best = y
                fx, fy = zip(*front)
                axes[0].step(fx, fy, where="post", color=COLORS[name], label=spec["label"])
            # (b) tolerance vs the fastest time to stay within it (V_surf, q and h)
            curve = []
            for tol in bench.TOLERANCES:
                row = bench.fastest(targets, "all_stays", tol, (name,), scene=scene)
                if row:
                    curve.append((row["stepping_wall_s"], tol))
            if curve:
                xs, ys = zip(*curve)
                axes[1].plot(xs, ys, "o-", color=COLORS[name], label=spec["label"], ms=4)
        axes[0].set(
            xscale="log",
            yscale="log",
            xlabel="stepping time to steady state [s]",
            ylabel="error at steady state (max of V_surf, q, h)",
            title=f"{scene}: error vs cost",
        )
        axes[1].set(
            xscale="log",
            yscale="log",
            xlabel="fastest stepping time to reach it [s]",
            ylabel="accuracy target (V_surf, q, h)",
            title=f"{scene}: time to accuracy",
        )
        for ax in axes:
            ax.grid(True, which="major", alpha=0.3)
        if axes[1].get_legend_handles_labels()[0]:
            axes[1].legend(fontsize=6.5, loc="best")
        fig.tight_layout()
        path = fig_dir / f"work_precision_{scene}.png"
        fig.savefig(path, dpi=90)
        plt.close(fig)
        made.append(path)

    # cost scaling in N
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 3.6))
    for name in ("heap-trbdf2", "heap-euler", "pde-scipy-sparse"):
        rows = sorted(
            (r for r in runs if r["sweep"] == "scaling" and r["solver"] == name and r["status"] == "ok"),
            key=lambda r: r["cells"],
        )
        if not rows:
            continue
        n = [r["cells"] for r in rows]
        if rows[0]["time_per_step_s"] is not None:
            axes[0].loglog(
                n,
                [r["time_per_step_s"] for r in rows],
                "o-",
                color=COLORS[name],
                label=bench.SOLVERS[name]["label"],
                ms=4,
            )
        axes[1].loglog(
            n,
            [r["stepping_wall_s"] for r in rows],
            "o-",
            color=COLORS[name],
            label=f"{bench.SOLVERS[name]['label']} (eps={rows[0]['eps']:g})",
            ms=4,
        )
    for ax in axes:
        if ax.lines:
            lo = min(min(line.get_ydata()) for line in ax.lines)
            ax.loglog([25, 3200], [lo, lo * 128], "k:", lw=1, label="∝ N")
        ax.set_xlabel("cells N")
        ax.grid(True, alpha=0.3)
    axes[0].set(ylabel="wall time per step [s]", title="cost per step")
    axes[1].set(ylabel="stepping time to steady state [s]", title="time to steady state")
    if axes[1].lines:
        axes[1].legend(fontsize=6.5)
    fig.tight_layout()
    path = fig_dir / "scaling.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    made.append(path)

    # regularisation floor
    fig, axes = plt.subplots(1, 2, figsize=(9.5, 3.6))
    for reg, color in (("sqrt", "C0"), ("capped", "C1"), ("papanastasiou", "C2")):
        rows = sorted(
            (
                r
                for r in runs
                if r["sweep"] == "regularisation"
                and r["solver"] == "heap-trbdf2"
                and r["regularisation"] == reg
                and r["status"] == "ok"
            ),
            key=lambda r: r["eps"],
        )
        if not rows:
            continue
        eps = [r["eps"] for r in rows]
        axes[0].loglog(eps, [r["err_v_surf"] for r in rows], "o-", color=color, label=f"{reg}: V_surf", ms=4)
        axes[0].loglog(eps, [r["err_q"] for r in rows], "s--", color=color, label=f"{reg}: q", ms=3)
        axes[1].loglog(eps, [r["stepping_wall_s"] for r in rows], "o-", color=color, label=reg, ms=4)
    axes[0].set(xlabel="regularisation γ̇ε", ylabel="relative error at steady state", title="error floor (N = 200)")
    axes[1].set(xlabel="regularisation γ̇ε", ylabel="stepping time to steady state [s]", title="cost (TR-BDF2)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=6.5)
    fig.tight_layout()
    path = fig_dir / "regularisation.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    made.append(path)
    return made


# ------------------------------------------------------------------- tables
def _f(x, digits=3):
    if x is None or x == "":
        return "–"
    if isinstance(x, str):
        return x
    if x == 0:
        return "0"
    return f"{x:.{digits}g}"


def _table(header, rows):
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def _time_cell(r, limit):
    if r is None:
        return "–"
    if r["status"] == "reached":
        return _f(r["stepping_wall_s"])
    if r["status"] == "reached (tracked only)":
        return _f(r["stepping_wall_s"]) + "†"
    if str(r["status"]).startswith(">"):
        return f"> {limit:g}"
    return str(r["status"])


def tables(out):
    from heaptransient import bench

    runs, targets = _read(out / "runs.csv"), _read(out / "targets.csv")
    summary = json.loads((out / "summary.json").read_text())
    limit = summary.get("limit_s", 60)
    blocks = {}

    # solvers side by side: time to V_surf within 1e-3 (issue's definition and "stays"), per N and eps
    rows = []
    for name in bench.SOLVERS:
        for r in sorted(
            (r for r in runs if r["sweep"] == "solvers" and r["solver"] == name), key=lambda r: (r["cells"], -r["eps"])
        ):
            tg = {
                (t["quantity"], t["tol"]): t
                for t in targets
                if t["sweep"] == "solvers"
                and t["solver"] == name
                and t["cells"] == r["cells"]
                and t["eps"] == r["eps"]
                and t["rtol"] == r["rtol"]
            }
            rows.append(
                [
                    name,
                    r["cells"],
                    _f(r["eps"]),
                    r["status"],
                    _f(r["setup_wall_s"]),
                    _time_cell(tg.get(("v_surf", 1e-3)), limit),
                    _time_cell(tg.get(("v_surf_stays", 1e-3)), limit),
                    _time_cell(tg.get(("all_stays", 1e-4)), limit),
                    _f(r["stepping_wall_s"])
                    if r["status"] == "ok"
                    else (f"> {limit:g}" if r["status"] in ("capped", "skipped") else r["status"]),
                    _f(r["steps"]),
                    _f(r["newton_iterations"]),
                    _f(r["rhs_evaluations"]),
                    _f(r["err_v_surf"], 2),
                    _f(r["err_q"], 2),
                    _f(r["err_h"], 2),
                    _f(r["err_profile"], 2),
                ]
            )
    blocks["solvers"] = _table(
        [
            "solver",
            "N",
            "γ̇ε",
            "status",
            "set-up [s]",
            "V first ≤1e-3 [s]",
            "V stays ≤1e-3 [s]",
            "all stay ≤1e-4 [s]",
            "to steady [s]",
            "steps",
            "Newton",
            "rhs",
            "err V",
            "err q",
            "err h",
            "err profile",
        ],
        rows,
    )

    # fastest per solver at equal accuracy
    rows = []
    for quantity, tol in (
        ("v_surf", 1e-2),
        ("v_surf", 1e-3),
        ("v_surf_stays", 1e-3),
        ("all_stays", 1e-3),
        ("all_stays", 1e-4),
        ("all_stays", 1e-5),
    ):
        for name in bench.SOLVERS:
            r = bench.fastest([t for t in targets if t["sweep"] in POOL], quantity, tol, (name,))
            if r is None:
                rows.append(
                    [
                        f"{quantity} ≤ {tol:g}",
                        name,
                        "not reached within the limit / at any setting tried",
                        "",
                        "",
                        "",
                        "",
                        "",
                    ]
                )
                continue
            rows.append(
                [
                    f"{quantity} ≤ {tol:g}",
                    name,
                    f"{r['regularisation']}, N={r['cells']}, γ̇ε={_f(r['eps'])}, rtol={_f(r['rtol'])}",
                    _f(r["t_target"], 4),
                    _f(r["stepping_wall_s"]),
                    _f(r["stepping_cpu_s"]),
                    _f(r["steps"]),
                    _f(r["rhs_evaluations"]),
                ]
            )
    blocks["fastest"] = _table(
        ["target", "solver", "fastest setting", "t* reached", "stepping wall [s]", "stepping CPU [s]", "steps", "rhs"],
        rows,
    )

    # plane
    rows = []
    for r in sorted((r for r in runs if r["sweep"] == "plane"), key=lambda r: (r["solver"], r["cells"], -r["eps"])):
        tg = {
            (t["quantity"], t["tol"]): t
            for t in targets
            if t["sweep"] == "plane"
            and t["solver"] == r["solver"]
            and t["cells"] == r["cells"]
            and t["eps"] == r["eps"]
        }
        rows.append(
            [
                r["solver"],
                r["cells"],
                _f(r["eps"]),
                r["status"],
                _f(r["setup_wall_s"]),
                _time_cell(tg.get(("all_stays", 1e-3)), limit),
                _f(r["stepping_wall_s"]) if r["status"] == "ok" else f"> {limit:g}",
                _f(r["err_v_surf"], 2),
                _f(r["err_q"], 2),
                _f(r["err_profile"], 2),
            ]
        )
    blocks["plane"] = _table(
        [
            "solver",
            "N",
            "γ̇ε",
            "status",
            "set-up [s]",
            "all stay ≤1e-3 [s]",
            "to steady [s]",
            "err V",
            "err q",
            "err profile",
        ],
        rows,
    )

    # regularisations
    rows = []
    for r in sorted(
        (r for r in runs if r["sweep"] == "regularisation"), key=lambda r: (r["regularisation"], r["solver"], -r["eps"])
    ):
        rows.append(
            [
                r["regularisation"],
                r["solver"],
                _f(r["eps"]),
                r["status"],
                _f(r["stepping_wall_s"]),
                _f(r["steps"]),
                _f(r["newton_iterations"]),
                _f(r["err_v_surf"], 2),
                _f(r["err_q"], 2),
                _f(r["err_h"], 2),
            ]
        )
    blocks["regularisation"] = _table(
        ["regularisation", "solver", "γ̇ε", "status", "to steady [s]", "steps", "Newton", "err V", "err q", "err h"],
        rows,
    )

    # tolerances
    rows = []
    for r in sorted((r for r in runs if r["sweep"] == "tolerance"), key=lambda r: (r["solver"], -r["rtol"])):
        rows.append(
            [
                r["solver"],
                r["cells"],
                _f(r["eps"]),
                _f(r["rtol"]),
                r["status"],
                _f(r["stepping_wall_s"]),
                _f(r["steps"]),
                _f(r["rhs_evaluations"]),
                _f(r["err_v_surf"], 2),
                _f(r["err_q"], 2),
                _f(r["err_profile"], 2),
            ]
        )
    blocks["tolerance"] = _table(
        ["solver", "N", "γ̇ε", "rtol", "status", "to steady [s]", "steps", "rhs", "err V", "err q", "err profile"], rows
    )

    # scaling
    rows = []
    for r in sorted((r for r in runs if r["sweep"] == "scaling"), key=lambda r: (r["solver"], r["cells"])):
        rows.append(
            [
                r["solver"],
                r["cells"],
                _f(r["eps"]),
                r["status"],
                _f(r["steps"]),
                _f(None if r["time_per_step_s"] is None else 1e3 * r["time_per_step_s"]),
                _f(None if r["time_per_step_s"] is None else 1e6 * r["time_per_step_s"] / r["cells"]),
                _f(r["stepping_wall_s"]),
                _f(r["err_v_surf"], 2),
                _f(r["err_q"], 2),
            ]
        )
    blocks["scaling"] = _table(
        ["solver", "N", "γ̇ε", "status", "steps", "ms / step", "µs / step / cell", "to steady [s]", "err V", "err q"],
        rows,
    )

    # best route to 1e-4
    best = sorted(
        (
            t
            for t in targets
            if t["sweep"] == "best" and t["quantity"] == "all_stays" and t["tol"] == 1e-4 and t["status"] == "reached"
        ),
        key=lambda t: t["stepping_wall_s"],
    )[:12]
    rows = []
    for t in best:
        r = next(
            r
            for r in runs
            if r["sweep"] == "best" and all(r[k] == t[k] for k in ("solver", "regularisation", "cells", "eps", "rtol"))
        )
        rows.append(
            [
                t["solver"],
                t["regularisation"],
                t["cells"],
                _f(t["eps"]),
                _f(t["rtol"]),
                _f(t["t_target"], 4),
                _f(t["stepping_wall_s"]),
                _f(r["stepping_wall_s"]),
                _f(r["err_v_surf"], 2),
                _f(r["err_q"], 2),
                _f(r["err_h"], 2),
            ]
        )
    blocks["best"] = _table(
        [
            "solver",
            "regularisation",
            "N",
            "γ̇ε",
            "rtol",
            "t* all stay ≤1e-4",
            "stepping to it [s]",
            "to steady [s]",
            "err V at steady",
            "err q",
            "err h",
        ],
        rows,
    )

    # physical time to steady state
    if (out / "physical.csv").exists():
        rows = []
        for r in _read(out / "physical.csv"):
            rows.append(
                [
                    r["width"],
                    _f(r["scaled_flux"]),
                    _f(r["flux"], 4),
                    _f(r["theta_deg"], 4),
                    _f(r["h"], 4),
                    _f(r["v_surf"], 4),
                    r["status"],
                    _f(r["t_v1e-2"], 4),
                    _f(r["t_v1e-2_s"], 3),
                    _f(r["t_steady"], 4),
                    _f(r["t_steady_s"], 3),
                    _f(r["wall_s"], 3),
                ]
            )
        blocks["physical"] = _table(
            [
                "W*",
                "Q*/W*^5/2",
                "Q*",
                "θ [°]",
                "h*",
                "V_surf*",
                "status",
                "t* V within 1e-2",
                "[s]",
                "t* steady",
                "[s]",
                "solver wall [s]",
            ],
            rows,
        )

    # fed heap (heaptransient only)
    if (out / "fed.csv").exists():
        rows = [
            [
                r["cells"],
                _f(r["rtol"]),
                r["status"],
                _f(r["t_steady"], 4),
                r["steps"],
                _f(r["wall_s"], 3),
                _f(r["err_theta_deg"]),
                _f(r["err_v_surf"]),
                _f(r["err_q"]),
                _f(r["err_h"]),
                _f(r["mass_error"]),
            ]
            for r in _read(out / "fed.csv")
        ]
        blocks["fed"] = _table(
            [
                "N",
                "rtol",
                "status",
                "t* steady",
                "steps",
                "wall [s]",
                "err θ [°]",
                "err V",
                "err q",
                "err h",
                "mass error",
            ],
            rows,
        )

    # cold start
    if (out / "coldstart.json").exists():
        cs = json.loads((out / "coldstart.json").read_text())
        blocks["coldstart"] = _table(
            ["command (fresh process)", "median wall [s]", "min [s]"],
            [[k, _f(v["median_s"]), _f(v["min_s"])] for k, v in cs.items()],
        )

    # end to end
    e2e = summary.get("e2e")
    if e2e:
        rows = []
        for key, entry in e2e.items():
            for name, v in entry.items():
                c = v["config"]
                rows.append(
                    [
                        key,
                        name,
                        f"{c['regularisation']}, N={c['cells']}, γ̇ε={_f(c['eps'])}, rtol={_f(c['rtol'])}",
                        _f(c["t_target"], 4),
                        _f(v["stepping_wall_s"]),
                        _f(v["wall_s"]),
                        _f(max(v["err_v_surf"], v["err_q"], v["err_h"]), 2),
                    ]
                )
        blocks["e2e"] = _table(
            ["target", "solver", "setting", "t*", "stepping [s]", "whole process [s]", "error at t* (max V, q, h)"],
            rows,
        )

    blocks["floors"] = floors(runs, targets, summary, out)

    m = summary.get("machine", {})
    blocks["machine"] = _table(
        ["", ""],
        [
            ["nproc", m.get("nproc")],
            ["CPU", m.get("cpu")],
            ["platform", m.get("platform")],
            ["python", m.get("python")],
            ["numpy", m.get("numpy")],
            ["scipy", m.get("scipy")],
            ["py-pde", m.get("py-pde")],
            ["numba", m.get("numba")],
            ["OPENBLAS_CORETYPE", m.get("OPENBLAS_CORETYPE") or "unset"],
            [
                "BLAS",
                "; ".join(
                    f"{b['internal_api']} {b['version']} {b['architecture']} ×{b['num_threads']}"
                    for b in (m.get("blas") or [])
                )
                or "–",
            ],
            ["load average at start", ", ".join(f"{x:.2f}" for x in (m.get("load_average") or []))],
            ["wall-time limit per run", f"{limit:g} s"],
            ["repeats (median of)", summary.get("repeats")],
            ["t_end (pile, plane)", ", ".join(f"{k}: {v:.4g}" for k, v in (summary.get("t_end") or {}).items())],
        ],
    )
    return blocks


SECTION_TOLERANCES = {"transient": (1e-2, 1e-3, 1e-4), "steady": (1e-5, 1e-6, 1e-7)}
"""Accuracy targets of the section rows (error at t_end against the reference): the steady rows all end within 1e-5."""


def section_tables(out):
    """The cross-channel section's block (``section``) from ``section.csv``; {} without it.

    For each mode, grid and tolerance: heaptransient's fastest row (over its Newton settings and
    rtols) and py-pde's fastest whose error (max-norm distance to the reference, relative) is
    within the tolerance, and their ratio (the issue's floor: ≥ 20× in stepping time). py-pde's
    scipy solver reports solve_ivp's F evaluations (finite-difference Jacobians included) as its
    ``steps``.
    """
    path = out / "section.csv"
    if not path.exists():
        return {}
    rows = _read(path)

    def fastest(pool, tol):
        ok = [r for r in pool if r["status"] == "ok" and r["err_u"] <= tol]
        return min(ok, key=lambda r: r["stepping_wall_s"]) if ok else None

    table = []
    for mode, tolerances in SECTION_TOLERANCES.items():
        for cells in sorted({r["cells"] for r in rows if r["mode"] == mode}):
            pool = [r for r in rows if r["mode"] == mode and r["cells"] == cells]
            for tol in tolerances:
                h = fastest([r for r in pool if r["solver"].startswith("heap")], tol)
                s = fastest([r for r in pool if r["solver"].startswith("pde")], tol)
                ratio = s["stepping_wall_s"] / h["stepping_wall_s"] if h and s else None
                table.append(
                    [mode, cells, _f(tol),
                     f"{h['solver'][len('heap-section-'):]}, rtol {_f(h['rtol'])}" if h else "not reached",
                     _f(h["stepping_wall_s"]) if h else "–", _f(h["err_u"], 2) if h else "–",
                     f"{h['steps']} / {h['factorisations']}" if h else "–",
                     f"rtol {_f(s['rtol'])}" if s else "not reached",
                     _f(s["stepping_wall_s"]) if s else "–", _f(s["err_u"], 2) if s else "–",
                     _f(s["steps"]) if s else "–",
                     f"{ratio:.2g}×" if ratio else "–", "yes" if ratio and ratio >= 20 else "no"]
                )  # fmt: skip
    header = ["mode", "cells", "error ≤", "heap-section (Newton, rtol)", "[s]", "error", "steps / LU",
              "py-pde BDF + sparsity", "[s]", "error", "F evals", "ratio", "≥ 20×"]  # fmt: skip
    return {"section": _table(header, table)}


def floors(runs, targets, summary, out):
    """The issue's floors, each with the measured number and whether it is met."""
    from heaptransient import bench

    pool = [t for t in targets if t["sweep"] in POOL]
    rows = []
    for quantity, tol in (("v_surf", 1e-3), ("v_surf_stays", 1e-3), ("all_stays", 1e-3), ("all_stays", 1e-4)):
        heap = bench.fastest(pool, quantity, tol, bench.HEAP)
        stock = bench.fastest(pool, quantity, tol, bench.STOCK)
        if heap and stock:
            ratio = stock["stepping_wall_s"] / heap["stepping_wall_s"]
            rows.append(
                [
                    f"stepping, {quantity} ≤ {tol:g}",
                    "≥ 20×",
                    f"{ratio:.3g}× ({_f(stock['stepping_wall_s'])} s {stock['solver']} / "
                    f"{_f(heap['stepping_wall_s'])} s {heap['solver']})",
                    "yes" if ratio >= 20 else "no",
                ]
            )
        elif heap:
            rows.append(
                [
                    f"stepping, {quantity} ≤ {tol:g}",
                    "≥ 20×",
                    f"no stock solver reached it within the limit; heaptransient {_f(heap['stepping_wall_s'])} s",
                    "yes (stock > limit)",
                ]
            )
    e2e = summary.get("e2e") or {}
    for key, entry in e2e.items():
        heap = [v for k, v in entry.items() if k.startswith("heap")]
        stock = {k: v for k, v in entry.items() if k.startswith("pde")}
        if heap and stock:
            h = min(heap, key=lambda v: v["wall_s"])
            name, s_ = min(stock.items(), key=lambda kv: kv[1]["wall_s"])
            ratio = s_["wall_s"] / h["wall_s"]
            rows.append(
                [
                    f"end to end (fresh process), {key.replace('@', ' ≤ ')}",
                    "≥ 100×",
                    f"{ratio:.3g}× ({_f(s_['wall_s'])} s {name} / {_f(h['wall_s'])} s)",
                    "yes" if ratio >= 100 else "no",
                ]
            )
    best = bench.fastest(pool, "all_stays", 1e-4, bench.HEAP)
    if best:
        r = next(
            r
            for r in runs
            if all(r[k] == best[k] for k in ("sweep", "solver", "regularisation", "cells", "eps", "rtol"))
        )
        ok_steady = r["stepping_wall_s"] <= 0.1 and max(r["err_v_surf"], r["err_q"], r["err_h"]) <= 1e-4
        rows.append(
            [
                "1e-4 in V_surf, q, h from rest (first time they stay within it)",
                "≤ 0.1 s",
                f"{_f(best['stepping_wall_s'])} s ({best['solver']}, {best['regularisation']}, N={best['cells']}, "
                f"γ̇ε={_f(best['eps'])}, rtol={_f(best['rtol'])})",
                "yes" if best["stepping_wall_s"] <= 0.1 else "no",
            ]
        )
        rows.append(
            [
                "… and on to the steady state (residual < 1e-7) of that setting",
                "≤ 0.1 s",
                f"{_f(r['stepping_wall_s'])} s, errors at steady V {_f(r['err_v_surf'], 2)}, q {_f(r['err_q'], 2)}, "
                f"h {_f(r['err_h'], 2)}",
                "yes" if ok_steady else "no",
            ]
        )
    for name in bench.HEAP:
        sc = sorted(
            (
                r
                for r in runs
                if r["sweep"] == "scaling" and r["solver"] == name and r["status"] == "ok" and r["time_per_step_s"]
            ),
            key=lambda r: r["cells"],
        )
        if len(sc) >= 3:
            n = np.log([r["cells"] for r in sc if r["cells"] >= 400])
            t = np.log([r["time_per_step_s"] for r in sc if r["cells"] >= 400])
            slope = float(np.polyfit(n, t, 1)[0]) if n.size >= 2 else float("nan")
            ratio = sc[-1]["time_per_step_s"] / sc[0]["time_per_step_s"]
            rows.append(
                [
                    f"cost per step linear in N ({name})",
                    "exponent ≤ 1 up to 3200",
                    f"exponent {slope:.2f} for N = 400…{sc[-1]['cells']}; ×{ratio:.3g} from N = {sc[0]['cells']} "
                    f"to {sc[-1]['cells']}",
                    "yes" if slope <= 1.1 else "no",
                ]
            )
    if (out / "coldstart.json").exists():
        cs = json.loads((out / "coldstart.json").read_text())
        for cmd, target in (("heaptransient steady", 0.5), ("heaptransient run", 3.0)):
            if cmd in cs:
                v = cs[cmd]["median_s"]
                rows.append(
                    [
                        f"`{cmd}` from a cold start",
                        f"≤ {target:g} s",
                        f"{v:.3g} s (median)",
                        "yes" if v <= target else "no",
                    ]
                )
    return _table(["floor", "target", "measured", "met"], rows)


def update_doc(blocks, doc=DOC):
    """Replace each ``<!-- bench:NAME -->`` … ``<!-- /bench:NAME -->`` block of the doc by the generated table."""
    text = doc.read_text()
    for name, table in blocks.items():
        begin, end = f"<!-- bench:{name} -->", f"<!-- /bench:{name} -->"
        i, j = text.find(begin), text.find(end)
        if i < 0 or j < 0:
            continue
        text = text[: i + len(begin)] + "\n" + table + "\n" + text[j:]
    doc.write_text(text)


# --------------------------------------------------------------------- main
def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="the quick mode only (< 30 s)")
    p.add_argument("--sections", default=",".join(SECTIONS), help=f"comma-separated subset of {', '.join(SECTIONS)}")
    p.add_argument("--solvers", default=None, help="comma-separated subset of the solvers (default: all)")
    p.add_argument("--limit", type=float, default=30.0, help="wall-time limit of one run's stepping, in s")
    p.add_argument("--repeats", type=int, default=3, help="clean repeats of each run (median reported)")
    p.add_argument("--out", type=Path, default=RESULTS, help="results directory")
    p.add_argument("--report-only", action="store_true", help="only regenerate figures and doc tables from --out")
    p.add_argument("--no-report", action="store_true", help="do not write figures or doc tables")
    p.add_argument("--overwrite", action="store_true", help="--quick: replace the results in a non-empty --out")
    p.add_argument("--resume", action="store_true", help="--quick: continue an interrupted call in --out")
    a = p.parse_args(argv)
    if a.quick:
        from heaptransient import bench
        from heaptransient.errors import InputError
        from heaptransient.tools.jsonio import dumps

        try:
            s = bench.quick(a.out, overwrite=a.overwrite, resume=a.resume)
        except InputError as err:  # an --out in use or not writable: one line, as the CLI says it
            print(f"work_precision.py: error: {err}", file=sys.stderr)
            return 2
        print(dumps({k: s[k] for k in ("stepping_speedup_1e-3", "wall_s")}))
        return 0
    if not a.report_only:
        sections = [s.strip() for s in a.sections.split(",") if s.strip()]
        unknown = set(sections) - set(SECTIONS)
        if unknown:
            p.error(f"unknown sections {sorted(unknown)}; choose from {', '.join(SECTIONS)}")
        solvers = None if a.solvers is None else [s.strip() for s in a.solvers.split(",") if s.strip()]
        run(sections, a.out, a.limit, a.repeats, solvers)
    if not a.no_report:
        blocks = section_tables(a.out)
        if (a.out / "runs.csv").exists():  # the column's sweeps (a run of --sections section alone has none)
            for path in figures(a.out):
                print(f"wrote {path}")
            blocks.update(tables(a.out))
        update_doc(blocks)
        print(f"updated {DOC.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
