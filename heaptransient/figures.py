r"""The paper's figures, regenerated from transient simulations (``heaptransient figures``).

Every simulated point comes from a run started from rest that reached steady
state (status ``steady``; a run that did not is an error), and is drawn over the
paper's closed-form curves (:mod:`heaptransient.theory.steady`):

fig. 8
    the μ(I) law. Simulated points are :math:`(I, |\tau|/P)` on the faces of the
    steady runs: :math:`I = |\partial_z u|/\sqrt P` from the simulated profile, and
    τ the stress that the momentum balance requires there,
    :math:`\tau(z) = -\int_0^z (\phi\sin\theta - 2\mu_w P/W\,\mathrm{sgn}\,u)\,dz'`.
    The two agree with μ(I) only if the run really is steady.
fig. 10
    the profiles V*(z*) for Q* = 31.5 at W* = 19, 57, 283 (eq. formulv3).
figs. 11–13
    :math:`\tan\theta`, :math:`V^*_{surf}/W^{*3/2}` and :math:`h^*/W^*` against
    :math:`X = Q^*/W^{*5/2}` for the five widths at :data:`PAPER_FLUXES`: the
    scaling functions f1, f2(0, ·), f3 (eq. scaling), log axes with a lin-lin inset.
fig. 14
    :math:`h^*/W^*` against :math:`\tan\theta`: the line :math:`(\tan\theta - \mu_s)/\mu_w` (eq. htheta).
fig. 15
    the heap lines :math:`h/d = W^*(\tan\theta - \mu_s)/\mu_w` of the five widths with
    the simulated points, and the plane's flow threshold (Forterre & Pouliquen 2003)
    :math:`h_{stop}/d = (L_0/d)(\mu_2 - \tan\theta)/(\tan\theta - \mu_s)`, :math:`L_0/d = 1.65`.
fig. 16
    θ = 25°, W* = 57: no bottom, a bottom below the yield depth (z_b > h), a bottom
    above it (z_b < h, a plane flow: V(z) − V(z_b), §6.2).

The drawing is in :mod:`heaptransient.viz.paper_figures` (the only part that imports
matplotlib); this module holds the plan (the scenes), the runs, the figure rows and the checks.

Floor: each simulated point of figs. 11–14 lies within :data:`TOLERANCE` (relative)
of the closed-form curve at the simulated abscissa; :func:`check_scaling_points`
asserts it. The runs go through :func:`heaptransient.sweep.run_sweep`.

Nothing is lost: the output directory is checked before the first run (writable;
a non-empty one is refused unless ``overwrite``), every finished run's row is
stored at once in ``DIR/progress.jsonl`` (:class:`heaptransient.sweep.RunLog`),
and ``resume=True`` (``heaptransient figures --resume``) reuses those rows and
runs only the others. The file is removed once the figures are written.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from heaptransient.config.scene import Scene
from heaptransient.viz import paper_figures as draw

from .sweep import RunLog, RunsInterrupted, flat_summary, run_sweep

if TYPE_CHECKING:
    from heaptransient.column.model import HeapFlowPDE
    from heaptransient.run.result import Result
    from heaptransient.theory.protocols import Material

PAPER_WIDTHS = (19.0, 57.0, 142.0, 283.0, 570.0)
"""Channel widths W* of the experiment (§2.1)."""

PAPER_FLUXES = (1.0, 2.0, 4.0, 8.0, 16.0, 31.5, 63.0, 89.0)
r"""Fluxes Q* per width: 1–89, the span of the experiment's flow rates (its figures quote Q* = 16.5, 31.5, 89)."""

FIG10_WIDTHS = (19.0, 57.0, 283.0)
FIG10_FLUX = 31.5
FIG16_ANGLE, FIG16_WIDTH = 25.0, 57.0
FIG16_BOTTOMS = (None, 35.0, 15.0)  # h(25°, W* = 57) = 26.2: no bottom, z_b > h, z_b < h
L0_OVER_D = 1.65
TOLERANCE = 1e-3


