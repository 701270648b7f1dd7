"""``simulate(Scene())`` in process, old tree against new, interleaved (issue #13's floor: ≤ 25 ms after warm-up).

Each round runs one child process per tree (old, then new) with ``PYTHONPATH`` set to the
tree; the child imports that tree's ``heaptransient`` (and checks that it did), runs
``simulate(Scene())`` twice to warm up (kernels from numba's disk cache, py-pde's imports),
then ``--repeats`` times, and reports the best CPU time (``time.process_time``) and wall
time, with the step and Newton counts (the trees must do the same work). The parent prints
one line per round and tree, and the best of each tree over the rounds::

    python3 benchmarks/default_run_speed.py OLD_TREE NEW_TREE [--rounds 3] [--repeats 15]

The load average is printed before and after: other jobs on a shared machine move single
timings by tens of per cent, the interleaving keeps old and new under the same load.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

CHILD = r"""
import json, os, sys, time
import heaptransient
from heaptransient import Scene, simulate
tree = os.path.realpath(sys.argv[1])
assert os.path.realpath(heaptransient.__file__).startswith(tree), (heaptransient.__file__, tree)
scene = Scene()
for _ in range(2):
    simulate(scene)
cpu, wall = [], []
for _ in range(int(sys.argv[2])):
    c, w = time.process_time(), time.perf_counter()
    result = simulate(scene)
    cpu.append(time.process_time() - c)
    wall.append(time.perf_counter() - w)
info = result.solver_info
print(json.dumps({"cpu": min(cpu), "wall": min(wall), "steps": info["steps"],
                  "newton": info["newton_iterations"], "stored": len(result.times), "t_steady": result.t_steady}))
"""


def measure(tree: Path, repeats: int) -> dict:
    env = {**os.environ, "PYTHONPATH": str(tree)}
    # from a neutral directory: ``python -c`` puts the working directory first on sys.path, and from a
    # tree's root the child would import that tree's package whatever PYTHONPATH says
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(tree), str(repeats)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=tempfile.gettempdir(),
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path)
    parser.add_argument("new", type=Path)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=15)
    args = parser.parse_args()
    print(f"load average before: {os.getloadavg()}")
    best: dict[str, dict] = {}
    for r in range(args.rounds):
        row = {}
        for name, tree in (("old", args.old), ("new", args.new)):
            m = row[name] = measure(tree, args.repeats)
            if name not in best or m["cpu"] < best[name]["cpu"]:
                best[name] = m
            print(
                f"round {r + 1} {name}: cpu {1e3 * m['cpu']:.2f} ms  wall {1e3 * m['wall']:.2f} ms  "
                f"steps {m['steps']}  newton {m['newton']}  stored {m['stored']}  t_steady {m['t_steady']!r}"
            )
        print(f"round {r + 1} new/old (cpu): {row['new']['cpu'] / row['old']['cpu']:.3f}")
    print(f"load average after: {os.getloadavg()}")
    old, new = best["old"], best["new"]
    same = all(old[k] == new[k] for k in ("steps", "newton", "stored", "t_steady"))
    print(
        f"best: old {1e3 * old['cpu']:.2f} ms, new {1e3 * new['cpu']:.2f} ms (cpu), new/old {new['cpu'] / old['cpu']:.3f}; "
        f"same steps, Newton iterations, stored times and t_steady: {same}"
    )


if __name__ == "__main__":
    main()
