r"""Plots of one run, drawn from a :class:`~heaptransient.output.rundata.RunData` (stored or in memory).

Conventions of the paper: depth z* downward, velocities in √(gd), times in √(d/g).
Every title names the run and its scene (:func:`scene_label`: W*, Q* or θ, z_b* where
set); the events of the run — t_steady, t_arrest, t_accel, or the time an interrupted
run reached — are marked on the time axes (:func:`mark_events`); a reference curve is
drawn only where the theory gives one:

- :func:`profile_figure`: u(z) at stored times, coloured by t* on a sequential map
  (with its colour bar), the final state emphasised in black; the closed-form steady
  profile V(z) (eq. formulv3; §6.2 on a plane) and its yield depth where a steady
  state exists; above θ2 (no steady state) the unbalanced surface layer
  W(tan θ − μ2)/μw instead; an arrested profile (u = 0) drawn off the axis;
- :func:`timeseries_figure`: V_surf(t), q(t), h(t) against their closed-form values,
  the steady residual against ``run.steady_tol``; above θ2 the slowest asymptotic
  surface acceleration :math:`\cos\theta(\tan\theta-\mu_2)` (the bound of
  :func:`heaptransient.run.diagnostics.predicted_surface_acceleration`) instead of a
  steady value; θ(t) and H(t) where the surface moves (the fed heaps), θ(t) with
  the closed-form θ(Q) of the feed (:func:`heaptransient.theory.steady.angle_from_flux`);
- :func:`kymograph_figure`: u(z, t) as colour, with h(t) over it;
- a non-local run (``rheology=nonlocal``, u and the fluidity g): :func:`fluidity_profile_figure`
  as its profile plot — u(z) beside the local law's closed form V(z) on linear and on
  log-velocity axes (the creep tail below the static depth), and g(z) beside the local law's
  g_loc(μ(z), P) — the time series with the surface shear rate γ̇(0)(t), and the kymograph;
- a section run (``model=section``, u(y, z, t)): :func:`section_figure`, three panels of the
  last stored state — the cross-section u(y, z) over the whole channel (a half-channel run
  mirrored about y = W/2, :func:`full_channel`) with the flowing depth h(y) (velocity
  criterion) and the regularised yield surface |τ| = μs P of the final summary
  (:func:`draw_depth_lines`), V_surf(y) against the 1-D column's closed-form V_surf, and the
  profiles u(z) on the centre line (the y-column nearest it) and at the wall (the wall column)
  against the column's V(z) — and the time series (h against the closed form's depth by the
  same velocity criterion). The 1-D column has Coulomb walls: beside a no-slip section it is
  labelled as the smooth-wall column, for scale (:func:`column_label`).

:func:`plot_run` saves them as PNG. Nothing here runs a simulation.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from types import ModuleType

    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from heaptransient.output.rundata import RunData

DPI = 100
FIGURES = ("profile", "timeseries", "kymograph")
"""The plots of a run, each saved as ``<name>.png`` by :func:`plot_run`."""

EVENTS = (("t_steady", "steady", "C2"), ("t_arrest", "arrested", "C7"), ("t_accel", "accelerating", "C3"))
"""The summary's event times (key, what happened, colour), marked where they are set."""


def _pyplot() -> ModuleType:
    import sys

    import matplotlib

    if "matplotlib.pyplot" not in sys.modules:  # files only: no display needed
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


@contextmanager
def scenario_figure(
    out_dir: str | Path, filename: str, ncols: int = 1, figsize: tuple[float, float] = (10.0, 4.0), **kwargs: Any
) -> Iterator[tuple[Figure, Any, Path]]:
    """A scenario script's comparison figure: ``(figure, axes, path)`` to draw on; on leaving, saved to
    ``out_dir/filename`` (``out_dir`` made if missing) at 120 dpi and closed. ``kwargs`` go to ``subplots``."""
    plt = _pyplot()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(1, ncols, figsize=figsize, **kwargs)
    path = out / filename
    try:
        yield fig, axes, path
        fig.savefig(path, dpi=120)
    finally:
        plt.close(fig)


