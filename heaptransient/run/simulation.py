"""Run a scene in time: :func:`simulate` returns a :class:`Result`.

The run goes through py-pde: the state is a :class:`pde.ScalarField`, the solver is
:class:`~heaptransient.solvers.implicit.ImplicitHeapSolver` (``solver="heap-implicit"``), and
trackers in simulation time store the states, collect the diagnostics and stop the
run once it is steady. Afterwards the status is decided:

``steady``
    the steady residual fell below ``run.steady_tol`` with a flowing layer
    (``t_steady``: the crossing, interpolated in log(residual) between the two
    accepted steps around it);
``arrested``
    the flow decayed below the creep velocity of the regularised static bed
    (``t_arrest``: the crossing of max|u|, located inside the step by
    :class:`heaptransient.run.events.FixedRunMonitor`);
``accelerating``
    the scene has no steady state (θ > θ2, or a flux above Q_max) and the
    surface acceleration over the last fifth of the run stays above half the
    asymptotic cos θ (tan θ − μ2) instead of decaying to zero (``t_accel``: the
    crossing of that level, located like the arrest; ``accel_depth``,
    ``surface_acceleration``);
``unfinished``, ``interrupted``
    none of these by ``t_end`` (or a transient that disagrees with the prediction);
    stopped by the user.

A result carries only the times of its status; the others are None.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from heaptransient.column.model import HeapFlowPDE
from heaptransient.run import diagnostics as diag
from heaptransient.run import events
from heaptransient.run.diagnostics import solver_summary  # also heaptransient.run.simulation.solver_summary, as before


@dataclass
class Result:
    """Outcome of :func:`simulate`: the time series, the final profile, the status and its evidence."""

    scene: object
    pde: HeapFlowPDE
    times: np.ndarray
    z: np.ndarray
    u: np.ndarray
    diagnostics: dict
    status: str
    storage: object
    solver_info: dict
    t_steady: float | None = None
    t_arrest: float | None = None
    t_accel: float | None = None
    accel_depth: float | None = None
    surface_acceleration: float | None = None
    wall_time: float = 0.0
    notes: list = field(default_factory=list)
    stopped_at: tuple | None = None
    """``(t, state)`` of the step boundary where a stop (Ctrl-C, SIGTERM) ended the run; None otherwise."""

    @property
    def final(self):
        """Diagnostics of the last stored state."""
        return {k: float(v[-1]) for k, v in self.diagnostics.items()}

    @property
    def closed_form(self):
        """The paper's steady state for the scene."""
        return self.pde.steady

    def errors(self):
        """Relative distance of the final state to the closed form (None where none exists)."""
        cf = self.closed_form
        if cf.regime not in ("pile", "plane"):
            return {"v_surf": None, "q": None, "h": None, "profile": None}
        fin = self.final
        exact = self.pde.closed_form(self.z)
        return {
            "v_surf": diag.relative_error(fin["v_surf"], cf.v_surf),
            "q": diag.relative_error(fin["q"], cf.q),
            # on a plane the whole layer flows: compare the yield depth of the stress
            "h": diag.relative_error(fin["h"], cf.yield_depth if cf.regime == "pile" else cf.h),
            "profile": float(np.max(np.abs(self.u[-1] - exact)) / cf.v_surf),
        }

    def summary(self):
        """A JSON-ready dict: status, times, final values, closed form and errors."""
        cf = self.closed_form
        fin = self.final
        info = self.solver_info
        return {
            "scene": self.scene.name,
            "status": self.status,
            "regime": cf.regime,
            "t_end": float(self.times[-1]),
            "t_steady": self.t_steady,
            "t_arrest": self.t_arrest,
            "t_accel": self.t_accel,
            "accel_depth": self.accel_depth,
            "surface_acceleration": self.surface_acceleration,
            "theta_deg": cf.theta_deg,
            "width": self.scene.width,
            "bottom": self.scene.bottom.depth,
            "v_surf": fin["v_surf"],
            "q": fin["q"],
            "h": fin["h"],
            "kinetic_energy": fin["kinetic_energy"],
            "residual": fin["residual"],
            "closed_form": {"v_surf": cf.v_surf, "q": cf.q, "h": cf.h, "yield_depth": cf.yield_depth},
            "errors": self.errors(),
            "solver": {
                **solver_summary(info, self.scene.numerics, self.pde.grid.depth),
                "dt_over_explicit_limit": info.get("dt_max_accepted", 0.0) / self.pde.explicit_dt_limit(self.u[-1]),
            },
            "wall_time_s": self.wall_time,
            "notes": list(self.notes),
        }


