r"""Run a fed scene in time: :func:`simulate_fed` returns a :class:`~heaptransient.run.fed_result.FedResult`.

The phases are built by :mod:`heaptransient.column.fed_setup`. The feed (:mod:`heaptransient.theory.feed`) drives one column (:mod:`heaptransient.column.fed_model`)
stepped by the py-pde solver ``"heap-fed"`` (:mod:`heaptransient.solvers.fed`). A run
has one or two phases:

``heap``
    the end-plate heap: the surface angle follows the stored mass until the
    column carries the feed (``steady``) or, above :math:`Q_{max}`, passes
    :math:`\theta_2` (``accelerating``, with ``t_accel``);
``plane`` then ``pile``
    on a rough incline the layer first flows as a whole with its surface parallel
    to the bottom (depth H(t)). When the stress ratio on the bottom face falls to
    :math:`\mu_s` while the layer thickens (the bottom had been flowing, or the layer
    is already deeper than :math:`h(\theta_b)`), a static layer has nucleated: the time
    ``t_nucleation`` (located by refining the step, interpolated inside it) and the feed
    :math:`Q_{in}(t_n)` are reported, and the run carries on as a pile that grows on
    the incline, its surface pivoting about the downstream end (a heap with
    :math:`\theta_{base} = \theta_b` and stored volume :math:`L H_n + L^2\sigma/2`).
    The pile model ignores the rigid bottom under the column; it is valid while the
    bottom there, :math:`H_n + X\sigma`, stays below the yield depth
    :math:`h_n + W\,\Delta\tan\theta/\mu_w`, i.e. for :math:`X \ge W/\mu_w`. With a
    column nearer the end the run stops at nucleation with status ``nucleated``.
    A pile that erodes back to :math:`\theta_b` (the feed fell below :math:`Q_b`) stops
    with status ``unfinished`` and a note: the reduced model does not turn back
    into a plane.

Statuses: ``steady`` (the residual — momentum and feed balance — below
``run.steady_tol`` after the feed's last change), ``accelerating``, ``arrested``
(the feed stopped and the flow with it), ``nucleated`` and ``unfinished``.
Every stored time records :data:`FIELDS`, including the fed mass
:math:`\int Q_{in}dt` (exact), the stored mass (from the geometry, θ or H) and the
outflux :math:`\int q\,dt`, whose balance is ``mass_error``.
"""

from __future__ import annotations

import math
import time

import numpy as np
from pde.trackers.base import FinishedSimulation, TrackerBase

from heaptransient.column.fed_setup import _tan, _yield_depth, build_pde, output_grid, pile_from_plane, prepare  # noqa: F401
from heaptransient.run.events import log_crossing_time, log_interpolate, peak_speed, short_enough
from heaptransient.run.fed_result import FedResult
from heaptransient.theory.fed_steady import threshold_flux

FIELDS = (
    "v_surf",
    "q",
    "h",
    "kinetic_energy",
    "residual",
    "theta",
    "tan_theta",
    "surface",
    "depth",
    "bottom_ratio",
    "feed",
    "stored_mass",
    "outflux",
    "fed_mass",
    "mass_error",
    "peak",
)
"""Diagnostics recorded at every stored time."""

STATUSES = ("steady", "accelerating", "arrested", "nucleated", "unfinished", "interrupted")