def _margins(
    width: float, height: float, left: float = 0.65, right: float = 0.15, top: float = 0.3, bottom: float = 0.5
) -> dict[str, float]:
    """Subplot margins in inches, fixed: tight_layout would draw every figure twice (a third of plot_run's time)."""
    return {"left": left / width, "right": 1 - right / width, "top": 1 - top / height, "bottom": bottom / height}


def _log_time(times: np.ndarray) -> bool:
    """Log time axis when the stored times span decades (the default geometric storage)."""
    positive = times[times > 0]
    return positive.size > 2 and positive[-1] / positive[0] > 100


def _finite(value: Any) -> float | None:
    """``value`` as a float if it is a finite number, else None (a stored closed form may hold null or "inf")."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


def has_steady_state(data: RunData) -> bool:
    """Whether the theory gives this run a steady state (and so closed-form references): not above θ2."""
    return data.closed_form.get("regime") != "accelerating"


def _depth_limit(data: RunData) -> float:
    h = [_finite(data.closed_form.get("yield_depth")) if has_steady_state(data) else None]
    h += [_finite(data.closed_form.get("h")), _finite(data.closed_form.get("accel_depth"))]
    h = [x for x in h if x is not None and x > 0]
    active = np.nonzero(np.max(np.abs(data.u), axis=0) > 1e-6 * max(1e-300, np.max(np.abs(data.u))))[0]
    deepest = data.z[active[-1]] if active.size else data.z[-1]
    return min(data.z[-1] * 1.02, 1.3 * max([deepest, *h])) if h or active.size else data.z[-1]


def scene_label(data: RunData) -> str:
    """What the run is: ``W* = 57, Q* = 31.5, θ = 25.00°`` (θ as reached), the feed, ``z_b* = …`` where set."""
    scene, summary = data.scene, data.summary
    width = scene.get("channel", {}).get("width")
    parts = ["no side walls" if width is None else f"W* = {width:g}"]
    feed = scene.get("feed")
    if feed:
        q_in = summary.get("feed", {}).get("q_in_final")
        parts.append(f"fed Q_in* = {feed['flux']:g}" + ("" if q_in in (None, feed["flux"]) else f" → {q_in:g}"))
        if feed.get("incline") is not None:
            parts.append(f"incline θ_b = {feed['incline']:g}°")
    else:
        drive = scene.get("drive", {})
        parts.append(f"Q* = {drive['flux']:g}" if drive.get("flux") is not None else f"angle {drive.get('angle'):g}°")
    theta = _finite(summary.get("theta_deg"))
    theta = _finite(data.closed_form.get("theta_deg")) if theta is None else theta
    if theta is not None:
        parts.append(f"θ = {theta:.2f}°")
    bottom = scene.get("bottom", {}).get("depth")
    if bottom is not None:
        parts.append(f"z_b* = {bottom:g}")
    return ", ".join(parts)


def _title(ax: Axes, data: RunData, what: str) -> None:
    ax.set_title(f"{data.name}: {what} ({data.status})\n{scene_label(data)}", fontsize=9)


def event_times(data: RunData) -> list[tuple[float, str, str]]:
    """``(t, label, colour)`` of the run's events: the status's time, or the time an interrupted run reached."""
    out = []
    for key, what, colour in EVENTS:
        when = _finite(data.summary.get(key))
        if when is not None:
            out.append((when, f"{what} at t* = {when:.4g}", colour))
    if data.status == "interrupted":
        out.append((float(data.times[-1]), f"interrupted at t* = {data.times[-1]:.4g}", "C1"))
    return out


def mark_events(ax: Axes, data: RunData, *, label: bool = True, log_t: bool = False) -> None:
    """Vertical lines at :func:`event_times` (a time 0 on a log axis at the first stored positive time)."""
    positive = data.times[data.times > 0]
    for when, text, colour in event_times(data):
        if log_t and when <= 0:
            when = float(positive[0]) if positive.size else when
        ax.axvline(when, color=colour, ls=":", lw=1.2, label=text if label else None)


def draw_profile(
    ax: Axes,
    z: np.ndarray,
    u: np.ndarray,
    *,
    closed_form: np.ndarray | None = None,
    h: Any = None,
    h_cf: Any = None,
    label: str = "simulation",
    color: str = "C0",
    lw: float = 2.0,
    reference: str = "closed form V(z) (steady)",
) -> None:
    """One velocity profile, depth downward, with the closed form (labelled ``reference``) and the yield depths marked."""
    ax.plot(u, z, color=color, lw=lw, label=label, zorder=3)
    if closed_form is not None:
        ax.plot(closed_form, z, "--", color="C3", lw=1.2, label=reference, zorder=4)
    h_cf, h = _finite(h_cf), _finite(h)  # a stored closed form holds "inf" for the yield depth of a plane
    if h_cf is not None and h_cf > 0:
        ax.axhline(h_cf, color="C3", ls=":", lw=1, label=f"closed-form yield depth h* = {h_cf:.4g}")
    if h is not None and h > 0:
        ax.axhline(h, color=color, ls="-.", lw=1, label=f"simulated yield depth h* = {h:.4g}")
    ax.set_xlabel("u*  (velocity / √(gd))")
    ax.set_ylabel("z*  (depth / d)")


def _snapshots(times: np.ndarray, n: int) -> np.ndarray:
    """Indices of about ``n`` stored times before the last, evenly spaced in log t (linear for uniform storage)."""
    if len(times) <= 2:
        return np.arange(len(times) - 1)
    log_t = _log_time(times)
    t0 = times[1] if log_t else times[0]
    targets = np.geomspace(t0, times[-1], n + 1) if log_t else np.linspace(t0, times[-1], n + 1)
    picks = np.unique([int(np.argmin(np.abs(times - x))) for x in targets[:-1]])
    return picks[picks < len(times) - 1]


def _draw_snapshots(fig: Figure, ax: Axes, data: RunData, values: np.ndarray, n_snapshots: int, *, bar: bool) -> None:
    """The profiles ``values`` at about ``n_snapshots`` earlier stored times, coloured by t* (with its colour bar if ``bar``)."""
    from matplotlib.colors import LogNorm, Normalize

    plt = _pyplot()
    times = data.times
    positive = times[times > 0]
    log_t = _log_time(times) and positive.size
    vmin = float(positive[0]) if log_t else float(times[0])
    vmax = float(times[-1]) if times[-1] > vmin else vmin + 1.0
    norm = LogNorm(vmin, vmax) if log_t else Normalize(vmin, vmax)
    cmap = plt.get_cmap("viridis")
    for i in _snapshots(times, n_snapshots):
        ax.plot(values[i], data.z, color=cmap(norm(max(times[i], vmin))), lw=1.0, zorder=2)
    if bar:
        mappable = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
        fig.colorbar(mappable, ax=ax, label="t* of the earlier profiles  (time / √(d/g))", pad=0.02)


def profile_figure(data: RunData, n_snapshots: int = 8) -> Figure:
    """u(z) at stored times and the closed form (module docstring); a non-local run's: :func:`fluidity_profile_figure`."""
    if data.g is not None:
        return fluidity_profile_figure(data, n_snapshots)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.6), gridspec_kw=_margins(6.0, 4.6, right=1.0, top=0.55))
    times = data.times
    _draw_snapshots(fig, ax, data, data.u, n_snapshots, bar=True)
    steady = has_steady_state(data)
    draw_profile(
        ax,
        data.z,
        data.u[-1],
        closed_form=data.closed_form_u if steady else None,
        h=data.diagnostics.get("h", [np.nan])[-1],
        h_cf=data.closed_form.get("yield_depth") if steady else None,
        label=f"final, t* = {times[-1]:.4g} ({data.status})",
        color="k",
        lw=2.2,
    )
    accel = _finite(data.closed_form.get("accel_depth")) or 0.0
    if not steady and accel > 0:
        ax.axhspan(0, accel, color="C3", alpha=0.12, lw=0, label=f"unbalanced layer W(tan θ − μ2)/μw = {accel:.4g}")
    umax = max(
        float(np.max(np.abs(data.u))), float(np.max(data.closed_form_u)) if data.closed_form_u is not None else 0
    )
    # an arrested profile (u = 0) is drawn a little right of the left edge, not on it
    ax.set_xlim(min(0.0, float(np.min(data.u))) - 0.04 * (umax or 1.0), 1.05 * (umax or 1.0))
    ax.set_ylim(_depth_limit(data), 0)
    _title(ax, data, "velocity profiles")
    ax.legend(fontsize=7, loc="lower right")
    return fig


