r"""What accuracy costs: work–precision benchmarks of heaptransient against py-pde's stock solvers.

Everything runs in one process, side by side, on the same scenes and the same
semi-discrete equation :math:`M\dot u = F(u)` (:class:`~heaptransient.column.model.HeapFlowPDE`;
the stock solvers get its compiled twin :class:`~heaptransient.column.stock_rhs.StockHeapFlowPDE`).

Solvers (:data:`SOLVERS`)
    ``heap-trbdf2``, ``heap-euler``: :class:`~heaptransient.solvers.implicit.ImplicitHeapSolver`;
    ``pde-euler``, ``pde-rk45``: py-pde's explicit adaptive solvers (``"explicit"`` with
    ``adaptive=True``, scheme Euler or Runge–Kutta–Fehlberg; py-pde 0.59 names them
    ``"euler"`` and ``"runge-kutta"``); ``pde-implicit``: py-pde's backward Euler
    (fixed step, fixed-point iteration, so its step is set to 0.4 × the explicit
    stability limit at rest, the largest for which the iteration converges);
    ``pde-scipy``: ``"scipy"`` with ``method="BDF"`` (solve_ivp, dense
    finite-difference Jacobian), ``pde-scipy-sparse``: the same with the
    tridiagonal ``jac_sparsity`` a careful user would pass.

One measurement (:func:`run_config`) of a configuration (scene, solver,
regularisation, cells, eps, rtol):

1. **set-up**: building the PDE and the stepper (py-pde compiles here; for
   ``scipy`` the right-hand side compiles on its first call, so a warm-up call is
   part of the set-up), wall (``time.perf_counter``) and CPU (``time.process_time``);
2. **tracked pass**: the stepper runs from rest through :data:`CHECKPOINTS_PER_DECADE`
   geometrically spaced times per decade, stopping once steady (residual of the
   steady equation < ``steady_tol``) or at ``t_end``; the state is diagnosed at each
   checkpoint (not timed). This locates, for each tolerance, the time the run
   meets each accuracy target of :data:`QUANTITIES` (``v_surf``: V_surf first
   within tol of the closed form, as the issue defines it; ``v_surf_stays`` and
   ``all_stays``: V_surf, resp. V_surf, q and h, within tol from then on). A run
   whose stepping time passes ``limit`` stops and is reported as ``> limit``;
3. **clean passes**: ``repeats`` fresh runs stopping only at those target times
   (so the stepper is not restarted at every checkpoint, which would penalise
   ``scipy``); the medians of their stepping times are the reported costs.

Outputs (:func:`write_outputs`): ``runs.csv`` (one row per configuration),
``targets.csv`` (one row per configuration, quantity and tolerance), ``summary.json``.

Nothing is lost (:func:`quick`, ``heaptransient bench``): the output directory is
checked before the first run (writable; a non-empty one is refused unless
``overwrite``), each measured configuration is stored in ``DIR/progress.jsonl``
as it finishes (:class:`heaptransient.sweep.RunLog`, through :func:`run_plan`),
and ``resume=True`` reuses the stored ones and measures only the rest. The file
is removed once the outputs are written.

What only the full benchmark (``benchmarks/work_precision.py``) needs — its plan, the
rule that skips a stock configuration costlier than one that passed the limit (the
``skip`` of :func:`run_plan`), the physical-time and fed-heap sections, the end-to-end
and cold-start timings of fresh processes — is in ``benchmarks/harness.py``;
``benchmarks/compare_trees.py`` times its rows for two source trees in one session. Tables are written by
:func:`heaptransient.tools.tables.write_table`, JSON by :func:`heaptransient.tools.jsonio.write_json`.
"""

from __future__ import annotations

import math
import os
import platform
import statistics
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from heaptransient.config.scene import Scene
from heaptransient.run import diagnostics as diag
from heaptransient.tools.jsonio import write_json
from heaptransient.tools.tables import write_table

from .errors import InputError

