"""Old against new in the same run: the rows of ``work_precision.py`` timed for two source trees, interleaved.

"Nothing gets slower" (#13) means every row of the work–precision benchmark within 10 % of
the old code *measured in the same session*: the machine's load changes by more than that
from one hour to the next, so two separate benchmark runs cannot tell. This script runs each
row for both trees, each tree in its own subprocess with ``PYTHONPATH`` set to the tree (so
that it imports that tree's ``heaptransient`` and its ``benchmarks/harness.py``), one chunk
of rows at a time, old then new, and the whole schedule ``--rounds`` times (old, new, old,
new, …): load that comes and goes hits both alike.

Rows (the same as ``work_precision.py``'s):

``sweep``
    one configuration of ``harness.full_plan()`` measured by ``heaptransient.bench.run_config``
    at a fixed ``t_end`` per scene (computed once, by the old tree, and given to both); the
    time compared is the stepping wall time to that ``t_end`` (the median of the row's clean
    passes), without the set-up.
``fed``
    ``harness.fed_work_precision`` for one (cells, rtol): the wall time of ``simulate_fed``.
``physical``
    ``harness.physical_times`` for one (W*, Q*/W*^{5/2}): the wall time of ``simulate``.

Each child first warms up (the compiled kernels load from their cache, py-pde compiles its
own), outside the timing. Both the CPU time (``time.process_time``) and the wall time are
taken; the CPU time is compared by default (``--clock``): on a shared machine the wall time
of a few-millisecond row moves by tens of per cent with the other processes, the CPU time
much less. Per row and tree the reported time is the smallest over the rounds (the one
least disturbed), with the spread over the rounds beside it; the ratio is new/old, and a
row more than ``--threshold`` (10 %) slower is measured ``--recheck`` (2) more rounds, then
flagged ``SLOWER`` if it still is. A row whose
step or Newton counts differ between the trees is marked ``steps differ``: the two did
different work, the ratio says what that cost. Rows that passed the time limit (``capped``)
or failed in either tree are listed but not compared.

Usage (from anywhere; the trees are source checkouts, e.g. a worktree of the old commit)::

    python3 benchmarks/compare_trees.py OLD_TREE NEW_TREE --quick     # a few minutes
    python3 benchmarks/compare_trees.py OLD_TREE NEW_TREE             # every row (hours)
    python3 benchmarks/compare_trees.py OLD NEW --sections sweep --match scaling --rounds 3

Writes ``compare.md`` (the table) and ``compare.json`` (every measurement) into ``--out``
(default ``benchmarks/results/compare-trees``); exits 1 if a compared row is flagged, else 0.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SECTIONS = ("sweep", "fed", "physical")
KEY = ("sweep", "scene", "solver", "regularisation", "cells", "eps", "rtol")

QUICK = [
    # (sweep, scene, solver, regularisation, cells, eps, rtol): each solver family, the plane, the
    # other regularisations, the exact-yield mode, a tight tolerance and the large grids of the scaling
    ("solvers", "pile", "heap-trbdf2", "sqrt", 200, 1e-6, 1e-4),
    ("solvers", "pile", "heap-euler", "sqrt", 200, 1e-6, 1e-4),
    ("solvers", "pile", "heap-trbdf2", "sqrt", 50, 1e-4, 1e-4),
    ("solvers", "pile", "pde-scipy-sparse", "sqrt", 50, 1e-2, 1e-4),
    ("solvers", "pile", "pde-rk45", "sqrt", 25, 1e-1, 1e-4),
    ("plane", "plane", "heap-trbdf2", "sqrt", 100, 1e-4, 1e-4),
    ("regularisation", "pile", "heap-trbdf2", "capped", 200, 1e-6, 1e-4),
    ("regularisation", "pile", "heap-euler", "papanastasiou", 200, 1e-6, 1e-4),
    ("regularisation", "pile", "heap-exact", "exact", 100, 1e-7, 1e-4),
    ("tolerance", "pile", "heap-trbdf2", "sqrt", 200, 1e-6, 1e-6),
    ("scaling", "pile", "heap-trbdf2", "sqrt", 3200, 1e-6, 1e-4),
    ("scaling", "pile", "heap-euler", "sqrt", 1600, 1e-6, 1e-4),
]
QUICK_FED = [(100, 1e-3), (400, 1e-4)]
QUICK_PHYSICAL = [(57, 1e-3)]


# ------------------------------------------------------------------ rows
def row_id(row: dict) -> str:
    """A row's name in the table: ``sweep/scene solver regularisation N=… eps=… rtol=…``, ``fed N=… rtol=…``, …"""
    if row["section"] == "sweep":
        s, scene, solver, reg, n, eps, rtol = row["key"]
        return f"{s}/{scene} {solver} {reg} N={n} eps={eps:g} rtol={rtol:g}"
    if row["section"] == "fed":
        return f"fed N={row['cells']} rtol={row['rtol']:g}"
    return f"physical W*={row['width']:g} X={row['scaled_flux']:g}"


