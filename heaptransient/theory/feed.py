r"""Feed schedules :math:`Q_{in}(t)`: the flux a hopper feeds into the channel segment.

A schedule is piecewise linear in time, given by knots :math:`(t_k, Q_k)` with
:math:`t_0 = 0`, constant before the first and after the last knot. A step is two
knots at the same time (the value is right-continuous, :math:`Q_{in}(t_s) = Q_1`).
The kinds of :class:`heaptransient.config.scene.Feed`:

``constant``  :math:`Q_{in} = Q_0`;
``step``      :math:`Q_0` before ``time``, ``flux_to`` after;
``ramp``      :math:`Q_0`, then linearly to ``flux_to`` over ``[time, time + duration]``;
``table``     linear interpolation of ``(times, values)``.

The fed mass :math:`\int_{t_0}^{t_1} Q_{in}\,dt` is exact (trapezoids between knots).
Between two knots :math:`Q_{in}` is one linear piece; a time integrator that
lands on every knot and integrates linear functions exactly (TR-BDF2, backward
Euler does not) reproduces the fed mass to round-off. :meth:`FeedSchedule.piece`
names the piece in force on a step so that a step ending on a jump uses the value
before it.
"""

from __future__ import annotations

import bisect
import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import numpy.typing as npt

    from heaptransient.theory.protocols import Feed


class FeedSchedule:
    """Piecewise linear :math:`Q_{in}(t)` through the knots ``(times, values)`` (times non-decreasing)."""

    def __init__(self, times: npt.ArrayLike, values: npt.ArrayLike) -> None:
        t = np.asarray(times, dtype=float)
        v = np.asarray(values, dtype=float)
        if t.ndim != 1 or t.shape != v.shape or t.size == 0:
            raise ValueError("feed schedule: times and values must be 1-d and of the same, nonzero length")
        if np.any(np.diff(t) < 0) or t[0] < 0:
            raise ValueError("feed schedule: times must be ≥ 0 and non-decreasing")
        if t[0] > 0:  # the schedule starts at t = 0 with its first value
            t, v = np.r_[0.0, t], np.r_[v[0], v]
        self.times, self.values = t, v
        # the knots as Python floats too: the solver asks for a piece and a value every step, and
        # bisect on a list answers in a fraction of np.searchsorted's call overhead (the same index)
        self._t, self._v = t.tolist(), v.tolist()
        dt = np.diff(t)
        self._cumulative = np.r_[0.0, np.cumsum(0.5 * dt * (v[1:] + v[:-1]))].tolist()

    @classmethod
    def from_feed(cls, feed: Feed) -> FeedSchedule:
        """The schedule of a feed (a :class:`heaptransient.config.scene.Feed`; :class:`~heaptransient.theory.protocols.Feed` says what is read)."""
        q0 = feed.flux
        if feed.kind == "constant":
            return cls([0.0], [q0])
        if feed.kind == "step":
            # Feed.__post_init__ guarantees flux_to for a step or a ramp, tuples for a table
            return cls([0.0, feed.time, feed.time], [q0, q0, feed.flux_to])  # type: ignore[arg-type]
        if feed.kind == "ramp":
            return cls([0.0, feed.time, feed.time + feed.duration], [q0, q0, feed.flux_to])  # type: ignore[arg-type]
        if feed.kind == "table":
            return cls(feed.times, feed.values)  # type: ignore[arg-type]
        raise ValueError(f"feed.kind = {feed.kind!r} is not known")

    # ------------------------------------------------------------ pieces
    @property
    def breakpoints(self) -> npt.NDArray[np.float64]:
        """The knot times (sorted, unique)."""
        return np.unique(self.times)

    @property
    def last_change(self) -> float:
        """Time of the last knot: from then on :math:`Q_{in}` is constant."""
        return float(self.times[-1])

    @property
    def final(self) -> float:
        """:math:`Q_{in}` after the last knot."""
        return float(self.values[-1])

    def piece(self, t: float) -> int:
        """Index k of the linear piece :math:`[t_k, t_{k+1})` holding time ``t`` (right-continuous).

        Index ``len(times) - 1`` is the constant tail after the last knot.
        """
        return bisect.bisect_right(self._t, t) - 1  # np.searchsorted(times, t, side="right") - 1

    def piece_of_step(self, t0: float, t1: float) -> int:
        """The piece in force on a step from ``t0`` to ``t1`` that crosses no knot."""
        return self.piece(0.5 * (t0 + t1))

    def next_breakpoint(self, t: float) -> float:
        """The first knot time after ``t`` (``inf`` if none)."""
        later = bisect.bisect_right(self._t, t * (1 + 1e-14) + 1e-300)  # the first knot above
        return self._t[later] if later < len(self._t) else math.inf

    def value(self, t: float, piece: int | None = None) -> float:
        """:math:`Q_{in}(t)`; with ``piece``, the linear piece ``piece`` extended to ``t``."""
        k = self.piece(t) if piece is None else piece
        t_k, v_k = self._t, self._v
        if k < 0:
            return v_k[0]
        if k >= len(t_k) - 1:
            return v_k[-1]
        span = t_k[k + 1] - t_k[k]
        if span == 0:
            return v_k[k + 1]
        return float(v_k[k] + (v_k[k + 1] - v_k[k]) * (t - t_k[k]) / span)

    # ---------------------------------------------------------- integrals
    def cumulative(self, t: float) -> float:
        r"""Fed mass since t = 0: :math:`\int_0^t Q_{in}\,dt'` (exact)."""
        if t <= 0:
            return 0.0
        k = self.piece(t)  # the lists, not the arrays: every stored state of a fed run asks (the same numbers)
        t_k, v_k = self._t, self._v
        q_k = v_k[k] if k < len(t_k) - 1 else v_k[-1]
        return float(self._cumulative[k] + 0.5 * (t - t_k[k]) * (q_k + self.value(t, k)))

    def integral(self, t0: float, t1: float) -> float:
        r""":math:`\int_{t_0}^{t_1} Q_{in}\,dt` (exact)."""
        return self.cumulative(t1) - self.cumulative(t0)

    def maximum(self, t0: float = 0.0, t1: float = math.inf) -> float:
        """Largest :math:`Q_{in}` on [t0, t1]."""
        inside = self.values[(self.times >= t0) & (self.times <= t1)]
        return float(max([self.value(t0), self.value(min(t1, self.last_change + 1.0)), *inside]))

    def __repr__(self) -> str:
        knots = ", ".join(f"({t:g}, {v:g})" for t, v in zip(self.times, self.values))
        return f"FeedSchedule([{knots}])"
