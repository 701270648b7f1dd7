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
import math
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


# ------------------------------------------------------------ the section
SECTION_GRIDS = ((12, 24), (24, 48), (48, 96))
"""(cells across the half channel, cells in depth) of the section's work–precision rows."""
SECTION_MODES = {"transient": 100.0, "steady": 3000.0}
"""t_end of the section rows: a fixed-time transient from rest, and on to the steady state (t* ≈ 1000)."""
HEAP_RTOLS = (1e-2, 1e-3, 1e-4, 1e-5, 1e-6)
SECTION_SOLVERS = {
    "heap-section-exact": {"options": {"newton": "exact"}, "rtols": HEAP_RTOLS},
    "heap-section-chord": {"options": {"newton": "chord"}, "rtols": HEAP_RTOLS},
    "heap-section-chord-ntol0.1": {"options": {"newton": "chord", "newton_tol": 0.1}, "rtols": HEAP_RTOLS},
    "pde-scipy-sparse": {"options": {}, "rtols": (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7)},
}
"""heaptransient's section solver (TR-BDF2; exact or chord Newton, the chord also with the Newton
tolerance 0.1 of the error scale instead of 1e-3) and py-pde's fastest stock solver on it."""
SECTION_EPS = 1e-3


def section_problem(ny, nz):
    """The section of the benchmark: W* = 57 at the column's θ(Q* = 31.5), half channel, Coulomb walls, γ̇ε = 1e-3."""
    from heaptransient.column.grid import DepthGrid
    from heaptransient.section import SectionGrid, SectionPDE

    steady = Scene().with_overrides(width=57.0, flux=31.5).steady()
    grid = SectionGrid(DepthGrid(1.6 * steady.h, nz, "quadratic"), 57.0, ny, "coulomb", True, 0.5)
    material = Scene().material
    eq = SectionPDE(grid, material, steady.tan_theta, eps=SECTION_EPS, velocity_scale=steady.v_surf)
    return eq, steady.v_surf


def section_stepper(eq, solver, rtol, v_scale):
    """(py-pde solver, stepper, state at rest) of one section row; ``solver`` a key of :data:`SECTION_SOLVERS`.

    Both get atol = rtol × V_surf of the column. The stock BDF gets the section's 3×3-block
    ``jac_sparsity`` (what a careful user passes) and ``SectionPDE.evolution_rate`` (the same
    compiled F, divided by the mass).
    """
    from pde.solvers.base import SolverBase
    from scipy.sparse import csr_matrix

    atol = rtol * v_scale
    if solver.startswith("heap"):
        options = SECTION_SOLVERS[solver]["options"]
        py_pde = SolverBase.from_name("heap-section", pde=eq, rtol=rtol, atol=atol, **options)
    else:
        op = eq.operator
        pattern = csr_matrix((np.ones(op.nonzeros), op.indices, op.indptr), shape=(eq.cells, eq.cells))
        py_pde = SolverBase.from_name(
            "scipy", pde=eq, backend="numpy", method="BDF", rtol=rtol, atol=atol, jac_sparsity=pattern
        )
    state = eq.make_state()
    return py_pde, py_pde.make_stepper(state, 1e-3), state


def section_errors(eq, u, reference):
    """Max-norm distance of ``u`` to ``reference`` over max |reference|, and of V_surf(W/2) and q, relative."""
    scale = float(np.abs(reference).max())
    v, v_ref = eq.surface_velocity(u)[-1], eq.surface_velocity(reference)[-1]
    return {
        "err_u": float(np.abs(u - reference).max()) / scale,
        "err_v_surf": abs(float(v) / float(v_ref) - 1.0),
        "err_q": abs(eq.flux(u) / eq.flux(reference) - 1.0),
    }


class _PastLimit(Exception):
    """A section row's stepping passed its wall-time limit."""


def _limit_rate(eq, deadline):
    """Make ``eq.evolution_rate`` (what py-pde's scipy solver calls) raise :class:`_PastLimit` after ``deadline[0]``."""
    rate = eq.evolution_rate

    def limited(state, t=0.0):
        if time.perf_counter() > deadline[0]:
            raise _PastLimit
        return rate(state, t)

    eq.evolution_rate = limited


def section_work_precision(grids=SECTION_GRIDS, modes=SECTION_MODES, repeats=3, limit=30.0, log=print):
    """Stepping time against accuracy of the section: heaptransient's solver and py-pde's BDF (rows of section.csv).

    For each grid and mode (:data:`SECTION_MODES`) the reference is the same grid's solution
    at t_end: of ``heap-section`` with the chord Newton at rtol = atol/V = 1e-9 for the
    transient, the steady section (:func:`heaptransient.section.steady.steady_section`, Newton to
    1e-10) for ``steady``. Each row is the median stepping wall time of ``repeats`` runs from
    rest to t_end (one run if the first took more than 5 s). py-pde's BDF is stopped once its
    stepping passes ``limit`` (status ``> limit``: at rtol = 1e-2 it can stall for minutes).
    """
    from heaptransient.section.steady import steady_section

    rows = []
    deadline = [math.inf]
    for ny, nz in grids:
        eq, v_scale = section_problem(ny, nz)
        _limit_rate(eq, deadline)
        for mode, t_end in modes.items():
            if mode == "steady":
                reference, _ = steady_section(eq)
            else:
                _, stepper, state = section_stepper(eq, "heap-section-chord", 1e-9, v_scale)
                stepper(state, 0.0, t_end)
                reference = state.data.ravel().copy()
            for solver, spec in SECTION_SOLVERS.items():
                for rtol in spec["rtols"]:
                    times, status = [], "ok"
                    while len(times) < repeats:
                        py_pde, stepper, state = section_stepper(eq, solver, rtol, v_scale)
                        start = time.perf_counter()
                        deadline[0] = start + limit
                        try:
                            stepper(state, 0.0, t_end)
                        except _PastLimit:
                            status = f"> {limit:g} s"
                        finally:
                            deadline[0] = math.inf
                        times.append(time.perf_counter() - start)
                        if times[0] > 5.0 or status != "ok":
                            break
                    info = py_pde.info
                    err = section_errors(eq, state.data.ravel(), reference)
                    if status != "ok":
                        err = dict.fromkeys(err, math.inf)
                    row = {
                        "status": status,
                        "mode": mode,
                        "t_end": t_end,
                        "solver": solver,
                        "cells": eq.cells,
                        "ny": ny,
                        "nz": nz,
                        "eps": SECTION_EPS,
                        "rtol": rtol,
                        "stepping_wall_s": statistics.median(times),
                        "repeats": len(times),
                        "steps": info.get("steps"),
                        "newton_iterations": info.get("newton_iterations"),
                        "factorisations": getattr(getattr(py_pde, "newton_matrix", None), "factorisations", None),
                        **err,
                    }
                    rows.append(row)
                    log(
                        f"section {mode} {eq.cells} cells {solver} rtol={rtol:g}: {status}, "
                        f"{row['stepping_wall_s']:.4g} s, err u {err['err_u']:.2e} V {err['err_v_surf']:.2e} "
                        f"q {err['err_q']:.2e}"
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