def _fed_theta_reference(data: RunData) -> tuple[np.ndarray | None, float | None]:
    """The closed-form θ(Q) of a fed heap: along the feed Q_in(t) where it varies, and at its final value."""
    final = _finite(data.closed_form.get("theta_deg"))
    feed, scene = data.diagnostics.get("feed"), data.scene
    if feed is None or np.ptp(feed) == 0 or (scene.get("feed") or {}).get("incline") is not None:
        return None, final
    from heaptransient.config.scene import Scene
    from heaptransient.theory.steady import FluxAboveMaximum, angle_from_flux

    material, width = Scene.from_dict(scene).material, scene["channel"]["width"]
    # a step or a table feeds a few values; a ramp many: θ(Q) is smooth, 64 root solves (4 ms each) and
    # linear interpolation in Q draw it
    fluxes = np.unique(feed)
    if fluxes.size > 64:
        fluxes = np.linspace(fluxes[0], fluxes[-1], 64)
    angles = np.full(fluxes.size, math.nan)
    for k, q in enumerate(fluxes):
        try:
            angles[k] = math.degrees(math.atan(angle_from_flux(float(q), width, material))) if q > 0 else math.nan
        except FluxAboveMaximum:  # no steady angle carries it: the heap steepens past θ2
            pass
    return np.interp(feed, fluxes, angles), final