if TYPE_CHECKING:
    from scipy.sparse import csr_matrix

    from heaptransient.column.model import HeapFlowPDE
    from heaptransient.sweep import RunLog

SOLVERS = {
    "heap-trbdf2": {"family": "heap", "method": "trbdf2", "label": "heaptransient TR-BDF2"},
    "heap-euler": {"family": "heap", "method": "euler", "label": "heaptransient backward Euler"},
    "heap-exact": {"family": "heap", "method": "exact", "label": "heaptransient exact yield (backward Euler)"},
    "pde-euler": {"family": "pde", "name": "euler", "label": "py-pde explicit Euler (adaptive)"},
    "pde-rk45": {"family": "pde", "name": "runge-kutta", "label": "py-pde explicit RKF45 (adaptive)"},
    "pde-implicit": {"family": "pde", "name": "implicit", "label": "py-pde implicit (fixed step)"},
    "pde-scipy": {"family": "pde", "name": "scipy", "label": "py-pde scipy BDF"},
    "pde-scipy-sparse": {"family": "pde", "name": "scipy", "sparse": True, "label": "py-pde scipy BDF + jac_sparsity"},
}
"""Benchmarked solvers: name -> how to build it."""

SCENES = {
    "pile": {"description": "pile, W* = 57, Q* = 31.5, from rest (the default scene)", "overrides": {}},
    "plane": {
        "description": "rigid-bottom plane, W* = 57, θ = 25°, z_b* = 15, from rest",
        "overrides": {"angle": 25.0, "bottom": 15.0},
    },
}
"""Benchmark scenes: overrides of the default :class:`~heaptransient.config.scene.Scene`."""

TOLERANCES = (1e-1, 1e-2, 1e-3, 1e-4, 1e-5)
"""Accuracy targets: relative distance to the closed form."""

CHECKPOINTS_PER_DECADE = 16
STEADY_TOL = 1e-7
ATOL = 1e-6

KEY_FIELDS = ("sweep", "scene", "solver", "regularisation", "cells", "eps", "rtol")
"""The fields of :class:`Config`: what names a configuration in every row of the outputs."""

ERROR_FIELDS = ("err_v_surf", "err_q", "err_h", "err_profile")
"""The relative errors against the closed form (:func:`errors`)."""

RUN_FIELDS = (
    *KEY_FIELDS,
    "status",
    "note",
    "setup_wall_s",
    "setup_cpu_s",
    "t_stop",
    "t_steady",
    "stepping_wall_s",
    "stepping_cpu_s",
    "steps",
    "rejected",
    "newton_iterations",
    "rhs_evaluations",
    "time_per_step_s",
    *ERROR_FIELDS,
    "repeats",
    "limit_s",
)
TARGET_MEASURES = ("steps", "rhs_evaluations", "newton_iterations", *ERROR_FIELDS)
"""What a target row reports of the clean run stopped at the target (besides its times)."""

TARGET_FIELDS = (
    *KEY_FIELDS,
    "quantity",
    "tol",
    "status",
    "t_target",
    "stepping_wall_s",
    "stepping_cpu_s",
    *TARGET_MEASURES,
    "repeats",
)


@dataclass(frozen=True)
class Config:
    """One benchmarked configuration."""

    scene: str = "pile"
    solver: str = "heap-trbdf2"
    regularisation: str = "sqrt"
    cells: int = 200
    eps: float = 1e-6
    rtol: float = 1e-4
    sweep: str = "solvers"

    def scene_object(self, t_end: float) -> Scene:
        over = dict(SCENES[self.scene]["overrides"])
        over.update(
            cells=self.cells,
            eps=self.eps,
            regularisation=self.regularisation,
            rtol=self.rtol,
            t_end=t_end,
            steady_tol=STEADY_TOL,
            atol=ATOL,
        )
        if SOLVERS[self.solver]["family"] == "heap":
            method = SOLVERS[self.solver]["method"]
            over["method"] = "euler" if method == "exact" else method  # exact mode steps with backward Euler
        return Scene().with_overrides(**over)


