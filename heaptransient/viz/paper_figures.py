r"""The paper's figures drawn from figure rows (:mod:`heaptransient.figures` runs the sweep and makes the rows).

A figure row is one steady run's flat summary (:func:`heaptransient.sweep.flat_summary`:
``width``, ``q``, ``h``, ``v_surf``, ``tan_theta``, ``regime``, ``bottom``, ``h_cf`` …)
plus its final profile ``z``, ``u``, the closed-form profile ``u_cf`` and the
fig. 8 samples ``i_samples``, ``mu_samples``. Each ``figN(rows, path, …)`` draws
one PNG at ``path`` over the closed-form curves of :mod:`heaptransient.theory`
(the equations are in each function's docstring) and returns ``path``. Nothing
here runs a simulation; matplotlib is imported at the first drawing (Agg backend).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from heaptransient.theory.rheology import friction
from heaptransient.theory.steady import f1, f2, f3, max_flux, velocity_profile
from heaptransient.viz.plotting import _pyplot

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from heaptransient.theory.protocols import Material

Row = Mapping[str, Any]
"""A figure row (module docstring)."""
PathT = TypeVar("PathT", str, Path)
"""The path a figure is saved at, returned as given."""

MARKERS = {19.0: "o", 57.0: "s", 142.0: "D", 283.0: "v", 570.0: "^"}  # the paper's symbols of the five widths
DPI = 100


def _save(fig: Figure, path: PathT) -> PathT:
    plt = _pyplot()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _finish(fig: Figure, ax: Axes, path: PathT, xlabel: str, ylabel: str, title: str, **legend: Any) -> PathT:
    """Label ``ax``, title it (10 pt), add its legend (7 pt, placed by ``legend``), lay out, save at ``path``, close."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, **legend)
    fig.tight_layout()
    return _save(fig, path)


def _even_in_depth(z: np.ndarray, zmax: float, n: int = 22) -> np.ndarray:
    """Indices of the cells nearest to n depths evenly spaced over [0, zmax] (the grid clusters at the surface)."""
    return np.unique([int(np.argmin(np.abs(z - x))) for x in np.linspace(z[0], zmax, n)])


def _by_width(rows: Sequence[Row]) -> dict[float, list[Row]]:
    """The rows grouped by their width, in the order of the rows."""
    out: dict[float, list[Row]] = {}
    for r in rows:
        out.setdefault(r["width"], []).append(r)
    return out


def fig8(rows: Sequence[Row], path: PathT, material: Material) -> PathT:
    r"""Fig. 8, the friction law: :math:`\mu(I) = \mu_s + (\mu_2 - \mu_s)/(I_0/I + 1)` with the (I, |τ|/P) samples of the rows."""
    plt = _pyplot()
    m = material
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    i = np.geomspace(1e-3, 5, 300)
    ax.plot(i, friction(i, m.mu_s, m.mu_2, m.i0), "k-", lw=1.5, label="μ(I) law")
    ax.axhline(m.mu_s, color="k", ls=":", lw=0.8)
    ax.axhline(m.mu_2, color="k", ls=":", lw=0.8)
    ax.text(0.5, m.mu_s - 0.014, "μs", fontsize=8)
    ax.text(3.5e-3, m.mu_2 - 0.018, "μ2", fontsize=8)
    for w, group in _by_width(rows).items():
        ii = np.concatenate([r["i_samples"] for r in group])
        mu = np.concatenate([r["mu_samples"] for r in group])
        ax.plot(ii, mu, MARKERS.get(w, "o"), mfc="none", ms=4, label=f"W* = {w:g}")
    ax.set_xscale("log")
    ax.set_ylim(m.mu_s - 0.025, m.mu_2 + 0.015)
    title = "fig. 8: friction law, from steady runs"
    return _finish(fig, ax, path, "I", "μ = |τ|/P", title, loc="lower right", bbox_to_anchor=(1.0, 0.06))


