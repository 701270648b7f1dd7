r"""Run a fed scene in time: :func:`simulate_fed` returns a :class:`~heaptransient.run.result.Result`.

The phases are built by :mod:`heaptransient.column.fed_setup` and run by the one driver loop
(:mod:`heaptransient.run.driver`) that runs a fixed scene's one phase too. The feed (:mod:`heaptransient.theory.feed`) drives one column (:class:`heaptransient.column.model.FedColumnPDE`)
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
from collections.abc import Callable, Iterable, Mapping
from itertools import groupby
from typing import TYPE_CHECKING, Any

import numpy as np

from heaptransient.column.fed_setup import (
    _feed_of,
    _incline_deg,
    _tan,
    _yield_depth,
    build_pde,  # noqa: F401  (kept importable from here, as before the re-layout)
    output_grid,  # noqa: F401
    pile_from_plane,
    prepare,
)
from heaptransient.run import status
from heaptransient.run.driver import Phase, drive, first_dt, solver_options
from heaptransient.run.events import log_interpolate, peak_speed, short_enough
from heaptransient.run.landings import StoredTimes
from heaptransient.run.recorder import Recorder
from heaptransient.run.result import FedResult, Result
from heaptransient.run.steady_stop import SteadyStop, recorded_residual
from heaptransient.theory.fed_steady import threshold_flux

if TYPE_CHECKING:
    from pde.storage.base import StorageBase

    from heaptransient.column.grid import DepthGrid
    from heaptransient.column.model import FedColumnPDE
    from heaptransient.config.scene import Scene
    from heaptransient.run.driver import Outcome
    from heaptransient.run.trackers import ProgressBar
    from heaptransient.theory.feed import FeedSchedule

__all__ = ["FIELDS", "FedRecorder", "FedResult", "PhaseMonitor", "Result", "prepare", "simulate_fed"]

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
class FedRecorder(Recorder):
    """The recorder of a fed run: u on the fixed output depths, and the diagnostics of the stored states.

    With ``on_record`` (CSV rows, checkpoints: they need a state's values when it is stored) each
    state is diagnosed as it comes; without, in blocks of ``block_values`` state values (the
    same values: each state is diagnosed alone, on the column it was stored from).
    """

    fields = FIELDS

    def __init__(
        self,
        out_grid: DepthGrid,
        interrupts: Any,
        storage: Any = None,
        mass0: float = 0.0,
        on_record: Callable[..., None] | None = None,
        block_values: int = 1 << 16,
    ) -> None:
        block = 1 if on_record is not None else max(1, block_values // out_grid.cells)
        super().__init__(interrupts, storage, on_record=on_record, block=block)
        self.out_grid, self.mass0 = out_grid, mass0
        self._nodes: tuple[FedColumnPDE, np.ndarray, np.ndarray] | None = None

    def restore(self, times: Iterable[float], series: Mapping[str, Iterable[float]], profiles: Iterable[Any]) -> None:
        """Take over the times, diagnostics and profiles stored before a resume."""
        self.times = [float(t) for t in times]
        self.profiles = [np.array(p) for p in profiles]
        self.data = {name: [float(v) for v in series[name]] for name in FIELDS}

    def grid(self, eq: FedColumnPDE) -> DepthGrid:
        return self.out_grid

    def profile(self, eq: FedColumnPDE, u: np.ndarray) -> np.ndarray:
        """u on the output depths, zero below the bottom of the layer (at z = ℓD).

        A heap or a pile (ℓ = 1) on the output grid itself has its cell centres as the output
        depths: the profile is u (the values the interpolation gives there, to the last bit).
        """
        ell = eq.geometry.scale(eq.surface)[0]
        if ell == 1.0 and eq.grid is self.out_grid:
            return u
        nodes = self._nodes
        if nodes is None or nodes[0] is not eq:  # the column's cell centres and bottom in ζ, once a phase
            zeta = np.append(eq.grid.centres, eq.grid.depth)
            nodes = self._nodes = (eq, zeta, np.zeros(zeta.size))
        _, zeta, values = nodes
        values[:-1] = u
        return np.interp(self.out_grid.centres, ell * zeta, values, right=0.0)

    def measure(self, eq: FedColumnPDE, u: np.ndarray, t: float) -> tuple[FedColumnPDE, np.ndarray, float | None]:
        """The column of the state, its state vector and, for the state a step just ended at, the steady
        residual the solver recorded for it (the state's own).

        The state vector of a state the solver has just reached is the solver's own (its
        ``solver_state``); of any other (the initial state), u packed with the surface unknowns.
        """
        reached = eq.solver_state
        if reached is not None and reached["t"] == t and reached.get("y") is not None:
            return eq, np.array(reached["y"]), recorded_residual(eq.solver_info, t)
        return eq, eq.pack(u), recorded_residual(eq.solver_info, t)

    def diagnose(self, eq: FedColumnPDE, profiles: list, times: list, measured: list) -> dict[str, Any]:
        """The states' diagnostics (``diagnose_rows`` of the column each was stored from) with the fed mass and the mass balance."""
        out: dict[str, list[float]] = {key: [] for key in FIELDS}
        # the runs of consecutive states of one column (a phase)
        for _, run in groupby(zip(times, measured), key=lambda row: id(row[1][0])):
            ts, rows = zip(*run)
            column = rows[0][0]
            values = column.diagnose_rows(np.array([y for _, y, _ in rows]), ts, [r for _, _, r in rows])
            fed = np.array([column.schedule.cumulative(t) for t in ts], dtype=float)
            balance = np.abs(fed - values["outflux"] - (values["stored_mass"] - self.mass0))
            values["fed_mass"] = fed
            values["mass_error"] = balance / np.where(fed > 0, fed, 1.0)  # absolute before anything is fed
            for key in FIELDS:
                out[key].extend(values[key].tolist())
        return out


# a phase event (nucleation, erosion) is placed to 1e-3 of t, a fixed run's arrest to
# heaptransient.run.events.EVENT_TIME_TOL (1e-5): two rules for two kinds of event, not one rule twice
PHASE_TIME_TOL = 1e-3
PHASE_FEED_TOL = 1e-5


class PhaseMonitor:
    r"""Sees every step before it is accepted: θ crossing θ2, nucleation on the plane, erosion of the pile, arrest.

    Returns a stop reason (``"nucleated"``, ``"eroded"``), ``"refine"`` or None;
    events go to ``events``. A step in which the bottom turns static, or in which the
    pile's pivot angle σ falls back through 0 (erosion), is refined until it is short
    enough to place the event in time (interpolated in it): at most
    :data:`PHASE_TIME_TOL` of the time reached and, on a ramp, short enough that the
    feed changes by at most :data:`PHASE_FEED_TOL` of itself. Once the feed has
    stopped for good, a step in which max|u| falls to the creep velocity of the
    layer's depth is refined (:func:`heaptransient.run.events.short_enough`) and
    ``events["t_arrest"]`` interpolated in it (log max|u|), as in a fixed-drive run;
    it is removed again if the flow picks up.
    """

    def __init__(self, eq: FedColumnPDE, events: dict[str, float]) -> None:
        self.eq, self.events = eq, events
        m = eq.scene.material
        self.mu_s, self.mu_2 = m.mu_s, m.mu_2
        self.can_arrest = eq.schedule.final <= 0
        self.peak: float | None = None  # max|u| of the last accepted state (arrest)
        self.plane = eq.geometry.kind == "incline"
        self.h_b = _yield_depth(math.tan(eq.geometry.theta_b), eq.scene.width, m) if self.plane else None
        self.flowed = False
        self._ratio: float | None = None
        if self.plane and math.tan(eq.geometry.theta_b) > m.mu_2:
            events.setdefault("t_accel", 0.0)  # a plane above θ2 has no steady state

    def state(self) -> dict[str, Any]:
        """What a resumed run's monitor needs of this one (the checkpoint's ``"monitor"``)."""
        return {"flowed": self.flowed, "ratio": self._ratio, "peak": self.peak}

    def restore(self, state: dict[str, Any]) -> None:
        """Take over :meth:`state` of an interrupted run's monitor."""
        self.flowed, self._ratio = state["flowed"], state["ratio"]
        self.peak = state.get("peak")  # absent in checkpoints written before arrests were located

    def _too_long(self, t0: float, t1: float) -> bool:
        sched = self.eq.schedule
        k = sched.piece_of_step(t0, t1)
        change = abs(sched.value(t1, k) - sched.value(t0, k))
        return t1 - t0 > PHASE_TIME_TOL * max(t1, 1.0) or change > PHASE_FEED_TOL * max(sched.value(t1, k), 1e-300)

    def _tan(self, y: np.ndarray) -> float:
        return math.tan(self.eq.geometry.angle(y[self.eq.cells])[0])

    def _arrest(
        self, y0: np.ndarray, t0: float, y1: np.ndarray, t1: float
    ) -> str | tuple[float | None, float | None, bool]:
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

    def __call__(self, y0: np.ndarray, t0: float, y1: np.ndarray, t1: float) -> str | None:
        arrest = self._arrest(y0, t0, y1, t1)
        if isinstance(arrest, str):  # "refine"
            return "refine"
        reason = self._phases(y0, t0, y1, t1)
        if reason != "refine":
            self.peak, t_arrest, changed = arrest
            if changed and t_arrest is None:
                self.events.pop("t_arrest", None)
            elif changed and t_arrest is not None:
                self.events["t_arrest"] = t_arrest
        return reason

    def _phases(self, y0: np.ndarray, t0: float, y1: np.ndarray, t1: float) -> str | None:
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
        if y1[n] < 0.0 and eq.geometry.theta_base > 0:  # the pivot angle σ passes 0: back to θ_b
            if self._too_long(t0, t1):
                return "refine"
            frac = y0[n] / (y0[n] - y1[n]) if y0[n] > 0 else 0.0  # σ linear in the short step
            ev["t_eroded"] = float(t0 + frac * (t1 - t0))
            return "eroded"
        return None


# --------------------------------------------------------------------- run
COUNTERS = ("steps", "rejected", "newton_failures", "newton_iterations", "rhs_evaluations")


def _add_solver_info(total: dict[str, Any], info: dict[str, Any]) -> dict[str, Any]:
    """Add one phase's solver counters and step history to the run's totals (in place)."""
    for key in COUNTERS:
        total[key] += info.get(key, 0)
    total["dt_max_accepted"] = max(total["dt_max_accepted"], info.get("dt_max_accepted", 0.0))
    total["history_t"] = total["history_t"] + list(info.get("history_t", []))
    total["history_residual"] = total["history_residual"] + list(info.get("history_residual", []))
    total["method"] = info.get("method", total.get("method"))
    return total


def simulate_fed(
    scene: Scene,
    *,
    storage: StorageBase | None = None,
    trackers: Iterable[Any] = (),  # py-pde trackers (those built on tracker_base() have no static type)
    on_record: Callable[[float, dict[str, float]], None] | None = None,
    prepared: tuple[FeedSchedule, FedColumnPDE, DepthGrid] | None = None,
    checkpoint: Callable[[dict[str, Any]], None] | None = None,
    resume: dict[str, Any] | None = None,
    progress: bool = False,
) -> Result:
    """Run the fed ``scene`` from its initial state to steady state, a stop event or ``run.t_end``.

    ``storage`` (a py-pde storage) receives u on the fixed output depths at the stored
    times; ``trackers`` are further py-pde trackers of the velocity field;
    ``on_record(t, values)`` is called with the diagnostics of every stored time;
    ``prepared`` is the output of :func:`prepare`; ``progress`` shows a tqdm bar on
    stderr (one over all phases, updated at the stored times).

    ``checkpoint(snapshot)`` is called after every stored time with everything the
    run needs to go on from there (a dict: the state vector, the solver's step state,
    the phase, events, monitor and counters; :mod:`heaptransient.output.writer`
    writes it). ``resume`` is such a snapshot with ``"history"`` = (times, diagnostics,
    profiles) stored up to it: the run continues from it and takes exactly the steps
    the uninterrupted run takes.
    """
    import pde

    storage = storage if storage is not None else pde.MemoryStorage()
    plan = _FedPlan(scene, storage, trackers, on_record, prepared, checkpoint, resume, progress)
    _, wall = drive(plan)
    if plan.bar is not None:
        plan.bar.close()
    recorder = plan.recorder
    recorder.close()
    times_arr, series = recorder.arrays()
    profiles = np.array(recorder.profiles)
    result = Result(
        scene,
        plan.eq,
        times_arr,
        plan.out_grid.centres,
        profiles,
        series,
        plan.status,
        storage,
        plan.info_total,
        plan.phases,
        plan.events,
        wall_time=wall,
        notes=plan.notes,
    )
    status.decide(result, plan.steady_stop, plan.monitor)
    return result


class _FedPlan:
    """The phases of a fed run (:class:`heaptransient.run.driver.Plan`): a heap, or a plane then a pile."""

    def __init__(
        self,
        scene: Scene,
        storage: Any,
        trackers: Iterable[Any],
        on_record: Callable[[float, dict[str, float]], None] | None,
        prepared: tuple[FeedSchedule, FedColumnPDE, DepthGrid] | None,
        checkpoint: Callable[[dict[str, Any]], None] | None,
        resume: dict[str, Any] | None,
        progress: bool,
    ) -> None:
        from pde.trackers.interrupts import FixedInterrupts

        self.scene, self.storage, self.on_record, self.checkpoint = scene, storage, on_record, checkpoint
        self.schedule, self.eq, self.out_grid = prepared if prepared is not None else prepare(scene)
        self.times = scene.run.store_times()
        loop: dict[str, Any] = {  # what a checkpoint carries over (snapshot)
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
        self.loop = loop
        self.phase: dict[str, Any] | None = None  # the running phase: kind, t_start
        self.solver_state: dict[str, Any] | None = None
        self.u_start: np.ndarray | None = None
        self.monitor_state: dict[str, Any] | None = None
        eq = self.eq
        if resume is not None:
            loop.update({k: resume[k] for k in ("events", "phases", "notes", "t", "dt", "plane_y", "info")})
            self.mass0 = resume["mass0"]
            if loop["plane_y"] is not None:
                eq = self.eq = pile_from_plane(eq, np.asarray(loop["plane_y"]), self.out_grid)
            self.u_start, eq.extra[...] = eq.unpack(np.asarray(resume["y"]))
            self.phase, self.solver_state, self.monitor_state = (
                resume["phase"],
                resume["solver_state"],
                resume["monitor"],
            )
        else:
            self.mass0 = eq.geometry.stored_mass(eq.surface)
        self.events: dict[str, float] = loop["events"]
        self.phases: list[dict[str, Any]] = loop["phases"]
        self.notes: list[str] = loop["notes"]
        self.info_total: dict[str, Any] = loop["info"]
        self.recorder = FedRecorder(
            self.out_grid,
            FixedInterrupts(self.times),
            storage,
            mass0=self.mass0,
            on_record=self._recorded if on_record is not None or checkpoint is not None else None,
        )
        if resume is not None:
            self.recorder.restore(*resume["history"])
        self.bar: ProgressBar | None = None
        self.trackers = list(trackers)
        if progress:
            from heaptransient.run.trackers import ProgressBar

            # the residual of the phase that is running (eq is rebound when a plane turns into a pile)
            self.bar = ProgressBar(
                eq,
                FixedInterrupts(self.times),
                residual=lambda u, t_: self.eq.residual(self.eq.pack(u), t_),
                close_on_finalize=False,
            )
            self.trackers.append(self.bar)
        self.t: float = loop["t"]
        self.dt: float = loop["dt"]
        self.status = "unfinished"
        self.monitor: PhaseMonitor | None = None
        self.steady_stop: SteadyStop | None = None
        self.resumed = resume is not None

    # ------------------------------------------------------------ snapshots
    def snapshot(self, t_now: float | None = None) -> dict[str, Any]:
        """At the last stored time, or at the step boundary a stop ended at: what a resumed run needs."""
        eq, recorder, monitor = self.eq, self.recorder, self.monitor
        assert monitor is not None, "a snapshot is taken once a phase has started"
        state = getattr(eq, "solver_state", None)
        t_now = recorder.times[-1] if t_now is None else t_now
        current = getattr(eq, "solver_info", None) or {}
        step_state = state if state is not None and state["t"] == t_now else None  # a stop ended at t_now
        if step_state is not None:
            y = np.array(step_state["y"])
        else:
            assert recorder.last_u is not None, "a snapshot follows a stored state"
            y = eq.pack(recorder.last_u)
        return {
            "t": t_now,
            "y": y,
            "mass0": self.mass0,
            "phase": self.phase,
            "events": dict(self.events),
            "phases": list(self.phases),
            "notes": list(self.notes),
            "plane_y": self.loop["plane_y"],
            "dt": self.loop["dt"],
            "info": _add_solver_info({**self.loop["info"]}, current),
            "monitor": monitor.state(),
            "solver_state": step_state,
        }

    def _recorded(self, t: float, values: dict[str, float], *, phase_change: bool = False) -> None:
        if self.on_record is not None:
            self.on_record(t, values)
        if self.checkpoint is not None and not phase_change:
            self.checkpoint(self.snapshot())

    # --------------------------------------------------------------- phases
    def first(self) -> Phase:
        scene, eq, schedule = self.scene, self.eq, self.schedule
        if (
            not self.resumed
            and eq.geometry.kind == "incline"
            and eq.surface >= _yield_depth(_tan(_incline_deg(scene)), scene.width, scene.material)
            and schedule.value(0.0) >= threshold_flux(_tan(_incline_deg(scene)), scene.width, scene.material)
        ):
            self.notes.append(
                "the initial layer is at least as deep as the yield depth h(θ_b) and the feed exceeds "
                "Q(θ_b, W): it is a pile from the start"
            )
            self.events.update(t_nucleation=0.0, q_nucleation=schedule.value(0.0), depth_nucleation=eq.surface)
            self.recorder.record(eq, eq.make_state().data, 0.0, phase_change=True)
            self.eq, self.loop["plane_y"] = _pile(eq, eq.pack(eq.make_state().data), self.out_grid)
        return self._next_phase()

    def _next_phase(self) -> Phase:
        from pde.trackers.interrupts import FixedInterrupts

        eq, t, recorder = self.eq, self.t, self.recorder
        state = eq.make_state(self.u_start)
        self.u_start = None
        monitor = self.monitor = PhaseMonitor(eq, self.events)
        if self.monitor_state is not None:  # what the interrupted run's monitor had seen
            monitor.restore(self.monitor_state)
            self.monitor_state = None
        later = self.scene.run.times_still_to_store(t, recorder.times[-1] if recorder.times else -math.inf)
        # the recorder and the steady stop: py-pde calls them at t, the solver at the later stored times
        at_start = StoredTimes.at_start(later, t)
        recorder.eq = eq
        recorder.interrupt = FixedInterrupts(at_start)
        if self.bar is not None:  # at the stored times only: extra interrupts would change the steps taken
            self.bar.interrupt = FixedInterrupts(later)
        sched = eq.schedule
        self.steady_stop = SteadyStop(
            eq,
            self.scene.run.steady_tol,
            FixedInterrupts(at_start),
            residual=lambda u, t_: eq.residual(eq.pack(u), t_),
            after=sched.last_change if sched.final > 0 else math.inf,
        )
        if self.phase is None:
            kind = "plane" if eq.geometry.kind == "incline" else ("pile" if eq.geometry.theta_base else "heap")
            self.phase = {"kind": kind, "t_start": t}
        return Phase(
            eq,
            state,
            t,
            self.scene.run.t_end,
            first_dt(self.dt, t, later),
            [recorder, *self.trackers, self.steady_stop],
            monitor,
            resume_state=self.solver_state,
            options={
                **solver_options(eq, self.scene.numerics),
                "landings": StoredTimes(later, t, [recorder, self.steady_stop]),
            },
            first_step=self.dt,
        )

    def after(self, outcome: Outcome) -> Phase | None:
        eq, recorder, scene = self.eq, self.recorder, self.scene
        stopped = getattr(eq, "solver_state", None)
        if (
            outcome.interrupted
            and self.checkpoint is not None
            and stopped is not None
            and stopped["f"] is not None
            and recorder.times
            and stopped["t"] > recorder.times[-1]
        ):
            # a stop ended the run at a step boundary after the last stored state (hours of steps on
            # a fine grid): the checkpoint takes that boundary, --resume goes on from it
            self.checkpoint(self.snapshot(stopped["t"]))
        self.solver_state = None
        solver_info = outcome.info
        _add_solver_info(self.info_total, solver_info)
        t = self.t = float(solver_info.get("t_reached", self.t))
        assert self.phase is not None and self.steady_stop is not None, "set when the phase started"
        self.phases.append({**self.phase, "t_end": t})
        self.phase = None
        stop = outcome.stop
        if outcome.interrupted:
            self.status = "interrupted"
            self.notes.append(f"interrupted by the user at t* = {t:.6g}")
            return None
        if stop is None:
            if self.steady_stop.t_steady is not None:
                self.status = "steady"
            return None
        recorder.record(eq, outcome.final.data, t, phase_change=True)
        self.dt = self.loop["dt"] = max(solver_info.get("dt_last", 1e-3), 1e-6)
        if stop == "nucleated":
            feed = _feed_of(scene)
            if scene.width is not None and feed.column_position < scene.width / scene.material.mu_w:
                self.status = "nucleated"
                self.notes.append(
                    f"a static layer nucleated at t = {self.events['t_nucleation']:.6g}; the reduced pile model "
                    f"needs the column at X ≥ W/μw = {scene.width / scene.material.mu_w:.4g} from the end (so "
                    "that the bottom stays below the flowing layer as the surface steepens); "
                    f"X = {feed.column_position:g}"
                )
                return None
            self.eq, self.loop["plane_y"] = _pile(eq, eq.pack(outcome.final.data), self.out_grid)
            return self._next_phase()
        if stop == "eroded":
            self.notes.append(
                f"the pile eroded back to θ_b at t = {self.events['t_eroded']:.6g} (the feed fell below Q(θ_b, W)); "
                "the reduced model does not turn the pile back into a plane flow"
            )
        return None


def _pile(plane: FedColumnPDE, y: np.ndarray, out_grid: DepthGrid) -> tuple[FedColumnPDE, np.ndarray]:
    """The pile continuing the plane state ``y``, and ``y`` (what a resumed run rebuilds it from)."""
    return pile_from_plane(plane, y, out_grid), np.array(y)
