"""Plots of one run, drawn from a :class:`~heaptransient.output.rundata.RunData` (stored or in memory).

Conventions of the paper: depth z* downward, velocities in √(gd), times in √(d/g).

- :func:`profile_figure`: u(z) at a few stored times and at the end, the closed-form
  steady profile V(z) (eq. formulv3; §6.2 on a plane), the simulated and the
  closed-form yield depth h;
- :func:`timeseries_figure`: V_surf(t), q(t), h(t) against their closed-form values,
  and the steady residual against ``run.steady_tol`` (θ(t) and H(t) are added
  when a run stores them and they move: the fed heaps);
- :func:`kymograph_figure`: u(z, t) as colour, with h(t) drawn over it.

:func:`plot_run` saves all three as PNG. Nothing here runs a simulation.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

DPI = 100


def _pyplot():
    import sys

    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:  # files only: no display needed
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _margins(width, height, left=0.65, right=0.15, top=0.3, bottom=0.5):
    """Subplot margins in inches, fixed: tight_layout would draw every figure twice (a third of plot_run's time)."""
    return {"left": left / width, "right": 1 - right / width, "top": 1 - top / height, "bottom": bottom / height}


def _log_time(times):
    """Log time axis when the stored times span decades (the default geometric storage)."""
    positive = times[times > 0]
    return positive.size > 2 and positive[-1] / positive[0] > 100


def _depth_limit(data):
    h = [data.closed_form.get("yield_depth"), data.closed_form.get("h")]
    h = [x for x in h if x is not None and np.isfinite(x) and x > 0]
    active = np.nonzero(np.max(np.abs(data.u), axis=0) > 1e-6 * max(1e-300, np.max(np.abs(data.u))))[0]
    deepest = data.z[active[-1]] if active.size else data.z[-1]
    return min(data.z[-1] * 1.02, 1.3 * max([deepest, *h])) if h or active.size else data.z[-1]


def draw_profile(ax, z, u, *, closed_form=None, h=None, h_cf=None, label="simulation", color="C0"):
    """One velocity profile, depth downward, with the closed form and the yield depths marked."""
    ax.plot(u, z, color=color, lw=2, label=label)
    if closed_form is not None:
        ax.plot(closed_form, z, "k--", lw=1.2, label="closed form (steady)")
    if h_cf is not None and np.isfinite(h_cf) and h_cf > 0:
        ax.axhline(h_cf, color="k", ls=":", lw=1, label=f"closed-form h* = {h_cf:.4g}")
    if h is not None and np.isfinite(h) and h > 0:
        ax.axhline(h, color=color, ls="-.", lw=1, label=f"yield depth h* = {h:.4g}")
    ax.set_xlabel("u*  (velocity / √(gd))")
    ax.set_ylabel("z*  (depth / d)")


def profile_figure(data, n_snapshots=5):
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 4.2), gridspec_kw=_margins(5.2, 4.2))
    times = data.times
    picks = []
    if len(times) > 2:  # snapshots evenly spaced in log t (linear t for uniform storage)
        t0 = times[1] if _log_time(times) else times[0]
        targets = (
            np.geomspace(t0, times[-1], n_snapshots)
            if _log_time(times)
            else np.linspace(t0, times[-1], n_snapshots + 1)[1:]
        )
        picks = np.unique([int(np.argmin(np.abs(times - x))) for x in targets])
    cmap = plt.get_cmap("Blues")
    for j, i in enumerate(picks[:-1]):
        ax.plot(
            data.u[i], data.z, color=cmap(0.3 + 0.5 * j / max(1, len(picks) - 1)), lw=1, label=f"t* = {times[i]:.3g}"
        )
    h = data.diagnostics.get("h", [np.nan])[-1]
    h_cf = data.closed_form.get("yield_depth")
    draw_profile(
        ax,
        data.z,
        data.u[-1],
        closed_form=data.closed_form_u,
        h=h,
        h_cf=h_cf,
        label=f"t* = {times[-1]:.4g} ({data.status})",
    )
    accel = data.closed_form.get("accel_depth") or 0.0
    if np.isfinite(accel) and accel > 0:
        ax.axhspan(0, accel, color="C3", alpha=0.12, lw=0, label=f"unbalanced layer W(tan θ − μ2)/μw = {accel:.4g}")
    ax.set_ylim(_depth_limit(data), 0)
    ax.set_xlim(left=min(0.0, float(np.min(data.u))))
    ax.set_title(f"{data.name}: velocity profile", fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    return fig


def timeseries_figure(data):
    plt = _pyplot()
    d, t = data.diagnostics, data.times
    cf = data.closed_form
    panels = [("v_surf", "V_surf*", cf.get("v_surf")), ("q", "q*", cf.get("q")), ("h", "h*", cf.get("yield_depth"))]
    for key, label in (("theta", "θ (deg)"), ("surface", "H*")):  # moving surface (fed heaps)
        if key in d and np.ptp(d[key]) > 0:
            panels.append((key, label, None))
    panels.append(("residual", "steady residual", data.scene.get("run", {}).get("steady_tol")))
    height = 1.35 * len(panels) + 0.8
    fig, axes = plt.subplots(
        len(panels),
        1,
        figsize=(5.2, height),
        sharex=True,
        gridspec_kw={**_margins(5.2, height, left=0.8), "hspace": 0.12},
    )
    log_t = _log_time(t)
    keep = t > 0 if log_t else np.ones_like(t, dtype=bool)
    for ax, (key, label, ref) in zip(axes, panels):
        ax.plot(t[keep], d[key][keep], color="C0", lw=1.5)
        if ref is not None and np.isfinite(ref):
            ax.axhline(ref, color="k", ls="--", lw=1, label="closed form" if key != "residual" else "steady_tol")
            # away from where the curve ends ("best" searches every point: slow)
            rising = d[key][keep][-1] >= d[key][keep][0] and key != "residual"
            ax.legend(fontsize=7, loc="lower right" if rising else "upper right")
        if key == "residual":
            ax.set_yscale("log")
        ax.set_ylabel(label, fontsize=9)
    if log_t:
        axes[-1].set_xscale("log")
    axes[-1].set_xlabel("t*  (time / √(d/g))")
    axes[0].set_title(f"{data.name}: time series ({data.status})", fontsize=10)
    return fig


def kymograph_figure(data):
    plt = _pyplot()
    t, z = data.times, data.z
    log_t = _log_time(t)
    keep = t > 0 if log_t else np.ones_like(t, dtype=bool)
    fig, ax = plt.subplots(figsize=(6.0, 3.8), gridspec_kw=_margins(6.0, 3.8, right=0.05))
    mesh = ax.pcolormesh(t[keep], z, data.u[keep].T, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="u*")
    if "h" in data.diagnostics:
        ax.plot(t[keep], data.diagnostics["h"][keep], color="w", lw=1.2, label="yield depth h*(t)")
    h_cf = data.closed_form.get("yield_depth")
    if h_cf is not None and np.isfinite(h_cf) and h_cf > 0:
        ax.axhline(h_cf, color="w", ls="--", lw=1, label="closed-form h*")
    ax.set_ylim(_depth_limit(data), 0)
    if log_t:
        ax.set_xscale("log")
    ax.set_xlabel("t*")
    ax.set_ylabel("z*")
    ax.set_title(f"{data.name}: u(z, t)", fontsize=10)
    ax.legend(fontsize=7, loc="lower left", framealpha=0.5)
    return fig


def plot_run(data, out_dir):
    """Save profile.png, timeseries.png and kymograph.png of ``data`` into ``out_dir``; returns the paths."""
    plt = _pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, make in (("profile", profile_figure), ("timeseries", timeseries_figure), ("kymograph", kymograph_figure)):
        fig = make(data)
        path = out_dir / f"{name}.png"
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
        paths.append(path)
    return paths