def simulate(
    scene,
    *,
    storage=None,
    trackers=(),
    eq=None,
    state=None,
    t_start=0.0,
    solver_state=None,
    history=None,
    max_memory: float | None = None,
):
    """Run ``scene`` from its initial condition to steady state or ``run.t_end``.

    Parameters
    ----------
    storage : pde storage, optional
        where states go (default: a :class:`pde.MemoryStorage`).
    trackers : extra py-pde trackers (e.g. a progress bar).
    eq, state, t_start : a prebuilt :class:`HeapFlowPDE`, the state and its time (for resuming).
    solver_state : the ``eq.solver_state`` recorded with that state: the resumed run then
        takes exactly the steps the uninterrupted one would have taken.
    history : ``(times, diagnostics, u)`` stored before ``t_start``, prepended to the result.
    max_memory : bytes the run may use instead of the machine's available memory.

    Unless ``eq`` is given (a caller that built it checked), a run whose memory
    estimate exceeds the available memory (or ``max_memory``) raises
    :class:`~heaptransient.errors.InputError` before anything is allocated
    (:func:`heaptransient.run.resources.check_fits`; the states are held in memory
    unless a ``storage`` is given). A stop requested through
    :func:`heaptransient.tools.interrupt.graceful` ends the run at a step boundary:
    status ``interrupted``, ``stopped_at`` that boundary.

    A scene with a feed (``scene.feed``) runs :func:`heaptransient.run.fed_simulation.simulate_fed`
    instead (its surface moves) and returns a :class:`~heaptransient.run.fed_simulation.FedResult`.
    """
    if eq is None:
        from heaptransient.run.resources import check_fits

        # microseconds; spares a scene of 10^9 cells the OOM killer (the results are the same)
        check_fits(scene, None, max_memory=max_memory, states_in_memory=storage is None)
    if scene.feed is not None:
        from heaptransient.run.fed_simulation import simulate_fed

        if eq is not None or state is not None or t_start or solver_state is not None or history is not None:
            raise ValueError("a fed scene (feed=…) cannot be resumed or run with a prebuilt HeapFlowPDE")
        return simulate_fed(scene, storage=storage, trackers=trackers)
    import pde

    from heaptransient.solvers import implicit as _  # noqa: F401  (registers "heap-implicit")

    eq = eq or HeapFlowPDE(scene)
    state = state if state is not None else eq.make_state()
    run, num = scene.run, scene.numerics
    storage = storage if storage is not None else pde.MemoryStorage()
    from pde.trackers.interrupts import FixedInterrupts

    times = run.store_times(t_start)
    if t_start > 0:
        last_stored = float(history[0][-1]) if history is not None and len(history[0]) else -math.inf
        times = run.times_still_to_store(t_start, last_stored)

    def interrupts():  # one stateful interrupt object per tracker
        return FixedInterrupts(times)

    diagnostics_tracker = diag.DiagnosticsTracker(eq, interrupts())
    stop = diag.SteadyStop(eq, run.steady_tol, interrupts())
    monitor = events.FixedRunMonitor(eq, state.data, t_start)
    eq.monitor = monitor  # the solver shows it every step before accepting it (solvers.protocol.Column.monitor)
    tracker_list = [storage.tracker(interrupts()), diagnostics_tracker, *trackers, stop]
    start = time.perf_counter()
    if eq.exact:
        from heaptransient.solvers import exact as _  # noqa: F401,F811  (registers "heap-exact")

        options = {"solver": "heap-exact"}
    else:
        options = {"solver": "heap-implicit", "method": num.method}
    # py-pde fires a tracker within half of this dt of its time: from a resumed t_start that is
    # not a stored time it must be smaller than the gap to the next one, or the next stored time
    # fires at t_start (a duplicate row, a missing state). The resumed solver takes its step size
    # from solver_state, so only a run from t = 0 starts with this dt as its first step.
    ahead = times[times > t_start]
    dt = 1e-4 if t_start <= 0 or not len(ahead) else min(1e-4, 1e-3 * (ahead[0] - t_start))
    final, info = eq.solve(
        state,
        t_range=(t_start, run.t_end),
        dt=dt,
        tracker=tracker_list,
        ret_info=True,
        rtol=num.rtol,
        atol=num.atol,
        resume_state=solver_state,
        **options,
    )
    wall = time.perf_counter() - start
    solver_info = info["solver"]
    times, series = diagnostics_tracker.arrays()
    z = eq.grid.centres
    if t_start <= 0 and not len(storage):
        u = final.data[None, :]
    else:
        u = _stored_profiles(storage, z.size, t_start, None if history is None else history[2])
    if history is not None:
        h_times, h_series, _ = history
        times = np.concatenate([h_times, times])
        series = {k: np.concatenate([np.asarray(h_series[k]), v]) for k, v in series.items()}
    result = Result(scene, eq, times, z, u, series, "unfinished", storage, solver_info, wall_time=wall)
    _decide_status(result, stop, monitor, t_start)
    if info.get("controller", {}).get("stop_reason") == "User interrupted simulation":
        # py-pde's controller catches Ctrl-C, finalises the trackers and returns what it has
        result.status = "interrupted"
        result.t_steady = result.t_arrest = result.t_accel = None
        result.accel_depth = result.surface_acceleration = None
        t_stop = (getattr(eq, "solver_state", None) or {}).get("t", float(times[-1]) if len(times) else t_start)
        result.stopped_at = (float(t_stop), final)  # the solver left the state of that step boundary in final
        result.notes.append(f"interrupted by the user at t* = {t_stop:.6g}")
    return result