# ----------------------------------------------------------------- measuring
def errors(eq: HeapFlowPDE, u: np.ndarray) -> dict[str, float]:
    """Relative errors of profile ``u`` against the closed form: v_surf, q, h, profile (max norm / V_surf)."""
    cf = eq.steady
    v = eq.grid.surface_value(u)
    q = eq.grid.integrate(u)
    h = diag.yield_depth(eq, u)
    h_ref = cf.yield_depth if cf.regime == "pile" else cf.h
    prof = float(np.max(np.abs(u - eq.closed_form())) / cf.v_surf)
    return {
        "err_v_surf": abs(v / cf.v_surf - 1.0),
        "err_q": abs(q / cf.q - 1.0),
        "err_h": abs(h / h_ref - 1.0),
        "err_profile": prof,
    }


class _Clock:
    """Accumulates wall and CPU time of the blocks it times."""

    def __init__(self) -> None:
        self.wall = self.cpu = 0.0

    def __enter__(self) -> _Clock:
        self._w, self._c = time.perf_counter(), time.process_time()
        return self

    def __exit__(self, *exc: object) -> None:
        self.wall += time.perf_counter() - self._w
        self.cpu += time.process_time() - self._c


class _Runner:
    """Builds one solver on one PDE and exposes ``stepper``, ``reset`` and ``counters``."""

    def __init__(self, config: Config, scene: Scene) -> None:
        spec = SOLVERS[config.solver]
        self.spec = spec
        self.config = config
        if spec["family"] == "heap":
            from heaptransient.column.model import HeapFlowPDE

            self.eq = HeapFlowPDE(scene)
        else:
            from heaptransient.column.stock_rhs import StockHeapFlowPDE

            self.eq = StockHeapFlowPDE(scene)
        self.u0 = self.eq.initial_velocity()
        self.state = self.eq.make_state(self.u0)
        self._build()

    # solver construction -------------------------------------------------
    def _build(self) -> None:
        spec, c, eq = self.spec, self.config, self.eq
        v = eq.velocity_scale
        if spec["family"] == "heap":
            from heaptransient.solvers.exact import ExactHeapSolver
            from heaptransient.solvers.implicit import ImplicitHeapSolver

            if spec["method"] == "exact":
                self.solver = ExactHeapSolver(eq, rtol=c.rtol, atol=ATOL)
            else:
                self.solver = ImplicitHeapSolver(eq, method=spec["method"], rtol=c.rtol, atol=ATOL)
            self.dt0 = 1e-4
            self.stepper = self.solver.make_stepper(self.state, self.dt0)
            return
        from pde.solvers.base import SolverBase

        name = spec["name"]
        if name in ("euler", "runge-kutta"):
            self.dt0 = 1e-4
            kwargs = {"adaptive": True, "tolerance": c.rtol * v}
        elif name == "implicit":
            self.dt0 = 0.4 * eq.explicit_dt_limit(np.zeros(c.cells))
            kwargs = {"maxerror": c.rtol * v, "maxiter": 100}
        else:
            self.dt0 = None
            kwargs = {"method": "BDF", "rtol": c.rtol, "atol": ATOL * v}
            if spec.get("sparse"):
                kwargs["jac_sparsity"] = tridiagonal_pattern(c.cells)
        self.solver = SolverBase.from_name(name, pde=eq, backend="numba", **kwargs)
        self.stepper = self.solver.make_stepper(self.state, self.dt0)
        if name == "scipy":  # compile the (lazily jitted) right-hand side now, not while stepping
            probe = self.state.copy()
            self.stepper(probe, 0.0, 1e-12)

    def reset(self) -> None:
        """Back to rest at t = 0 with fresh counters (heap: a new stepper, which compiles nothing)."""
        self.state.data[...] = self.u0
        if self.spec["family"] == "heap":
            self.stepper = self.solver.make_stepper(self.state, self.dt0)
            return
        self.eq.rhs_calls[0] = 0
        self.solver.info["steps"] = 0
        if self.dt0 is not None:
            self.solver.info["dt"] = float(self.dt0)

    def counters(self) -> dict[str, int | None]:
        info = self.solver.info
        if self.spec["family"] == "heap":
            return {
                "steps": info["steps"],
                "rejected": info["rejected"],
                "newton_iterations": info["newton_iterations"],
                "rhs_evaluations": info["rhs_evaluations"],
            }
        steps = None if self.spec["name"] == "scipy" else info.get("steps")  # py-pde stores nfev as "steps"
        return {
            "steps": steps,
            "rejected": None,
            "newton_iterations": None,
            "rhs_evaluations": int(self.eq.rhs_calls[0]),
        }