def quick_rows() -> list[dict]:
    rows = [{"section": "sweep", "key": list(k)} for k in QUICK]
    rows += [{"section": "fed", "cells": n, "rtol": r} for n, r in QUICK_FED]
    rows += [{"section": "physical", "width": w, "scaled_flux": x} for w, x in QUICK_PHYSICAL]
    return rows


# ------------------------------------------------------------------ child
def _tree_modules(tree: Path):
    """This tree's ``heaptransient.bench`` and ``benchmarks/harness.py`` (refusing another tree's package)."""
    sys.path.insert(0, str(tree / "benchmarks"))
    import harness

    from heaptransient import bench

    where = Path(bench.__file__).resolve()
    if tree.resolve() not in where.parents:
        raise SystemExit(f"compare_trees child: imported {where}, not from {tree}: is PYTHONPATH set to the tree?")
    return bench, harness


def _skip_rule(bench, harness):
    """The full benchmark's rule for not running a hopeless stock configuration, in this tree's spelling."""
    if hasattr(harness, "dominated"):
        return harness.dominated
    hopeless = bench._hopeless  # before #13's move: in the package, stock solvers only at the call

    return lambda c, capped: hopeless(c, capped) if bench.SOLVERS[c.solver]["family"] == "pde" else None


def _section_row(harness, row: dict) -> dict:
    """One run of a ``fed`` or ``physical`` row: the section's own function on that one setting."""
    if row["section"] == "fed":
        return harness.fed_work_precision(cells=(row["cells"],), rtols=(row["rtol"],), log=lambda msg: None)[0]
    return harness.physical_times(widths=(row["width"],), scaled_fluxes=(row["scaled_flux"],), log=lambda msg: None)[0]


