"""Make the figures of docs/nonlocal.md (the non-local fluidity model, issue #15) from simulations.

    PYTHONPATH=. python3 docs/figures/make_nonlocal_figures.py [--threshold-json threshold.json]

runs the scenarios ``nonlocal_heap``, ``nonlocal_incline`` and ``nonlocal_threshold`` (scenarios/)
and writes, next to this file,

* ``nonlocal_profiles.png``: the heap at W* = 57, Q* = 31.5, local and non-local laws, on linear
  and log-velocity axes (the local closed form dashed);
* ``nonlocal_hstop.png``: h_stop(θ) on an incline, the model's two curves and the
  Forterre–Pouliquen fit, with the transient runs 2 % thinner (arrest) and thicker (flow);
* ``nonlocal_threshold.png``: the heap's threshold in the (tan θ − μs, h) plane: the heap lines,
  the measured h_stop line, the model's Airy h_c and the transient thresholds — the bisected
  ones of ``benchmarks/fluidity_threshold.py --json`` when given, else the scenario's coarse
  bracket's middle.

Runs in about 3–5 minutes (the threshold piles stop slowly); every scene must end as its
scenario's docstring says, or the script stops.
"""

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
sys.path.insert(0, str(ROOT))

from heaptransient.scenarios import load_module  # noqa: E402
from heaptransient.theory.fluidity import FP_L0  # noqa: E402
from heaptransient.viz.paper_figures import nonlocal_hstop, nonlocal_profiles, nonlocal_threshold  # noqa: E402


def scenario(name):
    return load_module(ROOT / "scenarios" / f"{name}.py")


def profiles():
    mod = scenario("nonlocal_heap")
    results = mod.main_all()
    assert all(r.status == "steady" for r in results), [r.status for r in results]
    return nonlocal_profiles(
        mod.rows(results), HERE / "nonlocal_profiles.png", "W* = 57, Q* = 31.5: local and non-local"
    )


def hstop():
    mod = scenario("nonlocal_incline")
    results = mod.main_all()
    for s, r in zip(mod.SCENES, results, strict=True):
        expected = "arrested" if s.name.endswith("thinner") else "steady"
        assert r.status == expected, (s.name, r.status)
    return nonlocal_hstop(mod.curves(), mod.points(results), HERE / "nonlocal_hstop.png", mod.BASE.material)


def threshold(bench_json=None):
    mod = scenario("nonlocal_threshold")
    m = mod.BASE.material
    if bench_json:
        rows = []
        for r in json.loads(Path(bench_json).read_text())["rows"]:
            w, h_run = r["width"], r["h_c_transient"]
            tan_run = m.mu_s + m.mu_w * h_run / w
            rows.append({"width": w, "tan_theta_airy": mod.threshold(w).tan_theta_c, "h_c_airy": r["h_c_airy"],
                         "tan_theta_run": tan_run, "h_c_run": h_run})  # fmt: skip
    else:
        results = mod.main_all()
        rows = mod.rows(results)
        assert all("h_c_run" in r for r in rows), rows
    return nonlocal_threshold(rows, HERE / "nonlocal_threshold.png", m, FP_L0)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--threshold-json", help="benchmarks/fluidity_threshold.py --json output (bisected thresholds)")
    p.add_argument("--only", choices=("profiles", "hstop", "threshold"))
    args = p.parse_args()
    if args.only in (None, "profiles"):
        print(profiles())
    if args.only in (None, "hstop"):
        print(hstop())
    if args.only in (None, "threshold"):
        print(threshold(args.threshold_json))


if __name__ == "__main__":
    main()