def tridiagonal_pattern(n: int) -> csr_matrix:
    """Sparsity pattern of a tridiagonal Jacobian (for solve_ivp's ``jac_sparsity``)."""
    from scipy.sparse import csr_matrix

    rows = np.concatenate([np.arange(n), np.arange(n - 1), np.arange(1, n)])
    cols = np.concatenate([np.arange(n), np.arange(1, n), np.arange(n - 1)])
    return csr_matrix((np.ones(rows.size), (rows, cols)), shape=(n, n))


def checkpoints(t_end: float, per_decade: int = CHECKPOINTS_PER_DECADE, t_first: float = 0.1) -> np.ndarray:
    """Geometric checkpoint times from ``t_first`` to ``t_end`` (inclusive)."""
    n = max(2, int(math.ceil(per_decade * math.log10(t_end / t_first))) + 1)
    return np.unique(np.append(np.geomspace(t_first, t_end, n), t_end))


def _first(times: np.ndarray, mask: np.ndarray) -> float | None:
    """First time at which ``mask`` holds (None if never)."""
    idx = np.nonzero(mask)[0]
    return None if idx.size == 0 else float(times[idx[0]])


QUANTITIES = {
    "v_surf": "V_surf first within tol of the closed form (the issue's definition; a regularised run "
    "whose steady V_surf misses by more than tol can still cross the closed-form value on its way)",
    "v_surf_stays": "V_surf within tol from then on until steady state",
    "all_stays": "V_surf, q and h all within tol from then on until steady state",
}
"""Accuracy targets: which errors must be within the tolerance, and whether they must stay there."""


def _target_series(ser: dict[str, np.ndarray], worst: np.ndarray) -> tuple[tuple[str, np.ndarray, bool], ...]:
    return (("v_surf", ser["err_v_surf"], False), ("v_surf_stays", ser["err_v_surf"], True), ("all_stays", worst, True))


