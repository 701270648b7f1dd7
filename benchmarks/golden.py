"""Golden set for the restructure of issue #13: record every scene's outcome, check it after the move.

Issue #13 moves modules and merges the fixed-drive and fed columns into one model
with behaviour unchanged. Its floor: record, before moving anything, every
scenario's summary and final state, the fast test scenes and the bench quick
mode's errors and step counts; afterwards fixed-drive runs take identical steps
and Newton iterations and agree to 1e-12 relative, fed runs agree to 1e-9 with
step counts within 1 %. This script records that set and checks against it.

Usage (from anywhere)::

    python3 benchmarks/golden.py record [OUT.npz] [--scenarios DIR] [--no-bench] [--only TEXT]
    python3 benchmarks/golden.py check  [GOLDEN.npz] [--scenarios DIR] [--no-bench] [--only TEXT]

``OUT.npz`` / ``GOLDEN.npz`` default to :data:`DEFAULT_GOLDEN` (outside git: the
data never goes into the repository). Record with the old code on the path, e.g.
from a worktree of the commit before the move::

    git -C /work/main worktree add --detach /work/golden-base HEAD
    cd /tmp && PYTHONPATH=/work/golden-base python3 /work/main/benchmarks/golden.py \\
        record /work/golden/golden-b79d623.npz --scenarios /work/golden-base/scenarios
    python3 /work/main/benchmarks/golden.py check /work/golden/golden-b79d623.npz \\
        --scenarios /work/main/scenarios

What is run (the same list on record and check, matched by key):

* ``scenario:NAME`` — the ``SCENE`` of every ``DIR/NAME.py`` and ``scenario:NAME[SCENE_NAME]``
  each entry of its ``SCENES`` (loaded with ``heaptransient.scenarios.load_module``);
  scenes listed in :data:`SHORTEN` run with a smaller ``t_end`` (stored in the file);
* ``fast:LABEL`` — the fast test scenes of :data:`FAST_SCENES`;
* ``bench`` — ``heaptransient.bench.quick`` (its ``runs.csv``: errors and step counts).

A golden scene missing from the current definitions is rebuilt from its stored
``Scene.to_dict()`` (``Scene.from_dict``). Only the public API that survives the
move is used: ``Scene``, ``simulate``, ``Scene.with_overrides/to_dict/from_dict``,
``heaptransient.scenarios.find_scenario/load_module``, ``Result.summary()``,
``.u``, ``.times``, ``.z``, ``.diagnostics``; the bench module is looked up under
several import paths (:data:`BENCH_MODULES`), since it may move.

``check`` prints one row per scene: the largest relative difference of the final
``u`` (relative to max|u|), of all stored states, of v_surf, q, h and t_steady,
the step, rejected-step and Newton counts old/new and the worst other summary
field (informative). It exits 1 if a fixed-drive scene differs by more than 1e-12
or in its step, rejected or Newton counts, a fed scene (``scene.feed`` is not None)
by more than 1e-9 or in steps by more than 1 %, a status changed, a run failed, or a
heaptransient bench row differs (counts, or errors by more than 1e-12; py-pde stock-solver rows are
shown only, see :data:`BENCH_STOCK_PREFIX`); 0 otherwise.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import heaptransient
from heaptransient import Scene, simulate
from heaptransient.scenarios import find_scenario, load_module

DEFAULT_GOLDEN = Path("/work/golden/golden-b79d623.npz")
"""Where the golden set of commit b79d623 (the last one before the move) lives; outside git."""

DEFAULT_SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
"""The repository's scenarios/ beside this script (pass ``--scenarios`` for another checkout's)."""

FIXED_TOL = 1e-12
FED_TOL = 1e-9
FED_STEP_FRACTION = 0.01
SLOW_SECONDS = 60.0
"""A scene that takes longer than this is reported: shorten it in :data:`SHORTEN`."""

SHORTEN: dict[str, float] = {}
"""``key -> t_end`` for scenario scenes too slow to record whole (none needed at b79d623: all run in < 10 s)."""

FAST_SCENES: dict[str, dict[str, Any]] = {
    # fixed drive: the fast scenes of the test suite
    "default": {},
    "w19-q1": dict(width=19, flux=1),
    "spin-down": dict(angle=20, initial_angle=25, grid_depth=40, t_end=2000),
    "plane-no-walls": dict(width=None, bottom=20, angle=24),
    "plane-bottom15": dict(width=57, angle=25, bottom=15, cells=60),
    "exact": dict(regularisation="exact"),
    "above-theta2": dict(width=57, angle=34.76, t_end=300),
    "euler-w19": dict(width=19, flux=1, method="euler", cells=60),
    "capped": dict(cells=20, regularisation="capped", eps=1e-3),
    # fed
    "fed-heap": dict(feed=31.5, length=1000, initial_angle=24.5, cells=40, t_end=200),
    "fed-step": dict(width=57, feed=20, feed_to=31.5, feed_time=100, length=600, initial="steady", t_end=3000),
    "fed-table": dict(
        width=19, feed_times="0,50,2000,2050,20000", feed_values="0,10,10,0,0", length=1000, initial_angle=22
    ),
    "fed-incline-nucleates": dict(width=57, feed=40, incline=25, length=400, bottom=20, initial="steady"),
    "fed-incline-no-walls": dict(width=None, incline=25, feed=5, bottom=10, initial="steady", length=1000, t_end=1e5),
    "fed-incline-erodes": dict(
        width=57,
        incline=25,
        feed_times="0,3000,3001",
        feed_values="40,40,10",
        bottom=20,
        initial="steady",
        length=1000,
        t_end=1e5,
    ),
}
"""``label -> overrides of Scene()``: fast scenes of the tests (each < 10 s)."""

BENCH_MODULES = (
    "heaptransient.bench",
    "heaptransient.tools.bench",
    "heaptransient.benchmarks.bench",
    "heaptransient.cli.bench",
    "heaptransient.cli.commands.bench",
)
"""Import paths tried, in order, for the module with ``quick(out_dir, log=...)``."""

BENCH_KEY = ("sweep", "scene", "solver", "regularisation", "cells", "eps", "rtol")
BENCH_COUNTS = ("steps", "rejected", "newton_iterations", "rhs_evaluations")
BENCH_ERRORS = ("err_v_surf", "err_q", "err_h", "err_profile")
BENCH_TIMES = ("t_stop", "t_steady")
BENCH_WALL_DEPENDENT = ("capped", "skipped")
"""Bench statuses set by the wall-clock limit: such rows are shown, not compared."""

BENCH_STOCK_PREFIX = "pde-"
"""Bench rows of py-pde's stock solvers are shown, not compared: py-pde compiles their right-hand side
(heaptransient.column.stock_rhs) with fastmath, and whether numba inlines a freshly compiled heap_rate into it or calls
a disk-cached one changes its rounding (~1e-14), which scipy's adaptive BDF turns into other steps (found at
b79d623: 1073 vs 1124 right-hand sides, errors 1.6e-5 apart, between a fresh and a cached compile)."""

SUMMARY_SKIP = ("wall_time_s",)
"""Summary fields that are not numerics (wall clock)."""


# ----------------------------------------------------------------- the scenes
@dataclass
class Case:
    """One scene to run: its key (stable between record and check), where it came from and the scene."""

    key: str
    source: str
    scene: Scene


def scenario_cases(directory: Path, shorten: dict[str, float] = SHORTEN) -> list[Case]:
    """``SCENE`` and every ``SCENES`` entry of each ``directory/*.py`` (not ``_*.py``), in name order."""
    cases = []
    for path in sorted(Path(directory).glob("*.py")):
        if path.stem.startswith("_"):
            continue
        module = load_module(find_scenario(str(path)))
        extra = list(getattr(module, "SCENES", None) or [])
        names = [s.name for s in extra]
        scenes = [(f"scenario:{path.stem}", module.SCENE)]
        # keyed by name (robust to a reordered SCENES), by index where names repeat
        scenes += [
            (f"scenario:{path.stem}[{s.name if names.count(s.name) == 1 else i}]", s) for i, s in enumerate(extra)
        ]
        for key, scene in scenes:
            if key in shorten:
                scene = scene.with_overrides(t_end=shorten[key])
            cases.append(Case(key, str(path), scene))
    return cases


def fast_cases() -> list[Case]:
    """The scenes of :data:`FAST_SCENES`, each named after its label."""
    return [
        Case(f"fast:{label}", "FAST_SCENES", Scene(name=f"golden-{label}").with_overrides(**over))
        for label, over in FAST_SCENES.items()
    ]


def all_cases(scenarios: Path, only: str | None) -> list[Case]:
    cases = scenario_cases(scenarios) + fast_cases()
    return [c for c in cases if only is None or only in c.key]


def is_fed(scene: Scene) -> bool:
    return getattr(scene, "feed", None) is not None


# ------------------------------------------------------------------ one run
@dataclass
class Outcome:
    """What is stored of one run."""

    key: str
    kind: str  # "fixed" or "fed"
    scene: dict
    summary: dict | None
    counts: dict
    wall_s: float
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    diagnostics: dict[str, np.ndarray] = field(default_factory=dict)
    error: str | None = None


def _jsonable(obj: Any) -> Any:
    """numpy scalars and arrays as plain numbers and lists (for json.dumps ``default``)."""
    if hasattr(obj, "tolist"):
        return obj.tolist()
    if isinstance(obj, (set, tuple)):
        return list(obj)
    return str(obj)


def solver_counts(summary: dict, result: Any) -> dict:
    """steps, rejected, newton_iterations, newton_failures of the summary's solver entry (or the solver info)."""
    info = summary.get("solver") or getattr(result, "solver_info", {}) or {}
    return {k: info.get(k) for k in ("steps", "rejected", "newton_iterations", "newton_failures")}


def scene_dict(scene: Scene) -> dict:
    """``scene.to_dict()`` as it reads back from JSON (tuples become lists)."""
    return json.loads(json.dumps(scene.to_dict(), default=_jsonable))


def run_case(case: Case) -> Outcome:
    """Simulate ``case.scene``; a failure is an outcome too (its error message is kept)."""
    kind = "fed" if is_fed(case.scene) else "fixed"
    start = time.perf_counter()
    try:
        result = simulate(case.scene)
        summary = json.loads(json.dumps(result.summary(), default=_jsonable))
    except Exception as err:  # noqa: BLE001  (reported, and a failed check)
        return Outcome(
            case.key,
            kind,
            scene_dict(case.scene),
            None,
            {},
            time.perf_counter() - start,
            error=f"{type(err).__name__}: {err}",
        )
    wall = time.perf_counter() - start
    arrays = {
        "u": np.asarray(result.u, dtype=float),
        "times": np.asarray(result.times, dtype=float),
        "z": np.asarray(result.z, dtype=float),
    }
    diagnostics = {str(k): np.asarray(v, dtype=float) for k, v in (getattr(result, "diagnostics", {}) or {}).items()}
    return Outcome(
        case.key, kind, scene_dict(case.scene), summary, solver_counts(summary, result), wall, arrays, diagnostics
    )


def run_all(cases: Iterable[Case], log: Callable[[str], None] = print) -> list[Outcome]:
    outcomes = []
    for case in cases:
        out = run_case(case)
        status = out.error or (out.summary or {}).get("status")
        slow = f"  SLOW (> {SLOW_SECONDS:g} s: add {case.key!r} to SHORTEN)" if out.wall_s > SLOW_SECONDS else ""
        log(f"  {case.key:<44} {out.kind:<5} {out.wall_s:7.2f} s  steps {out.counts.get('steps')}  {status}{slow}")
        outcomes.append(out)
    return outcomes


# ----------------------------------------------------------------- the bench
def bench_module() -> tuple[Any, str] | tuple[None, None]:
    """The first module of :data:`BENCH_MODULES` that has ``quick``, and its name."""
    for name in BENCH_MODULES:
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue
        if callable(getattr(module, "quick", None)):
            return module, name
    return None, None


def _cell(text: str) -> Any:
    """A runs.csv cell as int, float, None ('') or the string."""
    if text == "":
        return None
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def run_bench(log: Callable[[str], None] = print) -> dict:
    """``quick()`` into a fresh folder; its runs.csv rows (parsed), the module used, the wall time."""
    module, name = bench_module()
    if module is None:
        return {"status": "unavailable", "note": f"no quick() in any of {', '.join(BENCH_MODULES)}", "rows": []}
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="golden-bench-") as tmp:
        out_dir = Path(tmp) / "quick"  # does not exist yet: quick() refuses a non-empty folder
        try:
            module.quick(out_dir, log=lambda msg: log(f"  bench: {msg}"))
        except Exception as err:  # noqa: BLE001
            return {
                "status": "failed",
                "module": name,
                "note": f"{type(err).__name__}: {err}",
                "rows": [],
                "wall_s": time.perf_counter() - start,
            }
        found = sorted(Path(tmp).rglob("runs.csv"))
        if not found:
            return {"status": "failed", "module": name, "note": "quick() wrote no runs.csv", "rows": []}
        with found[0].open(newline="") as fh:
            rows = [{k: _cell(v) for k, v in row.items()} for row in csv.DictReader(fh)]
    return {"status": "ok", "module": name, "rows": rows, "wall_s": time.perf_counter() - start}


# -------------------------------------------------------------- provenance
def _git(directory: Path, *args: str) -> str | None:
    """Output of a read-only git command in ``directory``, or None."""
    try:
        out = subprocess.run(["git", "-C", str(directory), *args], capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def provenance(scenarios: Path) -> dict:
    """Which heaptransient ran (file, version, commit, uncommitted changes) and on what."""
    package = Path(heaptransient.__file__).resolve().parent
    import numba
    import pde
    import scipy

    dirty = _git(package.parent, "status", "--porcelain", "--untracked-files=no")
    return {
        "heaptransient_file": str(Path(heaptransient.__file__).resolve()),
        "version": getattr(heaptransient, "__version__", None),
        "commit": _git(package.parent, "rev-parse", "HEAD"),
        "uncommitted_changes": None if dirty is None else bool(dirty),
        "scenarios": str(Path(scenarios).resolve()),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "py-pde": pde.__version__,
        "numba": numba.__version__,
        "scipy": scipy.__version__,
        "machine": platform.platform(),
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
    }


def print_provenance(meta: dict, label: str) -> None:
    print(f"{label}: heaptransient.__file__ = {meta['heaptransient_file']}")
    print(
        f"{label}: commit {meta['commit']} (uncommitted changes: {meta['uncommitted_changes']}), "
        f"scenarios from {meta['scenarios']}"
    )
    print(
        f"{label}: python {meta['python']}, numpy {meta['numpy']}, py-pde {meta['py-pde']}, "
        f"numba {meta['numba']}, scipy {meta['scipy']}"
    )


# ------------------------------------------------------------ the npz file
def save_golden(path: Path, meta: dict, outcomes: list[Outcome], bench: dict | None) -> None:
    """One .npz: ``meta``, ``cases`` and ``bench`` as JSON strings; per case i ``scene{i}``, ``summary{i}``
    (JSON), ``u{i}``, ``times{i}``, ``z{i}`` and ``diag{i}.NAME``. Written to a temporary file, then renamed."""
    data: dict[str, np.ndarray] = {}
    index = []
    for i, out in enumerate(outcomes):
        index.append(
            {
                "key": out.key,
                "kind": out.kind,
                "counts": out.counts,
                "wall_s": out.wall_s,
                "error": out.error,
                "diagnostics": sorted(out.diagnostics),
            }
        )
        data[f"scene{i}"] = np.array(json.dumps(out.scene, default=_jsonable))
        data[f"summary{i}"] = np.array(json.dumps(out.summary, default=_jsonable))
        for name, arr in out.arrays.items():
            data[f"{name}{i}"] = arr
        for name, arr in out.diagnostics.items():
            data[f"diag{i}.{name}"] = arr
    data["meta"] = np.array(json.dumps(meta, default=_jsonable))
    data["cases"] = np.array(json.dumps(index, default=_jsonable))
    data["bench"] = np.array(json.dumps(bench, default=_jsonable))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.npz")
    np.savez_compressed(tmp, **data)
    os.replace(tmp, path)


def load_golden(path: Path) -> tuple[dict, list[Outcome], dict | None]:
    """The inverse of :func:`save_golden`."""
    with np.load(path, allow_pickle=False) as npz:
        meta = json.loads(str(npz["meta"]))
        bench = json.loads(str(npz["bench"]))
        outcomes = []
        for i, entry in enumerate(json.loads(str(npz["cases"]))):
            arrays = {name: npz[f"{name}{i}"] for name in ("u", "times", "z") if f"{name}{i}" in npz.files}
            diagnostics = {name: npz[f"diag{i}.{name}"] for name in entry["diagnostics"]}
            outcomes.append(
                Outcome(
                    entry["key"],
                    entry["kind"],
                    json.loads(str(npz[f"scene{i}"])),
                    json.loads(str(npz[f"summary{i}"])),
                    entry["counts"],
                    entry["wall_s"],
                    arrays,
                    diagnostics,
                    entry["error"],
                )
            )
    return meta, outcomes, bench


# ------------------------------------------------------------- comparisons
def rel_diff(old: Any, new: Any) -> float:
    """|new − old| / |old| (absolute if old = 0); 0 if equal (None, NaN, ±inf included), inf if not comparable."""
    if old is None or new is None:
        return 0.0 if old is None and new is None else math.inf
    if isinstance(old, (bool, str)) or isinstance(new, (bool, str)):
        return 0.0 if old == new else math.inf
    old, new = float(old), float(new)
    if old == new or (math.isnan(old) and math.isnan(new)):
        return 0.0
    if not (math.isfinite(old) and math.isfinite(new)):
        return math.inf
    return abs(new - old) / abs(old) if old != 0 else abs(new - old)


def array_diff(old: np.ndarray | None, new: np.ndarray | None) -> float:
    """max|new − old| / max|old| (absolute if old is all zero); inf if the shapes differ."""
    if old is None or new is None or np.shape(old) != np.shape(new):
        return math.inf
    same = (old == new) | (np.isnan(old) & np.isnan(new))  # equal infinities and NaNs count as equal
    if same.all():
        return 0.0
    with np.errstate(invalid="ignore", over="ignore"):
        diff = float(np.max(np.where(same, 0.0, np.abs(new - old))))
    finite = np.abs(old[np.isfinite(old)])
    scale = float(np.max(finite)) if finite.size else 0.0
    if not math.isfinite(diff):
        return math.inf
    return diff / scale if scale > 0 else diff


def _leaves(obj: Any, prefix: str = "") -> dict[str, Any]:
    """Flat ``{"solver.steps": 12, ...}`` of a nested summary."""
    if isinstance(obj, dict):
        out = {}
        for k, v in obj.items():
            out.update(_leaves(v, f"{prefix}{k}."))
        return out
    if isinstance(obj, list):
        out = {}
        for i, v in enumerate(obj):
            out.update(_leaves(v, f"{prefix}{i}."))
        return out
    return {prefix[:-1]: obj}


def worst_field(old: dict, new: dict) -> tuple[str, float]:
    """The summary field (present in both, not :data:`SUMMARY_SKIP`) that differs most, and by how much."""
    a, b = _leaves(old), _leaves(new)
    worst, name = 0.0, "-"
    for key in a.keys() & b.keys():
        if key.split(".")[0] in SUMMARY_SKIP:
            continue
        d = rel_diff(a[key], b[key])
        if d > worst:
            worst, name = d, key
    return name, worst


def worst_diagnostic(old: dict[str, np.ndarray], new: dict[str, np.ndarray]) -> tuple[str, float]:
    worst, name = 0.0, "-"
    for key in old.keys() & new.keys():
        d = array_diff(old[key], new[key])
        if d > worst:
            worst, name = d, key
    return name, worst


@dataclass
class Comparison:
    key: str
    kind: str
    cells: dict[str, str]
    failures: list[str]
    notes: list[str]


def _count_failures(kind: str, old: dict, new: dict) -> list[str]:
    """Fixed drive: identical steps, rejected steps and Newton iterations; fed: steps within 1 %."""
    if kind == "fixed":
        return [
            f"{k} {old.get(k)} -> {new.get(k)}"
            for k in ("steps", "rejected", "newton_iterations")
            if old.get(k) != new.get(k)
        ]
    s0, s1 = old.get("steps"), new.get("steps")
    if s0 is None or s1 is None or abs(s1 - s0) > FED_STEP_FRACTION * s0:
        return [f"steps {s0} -> {s1} (> {FED_STEP_FRACTION:.0%})"]
    return []


def compare(old: Outcome, new: Outcome) -> Comparison:
    """The table row of one scene and the reasons it fails the floor."""
    tol = FIXED_TOL if old.kind == "fixed" else FED_TOL
    if old.error or new.error:
        fail = [] if old.error == new.error else [f"error: old {old.error!r}, new {new.error!r}"]
        return Comparison(old.key, old.kind, {}, fail or ["run failed (in both)"], [])
    values = {
        "u_final": array_diff(old.arrays["u"][-1], new.arrays["u"][-1]),
        "u_all": array_diff(old.arrays["u"], new.arrays["u"]),
        **{k: rel_diff(old.summary.get(k), new.summary.get(k)) for k in ("v_surf", "q", "h", "t_steady")},
    }
    failures = [f"{k} differs by {v:.3g} > {tol:g}" for k, v in values.items() if k != "u_all" and v > tol]
    if old.summary.get("status") != new.summary.get("status"):
        failures.append(f"status {old.summary.get('status')} -> {new.summary.get('status')}")
    failures += _count_failures(old.kind, old.counts, new.counts)
    notes = []
    if values["u_all"] > tol:
        notes.append(f"stored states differ by {values['u_all']:.3g}")
    if array_diff(old.arrays["times"], new.arrays["times"]) > tol:
        notes.append("stored times differ")
    field_name, field_diff = worst_field(old.summary, new.summary)
    diag_name, diag_diff = worst_diagnostic(old.diagnostics, new.diagnostics)
    if old.scene != new.scene:
        notes.append("scene dict differs")
    cells = {k: _fmt(v) for k, v in values.items()}
    cells["steps"] = f"{old.counts.get('steps')}/{new.counts.get('steps')}"
    cells["rejected"] = f"{old.counts.get('rejected')}/{new.counts.get('rejected')}"
    cells["newton"] = f"{old.counts.get('newton_iterations')}/{new.counts.get('newton_iterations')}"
    cells["other"] = f"{_fmt(field_diff)} {field_name if field_diff else ''}".strip()
    cells["diag"] = f"{_fmt(diag_diff)} {diag_name if diag_diff else ''}".strip()
    cells["status"] = str(new.summary.get("status"))
    return Comparison(old.key, old.kind, cells, failures, notes)


def _fmt(x: float) -> str:
    return "0" if x == 0 else ("inf" if math.isinf(x) else f"{x:.1e}")


def compare_bench(old: dict | None, new: dict | None) -> tuple[list[str], list[str]]:
    """Table lines and failures of the bench rows: counts identical, errors within 1e-12 (absolute: they
    are relative errors already), t_stop and t_steady within 1e-12 relative; rows of py-pde's stock solvers
    (:data:`BENCH_STOCK_PREFIX`) and rows whose status was set by the wall-clock limit are shown, not compared."""
    if not old or old.get("status") != "ok":
        return [f"bench: not in the golden set ({(old or {}).get('note', 'not recorded')})"], []
    if not new or new.get("status") != "ok":
        return [f"bench: {(new or {}).get('status', 'not run')} ({(new or {}).get('note', '')})"], ["bench did not run"]
    lines, failures = [], []
    new_rows = {tuple(r.get(k) for k in BENCH_KEY): r for r in new["rows"]}
    lines.append(f"bench ({old.get('module')} -> {new.get('module')}):")
    lines.append(
        f"  {'solver':<22} {'status':<14} {'steps':>11} {'rejected':>9} {'newton':>13} {'rhs':>13} "
        f"{'max err diff':>12} {'t_stop diff':>11}"
    )
    for row in old["rows"]:
        key = tuple(row.get(k) for k in BENCH_KEY)
        other = new_rows.get(key)
        name = f"{row['solver']}/{row['scene']}"
        if other is None:
            lines.append(f"  {name:<22} missing in the new bench")
            failures.append(f"bench {name}: missing")
            continue
        stock = str(row["solver"]).startswith(BENCH_STOCK_PREFIX)
        comparable = not stock and not ({row["status"], other["status"]} & set(BENCH_WALL_DEPENDENT))
        err = max(
            (
                abs(float(other[k]) - float(row[k]))
                if row[k] is not None and other[k] is not None
                else (0.0 if row[k] == other[k] else math.inf)
            )
            for k in BENCH_ERRORS
        )
        times = max(rel_diff(row[k], other[k]) for k in BENCH_TIMES)
        counts = {k: f"{row[k]}/{other[k]}" for k in BENCH_COUNTS}
        status = f"{row['status']}/{other['status']}"
        lines.append(
            f"  {name:<22} {status:<14} {counts['steps']:>11} {counts['rejected']:>9} "
            f"{counts['newton_iterations']:>13} {counts['rhs_evaluations']:>13} {_fmt(err):>12} "
            f"{_fmt(times):>11}"
            + (
                ""
                if comparable
                else "  (py-pde stock solver: not compared)"
                if stock
                else "  (wall-clock limited: not compared)"
            )
        )
        if not comparable:
            continue
        bad = [k for k in BENCH_COUNTS if row[k] != other[k]]
        if row["status"] != other["status"]:
            bad.append("status")
        if err > FIXED_TOL:
            bad.append(f"errors by {err:.3g}")
        if times > FIXED_TOL:
            bad.append(f"t_stop/t_steady by {times:.3g}")
        if bad:
            failures.append(f"bench {name}: {', '.join(bad)}")
    return lines, failures


COLUMNS = ("u_final", "u_all", "v_surf", "q", "h", "t_steady", "steps", "rejected", "newton", "status", "other", "diag")


def print_table(rows: list[Comparison]) -> None:
    width = max([len(r.key) for r in rows] + [5])
    widths = {c: max([len(c)] + [len(r.cells.get(c, "")) for r in rows]) for c in COLUMNS}
    print(f"{'scene':<{width}} kind  " + " ".join(f"{c:>{widths[c]}}" for c in COLUMNS) + "  verdict")
    for r in rows:
        verdict = "FAIL: " + "; ".join(r.failures) if r.failures else "ok"
        if r.notes:
            verdict += " (" + "; ".join(r.notes) + ")"
        print(
            f"{r.key:<{width}} {r.kind:<5} "
            + " ".join(f"{r.cells.get(c, '-'):>{widths[c]}}" for c in COLUMNS)
            + f"  {verdict}"
        )


# ----------------------------------------------------------------- commands
def record(out: Path, scenarios: Path, bench: bool, only: str | None) -> int:
    start = time.perf_counter()
    meta = provenance(scenarios)
    print_provenance(meta, "record")
    cases = all_cases(scenarios, only)
    print(f"running {len(cases)} scenes:")
    outcomes = run_all(cases)
    bench_data = None
    if bench and only is None:
        print("bench quick mode:")
        bench_data = run_bench()
        print(
            f"  bench: {bench_data['status']} ({bench_data.get('module')}), {len(bench_data['rows'])} rows, "
            f"{bench_data.get('wall_s', 0):.1f} s {bench_data.get('note', '')}"
        )
    meta.update(
        shorten=SHORTEN,
        tolerances={"fixed": FIXED_TOL, "fed": FED_TOL, "fed_steps": FED_STEP_FRACTION},
        record_wall_s=time.perf_counter() - start,
    )
    save_golden(out, meta, outcomes, bench_data)
    failed = [o.key for o in outcomes if o.error]
    print(
        f"recorded {len(outcomes)} scenes{' and the bench' if bench_data else ''} into {out} "
        f"in {meta['record_wall_s']:.1f} s" + (f"; FAILED runs: {', '.join(failed)}" if failed else "")
    )
    return 1 if failed else 0


def check(golden: Path, scenarios: Path, bench: bool, only: str | None) -> int:
    start = time.perf_counter()
    old_meta, old_outcomes, old_bench = load_golden(golden)
    print_provenance(old_meta, "golden")
    print_provenance(provenance(scenarios), "check ")
    current = {c.key: c for c in all_cases(scenarios, None)}
    old_outcomes = [o for o in old_outcomes if only is None or only in o.key]
    cases, missing = [], []
    for old in old_outcomes:
        case = current.get(old.key)
        if case is None:  # the definition went away: rebuild the recorded scene
            try:
                case = Case(old.key, "stored scene dict", Scene.from_dict(old.scene))
            except Exception as err:  # noqa: BLE001  (the scene itself changed shape)
                sys.exit(
                    f"golden scene {old.key} is not defined any more and Scene.from_dict cannot rebuild it: "
                    f"{type(err).__name__}: {err}"
                )
            missing.append(old.key)
        cases.append(case)
    print(
        f"rerunning {len(cases)} scenes"
        + (f" ({len(missing)} from their stored dict: {', '.join(missing)})" if missing else "")
        + ":"
    )
    outcomes = run_all(cases)
    rows = [compare(old, new) for old, new in zip(old_outcomes, outcomes)]
    print()
    print_table(rows)
    failures = [f"{r.key}: {'; '.join(r.failures)}" for r in rows if r.failures]
    extra = sorted(set(current) - {o.key for o in old_outcomes}) if only is None else []
    if extra:
        print(f"not in the golden set (not compared): {', '.join(extra)}")
    if bench and only is None:
        print("\nbench quick mode:")
        lines, bench_failures = compare_bench(old_bench, run_bench(log=lambda msg: None))
        print("\n".join(lines))
        failures += bench_failures
    print(
        f"\nchecked {len(rows)} scenes in {time.perf_counter() - start:.1f} s: "
        + ("all agree" if not failures else f"{len(failures)} FAILED")
    )
    for f in failures:
        print(f"  FAIL {f}")
    return 1 if failures else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("command", choices=("record", "check"))
    parser.add_argument(
        "path", nargs="?", type=Path, default=DEFAULT_GOLDEN, help=f"the golden .npz (default {DEFAULT_GOLDEN})"
    )
    parser.add_argument(
        "--scenarios",
        type=Path,
        default=DEFAULT_SCENARIOS,
        help=f"folder of the scenario files (default {DEFAULT_SCENARIOS})",
    )
    parser.add_argument("--no-bench", action="store_true", help="leave out the bench quick mode")
    parser.add_argument("--only", help="only the scenes whose key contains this text (and no bench)")
    args = parser.parse_args(argv)
    if args.command == "check" and not args.path.is_file():
        parser.error(f"{args.path}: no such golden file (record it first)")
    if not args.scenarios.is_dir():
        parser.error(f"--scenarios {args.scenarios}: not a folder")
    command = record if args.command == "record" else check
    return command(args.path, args.scenarios, not args.no_bench, args.only)


if __name__ == "__main__":
    sys.exit(main())