def _stored_profiles(storage, cells: int, t_start: float, history_u=None) -> np.ndarray:
    """The profiles ``history_u`` followed by the stored states after ``t_start``, as one (count, cells) array.

    A storage appended to after a resume holds the states before ``t_start`` too;
    they are skipped (``history_u`` holds them). The array is filled row by row:
    an array built from a list of the states held every state twice, 4 GB more
    at the end of a run of 10^6 cells with 250 stored states (the values are the same).
    """
    count = len(storage)
    stored_t = np.asarray(storage.times[:count], dtype=float)
    rows = np.nonzero(stored_t > t_start)[0] if t_start > 0 else np.arange(count)
    head = np.empty((0, cells)) if history_u is None else np.asarray(history_u).reshape(-1, cells)
    out = np.empty((head.shape[0] + rows.size, cells))
    out[: head.shape[0]] = head
    data = getattr(storage, "data", None)  # the stored arrays (a list, or an HDF5 dataset): no field per state
    for j, i in enumerate(rows, start=head.shape[0]):
        out[j] = storage[int(i)].data if data is None else data[int(i)]
    return out


def _decide_status(result, stop, monitor, t_start=0.0):
    """Set the status of ``result`` and the times of that status (and only those)."""
    eq = result.pde
    times, d = result.times, result.diagnostics
    info = result.solver_info
    if events.peak_speed(result.u[-1]) <= monitor.creep:
        result.status = "arrested"
        result.t_arrest = monitor.t_arrest
        if t_start > 0 and monitor.t_arrest == t_start:
            result.t_arrest = _stored_arrest_time(result, monitor.creep)  # arrested before a resume
        cf = eq.steady
        if cf.regime in ("pile", "plane"):
            result.notes.append(
                f"the closed form flows (V_surf = {cf.v_surf:.3g}) slower than the creep of the "
                f"regularised bed ({monitor.creep:.3g}): the regularisation hides this flow; use "
                "regularisation='exact' (or a much smaller eps)"
            )
        return
    if stop.t_steady is not None:
        result.status = "steady"
        crossing = events.log_crossing_time(
            info.get("history_t", []), info.get("history_residual", []), result.scene.run.steady_tol
        )
        result.t_steady = crossing if crossing is not None else stop.t_steady
        return
    predicted = eq.steady.regime == "accelerating"
    accel = diag.late_acceleration(times, d["v_surf"])
    a_pred = diag.predicted_surface_acceleration(eq)
    if predicted and accel is not None and a_pred > 0 and accel >= 0.5 * a_pred:
        result.status = "accelerating"
        result.surface_acceleration = accel
        result.t_accel = monitor.t_accel
        result.accel_depth = eq.steady.accel_depth
        result.notes.append(
            f"no steady state: the surface accelerates at {accel:.4g} (bounded below by "
            f"cos θ (tan θ − μ2) = {a_pred:.4g}); unbalanced layer depth W(tan θ − μ2)/μw = "
            f"{result.accel_depth:.4g}"
        )
        return
    if predicted:
        result.notes.append("the scene predicts acceleration but the run did not show it yet: increase run.t_end")
    elif accel is not None and accel > 0:
        result.notes.append("still speeding up at t_end: increase run.t_end")
    if not math.isfinite(d["residual"][-1]):
        result.notes.append("non-finite residual")


def _stored_arrest_time(result, creep):
    """The arrest crossing between the stored states around it (a resumed run that started arrested)."""
    peak = np.maximum(np.max(result.u, axis=1), -np.min(result.u, axis=1))
    first = diag.first_time(result.times, peak <= creep)
    i = int(np.searchsorted(result.times, first))
    if i == 0 or creep <= 0:
        return first
    return events.log_interpolate(result.times[i - 1], peak[i - 1], result.times[i], peak[i], creep)