def _panels(data: RunData) -> list[tuple[str, str, float | None]]:
    """(key, axis label, reference value or None) of each time series, in order."""
    d, cf, steady = data.diagnostics, data.closed_form, has_steady_state(data)
    # a section's h is its flowing depth by the velocity criterion: the closed form's by the same criterion
    h_ref = (data.summary.get("closed_form") or {}).get("h_velocity") if data.y is not None else cf.get("yield_depth")
    panels = [
        ("v_surf", "V_surf*", _finite(cf.get("v_surf"))),
        ("q", "q*", _finite(cf.get("q")) if steady else None),
        ("h", "h*", _finite(h_ref) if steady else None),
    ]
    for key, label in (("theta", "θ (deg)"), ("surface", "H*")):  # moving surface (fed heaps)
        if key in d and np.ptp(d[key]) > 0:
            panels.append((key, label, None))
    if "surface_shear_rate" in d:  # a non-local run's: 0 in the local law (no reference line drawn)
        panels.append(("surface_shear_rate", "γ̇(0)*", None))
    panels.append(("residual", "steady residual", _finite(data.scene.get("run", {}).get("steady_tol"))))
    return panels


def timeseries_figure(data: RunData) -> Figure:
    plt = _pyplot()
    d, t = data.diagnostics, data.times
    panels = _panels(data)
    height = 1.35 * len(panels) + 1.1
    fig, axes = plt.subplots(
        len(panels),
        1,
        figsize=(5.6, height),
        sharex=True,
        gridspec_kw={**_margins(5.6, height, left=0.8, top=0.6), "hspace": 0.12},
    )
    log_t = _log_time(t)
    keep = t > 0 if log_t else np.ones_like(t, dtype=bool)
    for n, (ax, (key, label, ref)) in enumerate(zip(axes, panels)):
        ax.plot(t[keep], d[key][keep], color="C0", lw=1.5, label="simulation" if n == 0 else None)
        if ref is not None:
            if key == "residual":
                reference = "steady_tol"
            elif data.y is not None:
                reference = column_label(data)
            else:  # a non-local run's reference is the local law's closed form
                reference = "closed form" if data.g is None else "local law's closed form"
            ax.axhline(ref, color="C3", ls="--", lw=1, label=reference)
        if key == "v_surf" and not has_steady_state(data):
            _draw_acceleration_bound(ax, data, keep)
        if key == "theta":
            curve, final = _fed_theta_reference(data)
            if curve is not None:
                ax.plot(t[keep], curve[keep], color="C3", ls="--", lw=1, label="closed-form θ(Q_in(t))")
            elif final is not None:
                ax.axhline(final, color="C3", ls="--", lw=1, label="closed-form θ(Q_in)")
        if key == "residual":
            ax.set_yscale("log")
        mark_events(ax, data, label=n == 0, log_t=log_t)
        ax.set_ylabel(label, fontsize=9)
        if ax.get_legend_handles_labels()[0]:
            # away from where the curve ends ("best" searches every point: slow)
            rising = d[key][keep][-1] >= d[key][keep][0] and key != "residual"
            ax.legend(fontsize=7, loc="lower right" if rising else "upper right")
    if log_t:
        axes[-1].set_xscale("log")
    axes[-1].set_xlabel("t*  (time / √(d/g))")
    _title(axes[0], data, "time series")
    return fig