def fig10(rows: Sequence[Row], path: PathT, widths: Sequence[float], flux: float) -> PathT:
    """Fig. 10, the profiles V*(z*) at Q* = ``flux``: closed form (eq. formulv3) and simulation, one colour per width.

    ``widths`` orders the colours; the line styles are the paper's (19 dashed, 57 dotted, 283 solid).
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(4.6, 4.0))
    styles = {19.0: "--", 57.0: ":", 283.0: "-"}  # the paper's dashed, dotted, solid
    hmax = 0.0
    for r in sorted(rows, key=lambda r: r["width"]):
        w = r["width"]
        colour = f"C{widths.index(w)}"
        ax.plot(r["u_cf"], r["z"], styles[w], color=colour, lw=1.5, label=f"W* = {w:g}, closed form")
        k = _even_in_depth(r["z"], 1.1 * r["h_cf"])
        ax.plot(r["u"][k], r["z"][k], MARKERS[w], mfc="none", ms=4, color=colour, label="simulation")
        hmax = max(hmax, r["h_cf"])
    ax.set_ylim(1.15 * hmax, 0)
    ax.set_xlim(left=0)
    return _finish(fig, ax, path, "$V^*$", "$z^*$", f"fig. 10: profiles at Q* = {flux:g}", loc="lower right")


def _scaling_figure(
    rows: Sequence[Row],
    path: PathT,
    material: Material,
    ylabel: str,
    title: str,
    value: Callable[[Row], float],
    curve: Callable[[float], float],
    inset_loc: tuple[float, float, float, float] = (0.1, 0.55, 0.35, 0.35),
) -> PathT:
    r"""One of figs. 11–13: ``value(row)`` against :math:`X = Q^*/W^{*5/2}` over ``curve(X)`` up to :math:`X_{max}` (eq. Qmax).

    Log axes, with a lin-lin inset at ``inset_loc`` (axes fractions).
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 4.0))
    x_max = max_flux(1.0, material)
    x = np.geomspace(5e-8, x_max, 200)
    y = np.array([curve(xx) for xx in x])
    inset = ax.inset_axes(list(inset_loc))
    for axis in (ax, inset):
        axis.plot(x, y, "k-", lw=1.3, label="closed form (eq. scaling)")
    for w, group in _by_width(rows).items():
        xs = np.array([r["q"] / w**2.5 for r in group])
        ys = np.array([value(r) for r in group])
        for axis, ms in ((ax, 5), (inset, 3)):
            axis.plot(xs, ys, MARKERS.get(w, "o"), mfc="none", ms=ms, label=f"W* = {w:g}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    if "tan" in ylabel:  # less than a decade: plain numbers on the log axis
        from matplotlib.ticker import FormatStrFormatter, MultipleLocator

        ax.yaxis.set_major_locator(MultipleLocator(0.05))
        ax.yaxis.set_major_formatter(FormatStrFormatter("%.2f"))
        ax.yaxis.set_minor_formatter(FormatStrFormatter(""))
    xs_all = np.array([r["q"] / r["width"] ** 2.5 for r in rows])
    ys_all = np.array([value(r) for r in rows])
    inset.set_xlim(0, 1.1 * xs_all.max())
    inset.set_ylim(0.95 * ys_all.min() if "tan" in ylabel else 0, 1.1 * ys_all.max())
    inset.tick_params(labelsize=6)
    inset.set_title("lin-lin", fontsize=6, pad=2)
    return _finish(fig, ax, path, "$Q^*/W^{*5/2}$", ylabel, title, loc="lower right")


def fig11(rows: Sequence[Row], path: PathT, material: Material) -> PathT:
    r"""Fig. 11: :math:`\tan\theta` against X over :math:`f_1(X)` (eq. scaling)."""
    tan, curve = (lambda r: r["tan_theta"]), (lambda x: f1(x, material))
    return _scaling_figure(rows, path, material, "tan θ", "fig. 11: slope against scaled flux", tan, curve)


def fig12(rows: Sequence[Row], path: PathT, material: Material) -> PathT:
    r"""Fig. 12: :math:`V^*_{surf}/W^{*3/2}` against X over :math:`f_2(0, X)` (eq. scaling)."""
    v, curve = (lambda r: r["v_surf"] / r["width"] ** 1.5), (lambda x: float(f2(0.0, x, material)))
    return _scaling_figure(rows, path, material, "$V^*_{surf}/W^{*3/2}$", "fig. 12: surface velocity", v, curve)


def fig13(rows: Sequence[Row], path: PathT, material: Material) -> PathT:
    r"""Fig. 13: :math:`h^*/W^*` against X over :math:`f_3(X)` (eq. scaling)."""
    h, curve = (lambda r: r["h"] / r["width"]), (lambda x: f3(x, material))
    return _scaling_figure(rows, path, material, "$h^*/W^*$", "fig. 13: flowing thickness", h, curve)


def fig14(rows: Sequence[Row], path: PathT, material: Material) -> PathT:
    r"""Fig. 14: :math:`h^*/W^*` against :math:`\tan\theta` over the line :math:`(\tan\theta - \mu_s)/\mu_w` (eq. htheta)."""
    plt = _pyplot()
    m = material
    fig, ax = plt.subplots(figsize=(5.0, 3.8))
    tan = np.linspace(m.mu_s, max(r["tan_theta"] for r in rows) * 1.02, 50)
    ax.plot(tan, (tan - m.mu_s) / m.mu_w, "k-", lw=1.3, label="(tan θ − μs)/μw (eq. htheta)")
    for w, group in _by_width(rows).items():
        ax.plot(
            [r["tan_theta"] for r in group],
            [r["h"] / w for r in group],
            MARKERS.get(w, "o"),
            mfc="none",
            ms=5,
            label=f"W* = {w:g}",
        )
    ax.set_xlim(m.mu_s - 0.005, None)
    ax.set_ylim(bottom=0)
    return _finish(fig, ax, path, "tan θ", "h* / W*", "fig. 14: thickness against slope", loc="upper left")


def fig15(rows: Sequence[Row], path: PathT, material: Material, l0_over_d: float) -> PathT:
    r"""Fig. 15: the heap lines :math:`h/d = W^*(\tan\theta - \mu_s)/\mu_w` with the rows, and the plane's threshold.

    The threshold of a flow on an inclined plane (Forterre & Pouliquen 2003):
    :math:`h_{stop}/d = (L_0/d)(\mu_2 - \tan\theta)/(\tan\theta - \mu_s)`, :math:`L_0/d` = ``l0_over_d``.
    """
    plt = _pyplot()
    m = material
    fig, ax = plt.subplots(figsize=(6.8, 4.0))
    tan = np.linspace(m.mu_s + 1e-4, m.mu_2 - 1e-4, 400)
    h_stop = l0_over_d * (m.mu_2 - tan) / (tan - m.mu_s)
    ax.plot(tan, h_stop, "k--", lw=1.3, label=f"$h_{{stop}}/d$, $L_0/d$ = {l0_over_d:g}\n(inclined plane)")
    for i, (w, group) in enumerate(_by_width(rows).items()):
        ax.plot(tan, w * (tan - m.mu_s) / m.mu_w, "-", color=f"C{i}", lw=1)
        ax.plot(
            [r["tan_theta"] for r in group],
            [r["h"] for r in group],
            MARKERS.get(w, "o"),
            color=f"C{i}",
            mfc="none",
            ms=5,
            label=f"heap, W* = {w:g}",
        )
    ax.set_yscale("log")
    ax.set_xlim(m.mu_s - 0.005, 0.56)
    ax.set_ylim(0.5, 2000)
    title = "fig. 15: heap lines and the plane's h_stop"
    return _finish(fig, ax, path, "tan θ", "h / d", title, loc="upper left", bbox_to_anchor=(1.01, 1.0))


def fig16(rows: Sequence[Row], path: PathT, material: Material, angle: float, width: float) -> PathT:
    """Fig. 16 at θ = ``angle``, W* = ``width``: the three rows (no bottom, z_b > h, z_b < h) side by side.

    Each panel: the simulated and the closed-form profile; with a bottom, the semi-infinite
    pile's profile too (a plane flow is V(z) − V(z_b) of it, §6.2).
    """
    plt = _pyplot()
    m = material
    tan = math.tan(math.radians(angle))
    fig, axes = plt.subplots(1, 3, figsize=(8.0, 3.6), sharey=True)
    titles = ("(a) no bottom", "(b) z_b > h", "(c) z_b < h")
    depth = 1.3 * max(r["z"][-1] for r in rows)
    for ax, r, title in zip(axes, rows, titles):
        z_fine = np.linspace(0, depth, 300)
        pile = velocity_profile(z_fine, tan, width, m)
        if r["bottom"] is not None:
            ax.plot(pile, z_fine, "k--", lw=1, label="semi-infinite pile")
            ax.axhspan(r["bottom"], depth, color="0.85", hatch="//", ec="0.5", lw=0)
            ax.axhline(r["bottom"], color="k", lw=1.5)
        ax.plot(r["u_cf"], r["z"], "-", color="C0", lw=1.5, label="closed form")
        k = _even_in_depth(r["z"], r["z"][-1])
        ax.plot(r["u"][k], r["z"][k], "o", color="C1", mfc="none", ms=4, label="simulation")
        ax.set_title(f"{title}  ({r['regime']})", fontsize=9)
        ax.set_xlabel("V*")
        ax.set_xlim(left=0)
    axes[0].set_ylim(depth, 0)
    axes[0].set_ylabel("z*")
    axes[0].legend(fontsize=7, loc="lower right")
    axes[2].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"fig. 16: plane versus pile, θ = {angle:g}°, W* = {width:g}", fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


# ------------------------------------------------------- the non-local model (issue #15, docs/nonlocal.md)
def nonlocal_profiles(rows: Sequence[Row], path: PathT, title: str) -> PathT:
    """Steady profiles of several laws side by side: V*(z*) on linear axes and on a log-velocity axis.

    Each row: ``label``, ``z``, ``u`` (cell values) and optionally ``u_cf`` (the local closed form at
    the same depths, drawn dashed). The log axis shows what the linear one hides: the local law's
    static zone (u = 0 below h; a regularised run creeps at its floor) against the non-local creep tail.
    """
    plt = _pyplot()
    fig, (lin, log) = plt.subplots(1, 2, figsize=(8.0, 4.0), sharey=True)
    depth = max(float(r["z"][-1]) for r in rows)
    cf_label: str | None = "local closed form"
    for i, r in enumerate(rows):
        z, u = np.asarray(r["z"]), np.asarray(r["u"])
        for ax in (lin, log):
            ax.plot(u, z, "-", color=f"C{i}", lw=1.5, label=r["label"])
        if r.get("u_cf") is not None:
            u_cf = np.asarray(r["u_cf"], dtype=float)
            lin.plot(u_cf, z, "k--", lw=0.8, label=cf_label)
            log.plot(np.where(u_cf > 0, u_cf, np.nan), z, "k--", lw=0.8)  # 0 below h: off the log axis
            cf_label = None
    lin.set_xlim(left=0)
    lin.set_xlabel("V*")
    log.set_xscale("log")
    top = max(float(np.max(r["u"])) for r in rows)
    log.set_xlim(1e-12 * top, 2 * top)
    log.set_xlabel("V* (log)")
    lin.set_ylim(depth, 0)
    lin.set_ylabel("z*")
    lin.legend(fontsize=7, loc="lower right")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, path)


