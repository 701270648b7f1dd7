r"""Events of a run located where they happen: inside the step that crosses them, not at a stored time.

Each solver calls ``monitor(u0, t0, u1, t1)`` before it accepts a step from
:math:`(t_0, u_0)` to :math:`(t_1, u_1)`; the monitor answers ``"refine"`` (the step is
retried with a quarter of its length) or None (accepted). A step in which an event
threshold is crossed is refined until it is at most :data:`EVENT_TIME_TOL` of the
time reached long (:func:`short_enough`), and the event time is interpolated inside
it, so it does not depend on the storage cadence (``run.t_store``, ``run.t_end``)
that sets the steps elsewhere (at the default storage the solver takes about one
step per stored time, ≈ 4 % of t long).

Events of a fixed-drive run (:class:`FixedRunMonitor`):

arrest
    the last time the peak velocity :math:`\max_i|u_i|` falls to the creep velocity
    :math:`u_c` of the regularised static bed (:func:`~heaptransient.run.diagnostics.creep_velocity`;
    0 in the exact mode, where arrest is the first state that is exactly at rest),
    interpolating :math:`\log\max|u|` linearly in t (the decay is exponential-like
    there); ``t_start`` if the run starts at or below it and stays there;
acceleration
    (scenes that predict no steady state) the last time the surface acceleration
    :math:`a = dV_{surf}/dt`, evaluated from the force, :math:`a = V_{surf}(M^{-1}F(u))`,
    rises to half the asymptotic :math:`\cos\theta(\tan\theta - \mu_2)`
    (:func:`~heaptransient.run.diagnostics.predicted_surface_acceleration`),
    interpolated linearly in t.

The steady time needs no monitor: it is interpolated in log(residual) from the
solver's per-step residual history by :func:`log_crossing_time`. (Refining the step
around it too was tried: it moves ``t_steady`` of the default scene from 980.11 to
980.48, while with ``t_store = 1`` it is 985.50 — what t_steady depends on is the
trajectory's accuracy in the residual's tail, not where in a step it is placed.)

Before these were located, the arrest was the first stored time after it (1.7 %
late on the spin-down of ``tests/run/test_events.py``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt

from heaptransient.run import diagnostics as diag
from heaptransient.tools.reductions import peak

if TYPE_CHECKING:
    from heaptransient.column.model import HeapFlowPDE

EVENT_TIME_TOL = 1e-5
"""Longest step, relative to the time reached (absolute before t = 1), inside which an event time is interpolated."""


def short_enough(t0: float, t1: float) -> bool:
    """Whether the step from t0 to t1 is short enough to interpolate an event inside it (:data:`EVENT_TIME_TOL`)."""
    return t1 - t0 <= EVENT_TIME_TOL * max(1.0, abs(t1))


def peak_speed(u: np.ndarray) -> float:
    """:math:`\\max_i |u_i|` of an array of any shape, compiled (the solver asks it at every step; numpy's
    ``max(np.max(u), -np.min(u))``, the same value, costs ≈ 5 µs of Python per call, and ``np.abs(u)`` a copy)."""
    return float(peak(u))


def log_interpolate(t0: float, v0: float, t1: float, v1: float, level: float) -> float:
    """Time in [t0, t1] where ``v`` reaches ``level``, interpolating log v linearly (v0, v1, level > 0); t1 otherwise."""
    if v0 <= 0 or v1 <= 0 or level <= 0 or v0 == v1:
        return float(t1)
    frac = (math.log(v0) - math.log(level)) / (math.log(v0) - math.log(v1))
    return float(t0 + min(max(frac, 0.0), 1.0) * (t1 - t0))


def log_crossing_time(
    times: npt.ArrayLike, values: npt.ArrayLike, level: float, after: float = -math.inf
) -> float | None:
    """First time at or after ``after`` when ``values`` falls below ``level``, log-interpolated between samples (None if never)."""
    times, values = np.asarray(times, dtype=float), np.asarray(values, dtype=float)
    below = np.nonzero((values < level) & (times >= after))[0]
    if below.size == 0:
        return None
    i = int(below[0])
    if i == 0 or times[i - 1] < after:
        return float(times[i])
    return log_interpolate(times[i - 1], values[i - 1], times[i], values[i], level)


class Monitor(Protocol):
    """The event monitor of a phase of a run (:mod:`heaptransient.run.driver`), seen by the solver before each step.

    ``monitor(y0, t0, y1, t1)`` returns None (accept the step), ``"refine"`` (retry it a
    quarter as long: an event lies inside it) or a reason to stop after it; events
    go to the monitor's attributes or the run's ``events``. Implemented by
    :class:`FixedRunMonitor` (a fixed column) and
    :class:`heaptransient.run.fed_simulation.PhaseMonitor` (the phases of a fed run,
    whose ``state()``/``restore()`` carry what it has seen across a checkpoint; a
    resumed fixed run starts a new monitor from its state).
    """

    # positional-only: the solvers call it so, and a fixed column names its state u, a fed one y
    def __call__(self, y0: np.ndarray, t0: float, y1: np.ndarray, t1: float, /) -> str | None: ...


class FixedRunMonitor:
    """Locates the arrest and the acceleration of a fixed-drive run (see the module docstring).

    After the run, :attr:`t_arrest` is the time since which the flow is arrested
    (None while it flows) and :attr:`t_accel` the time since which the surface
    accelerates at least at the threshold (None if not; only for scenes whose
    closed form predicts acceleration).
    """

    def __init__(self, eq: HeapFlowPDE, u_start: np.ndarray, t_start: float = 0.0, creep: float | None = None) -> None:
        self.eq = eq
        self.creep = diag.creep_velocity(eq) if creep is None else creep
        """The arrest level: the column's creep velocity (``creep``: another model's, the section's)."""
        self.peak = self.speed(u_start)
        self.t_arrest: float | None = float(t_start) if self.peak <= self.creep else None
        a_pred = diag.predicted_surface_acceleration(eq)
        self.accel_level = 0.5 * a_pred if eq.steady.regime == "accelerating" and a_pred > 0 else None
        self.t_accel: float | None = None
        self.accel: float | None = None
        if self.accel_level is not None:
            self.accel = self.surface_acceleration(u_start, t_start)
            self.t_accel = float(t_start) if self.accel >= self.accel_level else None

    def state(self) -> dict[str, float | None]:
        """What the monitor remembers of the last step it accepted (a checkpoint keeps it)."""
        return {"peak": self.peak, "t_arrest": self.t_arrest, "accel": self.accel, "t_accel": self.t_accel}

    def restore(self, memory: dict[str, float | None]) -> None:
        """Take over the memory of the monitor of an interrupted run (:meth:`state`): the resumed run sees what it saw.

        A resumed run's solver goes on from where the interrupted one was, which may lie
        after the stored time it resumes at (stored states are interpolated between steps):
        a monitor built from the stored state would compare the next step with that state.
        """
        peak = memory["peak"]
        assert peak is not None
        self.peak = float(peak)
        self.t_arrest, self.accel, self.t_accel = memory["t_arrest"], memory["accel"], memory["t_accel"]

    def speed(self, u: np.ndarray) -> float:
        r"""The flow speed the arrest is judged by: :math:`\max_i|u_i|` of the state u (:func:`peak_speed`)."""
        return peak_speed(u)

    def final_speed(self, result: Any) -> float:
        """:meth:`speed` of a run's last stored state (the status's arrest test)."""
        return peak_speed(result.u[-1])

    def arrest_note(self, result: Any) -> str | None:
        """Why an arrested run stopped where the closed form flows (None where it does not flow)."""
        cf = self.eq.steady
        if cf.regime not in ("pile", "plane"):
            return None
        return (
            f"the closed form flows (V_surf = {cf.v_surf:.3g}) slower than the creep of the "
            f"regularised bed ({self.creep:.3g}): the regularisation hides this flow; use "
            "regularisation='exact' (or a much smaller eps)"
        )

    def surface_acceleration(self, u: np.ndarray, t: float) -> float:
        """:math:`dV_{surf}/dt` of state u: the surface value of :math:`M^{-1}F(u, t)`."""
        eq = self.eq
        return float(eq.grid.surface_value(eq.rate(u, t) / eq.mass))

    def __call__(self, u0: np.ndarray, t0: float, u1: np.ndarray, t1: float) -> str | None:
        long_step = not short_enough(t0, t1)
        peak1 = self.speed(u1)
        t_arrest = self.t_arrest
        if peak1 > self.creep:
            t_arrest = None
        elif self.peak > self.creep:  # falls to the creep velocity inside this step
            if long_step:
                return "refine"
            t_arrest = log_interpolate(t0, self.peak, t1, peak1, self.creep) if self.creep > 0 else float(t1)
        accel0 = accel1 = self.accel
        t_accel = self.t_accel
        if self.accel_level is not None and accel0 is not None:  # both set, or neither (__init__)
            accel1 = self.surface_acceleration(u1, t1)
            level = self.accel_level
            if accel1 < level:
                t_accel = None
            elif accel0 < level:  # rises to the threshold inside this step
                if long_step:
                    return "refine"
                frac = (level - accel0) / (accel1 - accel0)
                t_accel = float(t0 + frac * (t1 - t0))
        self.peak, self.t_arrest, self.accel, self.t_accel = peak1, t_arrest, accel1, t_accel
        return None