def _draw_acceleration_bound(ax: Axes, data: RunData, keep: np.ndarray) -> None:
    """Above θ2: the slope cos θ (tan θ − μ2), the surface's slowest asymptotic acceleration, from t_accel on."""
    theta = _finite(data.summary.get("theta_deg")) or _finite(data.closed_form.get("theta_deg"))
    mu_2 = data.scene.get("material", {}).get("mu_2")
    if theta is None or mu_2 is None:
        return
    rate = math.cos(math.radians(theta)) * (math.tan(math.radians(theta)) - mu_2)
    t, v = data.times, data.diagnostics["v_surf"]
    start = _finite(data.summary.get("t_accel")) or 0.0
    after = keep & (t >= start)
    if rate <= 0 or not after.any():
        return
    i = int(np.argmax(after))
    ax.plot(
        t[after], v[i] + rate * (t[after] - t[i]), color="C3", ls="--", lw=1, label="bound: slope cos θ (tan θ − μ2)"
    )


def kymograph_figure(data: RunData) -> Figure:
    plt = _pyplot()
    t, z = data.times, data.z
    log_t = _log_time(t)
    keep = t > 0 if log_t else np.ones_like(t, dtype=bool)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), gridspec_kw=_margins(6.4, 4.2, right=0.05, top=0.55))
    if keep.sum() >= 2:
        mesh = ax.pcolormesh(t[keep], z, data.u[keep].T, shading="nearest", cmap="viridis")
    else:  # a single stored time: one column of colour
        mesh = ax.pcolormesh([t[-1], t[-1] + 1.0], z, np.repeat(data.u[-1:].T, 2, axis=1), shading="nearest")
    fig.colorbar(mesh, ax=ax, label="u*  (velocity / √(gd))")
    if "h" in data.diagnostics:
        ax.plot(t[keep], data.diagnostics["h"][keep], color="w", lw=1.2, label="yield depth h*(t)")
    h_cf = _finite(data.closed_form.get("yield_depth")) if has_steady_state(data) else None
    if h_cf is not None and h_cf > 0:
        ax.axhline(h_cf, color="w", ls="--", lw=1, label="closed-form h*")
    mark_events(ax, data, log_t=log_t)
    ax.set_ylim(_depth_limit(data), 0)
    if log_t:
        ax.set_xscale("log")
    ax.set_xlabel("t*  (time / √(d/g))")
    ax.set_ylabel("z*  (depth / d)")
    _title(ax, data, "u(z, t)")
    ax.legend(fontsize=7, loc="lower left", framealpha=0.5)
    return fig