def nonlocal_hstop(
    curves: Mapping[str, tuple[np.ndarray, np.ndarray]], points: Sequence[Row], path: PathT, material: Material
) -> PathT:
    r"""h_stop(θ) on an incline: the model's curves, the Forterre–Pouliquen fit and transient runs.

    ``curves``: label → (θ in degrees, h_stop/d), drawn as lines (the model's
    :math:`c\pi A/\sqrt{\tan\theta-\mu_s}` and the fit :math:`1.65(\mu_2-\tan\theta)/(\tan\theta-\mu_s)`).
    ``points``: rows with ``theta_deg``, ``h`` and ``status`` of transient runs: filled where the
    layer flowed, open where it arrested.
    """
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.0, 4.0))
    for i, (label, (theta, h)) in enumerate(curves.items()):
        ax.plot(
            theta, h, "--" if "fit" in label else "-", color="k" if "fit" in label else f"C{i}", lw=1.3, label=label
        )
    for status, style in (("steady", {"mfc": "C3"}), ("arrested", {"mfc": "none"})):
        sel = [p for p in points if p["status"] == status]
        if sel:
            ax.plot(
                [p["theta_deg"] for p in sel], [p["h"] for p in sel], "o", color="C3", ms=5,
                label=f"transient run: {'flows' if status == 'steady' else 'arrests'}", **style,
            )  # fmt: skip
    ax.set_yscale("log")
    ax.set_xlim(math.degrees(math.atan(material.mu_s)), 30.0)
    ax.set_ylim(0.5, 100)
    return _finish(
        fig, ax, path, "θ (°)", "h_stop / d", "h_stop(θ) on an incline: the non-local model and the measured fit"
    )