# ---------------------------------------------------------------- trackers
class FedRecorder(TrackerBase):
    """Diagnostics and the profile on the output grid at every interrupt; appends to a py-pde storage."""

    def __init__(self, out_grid, interrupts, storage=None, mass0=0.0, on_record=None):
        super().__init__(interrupts=interrupts)
        self.out_grid, self.storage, self.on_record = out_grid, storage, on_record
        self.eq = None
        self.mass0 = mass0
        self.times, self.profiles = [], []
        self.data = {name: [] for name in FIELDS}
        self.last_u = None
        self._field = None

    def restore(self, times, series, profiles):
        """Take over the times, diagnostics and profiles stored before a resume."""
        self.times = [float(t) for t in times]
        self.profiles = [np.array(p) for p in profiles]
        self.data = {name: [float(v) for v in series[name]] for name in FIELDS}

    def record(self, eq, u, t, **flags):
        """Store the state of ``eq`` (velocities ``u``, surface state ``eq.extra``) at time t."""
        if self.times and t <= self.times[-1]:
            return
        y = eq.pack(u)
        values = eq.diagnose(y, t)
        fed = eq.schedule.cumulative(t)
        values["fed_mass"] = fed
        balance = fed - values["outflux"] - (values["stored_mass"] - self.mass0)
        values["mass_error"] = abs(balance) / fed if fed > 0 else abs(balance)
        z = eq.depths()
        bottom = eq.geometry.scale(eq.surface)[0] * eq.grid.depth
        profile = np.interp(self.out_grid.centres, np.r_[z, bottom], np.r_[u, 0.0], right=0.0)
        self.times.append(float(t))
        self.profiles.append(profile)
        self.last_u = np.array(u)
        for key in FIELDS:
            self.data[key].append(float(values[key]))
        # the state first, then its diagnostics row: a kill between the two writes
        # never leaves a row whose state is missing
        if self.storage is not None:
            from pde import ScalarField

            if self._field is None:
                self._field = ScalarField(self.out_grid.pde_grid(), profile, label="u")
                self.storage.start_writing(self._field)
            self._field.data[...] = profile
            self.storage.append(self._field, float(t))
        if self.on_record is not None:
            self.on_record(float(t), values, **flags)

    def handle(self, field, t):
        self.record(self.eq, field.data, t)

    def arrays(self):
        return np.array(self.times), np.array(self.profiles), {k: np.array(v) for k, v in self.data.items()}


class FedSteadyStop(TrackerBase):
    """Stops once the feed no longer changes and the residual (momentum and balance) is below ``tol``."""

    def __init__(self, eq, tol, interrupts):
        super().__init__(interrupts=interrupts)
        self.eq, self.tol = eq, tol
        self.t_steady = None

    def handle(self, field, t):
        eq = self.eq
        if t < eq.schedule.last_change or eq.schedule.final <= 0:
            return
        if eq.residual(eq.pack(field.data), t) < self.tol:
            self.t_steady = t
            raise FinishedSimulation(f"steady at t = {t:g}")


EVENT_TIME_TOL = 1e-3
EVENT_FEED_TOL = 1e-5


class PhaseMonitor:
    r"""Sees every step before it is accepted: θ crossing θ2, nucleation on the plane, erosion of the pile, arrest.

    Returns a stop reason (``"nucleated"``, ``"eroded"``), ``"refine"`` or None;
    events go to ``events``. A step in which the bottom turns static is refined
    until it is short enough to place the event in time: at most
    :data:`EVENT_TIME_TOL` of the time reached and, on a ramp, short enough that the
    feed changes by at most :data:`EVENT_FEED_TOL` of itself. Once the feed has
    stopped for good, a step in which max|u| falls to the creep velocity of the
    layer's depth is refined (:func:`heaptransient.run.events.short_enough`) and
    ``events["t_arrest"]`` interpolated in it (log max|u|), as in a fixed-drive run;
    it is removed again if the flow picks up.
    """

    def __init__(self, eq, events):
        self.eq, self.events = eq, events
        m = eq.scene.material
        self.mu_s, self.mu_2 = m.mu_s, m.mu_2
        self.can_arrest = eq.schedule.final <= 0
        self.peak = None  # max|u| of the last accepted state (arrest)
        self.plane = eq.geometry.kind == "incline"
        self.h_b = _yield_depth(math.tan(eq.geometry.theta_b), eq.scene.width, m) if self.plane else None
        self.flowed = False
        self._ratio = None
        if self.plane and math.tan(eq.geometry.theta_b) > m.mu_2:
            events.setdefault("t_accel", 0.0)  # a plane above θ2 has no steady state

    def _too_long(self, t0, t1):
        sched = self.eq.schedule
        k = sched.piece_of_step(t0, t1)
        change = abs(sched.value(t1, k) - sched.value(t0, k))
        return t1 - t0 > EVENT_TIME_TOL * max(t1, 1.0) or change > EVENT_FEED_TOL * max(sched.value(t1, k), 1e-300)

    def _tan(self, y):
        return math.tan(self.eq.geometry.angle(y[self.eq.cells])[0])

    def _arrest(self, y0, t0, y1, t1):
        """``"refine"``, or (max|u| at y1, the arrest time or None, whether that time is new) after this step."""
        eq, n = self.eq, self.eq.cells
        if not self.can_arrest or t1 < eq.schedule.last_change:
            return None, self.events.get("t_arrest"), False
        peak0 = peak_speed(y0[:n]) if self.peak is None else self.peak
        peak1 = peak_speed(y1[:n])
        creep = eq.scene.numerics.creep_velocity(eq.geometry.scale(y1[n])[0] * eq.grid.depth)
        if peak1 > creep:
            return peak1, None, True
        if peak0 <= creep:
            return peak1, self.events.get("t_arrest", float(t0)), True
        if not short_enough(t0, t1):
            return "refine"
        return peak1, log_interpolate(t0, peak0, t1, peak1, creep), True

    def __call__(self, y0, t0, y1, t1):
        arrest = self._arrest(y0, t0, y1, t1)
        if arrest == "refine":
            return "refine"
        reason = self._phases(y0, t0, y1, t1)
        if reason != "refine":
            self.peak, t_arrest, changed = arrest
            if changed and t_arrest is None:
                self.events.pop("t_arrest", None)
            elif changed:
                self.events["t_arrest"] = t_arrest
        return reason

    def _phases(self, y0, t0, y1, t1):
        eq, ev, n = self.eq, self.events, self.eq.cells
        if self.plane:
            r0 = eq.bottom_ratio(y0) if self._ratio is None else self._ratio
            r1 = eq.bottom_ratio(y1)
            if r1 > self.mu_s:
                self.flowed, self._ratio = True, r1
                return None
            thickening = eq.surface_rate(y1, t1) > 0
            if thickening and (self.flowed or y1[n] >= self.h_b):
                if self._too_long(t0, t1):
                    return "refine"
                frac = 1.0 if r0 <= self.mu_s or r0 == r1 else (r0 - self.mu_s) / (r0 - r1)
                t_n = float(t0 + frac * (t1 - t0))
                ev.update(
                    t_nucleation=t_n,
                    q_nucleation=eq.schedule.value(t_n),
                    depth_nucleation=float(y0[n] + frac * (y1[n] - y0[n])),
                )
                return "nucleated"
            self._ratio = r1
            return None
        tan0, tan1 = self._tan(y0), self._tan(y1)
        if "t_accel" not in ev and tan1 >= self.mu_2:
            frac = 1.0 if tan1 == tan0 else (self.mu_2 - tan0) / (tan1 - tan0)
            ev["t_accel"] = float(t0 + min(max(frac, 0.0), 1.0) * (t1 - t0))
        if y1[n] < 0.0 and eq.geometry.theta_base > 0:
            ev["t_eroded"] = float(t1)
            return "eroded"
        return None