def child(argv: list[str]) -> int:
    """Run the rows of a spec (JSON on stdin) with the tree on PYTHONPATH; one ``ROW {json}`` line per row."""
    p = argparse.ArgumentParser(prog="compare_trees.py child")
    p.add_argument("--tree", type=Path, required=True)
    p.add_argument("mode", choices=("plan", "t-ends", "rows"))
    a = p.parse_args(argv)
    spec = json.loads(sys.stdin.read() or "{}")
    bench, harness = _tree_modules(a.tree)

    def emit(obj):
        print("ROW " + json.dumps(obj), flush=True)

    if a.mode == "plan":
        for c in harness.full_plan():
            emit({"section": "sweep", "key": [getattr(c, k) for k in KEY]})
        return 0
    if a.mode == "t-ends":
        emit({scene: bench.reference_t_end(scene) for scene in spec["scenes"]})
        return 0
    limit, repeats, t_ends = spec["limit"], spec["repeats"], spec["t_ends"]
    skip, capped = _skip_rule(bench, harness), []
    warmed = set()
    for row in spec["rows"]:
        out = {"row": row_id(row), "pid": os.getpid(), "load": os.getloadavg()[0]}
        if row["section"] == "sweep":
            config = bench.Config(*row["key"][1:], row["key"][0])
            warm = (config.solver, config.regularisation, config.scene)
            if warm not in warmed:  # kernels, py-pde's compiled stepper: not in the timing
                w = bench.Config(config.scene, config.solver, config.regularisation, 25, config.eps, 1e-2, "warm-up")
                bench.run_config(w, t_end=1.0, limit=limit, repeats=1)
                warmed.add(warm)
            dominant = skip(config, capped)
            if dominant is not None:
                out.update(status="skipped", note=f"costlier than capped N={dominant.cells}")
                emit(out)
                continue
            r, _, _ = bench.run_config(config, t_end=t_ends[config.scene], limit=limit, repeats=repeats)
            if r["status"] == "capped":
                capped.append(config)
            fields = ("status", "note", "stepping_wall_s", "stepping_cpu_s", "setup_wall_s", "steps", "rejected")
            out.update({k: r[k] for k in (*fields, "newton_iterations", "rhs_evaluations", "err_v_surf", "t_stop")})
            out.update(wall_s=r["stepping_wall_s"], cpu_s=r["stepping_cpu_s"])
        else:
            if row["section"] not in warmed:
                _section_row(harness, row)  # the first run in a process loads and compiles: not timed
                warmed.add(row["section"])
            results, cpus = [], []
            for _ in range(repeats):
                cpu = time.process_time()
                results.append(_section_row(harness, row))
                cpus.append(time.process_time() - cpu)
            walls = [r["wall_s"] for r in results]
            last = results[-1]
            ok = last["status"] == "steady"
            out.update(status="ok" if ok else last["status"], note="", steps=last["steps"], walls_s=walls)
            out.update(wall_s=statistics.median(walls), cpu_s=statistics.median(cpus))
        emit(out)
    return 0


