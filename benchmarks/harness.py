"""The full work–precision benchmark's own parts (``benchmarks/work_precision.py`` runs them).

:mod:`heaptransient.bench` measures one configuration (:func:`~heaptransient.bench.run_config`)
and runs a plan of them (:func:`~heaptransient.bench.run_plan`); its quick mode is
``heaptransient bench``. What only the full benchmark needs is here:

- :func:`full_plan`: every configuration of the full benchmark's sweeps, and :func:`dominated`,
  the rule by which a stock solver's configuration is not run once a cheaper one passed the limit;
- :func:`physical_times`, :func:`fed_work_precision`: the "physical" and "fed" sections;
- :func:`end_to_end`, :func:`cold_start`: fresh processes timed from outside. The
  end-to-end child is this file run as a script: ``python3 benchmarks/harness.py e2e …``
  (:func:`e2e_child`).

Imported by ``work_precision.py`` from its own folder (``benchmarks/`` on ``sys.path``).
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from heaptransient.bench import (
    HEAP,
    SCENES,
    SOLVERS,
    STOCK,
    Config,
    _first,
    _fmt,
    _Runner,
    errors,
)
from heaptransient.config.scene import Scene


# ------------------------------------------------------------------- plan
def full_plan():
    """Configurations of the full benchmark, in run order (the quick mode's: :func:`heaptransient.bench.quick_plan`)."""
    C = Config
    out = []
    # 1. solvers side by side, pile: grid size x regularisation strength
    for s in HEAP + STOCK:
        # the explicit and fixed-point solvers are hopeless below 1e-4; solve_ivp's BDF is not
        eps_list = (1e-1, 1e-2, 1e-3, 1e-4) if s in STOCK[:3] else (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
        for n in (25, 50, 100, 200, 400):
            for eps in eps_list:
                out.append(C("pile", s, "sqrt", n, eps, 1e-4, "solvers"))
    # 2. plane (rigid bottom): fewer points
    for s in HEAP + ("pde-euler", "pde-scipy", "pde-scipy-sparse"):
        for n in (50, 100, 200):
            for eps in (1e-2, 1e-3) if s.startswith("pde") else (1e-2, 1e-4, 1e-6):
                out.append(C("plane", s, "sqrt", n, eps, 1e-4, "plane"))
    # 3. regularisations x strengths (heaptransient, N = 200)
    for reg in ("sqrt", "capped", "papanastasiou"):
        for s in HEAP:
            for eps in (1e-1, 1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8):
                out.append(C("pile", s, reg, 200, eps, 1e-4, "regularisation"))
    # 4. tolerances
    for s in HEAP:
        for rtol in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
            out.append(C("pile", s, "sqrt", 200, 1e-6, rtol, "tolerance"))
    for s in ("pde-euler", "pde-scipy-sparse"):
        for rtol in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6):
            out.append(C("pile", s, "sqrt", 50, 1e-2, rtol, "tolerance"))
    # 5. cost scaling in N
    for s in HEAP:
        for n in (25, 50, 100, 200, 400, 800, 1600, 3200):
            out.append(C("pile", s, "sqrt", n, 1e-6, 1e-4, "scaling"))
    for n in (25, 50, 100, 200, 400, 800):
        out.append(C("pile", "pde-scipy-sparse", "sqrt", n, 1e-2, 1e-4, "scaling"))
    # 6. equal footing at high accuracy: solve_ivp and heaptransient over the same tolerances, grids and eps
    for s in HEAP + ("pde-scipy", "pde-scipy-sparse"):
        for n in (100, 200, 400):
            for eps in (1e-5, 1e-6):
                for rtol in (1e-2, 1e-3, 1e-4):
                    out.append(C("pile", s, "sqrt", n, eps, rtol, "fair"))
    # 7. the fastest route to 1e-4 in V_surf, q and h
    for reg in ("sqrt", "capped", "papanastasiou"):
        for s in HEAP:
            for n in (50, 100, 150, 200):
                for eps in (1e-5, 3e-6, 1e-6, 3e-7, 1e-7):
                    for rtol in (1e-3, 3e-4, 1e-4):
                        out.append(C("pile", s, reg, n, eps, rtol, "best"))
    # 8. the exact-yield mode beside them (eps only seeds its active sets)
    for n in (50, 100, 150, 200, 400):
        out.append(C("pile", "heap-exact", "exact", n, 1e-7, 1e-4, "regularisation"))
        for rtol in (1e-2, 1e-3, 3e-4, 1e-4):
            out.append(C("pile", "heap-exact", "exact", n, 1e-7, rtol, "best"))
    return out


def dominated(config, capped):
    """The configuration of ``capped`` (runs that passed the limit) that makes ``config`` hopeless, or None.

    Only py-pde's stock solvers are skipped (heaptransient's are always measured): a stock
    configuration of the same scene, solver and regularisation with at least as many cells,
    no larger eps and no looser rtol costs at least as much as the capped one.
    ``heaptransient.bench.run_plan(..., skip=dominated)`` reports it as ``> limit``.
    """
    if SOLVERS[config.solver]["family"] != "pde":
        return None
    for c in capped:
        if (c.scene, c.solver, c.regularisation) != (config.scene, config.solver, config.regularisation):
            continue
        if config.cells >= c.cells and config.eps <= c.eps and config.rtol <= c.rtol:
            return c
    return None


# ------------------------------------------------------------ physical time
def physical_times(widths=(19, 57, 142, 283, 570), scaled_fluxes=(1e-4, 1e-3, 1e-2), log=print, t_end=1e6):
    """Time to steady state of heaptransient's default run, in √(d/g) and in seconds (d = 0.53 mm)."""
    from heaptransient.run.simulation import simulate
    from heaptransient.theory.units import time_scale

    rows = []
    for w in widths:
        for x in scaled_fluxes:
            q = x * w**2.5
            scene = Scene().with_overrides(width=w, flux=q, t_end=t_end)
            start = time.perf_counter()
            res = simulate(scene)
            wall = time.perf_counter() - start
            ts = time_scale(scene.material.d_mm)
            times, v = res.times, res.diagnostics["v_surf"]
            within = {tol: _first(times, np.abs(v / res.closed_form.v_surf - 1) <= tol) for tol in (1e-2, 1e-3)}
            row = {
                "width": w,
                "scaled_flux": x,
                "flux": q,
                "theta_deg": res.closed_form.theta_deg,
                "h": res.closed_form.h,
                "v_surf": res.closed_form.v_surf,
                "status": res.status,
                "t_steady": res.t_steady,
                "t_steady_s": None if res.t_steady is None else res.t_steady * ts,
                "t_v1e-2": within[1e-2],
                "t_v1e-2_s": None if within[1e-2] is None else within[1e-2] * ts,
                "t_v1e-3": within[1e-3],
                "t_v1e-3_s": None if within[1e-3] is None else within[1e-3] * ts,
                "wall_s": wall,
                "steps": res.solver_info["steps"],
            }
            rows.append(row)
            log(
                f"W*={w} Q*/W*^2.5={x:g}: {res.status} t_steady*={_fmt(res.t_steady)} ({_fmt(row['t_steady_s'])} s), wall {wall:.3f} s"
            )
    return rows


def fed_work_precision(cells=(50, 100, 200, 400), rtols=(1e-2, 1e-3, 1e-4), log=print):
    """Accuracy against cost of a fed heap (heaptransient only: py-pde's solvers cannot carry its surface state).

    The fed heap of ``scenarios/fed_heap.py`` (W* = 57, Q_in = 31.5, L = 2000, from
    24°) relaxes to the pile that carries the feed; its errors are measured against
    that closed form (θ in degrees, V_surf, q, h relative) with the mass balance.
    """
    from heaptransient.run.fed_simulation import simulate_fed

    rows = []
    for n in cells:
        for rtol in rtols:
            scene = Scene(name="fed_heap").with_overrides(
                width=57, feed=31.5, length=2000, initial_angle=24, t_end=1e5, cells=n, rtol=rtol
            )
            res = simulate_fed(scene)
            err = res.errors()
            row = {
                "cells": n,
                "rtol": rtol,
                "status": res.status,
                "t_steady": res.t_steady,
                "steps": res.solver_info["steps"],
                "wall_s": res.wall_time,
                "err_theta_deg": err["theta_deg"],
                "err_v_surf": err["v_surf"],
                "err_q": err["q"],
                "err_h": err["h"],
                "mass_error": res.mass_error,
            }
            rows.append(row)
            log(
                f"fed heap N={n} rtol={rtol:g}: {res.status} t_steady*={_fmt(res.t_steady)}, "
                f"err θ {_fmt(err['theta_deg'])}° V {_fmt(err['v_surf'])}, {res.wall_time:.3f} s"
            )
    return rows


# ---------------------------------------------------------- process-level
E2E_SOLVERS = ("heap-trbdf2", "heap-euler", "pde-euler", "pde-rk45", "pde-scipy", "pde-scipy-sparse", "pde-implicit")


def e2e_child(argv):
    """Child of :func:`end_to_end`: import, build, solve to ``t_end``, print one JSON line (the user's whole process)."""
    import argparse

    p = argparse.ArgumentParser(prog="benchmarks/harness.py e2e")
    p.add_argument("--solver", required=True, choices=E2E_SOLVERS)
    p.add_argument("--scene", default="pile", choices=sorted(SCENES))
    p.add_argument("--cells", type=int, required=True)
    p.add_argument("--eps", type=float, required=True)
    p.add_argument("--rtol", type=float, required=True)
    p.add_argument("--regularisation", default="sqrt")
    p.add_argument("--t-end", type=float, required=True)
    a = p.parse_args(argv)
    c = Config(a.scene, a.solver, a.regularisation, a.cells, a.eps, a.rtol, "e2e")
    runner = _Runner(c, c.scene_object(a.t_end))
    t = runner.stepper(runner.state, 0.0, a.t_end)
    print(json.dumps({"t": t, **errors(runner.eq, runner.state.data)}))
    return 0


def end_to_end(config, t_end, repeats=3):
    """Wall time of a fresh Python process that imports, builds and solves ``config`` to ``t_end`` (median of ``repeats``)."""
    cmd = [
        sys.executable,
        str(Path(__file__).resolve()),
        "e2e",
        "--solver",
        config.solver,
        "--scene",
        config.scene,
        "--cells",
        str(config.cells),
        "--eps",
        repr(config.eps),
        "--rtol",
        repr(config.rtol),
        "--regularisation",
        config.regularisation,
        "--t-end",
        repr(t_end),
    ]
    walls, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        walls.append(time.perf_counter() - start)
        if proc.returncode != 0:
            raise RuntimeError(f"end-to-end child failed: {proc.stderr[-500:]}")
        out = json.loads(proc.stdout.strip().splitlines()[-1])
    return {"wall_s": statistics.median(walls), "walls_s": walls, **out}


FIRST_STEP_CHILD = r"""
import sys, time
t_launch = float(sys.argv[1])
from heaptransient.solvers import implicit as _solver
_orig = _solver.ImplicitHeapSolver._step
def _step(self, *a, **k):
    if not hasattr(_solver, "_first"):
        _solver._first = time.time()
        sys.stderr.write(f"FIRST_STEP {_solver._first - t_launch}\n")
    return _orig(self, *a, **k)
_solver.ImplicitHeapSolver._step = _step
from heaptransient.cli import main
rc = main(["run", *sys.argv[2:]])
sys.stderr.write(f"DONE {time.time() - t_launch}\n")
sys.exit(rc)
"""


def cold_start(repeats=5, run_args=(), extra_runs=(("--no-plots",), ("--no-plots", "--json"))):
    """Wall times of fresh processes: ``heaptransient steady``, ``heaptransient run``, the import of the CLI, and launch → first step.

    The processes run in a scratch directory, so that the run directories they write are thrown away.
    """
    import tempfile

    exe = [sys.executable, "-m", "heaptransient.cli"]
    commands = {
        "python -c pass": [sys.executable, "-c", "pass"],
        "import heaptransient.cli": [sys.executable, "-c", "import heaptransient.cli"],
        "heaptransient steady": [*exe, "steady"],
        "heaptransient run": [*exe, "run", *run_args],
    }
    for extra in extra_runs:
        commands[f"heaptransient run {' '.join(extra)}"] = [*exe, "run", *run_args, *extra]
    out = {}
    scratch = tempfile.TemporaryDirectory(prefix="heaptransient-coldstart-")
    for name, cmd in commands.items():
        walls = []
        for _ in range(repeats):
            start = time.perf_counter()
            subprocess.run(cmd, capture_output=True, check=True, cwd=scratch.name)
            walls.append(time.perf_counter() - start)
        out[name] = {"median_s": statistics.median(walls), "min_s": min(walls), "walls_s": walls}
    first, done = [], []
    for _ in range(repeats):
        proc = subprocess.run(
            [sys.executable, "-c", FIRST_STEP_CHILD, repr(time.time()), *run_args],
            capture_output=True,
            text=True,
            check=True,
            cwd=scratch.name,
        )
        for line in proc.stderr.splitlines():
            if line.startswith("FIRST_STEP"):
                first.append(float(line.split()[1]))
            if line.startswith("DONE"):
                done.append(float(line.split()[1]))
    scratch.cleanup()
    out["heaptransient run: launch to first step"] = {
        "median_s": statistics.median(first),
        "min_s": min(first),
        "walls_s": first,
    }
    out["heaptransient run: launch to exit (same child)"] = {
        "median_s": statistics.median(done),
        "min_s": min(done),
        "walls_s": done,
    }
    return out


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] == "e2e":
        return e2e_child(argv[1:])
    print("use benchmarks/work_precision.py (or `heaptransient bench` for the quick mode)", file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