class FigureCheckError(RuntimeError):
    """A simulated point is farther from the closed form than :data:`TOLERANCE`, or a run was not steady."""


# ----------------------------------------------------------------- the runs
def scaling_scenes() -> list[Scene]:
    """The five widths at :data:`PAPER_FLUXES`, from rest (figs. 8, 10–15)."""
    return [Scene(name=f"W{w:g}-Q{q:g}").with_overrides(width=w, flux=q) for w in PAPER_WIDTHS for q in PAPER_FLUXES]


def transition_scenes() -> list[Scene]:
    """Fig. 16: θ = 25°, W* = 57 with no bottom, z_b > h and z_b < h."""
    names = ("no-bottom", "bottom-below-h", "bottom-above-h")
    return [
        Scene(name=f"fig16-{n}").with_overrides(width=FIG16_WIDTH, angle=FIG16_ANGLE, bottom=b)
        for n, b in zip(names, FIG16_BOTTOMS)
    ]


def figure_row(scene: Scene, samples: int = 14) -> dict[str, Any]:
    """Simulate ``scene``; its summary row plus the final profile, the closed form and μ(I) samples."""
    from heaptransient.run.simulation import simulate

    return row_from_result(simulate(scene), samples)


def row_from_result(result: Result, samples: int = 14) -> dict[str, Any]:
    """The figure row of a finished run (see :func:`figure_row`)."""
    scene = result.scene
    row = flat_summary(result.summary(), scene)
    eq, u = result.pde, result.u[-1]
    row["z"], row["u"] = result.z, u
    row["u_cf"] = eq.closed_form() if eq.steady.regime in ("pile", "plane") else None
    row["i_samples"], row["mu_samples"] = _mu_samples(eq, u, row["h"], samples)
    return row