# --------------------------------------------------------------------- run
COUNTERS = ("steps", "rejected", "newton_failures", "newton_iterations", "rhs_evaluations")


def _add_solver_info(total, info):
    """Add one phase's solver counters and step history to the run's totals (in place)."""
    for key in COUNTERS:
        total[key] += info.get(key, 0)
    total["dt_max_accepted"] = max(total["dt_max_accepted"], info.get("dt_max_accepted", 0.0))
    total["history_t"] = total["history_t"] + list(info.get("history_t", []))
    total["history_residual"] = total["history_residual"] + list(info.get("history_residual", []))
    total["method"] = info.get("method", total.get("method"))
    return total


def simulate_fed(
    scene, *, storage=None, trackers=(), on_record=None, prepared=None, checkpoint=None, resume=None, progress=False
):
    """Run the fed ``scene`` from its initial state to steady state, a stop event or ``run.t_end``.

    ``storage`` (a py-pde storage) receives u on the fixed output depths at the stored
    times; ``trackers`` are further py-pde trackers of the velocity field;
    ``on_record(t, values)`` is called with the diagnostics of every stored time;
    ``prepared`` is the output of :func:`prepare`; ``progress`` shows a tqdm bar on
    stderr (one over all phases, updated at the stored times).

    ``checkpoint(snapshot)`` is called after every stored time with everything the
    run needs to go on from there (a dict: the state vector, the solver's step state,
    the phase, events, monitor and counters; :mod:`heaptransient.output.fed_checkpoint`
    writes it). ``resume`` is such a snapshot with ``"history"`` = (times, diagnostics,
    profiles) stored up to it: the run continues from it and takes exactly the steps
    the uninterrupted run takes.
    """
    import pde
    from pde.trackers.interrupts import FixedInterrupts

    from heaptransient.solvers import fed as _  # noqa: F401  (registers "heap-fed")

    run, num = scene.run, scene.numerics
    schedule, eq, out_grid = prepared if prepared is not None else prepare(scene)
    storage = storage if storage is not None else pde.MemoryStorage()
    times = run.store_times()
    loop = {
        "events": {},
        "phases": [],
        "notes": [],
        "t": 0.0,
        "dt": 1e-4,
        "plane_y": None,
        "info": {
            "steps": 0,
            "rejected": 0,
            "newton_failures": 0,
            "newton_iterations": 0,
            "rhs_evaluations": 0,
            "dt_max_accepted": 0.0,
            "history_t": [],
            "history_residual": [],
        },
    }
    phase, solver_state, u_start, monitor_state = None, None, None, None
    if resume is not None:
        loop.update({k: resume[k] for k in ("events", "phases", "notes", "t", "dt", "plane_y", "info")})
        mass0 = resume["mass0"]
        if loop["plane_y"] is not None:
            eq = pile_from_plane(eq, np.asarray(loop["plane_y"]), out_grid)
        u_start, eq.extra[...] = eq.unpack(np.asarray(resume["y"]))
        phase, solver_state, monitor_state = resume["phase"], resume["solver_state"], resume["monitor"]
    else:
        mass0 = eq.geometry.stored_mass(eq.surface)

    def snapshot(t_now=None):  # at the last stored time, or at the step boundary a stop ended at
        state = getattr(eq, "solver_state", None)
        t_now = recorder.times[-1] if t_now is None else t_now
        current = getattr(eq, "solver_info", None) or {}
        at_step = state is not None and state["t"] == t_now
        y = np.array(state["y"]) if at_step else eq.pack(recorder.last_u)
        return {
            "t": t_now,
            "y": y,
            "mass0": mass0,
            "phase": phase,
            "events": dict(events),
            "phases": list(phases),
            "notes": list(notes),
            "plane_y": loop["plane_y"],
            "dt": loop["dt"],
            "info": _add_solver_info({**loop["info"]}, current),
            "monitor": {"flowed": monitor.flowed, "ratio": monitor._ratio, "peak": monitor.peak},
            "solver_state": state if at_step else None,
        }

    def recorded(t, values, *, phase_change=False):
        if on_record is not None:
            on_record(t, values)
        if checkpoint is not None and not phase_change:
            checkpoint(snapshot())

    recorder = FedRecorder(out_grid, FixedInterrupts(times), storage, mass0=mass0, on_record=recorded)
    if resume is not None:
        recorder.restore(*resume["history"])
    events, phases, notes, info_total = loop["events"], loop["phases"], loop["notes"], loop["info"]
    bar = None
    if progress:
        from heaptransient.run.trackers import ProgressBar

        # the residual of the phase that is running (eq is rebound when a plane turns into a pile)
        bar = ProgressBar(
            eq, FixedInterrupts(times), residual=lambda u, t_: eq.residual(eq.pack(u), t_), close_on_finalize=False
        )
        trackers = [*trackers, bar]
    start = time.perf_counter()
    t, dt, status, stop = loop["t"], loop["dt"], "unfinished", None
    if (
        resume is None
        and eq.geometry.kind == "incline"
        and eq.surface >= _yield_depth(_tan(scene.feed.incline), scene.width, scene.material)
        and schedule.value(0.0) >= threshold_flux(_tan(scene.feed.incline), scene.width, scene.material)
    ):
        notes.append(
            "the initial layer is at least as deep as the yield depth h(θ_b) and the feed exceeds "
            "Q(θ_b, W): it is a pile from the start"
        )
        events.update(t_nucleation=0.0, q_nucleation=schedule.value(0.0), depth_nucleation=eq.surface)
        recorder.record(eq, eq.make_state().data, 0.0, phase_change=True)
        eq, loop["plane_y"] = _pile(eq, eq.pack(eq.make_state().data), out_grid)
    while True:
        state = eq.make_state(u_start)
        u_start = None
        monitor = PhaseMonitor(eq, events)
        if monitor_state is not None:  # what the interrupted run's monitor had seen
            monitor.flowed, monitor._ratio = monitor_state["flowed"], monitor_state["ratio"]
            monitor.peak = monitor_state.get("peak")  # absent in checkpoints written before arrests were located
            monitor_state = None
        eq.monitor = monitor
        later = scene.run.times_still_to_store(t, recorder.times[-1] if recorder.times else -math.inf)
        recorder.eq = eq
        recorder.interrupt = FixedInterrupts(later)
        if bar is not None:  # at the stored times only: extra interrupts would change the steps taken
            bar.interrupt = FixedInterrupts(later)
        steady_stop = FedSteadyStop(eq, run.steady_tol, FixedInterrupts(later))
        tracker_list = [recorder, *trackers, steady_stop]
        if phase is None:
            phase = {
                "kind": "plane" if eq.geometry.kind == "incline" else ("pile" if eq.geometry.theta_base else "heap"),
                "t_start": t,
            }
        # py-pde fires a tracker within half of this dt of its time: from a resumed t that must be
        # less than the gap to the next stored time (the resumed solver's step comes from solver_state)
        ahead = later[later > t]
        dt_pde = dt if solver_state is None or not len(ahead) else min(dt, 1e-3 * (ahead[0] - t))
        final, info = eq.solve(
            state,
            t_range=(t, run.t_end),
            dt=dt_pde,
            solver="heap-fed",
            tracker=tracker_list,
            ret_info=True,
            method=num.method,
            rtol=num.rtol,
            atol=num.atol,
            resume_state=solver_state,
        )
        interrupted = info.get("controller", {}).get("stop_reason") == "User interrupted simulation"
        stopped = getattr(eq, "solver_state", None)
        if (
            interrupted
            and checkpoint is not None
            and stopped is not None
            and stopped["f"] is not None
            and recorder.times
            and stopped["t"] > recorder.times[-1]
        ):
            # a stop ended the run at a step boundary after the last stored state (hours of steps on
            # a fine grid): the checkpoint takes that boundary, --resume goes on from it
            checkpoint(snapshot(stopped["t"]))
        solver_state = None
        solver_info = info["solver"]
        _add_solver_info(info_total, solver_info)
        t = float(solver_info.get("t_reached", t))
        phases.append({**phase, "t_end": t})
        phase = None
        stop = solver_info.get("stop")
        if interrupted:
            status = "interrupted"
            notes.append(f"interrupted by the user at t* = {t:.6g}")
            break
        if stop is None:
            if steady_stop.t_steady is not None:
                status = "steady"
            break
        recorder.record(eq, final.data, t, phase_change=True)
        dt = loop["dt"] = max(solver_info.get("dt_last", 1e-3), 1e-6)
        if stop == "nucleated":
            feed = scene.feed
            if scene.width is not None and feed.column_position < scene.width / scene.material.mu_w:
                status = "nucleated"
                notes.append(
                    f"a static layer nucleated at t = {events['t_nucleation']:.6g}; the reduced pile model needs "
                    f"the column at X ≥ W/μw = {scene.width / scene.material.mu_w:.4g} from the end (so that the "
                    f"bottom stays below the flowing layer as the surface steepens); X = {feed.column_position:g}"
                )
                break
            eq, loop["plane_y"] = _pile(eq, eq.pack(final.data), out_grid)
            continue
        if stop == "eroded":
            notes.append(
                f"the pile eroded back to θ_b at t = {t:.6g} (the feed fell below Q(θ_b, W)); "
                "the reduced model does not turn the pile back into a plane flow"
            )
        break
    wall = time.perf_counter() - start
    if bar is not None:
        bar.close()
    if recorder._field is not None:
        storage.end_writing()
    times_arr, profiles, series = recorder.arrays()
    result = FedResult(
        scene,
        eq,
        times_arr,
        out_grid.centres,
        profiles,
        series,
        status,
        storage,
        info_total,
        phases,
        events,
        t_steady=None,
        wall_time=wall,
        notes=notes,
    )
    _decide_status(result, steady_stop)
    return result


