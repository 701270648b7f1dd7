r"""The status of a finished run, fixed or fed, and the times that belong to it (:func:`decide`).

Statuses and their own times (every other time of :data:`TIME_FIELDS` is None):

``steady`` — ``t_steady``
    the steady residual fell below ``run.steady_tol`` (a fed run: after the feed's
    last change) with a flowing layer; the crossing is interpolated in
    log(residual) between the two accepted steps around it
    (:func:`heaptransient.run.events.log_crossing_time`);
``arrested`` — ``t_arrest``
    the flow decayed below the creep velocity of the regularised static bed
    (a fed run: once the feed has stopped), located inside the step by the run's
    monitor (:mod:`heaptransient.run.events`);
``accelerating`` — ``t_accel``, ``accel_depth``, ``surface_acceleration``
    no steady state: a fixed scene with θ > θ2 (or a flux above Q_max) whose surface
    acceleration over the last fifth of the run stays above half the asymptotic
    :math:`\cos\theta(\tan\theta - \mu_2)`; a fed heap whose surface passed θ2 and
    still speeds up;
``nucleated`` (fed), ``unfinished``, ``interrupted``
    a static layer nucleated with the column too near the end for the pile model;
    none of the above by ``t_end``; stopped by the user.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heaptransient.run import diagnostics as diag
from heaptransient.run import events

OWN_TIMES: dict[str, tuple[str, ...]] = {
    "steady": ("t_steady",),
    "arrested": ("t_arrest",),
    "accelerating": ("t_accel", "accel_depth", "surface_acceleration"),
}
"""The fields of :data:`TIME_FIELDS` each status carries."""
TIME_FIELDS = ("t_steady", "t_arrest", "t_accel", "accel_depth", "surface_acceleration")


def keep_own_times(result: Any) -> None:
    """Set every field of :data:`TIME_FIELDS` that does not belong to ``result.status`` to None."""
    own = OWN_TIMES.get(result.status, ())
    for name in TIME_FIELDS:
        if name not in own:
            setattr(result, name, None)


def decide(result: Any, steady_stop: Any, monitor: Any, t_start: float = 0.0, *, interrupted: bool = False) -> None:
    """Set the status of ``result`` (fixed or fed) and the times of that status, and only those.

    ``steady_stop`` is the run's :class:`heaptransient.run.steady_stop.SteadyStop`;
    ``monitor`` the fixed run's :class:`heaptransient.run.events.FixedRunMonitor`
    (a fed run's events are in ``result.events``); ``t_start`` where a resumed fixed run
    began; ``interrupted``: a stop ended the run (a fed run's loop has set that status
    already; a fixed run keeps the notes of what it was doing when it stopped).
    """
    if result.fed:
        _decide_fed(result, steady_stop)
    else:
        _decide_fixed(result, steady_stop, monitor, t_start)
    if interrupted:
        result.status = "interrupted"
    keep_own_times(result)


def steady_time(result: Any, t_stopped: float | None, after: float = -math.inf) -> float | None:
    """The crossing of ``run.steady_tol`` in the solver's residual history after ``after`` (else the stop's time)."""
    info = result.solver_info
    crossing = events.log_crossing_time(
        info.get("history_t", []), info.get("history_residual", []), result.scene.run.steady_tol, after=after
    )
    return crossing if crossing is not None else t_stopped


def _decide_fixed(result: Any, stop: Any, monitor: Any, t_start: float) -> None:
    eq = result.pde
    times, d = result.times, result.diagnostics
    if monitor.final_speed(result) <= monitor.creep:
        result.status = "arrested"
        result.t_arrest = monitor.t_arrest
        if t_start > 0 and monitor.t_arrest == t_start:
            result.t_arrest = _stored_arrest_time(result, monitor.creep)  # arrested before a resume
        note = monitor.arrest_note(result)
        if note is not None:
            result.notes.append(note)
        return
    if stop.t_steady is not None:
        result.status = "steady"
        result.t_steady = steady_time(result, stop.t_steady)
        return
    predicted = eq.steady.regime == "accelerating"
    accel = diag.late_acceleration(times, d["v_surf"])
    a_pred = diag.predicted_surface_acceleration(eq)
    if predicted and accel is not None and a_pred > 0 and accel >= 0.5 * a_pred:
        result.status = "accelerating"
        result.surface_acceleration = accel
        result.t_accel = monitor.t_accel
        result.accel_depth = eq.steady.accel_depth
        rough = getattr(eq.grid, "wall", "coulomb") == "noslip"  # a section's walls; the depth is the Coulomb column's
        result.notes.append(
            f"no steady state: the surface accelerates at {accel:.4g} (bounded below by "
            f"cos θ (tan θ − μ2) = {a_pred:.4g}); unbalanced layer depth W(tan θ − μ2)/μw = "
            f"{result.accel_depth:.4g}" + (" (of the 1-D column with smooth Coulomb walls)" if rough else "")
        )
        return
    if predicted:
        result.notes.append("the scene predicts acceleration but the run did not show it yet: increase run.t_end")
    elif accel is not None and accel > 0:
        result.notes.append("still speeding up at t_end: increase run.t_end")
    if not math.isfinite(d["residual"][-1]):
        result.notes.append("non-finite residual")


def _stored_arrest_time(result: Any, creep: float) -> float | None:
    """The arrest crossing between the stored states around it (a resumed run that started arrested)."""
    u = np.reshape(result.u, (len(result.u), -1))  # a section's states are (N_y, N_z) fields
    peak = np.maximum(np.max(u, axis=1), -np.min(u, axis=1))
    first = diag.first_time(result.times, peak <= creep)
    if first is None:  # not at rest at the end (the caller found the last state arrested: not reached)
        return None
    i = int(np.searchsorted(result.times, first))
    if i == 0 or creep <= 0:
        return first
    return events.log_interpolate(result.times[i - 1], peak[i - 1], result.times[i], peak[i], creep)


def _decide_fed(result: Any, stop: Any) -> None:
    """A fed run's loop set ``steady``, ``nucleated`` or ``interrupted`` already; decide an ``unfinished`` one."""
    d, m = result.diagnostics, result.scene.material
    if result.status == "steady":
        result.t_steady = steady_time(result, stop.t_steady, after=result.pde.schedule.last_change)
        return
    if result.status != "unfinished":
        return
    creep = result.scene.numerics.creep_velocity(d["depth"][-1])
    if result.pde.schedule.final <= 0 and d["peak"][-1] <= creep:
        result.status = "arrested"
        result.t_arrest = result.events.get("t_arrest", float(result.times[-1]))
        return
    accel = diag.late_acceleration(result.times, d["v_surf"])
    t_accel = result.events.get("t_accel")
    if t_accel is not None and d["tan_theta"][-1] >= m.mu_2 * (1 - 1e-3) and accel is not None and accel > 0:
        result.status = "accelerating"
        result.t_accel = t_accel
        result.surface_acceleration = accel
        tan = d["tan_theta"][-1]
        result.accel_depth = result.scene.width * max(tan - m.mu_2, 0.0) / m.mu_w if result.scene.width else None
        result.notes.append(
            f"the surface passed θ2 = {m.theta_2_deg:.4g}° at t = {t_accel:.6g}: "
            "the feed exceeds what a steady flow can carry (Q_max), the surface layer accelerates"
        )
        return
    if t_accel is not None:
        result.notes.append(f"the surface passed θ2 at t = {t_accel:.6g} and came back below it")
    if "t_eroded" not in result.events:
        result.notes.append("not steady at t_end: increase run.t_end")