def run_config(
    config: Config, *, t_end: float, limit: float = 60.0, repeats: int = 3, tolerances: Sequence[float] = TOLERANCES
) -> tuple[dict[str, Any], list[dict[str, Any]], dict[str, Any]]:
    """Measure ``config``; returns ``(run_row, target_rows, series)`` (see the module docstring)."""
    base = {k: getattr(config, k) for k in KEY_FIELDS}
    row = dict.fromkeys(RUN_FIELDS)
    row.update(base, limit_s=limit, repeats=0, note="")
    scene = config.scene_object(t_end)
    with _Clock() as setup:
        try:
            runner = _Runner(config, scene)
        except Exception as err:  # noqa: BLE001  (a solver that cannot start is a result)
            row.update(status="failed", note=f"set-up: {type(err).__name__}: {err}"[:300])
            return row, [], {}
    row.update(setup_wall_s=setup.wall, setup_cpu_s=setup.cpu)
    eq = runner.eq

    # --- tracked pass
    times = checkpoints(t_end)
    series = {"t": [], "wall": [], "err_v_surf": [], "err_q": [], "err_h": [], "err_profile": [], "residual": []}
    clock = _Clock()
    t = 0.0
    status, note, t_steady = "ok", "", None
    for t_next in times:
        try:
            with clock:
                t = runner.stepper(runner.state, t, float(t_next))
        except Exception as err:  # noqa: BLE001
            status, note = "failed", f"t = {t:.4g}: {type(err).__name__}: {err}"[:300]
            break
        u = runner.state.data
        if not np.all(np.isfinite(u)):
            status, note = "failed", f"non-finite state at t = {t:.4g}"
            break
        e = errors(eq, u)
        series["t"].append(t)
        series["wall"].append(clock.wall)
        for k, val in e.items():
            series[k].append(val)
        series["residual"].append(eq.residual(u, t))
        if series["residual"][-1] < STEADY_TOL:
            t_steady = t
            break
        # stop before the next interval would carry the run far past the limit
        n = len(series["t"])
        rate = (
            clock.wall / max(t, 1e-300)
            if n < 2
            else ((series["wall"][-1] - series["wall"][-2]) / max(series["t"][-1] - series["t"][-2], 1e-300))
        )
        nxt = times[min(np.searchsorted(times, t, side="right"), times.size - 1)]
        if clock.wall > limit or clock.wall + rate * (nxt - t) > 1.5 * limit:
            status = "capped"
            note = f"stepping passed {limit:g} s at t = {t:.4g} (of {t_end:g})"
            break
    ser = {k: np.array(v) for k, v in series.items()}
    row.update(status=status, note=note, t_steady=t_steady, t_stop=t if series["t"] else 0.0)
    if series["t"]:
        row.update({k: float(ser[k][-1]) for k in ERROR_FIELDS})
    row.update(runner.counters())
    row.update(stepping_wall_s=clock.wall, stepping_cpu_s=clock.cpu)

    # --- target times from the tracked pass
    targets = []
    if series["t"]:
        worst = np.maximum.reduce([ser["err_v_surf"], ser["err_q"], ser["err_h"]])
        for quantity, err, stay in _target_series(ser, worst):
            for tol in tolerances:
                t_hit = (diag.first_time if stay else _first)(ser["t"], err <= tol)  # at a checkpoint
                targets.append({"quantity": quantity, "tol": tol, "t_target": t_hit})
    stops = sorted({tg["t_target"] for tg in targets if tg["t_target"] is not None} | {row["t_stop"]})

    # --- clean passes (only for runs that finished within the limit)
    if status == "ok" and stops and stops[-1] > 0:
        n_rep = repeats if clock.wall < 5.0 else 1
        samples = []
        for _ in range(n_rep):
            runner.reset()
            rec = {}
            clean = _Clock()
            t = 0.0
            for stop in stops:
                with clean:
                    t = runner.stepper(runner.state, t, stop)
                rec[stop] = {"wall": clean.wall, "cpu": clean.cpu, **runner.counters(), **errors(eq, runner.state.data)}
            samples.append(rec)
        row["repeats"] = n_rep
        last = row["t_stop"]
        row.update(
            stepping_wall_s=statistics.median(s[last]["wall"] for s in samples),
            stepping_cpu_s=statistics.median(s[last]["cpu"] for s in samples),
        )
        row.update({k: samples[-1][last][k] for k in ("steps", "rejected", "newton_iterations", "rhs_evaluations")})
        row.update({k: samples[-1][last][k] for k in ERROR_FIELDS})
        for tg in targets:
            if tg["t_target"] is None:
                continue
            recs = [s[tg["t_target"]] for s in samples]
            tg.update(
                stepping_wall_s=statistics.median(r["wall"] for r in recs),
                stepping_cpu_s=statistics.median(r["cpu"] for r in recs),
                **{k: recs[-1][k] for k in TARGET_MEASURES},
                repeats=n_rep,
            )
    if row["steps"]:
        row["time_per_step_s"] = row["stepping_wall_s"] / row["steps"]
    for tg in targets:
        verify_target(tg)
    target_rows = []
    for tg in targets:
        out = dict.fromkeys(TARGET_FIELDS)
        out.update(base)
        out.update(tg)
        if tg["t_target"] is None:
            out["status"] = {"ok": "never", "capped": f"> {limit:g} s"}.get(status, status)
        elif tg.get("status"):
            pass  # set by verify_target
        else:
            out["status"] = "reached" if "stepping_wall_s" in tg else "reached (tracked only)"
            if "stepping_wall_s" not in tg:  # capped or failed later: the tracked time is all we have
                i = int(np.nonzero(ser["t"] == tg["t_target"])[0][0])
                out["stepping_wall_s"] = float(ser["wall"][i])
        target_rows.append(out)
    if status == "capped":
        # targets not reached before the cap are "> limit", not "never"
        for out in target_rows:
            if out["t_target"] is None:
                out["status"] = f"> {limit:g} s"
    return row, target_rows, {k: v.tolist() for k, v in ser.items()}