# ------------------------------------------------------------ a non-local run
def local_fluidity_profile(data: RunData) -> np.ndarray | None:
    r"""The local law's fluidity :math:`g_{loc}(\mu(z), P(z))` at the run's final angle, None without a steady state.

    In a steady column the stress ratio is fixed by the momentum balance alone, whatever the
    law: :math:`\mu(z) = \tan\theta - \mu_w z/W` (no walls: :math:`\tan\theta`), and
    :math:`P = \phi\cos\theta\,z`; :meth:`~heaptransient.theory.fluidity.FluidityLaw.local_fluidity`
    of them is what g would be without the non-local term (A → 0), the reference of g(z).
    """
    from heaptransient.config.scene import Scene
    from heaptransient.theory.fluidity import FluidityLaw, static_friction

    theta = _finite(data.summary.get("theta_deg"))
    if theta is None or not has_steady_state(data):
        return None
    scene = Scene.from_dict(data.scene)
    m, rh = scene.material, scene.rheology
    z = np.asarray(data.z, dtype=float)
    mu = static_friction(math.tan(math.radians(theta)), scene.width, m.mu_w, z)
    law = FluidityLaw.from_material(m, rh.a, rh.variant)
    with np.errstate(invalid="ignore"):
        g = law.local_fluidity(np.minimum(mu, m.mu_2), m.phi * math.cos(math.radians(theta)) * z)
    return np.where(np.isfinite(g), g, np.nan)


def fluidity_profile_figure(data: RunData, n_snapshots: int = 8) -> Figure:
    """The profiles of a non-local run (``rheology=nonlocal``), three panels sharing the depth axis.

    u(z) at stored times with the local law's closed form V(z) beside the final one; the same
    on a log-velocity axis, where the non-local creep tail below the static depth h shows
    (the local law's V(z) ends at its yield depth); and the fluidity g(z) at the same times
    with the local law's :func:`local_fluidity_profile`.
    """
    plt = _pyplot()
    width, height = 12.0, 4.8
    fig, (ax_u, ax_log, ax_g) = plt.subplots(
        1, 3, figsize=(width, height), sharey=True,
        gridspec_kw={**_margins(width, height, right=1.0, top=0.65), "wspace": 0.12},
    )  # fmt: skip
    steady = has_steady_state(data)
    final_label = f"non-local, final t* = {data.times[-1]:.4g} ({data.status})"
    h = data.diagnostics.get("h", [np.nan])[-1]
    h_cf = data.closed_form.get("yield_depth") if steady else None
    closed_form = data.closed_form_u if steady else None
    _draw_snapshots(fig, ax_u, data, data.u, n_snapshots, bar=False)
    draw_profile(
        ax_u, data.z, data.u[-1], closed_form=closed_form, h=h, h_cf=h_cf, label=final_label, color="k",
        reference="local law's closed form V(z) (steady)",
    )  # fmt: skip
    umax = max(float(np.max(np.abs(data.u))), float(np.max(closed_form)) if closed_form is not None else 0.0) or 1.0
    ax_u.set_xlim(min(0.0, float(np.min(data.u))) - 0.04 * umax, 1.05 * umax)
    ax_u.legend(fontsize=7, loc="lower right")
    _title(ax_u, data, "velocity")

    final = np.asarray(data.u[-1], dtype=float)
    positive = final[final > 0]
    floor = max(float(np.min(positive)), 1e-14 * umax) if positive.size else 1e-14 * umax
    ax_log.plot(np.where(final > 0, final, np.nan), data.z, color="k", lw=2.0, label="non-local u(z), final")
    if closed_form is not None:
        cf = np.asarray(closed_form, dtype=float)
        ax_log.plot(np.where(cf > 0, cf, np.nan), data.z, "--", color="C3", lw=1.2, label="local law V(z)")
    creep = _finite(data.summary.get("creep_length"))
    if _finite(h) is not None and h > 0:
        ax_log.axhline(h, color="k", ls="-.", lw=1, label=f"static depth h* = {h:.4g}")
    if creep is not None:
        ax_log.plot([], [], " ", label=f"creep length {creep:.3g} d, 5 d below h")
    ax_log.set_xscale("log")
    ax_log.set_xlim(0.5 * floor, 2.0 * umax)
    ax_log.set_xlabel("u*  (log scale: the creep tail)")
    ax_log.legend(fontsize=7, loc="upper left")

    g = np.asarray(data.g, dtype=float)
    _draw_snapshots(fig, ax_g, data, g, n_snapshots, bar=True)
    ax_g.plot(g[-1], data.z, color="k", lw=2.0, label="non-local g(z), final", zorder=3)
    g_loc = local_fluidity_profile(data)
    if g_loc is not None:
        ax_g.plot(g_loc, data.z, "--", color="C3", lw=1.2, label="local law g_loc(μ(z), P)", zorder=4)
    ax_g.set_xlim(0.0, 1.05 * max(float(np.max(g)), float(np.nanmax(g_loc)) if g_loc is not None else 0.0, 1e-300))
    ax_g.set_xlabel("g*  (fluidity / √(g/d))")
    ax_g.legend(fontsize=7, loc="lower right")
    ax_u.set_ylim(_depth_limit(data), 0)
    return fig


