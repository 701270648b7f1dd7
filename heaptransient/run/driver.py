"""The one driver loop of every run: phases of a column, each solved through py-pde (:func:`drive`).

A run is a sequence of :class:`Phase`\\ s. A fixed-drive run is one phase of a column
with a fixed surface; a fed run one phase (a heap) or two (a plane flow on an
incline, then the pile that nucleates on it). A :class:`Plan` says what the first
phase is and, from the :class:`Outcome` of each, what the next one is (None: the run
is over). Each phase is one ``eq.solve`` of py-pde with the solver of its column
(:func:`solver_options`), its trackers (the recorder, the caller's trackers, the
steady stop) and its event monitor, which the solver shows every step before
accepting it (:attr:`heaptransient.solvers.protocol.Column.monitor`;
:mod:`heaptransient.run.events`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:
    from heaptransient.run.events import Monitor

INTERRUPTED = "User interrupted simulation"
"""py-pde's stop reason when a requested stop (Ctrl-C, SIGTERM) ended the solve."""


@dataclass
class Phase:
    """One solve: the column ``eq`` from ``state`` over [t_start, t_end] with these trackers and monitor."""

    eq: Any
    state: Any
    t_start: float
    t_end: float
    dt: float
    trackers: list
    monitor: Monitor | None
    resume_state: dict | None = None
    options: dict = field(default_factory=dict)
    """The solver (``solver``, ``method``) and its tolerances (``rtol``, ``atol``)."""
    first_step: float | None = None
    """The solver's first step, when it is not ``dt`` (:func:`first_dt`)."""


@dataclass
class Outcome:
    """What a phase's solve gave: the final field, the solver's info, and why it ended."""

    phase: Phase
    final: Any
    info: dict
    interrupted: bool

    @property
    def stop(self) -> str | None:
        """The monitor's reason to stop (``info["stop"]``), None if the phase ended otherwise."""
        return self.info.get("stop")

    @property
    def t_reached(self) -> float:
        """The time the solver reached."""
        return float(self.info.get("t_reached", self.phase.t_start))


class Plan(Protocol):
    """The phases of a run: the first, then each next one from the outcome of the last (None: done)."""

    def first(self) -> Phase | None: ...

    def after(self, outcome: Outcome) -> Phase | None: ...


def solver_options(eq: Any, numerics: Any) -> dict[str, Any]:
    """The py-pde solver of the column ``eq`` and its settings: ``heap-fluidity`` (the non-local column or section),
    ``heap-section`` (the cross-channel section),
    ``heap-fed`` (moving surface), ``heap-exact`` or ``heap-implicit``."""
    tolerances = {"rtol": numerics.rtol, "atol": numerics.atol}
    from heaptransient.fluidity import model  # noqa: F401  (registers "heap-fluidity")
    from heaptransient.fluidity.state import FluidityState
    from heaptransient.section.model import SectionPDE

    if isinstance(eq, FluidityState):  # the fluidity column or section
        return {"solver": "heap-fluidity", "method": numerics.method, **tolerances}
    if isinstance(eq, SectionPDE):
        from heaptransient.section import solver  # noqa: F401  (registers "heap-section")

        return {"solver": "heap-section", "method": numerics.method, **tolerances}
    if eq.moving:
        from heaptransient.solvers import fed  # noqa: F401  (registers "heap-fed" with py-pde)

        return {"solver": "heap-fed", "method": numerics.method, **tolerances}
    if eq.exact:
        from heaptransient.solvers import exact  # noqa: F401  (registers "heap-exact")

        return {"solver": "heap-exact", **tolerances}  # one scheme: the exact-yield backward Euler
    from heaptransient.solvers import implicit  # noqa: F401  (registers "heap-implicit")

    return {"solver": "heap-implicit", "method": numerics.method, **tolerances}


def first_dt(dt: float, t: float, later: np.ndarray) -> float:
    """The dt handed to py-pde for a phase starting at t before the stored times ``later``.

    py-pde fires a tracker within half of this dt of its time, so it must be smaller
    than the gap to the next stored time, or that stored time fires at t (a duplicate
    row, a missing state): from a resumed t that is not a stored time, and at the start
    of a fed run's next phase, whose first step is the last one of the phase before
    (given to the solver as ``Phase.first_step``).
    """
    ahead = later[later > t]  # a resume at a stored time not yet stored stores t itself first
    if not len(ahead):
        return dt
    return min(dt, 1e-3 * (ahead[0] - t))


def solve_phase(phase: Phase) -> Outcome:
    """Run one phase through py-pde (its monitor set on the column)."""
    eq = phase.eq
    eq.monitor = phase.monitor
    final = eq.solve(
        phase.state,
        t_range=(phase.t_start, phase.t_end),
        dt=phase.dt,
        tracker=phase.trackers,
        ret_info=False,  # py-pde's info is a deep copy of eq.diagnostics (the state, the step history): read it there
        resume_state=phase.resume_state,
        **({} if phase.first_step is None else {"first_step": phase.first_step}),
        **phase.options,
    )
    info = eq.diagnostics  # this solve's: its controller's entries, and "solver", the solver's own info dict
    # py-pde's controller catches Ctrl-C, finalises the trackers and returns what it has
    interrupted = info.get("controller", {}).get("stop_reason") == INTERRUPTED
    return Outcome(phase, final, info["solver"], interrupted)


def drive(plan: Plan) -> tuple[list[Outcome], float]:
    """Run the phases of ``plan``: (their outcomes, the wall time in seconds)."""
    start = time.perf_counter()
    outcomes = []
    phase = plan.first()
    while phase is not None:
        outcome = solve_phase(phase)
        outcomes.append(outcome)
        phase = plan.after(outcome)
    return outcomes, time.perf_counter() - start