def target_error(row: dict[str, Any]) -> float | None:
    """The error a target row's quantity refers to, as measured at the end of the clean run."""
    keys = ("err_v_surf",) if str(row["quantity"]).startswith("v_surf") else ("err_v_surf", "err_q", "err_h")
    vals = [row.get(k) for k in keys]
    return None if any(v is None or v == "" for v in vals) else max(float(v) for v in vals)


def verify_target(row: dict[str, Any]) -> dict[str, Any]:
    """Mark a target whose clean re-run missed it (its trajectory differs slightly from the tracked run's).

    The clean run stops at the time the tracked run met the target; if its own error there
    exceeds the tolerance, the target's status becomes ``"missed in clean run"`` and it is left
    out of the comparisons (:func:`fastest`).
    """
    err = target_error(row)
    if row.get("t_target") not in (None, "") and row.get("stepping_wall_s") not in (None, "") and err is not None:
        if err > float(row["tol"]) and str(row.get("status", "")) in ("", "None", "reached"):
            row["status"] = "missed in clean run"
    return row


# ------------------------------------------------------------------- sweeps
def reference_t_end(scene_name: str, factor: float = 2.0) -> float:
    """Simulation time to run a scene: ``factor`` × the time the default solver takes to reach steady state."""
    from heaptransient.run.simulation import simulate

    over = dict(SCENES[scene_name]["overrides"], cells=200, eps=1e-7, rtol=1e-5, steady_tol=STEADY_TOL)
    res = simulate(Scene().with_overrides(**over))
    if res.t_steady is None:
        raise RuntimeError(f"reference run of scene {scene_name!r} did not reach steady state")
    return factor * res.t_steady


STOCK = ("pde-euler", "pde-rk45", "pde-implicit", "pde-scipy", "pde-scipy-sparse")
HEAP = ("heap-trbdf2", "heap-euler")


def quick_plan() -> list[Config]:
    """Configurations of the quick mode, in run order (the full plan: ``benchmarks/harness.py``)."""
    return [
        Config("pile", s, "sqrt", 50, 1e-5, 1e-4, "quick") for s in ("heap-trbdf2", "heap-euler", "pde-scipy-sparse")
    ]