# ------------------------------------------------------------ a section run
def full_channel(data: RunData, index: int = -1, field: Any = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(y faces, y centres, u of stored state ``index``) across the whole channel: a half-channel run mirrored about y = W/2.

    ``field``: the stored fields to take instead of ``data.u`` (a non-local section's ``data.g``).
    """
    u = np.asarray((data.u if field is None else field)[index], dtype=float)
    y = np.asarray(data.y, dtype=float)
    faces = np.asarray(data.y_faces, dtype=float) if data.y_faces is not None else None
    width = data.scene.get("channel", {}).get("width")
    if not data.scene.get("numerics", {}).get("half", False) or width is None:
        return (faces if faces is not None else _faces_of(y)), y, u
    faces = faces if faces is not None else _faces_of(y)
    return (
        np.concatenate([faces, width - faces[-2::-1]]),
        np.concatenate([y, width - y[::-1]]),
        np.concatenate([u, u[::-1]]),
    )


def _faces_of(centres: np.ndarray) -> np.ndarray:
    """Cell faces halfway between the centres (the outer ones as far out as the inner): for drawing only."""
    mid = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])


def _mirror(values: list[float], data: RunData) -> np.ndarray:
    v = np.asarray(values, dtype=float)
    return np.concatenate([v, v[::-1]]) if data.scene.get("numerics", {}).get("half", False) else v


def column_label(data: RunData) -> str:
    """What the 1-D column's closed form beside a section is: the same walls, or (no-slip walls) only for scale."""
    if data.scene.get("channel", {}).get("wall") == "noslip":
        return "1-D column, smooth Coulomb walls (for scale)"
    return "1-D column (closed form)" if data.g is None else "1-D column, local μ(I) law (closed form)"


def draw_depth_lines(ax: Axes, data: RunData, across: dict[str, Any], y: np.ndarray, when: str = "") -> None:
    """The flowing depth h(y) (velocity criterion) and the regularised yield surface |τ| = μs P on a cross-section map."""
    if across.get("h"):
        ax.plot(y, _mirror(across["h"], data), color="w", lw=1.2, label=f"flowing depth h(y){when}")
    if across.get("h_yield"):
        nonlocal_law = data.g is not None  # the same criterion: the static depth, below which the layer creeps
        label = f"static depth μ = μs{when}" if nonlocal_law else f"yield surface |τ| = μs P{when} (regularised)"
        ax.plot(y, _mirror(across["h_yield"], data), color="w", lw=1.0, ls=":", label=label)
    if across.get("h") or across.get("h_yield"):
        ax.legend(fontsize=7, loc="lower right")


def section_figure(data: RunData) -> Figure:
    """The plot of a section run (module docstring): the cross-section, V_surf(y), the centre and wall profiles."""
    plt = _pyplot()
    rows = 3 if data.g is None else 4  # a non-local section: its fluidity's map too
    fig, axes = plt.subplots(rows, 1, figsize=(6.0, 3.0 * rows), gridspec_kw={"hspace": 0.45})
    ax_map, ax_v, ax_u = axes[0], axes[-2], axes[-1]
    y_faces, y, u = full_channel(data)
    z = np.asarray(data.z, dtype=float)
    z_faces = np.asarray(data.z_faces, dtype=float) if data.z_faces is not None else _faces_of(z)
    mesh = ax_map.pcolormesh(y_faces, z_faces, u.T, shading="flat", cmap="viridis")
    fig.colorbar(mesh, ax=ax_map, label="u*  (√(gd))")
    across: dict[str, Any] = data.summary.get("across") or {}
    draw_depth_lines(ax_map, data, across, y)
    ax_map.set_ylim(z_faces[-1], 0.0)
    ax_map.set_xlabel("y*  (across the channel, d)")
    ax_map.set_ylabel("z*  (depth, d)")
    _title(ax_map, data, "cross-section u(y, z), last state")
    if data.g is not None:
        draw_fluidity_map(fig, axes[1], data, y_faces, z_faces, across, y)
    v_column = data.closed_form.get("v_surf")
    if across.get("v_surf"):
        ax_v.plot(y, _mirror(across["v_surf"], data), color="C0", lw=1.5, marker=".", label="section V_surf(y)")
    if isinstance(v_column, (int, float)) and np.isfinite(v_column):
        ax_v.axhline(v_column, color="C3", ls="--", lw=1, label=column_label(data))
    ax_v.set_xlim(y_faces[0], y_faces[-1])
    ax_v.set_xlabel("y*")
    ax_v.set_ylabel("V_surf*")
    ax_v.legend(fontsize=7)
    stored_y = np.asarray(data.y, dtype=float)
    half = stored_y.size - 1 if data.scene.get("numerics", {}).get("half", False) else stored_y.size // 2
    final = np.asarray(data.u[-1], dtype=float)
    ax_u.plot(final[half], z, color="C0", lw=1.5, label=f"centre line (y* = {stored_y[half]:.3g})")
    ax_u.plot(final[0], z, color="C1", lw=1.5, label=f"wall (y* = {stored_y[0]:.3g})")
    if data.closed_form_u is not None:
        ax_u.plot(data.closed_form_u, z, color="C3", ls="--", lw=1, label=column_label(data))
    ax_u.set_ylim(z_faces[-1], 0.0)
    ax_u.set_xlabel("u*  (√(gd))")
    ax_u.set_ylabel("z*")
    ax_u.legend(fontsize=7, loc="lower right")
    return fig


def draw_fluidity_map(
    fig: Figure,
    ax: Axes,
    data: RunData,
    y_faces: np.ndarray,
    z_faces: np.ndarray,
    across: dict[str, Any],
    y: np.ndarray,
) -> None:
    """log10 of a non-local section's last fluidity g(y, z) (in √(g/d); γ̇ = μ g), with its depth lines.

    The fluidity falls by decades below the flowing layer (the creep tail): a log scale shows it; values
    at or below 1e-12 (the law's floor, or a collapsed g) are clipped there.
    """
    _, _, g = full_channel(data, field=data.g)
    log_g = np.log10(np.maximum(g, 1e-12))
    mesh = ax.pcolormesh(y_faces, z_faces, log_g.T, shading="flat", cmap="magma")
    fig.colorbar(mesh, ax=ax, label="log10 g*  (g* = g / √(g/d))")
    draw_depth_lines(ax, data, across, y)
    ax.set_ylim(z_faces[-1], 0.0)
    ax.set_xlabel("y*  (across the channel, d)")
    ax.set_ylabel("z*  (depth, d)")
    ax.set_title("fluidity log10 g(y, z), last state", fontsize=9)


MAKERS = {
    "profile": profile_figure,
    "timeseries": timeseries_figure,
    "kymograph": kymograph_figure,
    "section": section_figure,
}


SECTION_FIGURES = ("section", "timeseries")
"""The plots of a section run (``data.y`` set): :func:`section_figure` and the time series."""


def plot_run(data: RunData, out_dir: str | Path) -> list[Path]:
    """Save profile.png, timeseries.png and kymograph.png of ``data`` into ``out_dir``; returns the paths.

    A section run (u(y, z, t)) gets section.png and timeseries.png (:data:`SECTION_FIGURES`).
    """
    plt = _pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for name in FIGURES if data.y is None else SECTION_FIGURES:
        fig = MAKERS[name](data)
        path = out_dir / f"{name}.png"
        fig.savefig(path, dpi=DPI)
        plt.close(fig)
        paths.append(path)
    return paths
