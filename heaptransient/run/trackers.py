"""Trackers and helpers of a run that are not tied to its output files.

:class:`ProgressBar` (a tqdm bar of the way to steady state) is used by plain runs
(:mod:`heaptransient.output.rundir`) and fed runs (:mod:`heaptransient.run.fed_simulation`);
:class:`Throttle` limits how often a checkpoint is written (plain and fed run
directories). They live here, below both, so that the running modules need not
import the output module (which imports them: no import cycle).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from pde.trackers.base import TrackerBase

    from heaptransient.column.model import ColumnPDE


def tracker_base() -> type[TrackerBase]:
    """py-pde's ``TrackerBase``, imported when a tracker class is defined (importing this module loads py-pde)."""
    from pde.trackers.base import TrackerBase

    return TrackerBase


class ProgressBar(tracker_base()):  # type: ignore[misc]  # py-pde's TrackerBase, imported when this is defined
    """A tqdm bar (on stderr) of the way to steady state, updated in simulation time.

    Progress is the larger of t/t_end and the fraction of the way, in
    log(residual), from the first residual down to ``run.steady_tol``.
    """

    def __init__(
        self,
        eq: ColumnPDE,
        interrupts: Any,
        *,
        residual: Callable[[np.ndarray, float], float] | None = None,
        close_on_finalize: bool = True,
    ) -> None:
        super().__init__(interrupts=interrupts)
        self.eq = eq
        self.residual = residual if residual is not None else eq.residual  # residual(u, t)
        self.close_on_finalize = close_on_finalize  # False: one bar over several solves (a fed run's phases)
        self.bar: Any = None  # the tqdm bar, from the first initialize to close
        self._r0: float | None = None

    def initialize(self, field: Any, info: dict[str, Any] | None = None) -> float:
        from tqdm.auto import tqdm

        if self.bar is not None:
            return super().initialize(field, info)
        self.bar = tqdm(
            total=1000,
            desc=self.eq.scene.name,
            unit="‰",
            leave=True,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {postfix} [{elapsed}]",
        )
        return super().initialize(field, info)

    def handle(self, field: Any, t: float) -> None:
        run = self.eq.scene.run
        res = self.residual(field.data, t)
        frac = t / run.t_end if run.t_end > 0 else 1.0
        if math.isfinite(res) and res > 0:
            if self._r0 is None:
                self._r0 = max(res, 10 * run.steady_tol)
            span = math.log(self._r0 / run.steady_tol)
            frac = max(frac, math.log(self._r0 / max(res, run.steady_tol)) / span)
        self.bar.n = int(1000 * min(frac, 1.0))
        self.bar.set_postfix_str(f"t*={t:.4g} residual={res:.2e}", refresh=False)
        self.bar.refresh()

    def finalize(self, info: dict[str, Any] | None = None) -> None:
        super().finalize(info)
        if self.close_on_finalize:
            self.close()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class Throttle:
    """Writes the latest offered item at most every ``interval`` seconds of wall time; :meth:`flush` writes the rest.

    Checkpoints are throttled: a resume cuts the stored states back to its
    checkpoint and computes them again, identically, so a checkpoint a little
    behind the storage loses nothing — while writing (and renaming) one at each of
    the ≈ 200 stored times of a short run cost more than the run's stepping.
    Whoever stops a run flushes, so a stop by Ctrl-C or SIGTERM leaves the
    checkpoint of the last stored state; after a SIGKILL it is at most
    ``interval`` behind.
    """

    def __init__(self, write: Callable[[Any], object], interval: float = 0.5) -> None:
        self.write, self.interval = write, interval
        self.pending: Any = None
        self._last: float | None = None

    def offer(self, item: Any) -> None:
        self.pending = item
        now = time.monotonic()
        if self._last is None or now - self._last >= self.interval:
            self.flush()

    def flush(self) -> None:
        if self.pending is not None:
            item, self.pending = self.pending, None
            self.write(item)
            self._last = time.monotonic()