def _mu_samples(eq: HeapFlowPDE, u: np.ndarray, h: float, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """(I, |τ_balance|/P) on faces of the flowing layer, ``samples`` of them spread evenly in log I."""
    gamma, _, _ = eq.stress.face_stress(u, derivative=False)
    pressure = eq.stress.pressure
    other = np.zeros_like(u)
    for effect in eq.effects:
        if effect is not eq.stress:
            effect.add(u, 0.0, other)
    tau_balance = -np.cumsum(other)  # τ on faces 1..N: Σ_{i≤j} (τ_{i+1} − τ_i) = −Σ_{i≤j} F_other
    inertial = np.abs(gamma) / np.sqrt(pressure)
    faces = eq.grid.faces[1:]
    ok = np.nonzero((faces < 0.95 * h) & (inertial > 1e-3))[0]
    if ok.size == 0:
        return np.array([]), np.array([])
    targets = np.geomspace(inertial[ok].min(), inertial[ok].max(), samples)
    pick = np.unique([ok[np.argmin(np.abs(np.log(inertial[ok]) - math.log(x)))] for x in targets])
    return inertial[pick], np.abs(tau_balance[pick]) / pressure[pick]


# ------------------------------------------------------------------ checks
def scaling_deviations(row: Mapping[str, Any], material: Material) -> dict[str, float]:
    """Relative distance of one run's points on figs. 11–14 to the closed-form curves at X = q*/W*^{5/2}."""
    from heaptransient.theory.steady import f1, f2, f3

    w = row["width"]
    x = row["q"] / w**2.5
    return {
        "fig11_tan_theta": row["tan_theta"] / f1(x, material) - 1.0,
        "fig12_v_surf": (row["v_surf"] / w**1.5) / float(f2(0.0, x, material)) - 1.0,
        "fig13_h": (row["h"] / w) / f3(x, material) - 1.0,
        "fig14_h_vs_tan": (row["h"] / w) / ((row["tan_theta"] - material.mu_s) / material.mu_w) - 1.0,
    }


def check_steady(rows: Sequence[Mapping[str, Any]]) -> None:
    """Raise :class:`FigureCheckError` naming every run of ``rows`` that did not reach steady state."""
    bad = [
        f"{r['scene']} ({r['status']}{': ' + r['error'] if r.get('error') else ''})"
        for r in rows
        if r["status"] != "steady"
    ]
    if bad:
        raise FigureCheckError(f"figure runs that did not reach steady state: {', '.join(bad)}")


def check_scaling_points(
    rows: Sequence[Mapping[str, Any]], material: Material | None = None, tolerance: float = TOLERANCE
) -> dict[str, float]:
    """Largest |relative deviation| per figure; raises :class:`FigureCheckError` above ``tolerance``."""
    material = material or Scene().material
    check_steady(rows)
    worst: dict[str, float] = {}
    for row in rows:
        for key, dev in scaling_deviations(row, material).items():
            if abs(dev) > tolerance:
                raise FigureCheckError(
                    f"{key}: run {row['scene']} lies {dev:+.3e} (relative) from the closed form, beyond {tolerance:g}"
                )
            worst[key] = max(worst.get(key, 0.0), abs(dev))
    return worst


def mu_deviation(rows: Sequence[Mapping[str, Any]], material: Material | None = None) -> float:
    """Largest |μ_balance/μ(I) − 1| over the fig. 8 samples."""
    from heaptransient.theory.rheology import friction

    m = material or Scene().material
    devs = [
        np.max(np.abs(r["mu_samples"] / friction(r["i_samples"], m.mu_s, m.mu_2, m.i0) - 1.0))
        for r in rows
        if len(r["i_samples"])
    ]
    return float(max(devs)) if devs else math.nan


# ------------------------------------------------------------------ driver
ARRAY_KEYS = ("z", "u", "u_cf", "i_samples", "mu_samples")
"""The entries of a figure row that are arrays (stored as lists in the run log)."""


def _from_log(row: dict) -> dict:
    """A figure row as read back from the run log: its arrays as numpy arrays again."""
    return {k: (np.asarray(v, dtype=float) if k in ARRAY_KEYS and v is not None else v) for k, v in row.items()}


def collect_rows(scenes: list[Scene], log: RunLog, *, scheduler: Any = None, workers: int | None = None) -> list[dict]:
    """The figure rows of ``scenes`` in their order: those stored in ``log``, the others run now.

    Each finished run is stored in ``log`` at once, and every row used is the one
    read back from it, so that a call continued with ``resume`` draws exactly what an
    uninterrupted one draws. A failed run is not stored (a later ``resume`` runs it
    again: the figures cannot be made without it); a run stopped by Ctrl-C raises
    :class:`~heaptransient.sweep.RunsInterrupted`.
    """
    rows = {s.name: _from_log(log.records[s.name]) for s in scenes if s.name in log.records}
    todo = [s for s in scenes if s.name not in rows]
    log.open()  # the directory and the file exist before the first run

    def store(index: int, row: dict) -> None:
        name = todo[index].name
        rows[name] = row if row["status"] == "failed" else _from_log(log.append(name, row))

    try:
        run_sweep(todo, figure_row, scheduler=scheduler, workers=workers, on_row=store)
    except KeyboardInterrupt:
        log.close()
        stored = sum(s.name in log.records for s in scenes)
        raise RunsInterrupted("figures", log.path, stored, len(scenes)) from None
    log.close()
    return [rows[s.name] for s in scenes]


def draw_figures(
    out: Path, scaling_rows: list[dict], fig10_rows: list[dict], transition_rows: list[dict], material: Material
) -> list[Path]:
    """Draw every figure from the rows into ``out`` (existing PNGs of the same names are replaced).

    The drawing is :mod:`heaptransient.viz.paper_figures`; this says which rows and settings go into which file.
    """
    return [
        draw.fig8(scaling_rows, out / "fig08_mu_of_I.png", material),
        draw.fig10(fig10_rows, out / "fig10_profiles.png", FIG10_WIDTHS, FIG10_FLUX),
        draw.fig11(scaling_rows, out / "fig11_tan_theta.png", material),
        draw.fig12(scaling_rows, out / "fig12_surface_velocity.png", material),
        draw.fig13(scaling_rows, out / "fig13_thickness.png", material),
        draw.fig14(scaling_rows, out / "fig14_thickness_vs_slope.png", material),
        draw.fig15(scaling_rows, out / "fig15_hstop.png", material, L0_OVER_D),
        draw.fig16(transition_rows, out / "fig16_plane_vs_pile.png", material, FIG16_ANGLE, FIG16_WIDTH),
    ]


def fig10(rows: list[dict], path: Path) -> Path:
    """The fig. 10 panel (profiles at Q* = 31.5 across the widths) of ``rows`` into ``path``: what scenario scripts draw."""
    return draw.fig10(rows, path, FIG10_WIDTHS, FIG10_FLUX)


def fig16(rows: list[dict], path: Path, material: Material | None = None) -> Path:
    """The fig. 16 panel (plane versus pile) of ``rows`` into ``path``: what scenario scripts draw."""
    from heaptransient.config.scene import Material

    return draw.fig16(rows, path, material or Material(), FIG16_ANGLE, FIG16_WIDTH)


def make_figures(
    out_dir: str | Path = "figures",
    *,
    scheduler: Any = None,
    workers: int | None = None,
    overwrite: bool = False,
    resume: bool = False,
) -> dict:
    """Run the figure sweep and write every figure into ``out_dir``; returns a report dict.

    The report holds the PNG paths, the largest relative deviation per figure
    (figs. 11–14 are asserted below :data:`TOLERANCE`), the number of runs and the wall time.

    ``out_dir`` is checked before any run: it must be writable, and one that holds files
    is refused unless ``overwrite`` (its figures are replaced; other files are left alone)
    or ``resume`` (it holds the ``progress.jsonl`` of an interrupted call: its runs are
    reused, the others run; the message of the refusal says when). Raises
    :class:`~heaptransient.errors.InputError` for those, :class:`FigureCheckError` if a
    point is off the closed form, :class:`~heaptransient.sweep.RunsInterrupted` on Ctrl-C.
    """
    start = time.perf_counter()
    material = Scene().material
    scaling, transition = scaling_scenes(), transition_scenes()
    out = Path(out_dir)
    # the stored rows depend only on the scenes: their names are the settings a resumed call must match
    log = RunLog.prepare(
        out,
        {"format": 1, "scenes": [s.name for s in [*scaling, *transition]]},
        overwrite=overwrite,
        resume=resume,
        command="heaptransient figures",
    )
    rows = collect_rows([*scaling, *transition], log, scheduler=scheduler, workers=workers)
    scaling_rows, transition_rows = rows[: len(scaling)], rows[len(scaling) :]
    worst = check_scaling_points(scaling_rows, material)
    check_steady(transition_rows)
    sweep_time = time.perf_counter() - start
    fig10_rows = [r for r in scaling_rows if r["width"] in FIG10_WIDTHS and r["flux_in"] == FIG10_FLUX]
    try:
        paths = draw_figures(out, scaling_rows, fig10_rows, transition_rows, material)
    except KeyboardInterrupt:  # every run is stored: --resume only draws
        raise RunsInterrupted("figures", log.path, len(rows), len(rows)) from None
    profile_err = max(r["err_profile"] for r in [*fig10_rows, *transition_rows])
    log.finish()  # the figures are written: the stored runs are not needed any more
    return {
        "paths": [str(p) for p in paths],
        "runs": len(rows),
        "max_deviation": worst,
        "fig8_mu_deviation": mu_deviation(scaling_rows, material),
        "fig10_fig16_profile_error": profile_err,
        "sweep_seconds": sweep_time,
        "seconds": time.perf_counter() - start,
    }