def _pile(plane, y, out_grid):
    """The pile continuing the plane state ``y``, and ``y`` (what a resumed run rebuilds it from)."""
    return pile_from_plane(plane, y, out_grid), np.array(y)


def _decide_status(result, steady_stop):
    """Set the status of ``result`` and the times of that status (the others stay None)."""
    d, m = result.diagnostics, result.scene.material
    if result.status == "steady":
        info = result.solver_info
        crossing = log_crossing_time(
            info["history_t"],
            info["history_residual"],
            result.scene.run.steady_tol,
            after=result.pde.schedule.last_change,
        )
        result.t_steady = crossing if crossing is not None else steady_stop.t_steady
        return
    if result.status != "unfinished":
        return
    num = result.scene.numerics
    creep = num.creep_velocity(d["depth"][-1])
    if result.pde.schedule.final <= 0 and d["peak"][-1] <= creep:
        result.status = "arrested"
        result.t_arrest = result.events.get("t_arrest", float(result.times[-1]))
        return
    from heaptransient.run.diagnostics import late_acceleration

    accel = late_acceleration(result.times, d["v_surf"])
    t_accel = result.events.get("t_accel")
    if t_accel is not None and d["tan_theta"][-1] >= m.mu_2 * (1 - 1e-3) and accel is not None and accel > 0:
        result.status = "accelerating"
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