# ------------------------------------------------------------------ parent
def call(tree: Path, mode: str, spec: dict, log) -> list[dict]:
    """Run this file as a child in ``tree``'s environment; the rows it printed."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    cmd = [sys.executable, str(Path(__file__).resolve()), "child", "--tree", str(tree), mode]
    proc = subprocess.run(cmd, input=json.dumps(spec), capture_output=True, text=True, env=env, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"child in {tree} ({mode}) failed:\n{proc.stderr[-2000:]}")
    return [json.loads(line[4:]) for line in proc.stdout.splitlines() if line.startswith("ROW ")]


def chunks(rows: list[dict], size: int) -> list[list[dict]]:
    return [rows[i : i + size] for i in range(0, len(rows), size)]


def summarise(
    rows: list[dict], runs: dict[str, dict[str, list[dict]]], threshold: float, clock: str = "cpu"
) -> list[dict]:
    """One line per row: the smallest ``clock`` time of each tree over the rounds, its spread, the ratio, the flags.

    ``ratio`` is new/old of the ``clock`` times (``cpu`` or ``wall``), ``other_ratio`` that of the other clock.
    """
    other = "wall" if clock == "cpu" else "cpu"
    lines = []
    for row in rows:
        name = row_id(row)
        line = {"row": name}
        per_tree = runs.get(name, {})
        comparable = True
        for tree in ("old", "new"):
            got = per_tree.get(tree, [])
            ok = [m for m in got if m.get("status") == "ok" and m.get(f"{clock}_s") and m.get(f"{other}_s")]
            line[f"{tree}_status"] = ",".join(sorted({str(m.get("status")) for m in got})) or "not run"
            if not ok or len(ok) < len(got):
                comparable = False
                line[f"{tree}_s"] = None
                continue
            times = [m[f"{clock}_s"] for m in ok]
            line[f"{tree}_s"] = min(times)
            line[f"{tree}_spread"] = max(times) / min(times) - 1.0
            line[f"{tree}_{other}_s"] = min(m[f"{other}_s"] for m in ok)
            line[f"{tree}_steps"] = ok[-1].get("steps")
            line[f"{tree}_newton"] = ok[-1].get("newton_iterations")
        flags = []
        if comparable:
            line["ratio"] = line["new_s"] / line["old_s"]
            line["other_ratio"] = line[f"new_{other}_s"] / line[f"old_{other}_s"]
            if line["ratio"] > 1.0 + threshold:
                flags.append("SLOWER")
            if (line["old_steps"], line["old_newton"]) != (line["new_steps"], line["new_newton"]):
                flags.append("steps differ")
        else:
            line["ratio"] = line["other_ratio"] = None
            flags.append("not compared")
        line["flags"] = flags
        lines.append(line)
    return lines


def _f(x, fmt=".4g"):
    return "–" if x is None else format(x, fmt)


def table(lines: list[dict], threshold: float, clock: str = "cpu") -> str:
    other = "wall" if clock == "cpu" else "cpu"
    head = (
        f"| row | old {clock} [s] | new {clock} [s] | new/old | new/old {other} | spread old, new | "
        "steps old → new | flags |"
    )
    out = [head, "|---|---|---|---|---|---|---|---|"]
    for ln in lines:
        spread = (
            f"{_f(ln.get('old_spread'), '.1%')}, {_f(ln.get('new_spread'), '.1%')}" if ln["ratio"] is not None else ""
        )
        steps = f"{ln.get('old_steps')} → {ln.get('new_steps')}" if ln["ratio"] is not None else ""
        status = "" if ln["ratio"] is not None else f" (old {ln['old_status']}, new {ln['new_status']})"
        ratio, other_ratio = _f(ln["ratio"], ".3f"), _f(ln["other_ratio"], ".3f")
        out.append(
            f"| {ln['row']} | {_f(ln['old_s'])} | {_f(ln['new_s'])} | {ratio} | {other_ratio} | {spread} | {steps} | "
            f"{', '.join(ln['flags'])}{status} |"
        )
    compared = [ln for ln in lines if ln["ratio"] is not None]
    slower = [ln for ln in compared if "SLOWER" in ln["flags"]]
    if compared:
        ratios = [ln["ratio"] for ln in compared]
        out.append("")
        out.append(
            f"{len(compared)} rows compared: new/old ({clock}) median {statistics.median(ratios):.3f}, "
            f"range {min(ratios):.3f}–{max(ratios):.3f}; {len(slower)} more than {threshold:.0%} slower."
        )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv[:1] == ["child"]:
        return child(argv[1:])
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("old", type=Path, help="the old source tree (a checkout: heaptransient/ and benchmarks/ in it)")
    p.add_argument("new", type=Path, help="the new source tree")
    p.add_argument("--quick", action="store_true", help="a subset of the rows that runs in a few minutes")
    p.add_argument("--sections", default=",".join(SECTIONS), help=f"comma-separated subset of {', '.join(SECTIONS)}")
    p.add_argument("--match", default=None, help="only the rows whose name contains this text")
    p.add_argument("--rounds", type=int, default=2, help="how many times each tree runs every row (default 2)")
    p.add_argument("--repeats", type=int, default=3, help="clean passes per row and round (median; default 3)")
    p.add_argument("--limit", type=float, default=30.0, help="wall-time limit of one row's stepping, in s")
    p.add_argument("--chunk", type=int, default=None, help="rows per child process (default: 1 quick, 10 full)")
    p.add_argument("--threshold", type=float, default=0.10, help="flag rows slower by more than this (0.10)")
    p.add_argument(
        "--clock", choices=("cpu", "wall"), default="cpu", help="compare CPU (default: least disturbed by load) or wall"
    )
    p.add_argument("--recheck", type=int, default=2, help="more rounds for the rows flagged slower (default 2)")
    p.add_argument("--out", type=Path, default=HERE / "results" / "compare-trees", help="output directory")
    a = p.parse_args(argv)
    old, new = a.old.resolve(), a.new.resolve()
    for tree in (old, new):
        if not (tree / "heaptransient" / "__init__.py").is_file() or not (tree / "benchmarks" / "harness.py").is_file():
            p.error(f"{tree}: not a heaptransient source tree (needs heaptransient/ and benchmarks/harness.py)")
    sections = {s.strip() for s in a.sections.split(",") if s.strip()}
    if sections - set(SECTIONS) or a.rounds < 1 or a.repeats < 1:
        p.error(f"--sections from {', '.join(SECTIONS)}; --rounds and --repeats at least 1")

    def log(msg):
        print(msg, file=sys.stderr, flush=True)

    start = time.perf_counter()
    if a.quick:
        rows = quick_rows()
    else:
        plans = [call(tree, "plan", {}, log) for tree in (old, new)]
        in_old = {json.dumps(r["key"]) for r in plans[0]}
        rows = [r for r in plans[1] if json.dumps(r["key"]) in in_old]
        only = len(plans[1]) - len(rows)
        if only:
            log(f"{only} rows of the new plan are not in the old one: not compared")
        rows += [{"section": "fed", "cells": n, "rtol": r} for n in (50, 100, 200, 400) for r in (1e-2, 1e-3, 1e-4)]
        rows += [
            {"section": "physical", "width": w, "scaled_flux": x}
            for w in (19, 57, 142, 283, 570)
            for x in (1e-4, 1e-3, 1e-2)
        ]
    rows = [r for r in rows if r["section"] in sections and (a.match is None or a.match in row_id(r))]
    if not rows:
        p.error("no rows to run (see --sections and --match)")
    scenes = sorted({r["key"][1] for r in rows if r["section"] == "sweep"})
    t_ends = call(old, "t-ends", {"scenes": scenes}, log)[0] if scenes else {}
    log(f"{len(rows)} rows, {a.rounds} rounds; t_end {t_ends} (from the old tree, for both)")
    runs: dict[str, dict[str, list[dict]]] = {}
    size = a.chunk or (1 if a.quick else 10)

    def measure(todo: list[dict], rounds: range) -> None:
        groups = chunks(todo, size)
        for rnd in rounds:
            for i, group in enumerate(groups):
                for label, tree in (("old", old), ("new", new)):
                    spec = {"rows": group, "limit": a.limit, "repeats": a.repeats, "t_ends": t_ends}
                    for m in call(tree, "rows", spec, log):
                        runs.setdefault(m["row"], {}).setdefault(label, []).append({**m, "round": rnd})
                        log(
                            f"round {rnd + 1} [{i + 1}/{len(groups)}] {label}: {m['row']}: {m['status']} "
                            f"cpu {_f(m.get('cpu_s'))} s, wall {_f(m.get('wall_s'))} s"
                        )

    measure(rows, range(a.rounds))
    lines = summarise(rows, runs, a.threshold, a.clock)
    flagged = [r for r, ln in zip(rows, lines) if "SLOWER" in ln["flags"]]
    if flagged and a.recheck > 0:  # a burst of load on one side: the best of more rounds decides
        log(f"{len(flagged)} rows flagged slower: {a.recheck} more rounds of them")
        measure(flagged, range(a.rounds, a.rounds + a.recheck))
        lines = summarise(rows, runs, a.threshold, a.clock)
    text = table(lines, a.threshold, a.clock)
    print(text)
    a.out.mkdir(parents=True, exist_ok=True)
    header = (
        f"old: {old}\nnew: {new}\n{len(rows)} rows × {a.rounds} rounds (old, new interleaved per "
        f"{'row' if size == 1 else 'chunk'}), {a.repeats} clean passes each, {len(flagged)} rows rechecked "
        f"in {a.recheck} more rounds; {a.clock} time compared; {time.perf_counter() - start:.0f} s in all\n\n"
    )
    (a.out / "compare.md").write_text(header + text + "\n")
    report = {"old": str(old), "new": str(new), "t_ends": t_ends, "args": vars(a), "lines": lines, "runs": runs}
    (a.out / "compare.json").write_text(json.dumps(report, indent=1, default=str) + "\n")
    log(f"wrote {a.out / 'compare.md'} and compare.json")
    return 1 if any("SLOWER" in ln["flags"] for ln in lines) else 0


if __name__ == "__main__":
    sys.exit(main())