def run_plan(
    configs: Sequence[Config],
    *,
    limit: float,
    repeats: int,
    log: Callable[[str], object] = print,
    t_ends: dict[str, float] | None = None,
    progress: RunLog | None = None,
    skip: Callable[[Config, list[Config]], Config | None] | None = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]], dict[str, Any], dict[str, float]]:
    """Run ``configs`` in order; returns ``(runs, targets, series, t_ends)``.

    ``skip(config, capped)``, if given, names a configuration of ``capped`` (those that passed
    the limit so far) that makes ``config`` hopeless; it is then not run but reported as
    ``> limit`` (the full benchmark's rule: ``benchmarks/harness.py``, ``dominated``). Returns ``(runs, targets, series, t_ends)``. With ``progress`` (a
    :class:`heaptransient.sweep.RunLog`), each scene's reference ``t_end`` and each measured
    configuration are stored in it as soon as they are known, and those it holds already
    (from an interrupted call) are reused instead of being measured again. Every result
    used is the one read back from the log, so a continued call returns what an
    uninterrupted one would (the same rows, the same configurations dominated).
    """
    t_ends = dict(t_ends or {})
    if progress is not None:
        for key, value in progress.records.items():
            if key.startswith("t_end|"):
                scene = key.split("|", 1)[1]
                if t_ends.setdefault(scene, value) != value:
                    raise InputError(
                        f"{progress.path}: its runs of scene {scene!r} used t_end = {value:.6g}, "
                        f"not {t_ends[scene]:.6g}; give a new directory, or --overwrite to start again"
                    )
    runs, targets, series = [], [], {}
    capped = []
    for i, c in enumerate(configs):
        if c.scene not in t_ends:
            t_ends[c.scene] = reference_t_end(c.scene)
            if progress is not None:
                t_ends[c.scene] = progress.append(f"t_end|{c.scene}", t_ends[c.scene])
            log(f"scene {c.scene}: t_end = {t_ends[c.scene]:.4g}")
        dominated = None if skip is None else skip(c, capped)
        if dominated is not None:
            row = dict.fromkeys(RUN_FIELDS)
            row.update({k: getattr(c, k) for k in KEY_FIELDS})
            row.update(
                status="skipped",
                limit_s=limit,
                repeats=0,
                note=f"> {limit:g} s: costlier than cells={dominated.cells}, eps={dominated.eps:g}, "
                f"rtol={dominated.rtol:g}, which passed the limit",
            )
            runs.append(row)
            for quantity in QUANTITIES:
                for tol in TOLERANCES:
                    out = dict.fromkeys(TARGET_FIELDS)
                    out.update({k: row[k] for k in KEY_FIELDS})
                    out.update(quantity=quantity, tol=tol, status=f"> {limit:g} s")
                    targets.append(out)
            log(f"[{i + 1}/{len(configs)}] {c.solver} N={c.cells} eps={c.eps:g} rtol={c.rtol:g}: skipped (> limit)")
            continue
        key = _key(c)
        stored = progress is not None and key in progress.records
        if stored:
            record = progress.records[key]
        else:
            row, trows, ser = run_config(c, t_end=t_ends[c.scene], limit=limit, repeats=repeats)
            record = {"row": row, "targets": trows, "series": ser}
            if progress is not None:
                record = progress.append(key, record)  # on disk before the next configuration starts
        row, trows, ser = record["row"], record["targets"], record["series"]
        if row["status"] == "capped":
            capped.append(c)
        runs.append(row)
        targets.extend(trows)
        series[key] = ser
        log(
            f"[{i + 1}/{len(configs)}] {c.sweep}/{c.scene} {c.solver} {c.regularisation} N={c.cells} eps={c.eps:g} "
            f"rtol={c.rtol:g}: {row['status']} setup {_fmt(row['setup_wall_s'])} s, stepping "
            f"{_fmt(row['stepping_wall_s'])} s, err V {_fmt(row['err_v_surf'])} q {_fmt(row['err_q'])} "
            f"h {_fmt(row['err_h'])} {row['note']}" + (" (stored by the interrupted run)" if stored else "")
        )
    return runs, targets, series, t_ends


def _key(c: Config) -> str:
    return f"{c.sweep}|{c.scene}|{c.solver}|{c.regularisation}|{c.cells}|{c.eps:g}|{c.rtol:g}"


def _fmt(x: object) -> str:
    return "-" if x is None else (f"{x:.3g}" if isinstance(x, float) else str(x))


# ------------------------------------------------------------------- output
def machine_info() -> dict[str, Any]:
    """The machine and the software versions (for docs/performance.md)."""
    import numba
    import pde
    import scipy

    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    info = {
        "nproc": os.cpu_count(),
        "cpu": cpu,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "py-pde": pde.__version__,
        "numba": numba.__version__,
        "OPENBLAS_CORETYPE": os.environ.get("OPENBLAS_CORETYPE"),
        "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None,
    }
    try:
        from threadpoolctl import threadpool_info

        info["blas"] = [
            {k: p.get(k) for k in ("internal_api", "version", "architecture", "num_threads")} for p in threadpool_info()
        ]
    except ImportError:
        info["blas"] = None
    return info


