r"""What the solvers need of a column: the protocol they talk to, and the compiled entry point it implements.

The solvers of this package integrate :math:`M\dot y = F(y, t)` for a state
:math:`y = (v, e)` of N cell values and ``extra`` surface unknowns (none for a fixed
surface; the surface variable s and the outflux A for a moving one). They know no
scene, no effect and no column class: everything they use is declared here.

:class:`Column` (a :class:`typing.Protocol`) lists the Python side: the mass, the
rate, the error scales, the steady residual, the breakpoints of the explicit time
dependence, the compiled parameters of the assembler, and the two declared
attributes through which a solver hands its state to trackers and checkpoints
(:attr:`Column.solver_state`, :attr:`Column.solver_info`).

:func:`assemble` is the compiled side: a stub that the column overloads (numba
``@overload``) for the type of its compiled parameters
(:meth:`Column.compiled`). A compiled Newton (:mod:`heaptransient.solvers.newton`)
calls it; numba then compiles one specialisation per column type — per set of
effects that are on — and caches it on disk.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import numpy as np


def assemble(system: Any, y: np.ndarray, q_in: float, dest: Any, with_jac: bool) -> None:
    r"""F(y) and, with ``with_jac``, its derivatives into ``dest`` = (out, jac, a, c).

    ``system`` is what :meth:`Column.compiled` returns; ``q_in`` the feed at the time
    of the evaluation (unused for a fixed surface); ``out`` F(y) (N values, then the
    surface rows of a moving surface); ``jac`` the tridiagonal block (3, N) in LAPACK
    band layout; ``a`` = :math:`\partial F/\partial\dot s` and ``c`` = :math:`\partial F/\partial s`
    (moving surface only). Only compiled code calls it: a column overloads it with
    ``numba.extending.overload``.
    """
    raise NotImplementedError("assemble runs compiled only; the column overloads it for its parameter type")


@dataclass(frozen=True)
class Border:
    r"""The affine surface rows of a moving column: :math:`\dot s = \kappa(Q_{in} - w\cdot v)`, :math:`\dot A = w\cdot v`."""

    kappa: float
    weights: np.ndarray


class Column(Protocol):
    """The column as the solvers see it (implemented by :class:`heaptransient.column.model.ColumnPDE`)."""

    mass: np.ndarray
    """Lumped mass of every unknown, (N + extra,)."""
    cells: int
    velocity_scale: float
    """Reference velocity of the absolute tolerance (atol·v_ref)."""
    state_scale: float
    """Reference size of the surface variable s (moving surface only)."""
    solver_state: dict[str, Any] | None
    """Set by the solver at every step boundary it hands back: what a resumed run needs to continue exactly."""
    solver_info: dict[str, Any] | None
    """The running solver's counters (read by checkpoints between steps)."""
    monitor: Any
    """None, or ``monitor(y0, t0, y1, t1) -> None | "refine" | reason`` called before a step is accepted."""

    @property
    def border(self) -> Border | None:
        """The surface rows of a moving column; None for a fixed surface (tridiagonal system)."""

    def pack(self, u: np.ndarray) -> np.ndarray:
        """State vector y of the field values u (and the column's surface unknowns)."""

    def unpack_into(self, y: np.ndarray, u: np.ndarray) -> None:
        """Write the field values of y into u and keep y's surface unknowns."""

    def rate(self, y: np.ndarray, t: float, piece: int | None = None) -> np.ndarray:
        """F(y, t) (numpy form)."""

    def compiled(self, t: float) -> Any:
        """The compiled parameters of :func:`assemble` at time t (explicit forcing evaluated at t)."""

    def feed(self, t: float, piece: int | None) -> float:
        """Q_in(t) on the given piece of the schedule (0 for a fixed surface)."""

    def error_scale(self, y0: np.ndarray, y1: np.ndarray | None, atol: float, rtol: float) -> np.ndarray:
        """atol·ref + rtol·|y| per unknown; inf where an unknown is not error-controlled."""

    def step_residual(self, y: np.ndarray, t: float, piece: int | None, rate: np.ndarray) -> float:
        """Steady residual of the accepted state y with known rate F(y, t)."""

    def next_breakpoint(self, t: float) -> float:
        """The first knot of the explicit time dependence after t (inf: none)."""

    def piece_of_step(self, t0: float, t1: float) -> int | None:
        """Which smooth piece of the time dependence the step [t0, t1] lies on (None: no pieces)."""

    def yield_problem(self) -> YieldProblem:
        """The pieces of the exact-yield step (:class:`YieldProblem`)."""

    def body_force(self, t: float) -> np.ndarray:
        """The u-independent part of F at time t (gravity, forcing)."""


class Landings(Protocol):
    """Times a solver lands on and reports itself, between the times py-pde hands it back (solver option ``landings``).

    py-pde's controller runs its tracker loop each time the stepper returns; with
    ``landings`` the stepper also lands on :meth:`next_time` (a step is clipped to it,
    exactly as to the end of a stepper call, so the steps taken are those of a stepper
    handed back at every one of them) and shows the state there to :meth:`land`
    without returning. The stored times of a run are its landings (a recorder and a
    steady stop: :class:`heaptransient.run.landings.StoredTimes`), so py-pde's loop
    runs only at the times of the trackers it still calls itself (progress bars,
    checkpoints, CSV rows), not at every stored time.
    """

    def next_time(self, t: float) -> float:
        """The first landing after t (inf: none left)."""

    def land(self, state: Any, t: float) -> str | None:
        """The stepper stands at the landing t with ``state`` (the py-pde field, written); a reason to stop there, or None.

        On a reason the stepper returns t to py-pde (whose trackers of t then run)
        and ends the run with :class:`~pde.trackers.base.FinishedSimulation` at its next call.
        """


class FixedDrive:
    """What a column under a fixed surface with no explicit time dependence answers the solvers alike
    (the cross-channel section, the fluidity column): no feed, no breakpoints, no pieces, no surface rows."""

    border: Border | None = None
    """A fixed surface: no surface rows."""
    state_scale = 1.0

    def feed(self, t: float, piece: int | None = None) -> float:
        """No feed: 0."""
        return 0.0

    def next_breakpoint(self, t: float) -> float:
        """No explicit time dependence: inf."""
        return math.inf

    def piece_of_step(self, t0: float, t1: float) -> int | None:
        """No pieces."""
        return None


@dataclass(frozen=True)
class YieldProblem:
    r"""The column as an incremental energy (exact-yield step): faces 1..N, cells 1..N.

    ``pressure`` and ``spacing`` on faces, ``mu_s``, ``dmu`` = μ2 − μs, ``i0`` of the
    μ(I) law and ``wall`` the Coulomb coefficient :math:`w_i` per cell (zeros without walls).
    """

    mass: np.ndarray
    pressure: np.ndarray
    spacing: np.ndarray
    mu_s: float
    dmu: float
    i0: float
    wall: np.ndarray