def nonlocal_threshold(rows: Sequence[Row], path: PathT, material: Material, l0_over_d: float) -> PathT:
    r"""The heap's threshold in the (tan θ, h) plane (the paper's fig. scalinghc) with the model's h_c(W).

    Rows per width: ``width``, ``tan_theta_airy``, ``h_c_airy`` and, where measured, ``tan_theta_run``,
    ``h_c_run`` (the transient threshold). Drawn over the heap lines h = W(tan θ − μs)/μw and the
    measured stopping line :math:`(L_0/d)(\mu_2-\tan\theta)/(\tan\theta-\mu_s)` on which the paper finds
    the threshold states.
    """
    plt = _pyplot()
    m = material
    fig, ax = plt.subplots(figsize=(6.8, 4.0))
    x = np.geomspace(1e-3, 0.15, 600)  # tan θ − μs
    ax.plot(x, l0_over_d * (m.mu_2 - m.mu_s - x) / x, "k--", lw=1.3, label="measured $h_{stop}$ (plane)")
    for i, r in enumerate(rows):
        w = float(r["width"])
        ax.plot(x, w * x / m.mu_w, "-", color=f"C{i}", lw=0.8)
        ax.plot(r["tan_theta_airy"] - m.mu_s, r["h_c_airy"], MARKERS.get(w, "o"), color=f"C{i}", mfc="none", ms=7)
        if r.get("h_c_run") is not None:
            ax.plot(
                r["tan_theta_run"] - m.mu_s,
                r["h_c_run"],
                MARKERS.get(w, "o"),
                color=f"C{i}",
                ms=3.5,
                label=f"W* = {w:g}",
            )
    ax.plot([], [], "ko", mfc="none", ms=7, label="model h_c: Airy (open)")
    ax.plot([], [], "ko", ms=3.5, label="model h_c: transient runs (filled)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(1e-3, 0.15)
    ax.set_ylim(1, 100)
    return _finish(
        fig, ax, path, "tan θ − μs", "h / d", "the heap's flow threshold: model against the h_stop line",
        loc="upper left", bbox_to_anchor=(1.01, 1.0),
    )  # fmt: skip