def write_outputs(
    out_dir: str | Path, runs: list[dict[str, Any]], targets: list[dict[str, Any]], summary: dict[str, Any]
) -> Path:
    """``runs.csv``, ``targets.csv``, ``summary.json`` in ``out_dir``, each written atomically.

    The caller checks ``out_dir`` (:func:`quick` does, before any run): existing files are replaced.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_table(runs, out_dir / "runs.csv", RUN_FIELDS)
    write_table(targets, out_dir / "targets.csv", TARGET_FIELDS)
    write_json(out_dir / "summary.json", summary, indent=1)
    return out_dir


def fastest(
    targets: Iterable[dict[str, Any]], quantity: str, tol: float, solvers: Iterable[str], scene: str = "pile"
) -> dict[str, Any] | None:
    """Fastest reached target row (by stepping wall time) among ``solvers``."""
    rows = [
        r
        for r in targets
        if r["scene"] == scene
        and r["quantity"] == quantity
        and r["tol"] == tol
        and r["solver"] in solvers
        and r["status"] == "reached"
        and r["stepping_wall_s"] is not None
    ]
    return min(rows, key=lambda r: r["stepping_wall_s"]) if rows else None


def quick(
    out_dir: str | Path,
    log: Callable[[str], object] = print,
    limit: float = 10.0,
    *,
    overwrite: bool = False,
    resume: bool = False,
) -> dict[str, Any]:
    """The quick mode: a handful of small runs (< 30 s), CSV + JSON into ``out_dir``; returns the summary.

    ``out_dir`` is checked before any run: it must be writable, and one that holds files
    is refused unless ``overwrite`` (runs.csv, targets.csv and summary.json are replaced;
    other files are left alone) or ``resume`` (it holds the ``progress.jsonl`` of an
    interrupted call: the configurations stored there are reused, the others measured;
    the refusal's message says when). Each measured configuration is stored there as it
    finishes; Ctrl-C raises :class:`heaptransient.sweep.RunsInterrupted`. The summary's
    ``resumed_runs`` counts the configurations taken from the earlier call.
    """
    from .sweep import RunLog, RunsInterrupted

    configs = quick_plan()
    # the settings the stored measurements depend on: a resumed call must use the same
    header = {"mode": "quick", "limit_s": limit, "repeats": 1, "configs": [_key(c) for c in configs]}
    progress = RunLog.prepare(
        out_dir,
        header,
        overwrite=overwrite,
        resume=resume,
        command="heaptransient bench",
        is_run=lambda key: not key.startswith("t_end|"),
    )
    resumed = sum(_key(c) in progress.records for c in configs)
    progress.open()  # the directory and the file exist before the first run
    start = time.perf_counter()
    try:
        runs, targets, _, t_ends = run_plan(configs, limit=limit, repeats=1, log=log, progress=progress)
    except KeyboardInterrupt:
        progress.close()
        stored = sum(_key(c) in progress.records for c in configs)
        raise RunsInterrupted("bench", progress.path, stored, len(configs)) from None
    progress.close()
    best_heap = fastest(targets, "v_surf_stays", 1e-3, HEAP)
    best_stock = fastest(targets, "v_surf_stays", 1e-3, STOCK)
    summary = {
        "mode": "quick",
        "machine": machine_info(),
        "t_end": t_ends,
        "limit_s": limit,
        "fastest_to_1e-3": {"heaptransient": best_heap, "py-pde": best_stock},
        "stepping_speedup_1e-3": (
            best_stock["stepping_wall_s"] / best_heap["stepping_wall_s"]
            if best_heap and best_stock and best_heap["stepping_wall_s"]
            else None
        ),
        "wall_s": time.perf_counter() - start,
        "resumed_runs": resumed,
    }
    write_outputs(out_dir, runs, targets, summary)
    progress.finish()  # the outputs hold everything now
    return summary
