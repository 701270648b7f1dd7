"""Make the figures of the "Feeding the heap" section of docs/model.md from simulations.

    python3 docs/figures/make_fed_figures.py

runs the scenarios ``fed_heap``, ``fed_step`` and ``fed_plane_to_pile`` (scenarios/)
and writes, next to this file,

* ``fed_heap.png``, ``fed_step.png``, ``fed_plane_to_pile.png``: the time series
  θ(t), H(t) (surface height at the column: the layer depth on the incline,
  X tan(θ − θ_base) above the lip level on a heap), h(t), q(t) with Q_in(t) and
  V_surf(t), each against the closed form the feed leads to;
* ``fed_regime_map.png``: the regime (θ_b, Q_in) → plane / pile / accelerating of an
  incline at W* = 57 from the closed forms (heaptransient.theory.fed_steady), with the
  outcomes of transient runs at θ_b = 25° marked on it.

Runs in about 10 s; needs matplotlib (Agg backend) and heaptransient. Every run
must end as its docstring says, or the script stops.
"""

import importlib.util
import math
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from heaptransient import Scene, simulate  # noqa: E402
from heaptransient.theory import steady as st  # noqa: E402
from heaptransient.theory.fed_steady import REGIMES, regime_map, threshold_flux  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
DPI = 80
MATERIAL = Scene().material


def _scenario(name):
    spec = importlib.util.spec_from_file_location(name, ROOT / "scenarios" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def plot_timeseries(result, path, title):
    """Five panels sharing the time axis; dashed: the closed form the feed leads to."""
    d, t = result.diagnostics, result.times
    cf = result.closed_form
    t_show = 1.2 * result.t_steady if result.t_steady else t[-1]
    keep = t <= t_show
    panels = [
        ("theta", "θ (deg)", cf.theta_deg),
        ("surface", "H* at column", None),
        ("h", "h*", cf.h),
        ("q", "q*, Q_in*", cf.q),
        ("v_surf", "V_surf*", cf.v_surf),
    ]
    fig, axes = plt.subplots(len(panels), 1, figsize=(5.4, 6.4), sharex=True)
    for ax, (key, label, ref) in zip(axes, panels):
        ax.plot(t[keep], d[key][keep], color="C0", lw=1.5, label="simulation")
        if key == "q":
            ax.plot(t[keep], d["feed"][keep], color="C1", lw=1.0, ls="-.", label="feed Q_in(t)")
        if ref is not None and math.isfinite(ref):
            ax.axhline(ref, color="k", ls="--", lw=0.9, label="closed form")
        nuc = result.nucleation
        if nuc is not None:
            ax.axvline(nuc["t"], color="C3", lw=0.9, ls=":", label="static layer nucleates")
        ax.set_ylabel(label, fontsize=9)
        ax.tick_params(labelsize=8)
    axes[3].legend(fontsize=7, loc="lower right")
    axes[-1].set_xlim(0, t_show)
    axes[-1].set_xlabel("t*  (time / √(d/g))")
    axes[0].set_title(f"{title} — {result.status}, mass error {result.mass_error:.0e}", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)


def plot_regime_map(path, width=57.0):
    """The closed-form map of an incline and the transient runs at θ_b = 25° on it."""
    m = MATERIAL
    angles = np.linspace(18.0, 34.0, 161)
    fluxes = np.geomspace(0.3, 1e4, 181)
    table = regime_map(width, m, angles, fluxes)
    codes = np.vectorize({r: i for i, r in enumerate(REGIMES)}.get)(table)
    fig, ax = plt.subplots(figsize=(5.4, 3.9))
    colours = matplotlib.colors.ListedColormap(["#a6cee3", "#b2df8a", "#fb9a99", "#dddddd"])
    ax.pcolormesh(fluxes, angles, codes, cmap=colours, vmin=-0.5, vmax=3.5, shading="nearest")
    tans = np.tan(np.radians(angles))
    q_b = [threshold_flux(tb, width, m) for tb in tans]
    ax.plot(q_b, angles, "k-", lw=1.2, label="Q(θ_b, W): the plane's largest flux")
    ax.axvline(st.max_flux(width, m), color="k", ls="--", lw=1.0, label="Q_max")
    for label, colour, x, y in (
        ("plane", "#1f78b4", 1.0, 29.5),
        ("pile", "#33a02c", 400.0, 24.0),
        ("accelerating", "#e31a1c", 3.0, 33.3),
    ):
        ax.text(x, y, label, color=colour, fontsize=9)
    runs = []
    for q in (10.0, 20.0, 30.0, 35.0, 50.0, 200.0):
        scene = Scene().with_overrides(
            width=width, feed=q, incline=25, length=1000, bottom=12, initial="steady", t_end=2e5
        )
        result = simulate(scene)
        if result.status != "steady":
            raise SystemExit(f"incline run at Q* = {q} ended {result.status}: {result.notes}")
        kind = "pile" if result.nucleation is not None else "plane"
        runs.append((q, kind))
        ax.plot(q, 25.0, "o" if kind == "plane" else "s", ms=6, mfc="w" if kind == "plane" else "k", mec="k")
    ax.plot([], [], "o", mfc="w", mec="k", label="run ends a plane flow")
    ax.plot([], [], "s", mfc="k", mec="k", label="run nucleates a static layer")
    ax.set_xscale("log")
    ax.set_xlim(fluxes[0], fluxes[-1])
    ax.set_xlabel("feed Q_in*")
    ax.set_ylabel("incline θ_b (deg)")
    ax.set_title(f"Regimes of a fed incline, W* = {width:g} (closed forms) and runs at θ_b = 25°", fontsize=9)
    ax.legend(fontsize=7, loc="lower left", framealpha=0.85)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return runs


def main(out_dir=HERE):
    out_dir = Path(out_dir)
    expected = {"fed_heap": "steady", "fed_step": "steady", "fed_plane_to_pile": "steady"}
    titles = {
        "fed_heap": "Fed heap, W* = 57, Q* = 31.5 from 24°",
        "fed_step": "Step Q* 20 → 31.5 at t* = 2000, W* = 57",
        "fed_plane_to_pile": "Incline θ_b = 25°, ramp Q* 25 → 38, W* = 57",
    }
    paths = []
    for name, status in expected.items():
        result = _scenario(name).main()
        if result.status != status or result.mass_error > 1e-10:
            raise SystemExit(f"{name}: status {result.status}, mass error {result.mass_error:.2e}; expected {status}")
        path = out_dir / f"{name}.png"
        plot_timeseries(result, path, titles[name])
        paths.append(path)
    path = out_dir / "fed_regime_map.png"
    plot_regime_map(path)
    paths.append(path)
    return paths


if __name__ == "__main__":
    for p in main(*sys.argv[1:]):
        print(p)
