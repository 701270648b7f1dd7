"""Memory and disk a run will need, checked before anything is allocated or written.

:func:`estimate` predicts a run's peak resident memory and the size of its
``states.h5`` from the number of cells N and the number S of stored states
(every time of ``scene.run.store_times()``; a run that turns steady stores
fewer, so this is an upper bound)::

    memory      ≈ BASE + N·(per cell) + S·N·(per stored value) [+ S·N·(plots)]
    states.h5   ≈ S·N·8 B + N·FILE_PER_CELL

:func:`check_fits` refuses, with one :class:`~heaptransient.errors.InputError`
line naming the field to change, a run that would not fit the machine's
available memory (or ``max_memory``) or the free disk at its output directory.

How the constants were measured (Linux, Python 3.11, py-pde 0.59, numba 0.68):
peak resident memory (``VmHWM`` of ``/proc/self/status``) of whole
``run_to_directory`` / ``run_fed_to_directory`` runs in fresh processes, with
``t_end`` and ``t_store`` chosen to store S = 2 or ≈ 100–200 states:

- fixed drive, S = 2, no plots: 296 MB at N = 10^5, 461 MB at 4·10^5, 700 MB at
  10^6. The largest slope between two of them is 550 B per cell: the grid and
  the effects' arrays, the Newton's work arrays, the depths and the closed form
  as JSON lists and text for the HDF5 attributes, the diagnostics' temporaries.
  :data:`PER_CELL` = 560 B with :data:`BASE` = 250 MB lies above all three.
- per stored value (S = 101 against S = 2 at N = 10^5): 9.3 B. A run directory
  holds no state in memory while it runs, but the
  :class:`~heaptransient.run.result.Result` reads every stored state back at the
  end (8 B each). :data:`PER_STORED` = 10 B. In memory
  (:func:`~heaptransient.run.simulation.simulate` with its default
  ``pde.MemoryStorage``) the storage holds them too: 14.7 B measured the same
  way, :data:`PER_STORED_IN_MEMORY` = 16 B.
- the plots: 85 B per stored value more (the kymograph is a ``pcolormesh`` of
  every stored state and cell): :data:`PLOTS_PER_STORED` = 90 B; the animation
  15 B more (it reads the run back): :data:`ANIMATE_PER_STORED` = 16 B.
- fed runs: 305 MB at N = 10^5 and 506 MB at 4·10^5 (stopped by SIGTERM within
  their first step: setup, Newton iterations, the end of the run), a slope of
  670 B per cell (the numpy Newton on the bordered column makes its temporaries
  per iteration): :data:`FED_PER_CELL` = 700 B. The recorder keeps every profile
  while it runs and makes an array of them at the end: 18–20 B per stored value
  (N = 5000, S = 2, 101, 201), :data:`FED_PER_STORED` = 20 B.
- non-local runs (``rheology=nonlocal``) store two fields, u and g: every per-stored
  rate counts twice. The fluidity column (uniform grid, S = 2): 387 MB at N = 10^5,
  1010 MB at 4·10^5, 2.08 kB per cell (the sparse Jacobian of (u, g) on its CSR
  pattern, the banded LU's storage, the numpy operator's face arrays):
  :data:`NONLOCAL_PER_CELL` = 2.2 kB. The non-local section (the half channel; N
  counted as N_z × cells_y): 282 MB at 400 × 64, 510 MB at 800 × 128, 2.98 kB per cell
  and growing with N (SuperLU's fill-in): :data:`NONLOCAL_SECTION_PER_CELL` = 3.5 kB.
  The local section keeps the column's rates (a lower bound, not measured).
- ``states.h5``: py-pde stores the states gzip-compressed (a state at rest takes
  almost nothing), so 8 B per value, uncompressed, is the bound; the depths and
  the closed form are HDF5 attributes as JSON text, ≈ 58 B per cell, written
  twice (when the file is opened and when it is closed; HDF5 does not reuse the
  space): 121 B per cell measured at N = 10^5 and 10^6 (577 MB at 5·10^6 cells
  with one state). :data:`FILE_PER_CELL` = 125 B. Each ``--resume`` writes them
  once more; this check is made for a new run only.

For example, 10^6 cells with the default 251 store times: ≈ 3.3 GB of memory
without the plots (≈ 26 GB with them), ≈ 2.1 GB of ``states.h5``.

The available memory is ``MemAvailable`` of ``/proc/meminfo`` (or the physical
memory, ``os.sysconf``), lowered to a cgroup's limit if one is set.
"""

from __future__ import annotations

import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from heaptransient.config.scene import DEFAULT_CELLS_Y
from heaptransient.errors import InputError
from heaptransient.tools.paths import _first_existing_parent

if TYPE_CHECKING:
    from heaptransient.config.scene import Scene

BASE = 250e6
"""Bytes of a run before it has any cell: the interpreter, numpy, numba, py-pde, h5py."""
PER_CELL = 560.0
"""Bytes per cell of a fixed-drive run (setup, solver, diagnostics)."""
FED_PER_CELL = 700.0
"""Bytes per cell of a fed run."""
NONLOCAL_PER_CELL = 2200.0
"""Bytes per cell of a non-local (fluidity) column run: u and g, the block-tridiagonal Jacobian and its banded LU."""
NONLOCAL_SECTION_PER_CELL = 3500.0
"""Bytes per cell (N_z × cells_y) of a non-local section run: the 5-point Jacobian of u and g and SuperLU's factors."""
PER_STORED = 10.0
"""Bytes per stored value (state × cell) of a run that writes its states to a file."""
PER_STORED_IN_MEMORY = 16.0
"""Bytes per stored value of :func:`~heaptransient.run.simulation.simulate` with an in-memory storage."""
FED_PER_STORED = 20.0
"""Bytes per stored value of a fed run (its recorder keeps every profile)."""
PLOTS_PER_STORED = 90.0
"""Bytes per stored value of the plots (the kymograph draws every stored value)."""
ANIMATE_PER_STORED = 16.0
"""Bytes per stored value of the animation (it reads the run directory back while the result is alive)."""
FILE_PER_STORED = 8.0
"""Bytes per stored value in ``states.h5`` (float64; gzip rarely saves much on a flowing profile)."""
FILE_PER_CELL = 125.0
"""Bytes per cell of ``states.h5`` beyond the states: the depths and closed form as JSON attributes, twice."""
OTHER_FILES_PER_CELL = 64.0
"""Bytes per cell of the checkpoint (up to four arrays of a fed run, the old one and its replacement)."""
OTHER_FILES = 5e6
"""Bytes of the small files: scene, summary, plots, an animation."""
OTHER_FILES_PER_STATE = 300.0
"""Bytes per stored state of ``diagnostics.csv`` (a row of up to 17 numbers)."""

_MANY = 10**6  # above this many stored times the count is computed, not listed (store_times() would allocate them)


@dataclass(frozen=True)
class Estimate:
    """What a run will need at most: peak memory and the bytes it writes (all in bytes)."""

    cells: int
    states: int
    """Stored states (every store time; a run that turns steady stores fewer)."""
    memory: float
    """Peak resident memory of the process."""
    states_file: float
    """Size of ``states.h5``."""
    disk: float
    """Everything the run directory will hold (``states.h5``, checkpoint, small files)."""

    def __str__(self) -> str:
        return (
            f"{self.cells} cells × {self.states} stored states: ≈ {format_bytes(self.memory)} of memory, "
            f"≈ {format_bytes(self.states_file)} in states.h5"
        )


def format_bytes(value: float) -> str:
    """``7.83 TB``, ``25.1 GB``, ``310 MB`` … (decimal units, three significant digits)."""
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if value >= size:
            return f"{value / size:.3g} {unit}"
    return f"{value:.0f} B"


def stored_states(scene: Scene) -> int:
    """Upper bound of the states the run stores: every store time (a fed run: and its two phase changes).

    Counted without listing them when there are very many (a tiny ``t_store``):
    ``store_times()`` would allocate an array of them all.
    """
    run = scene.run
    if run.t_store is not None and run.t_end / run.t_store > _MANY:
        count = int(min(run.t_end / run.t_store, 1e18)) + 2
    else:
        count = len(run.store_times())
    return count + (2 if scene.feed is not None else 0)


def _rates(scene: Scene, plots: bool, states_in_memory: bool, animate: bool = False) -> tuple[float, float]:
    """(bytes per cell, bytes per stored value) of the memory estimate."""
    if scene.feed is not None:  # an in-memory storage holds another copy of the recorder's profiles
        per_cell, per_stored = FED_PER_CELL, FED_PER_STORED + (8.0 if states_in_memory else 0.0)
    else:
        per_cell, per_stored = PER_CELL, (PER_STORED_IN_MEMORY if states_in_memory else PER_STORED)
    per_stored += (PLOTS_PER_STORED if plots else 0.0) + (ANIMATE_PER_STORED if animate else 0.0)
    if scene.rheology.nonlocal_law:
        section = scene.numerics.model == "section"
        per_cell = NONLOCAL_SECTION_PER_CELL if section else NONLOCAL_PER_CELL
    return per_cell, fields(scene) * per_stored


def fields(scene: Scene) -> int:
    """The fields a run stores per cell and state: u, and g with the non-local law (module docstring)."""
    return 2 if scene.rheology.nonlocal_law else 1


def estimate(scene: Scene, *, plots: bool = False, animate: bool = False, states_in_memory: bool = False) -> Estimate:
    """Peak memory and output sizes of running ``scene`` (module docstring: the formula and its constants).

    ``plots`` / ``animate``: the run draws its plots / its animation at the end (from
    every stored value); ``states_in_memory``: the states go to an in-memory
    storage (``simulate()`` without one).
    Nothing is allocated: safe for any number of cells.
    """
    cells = int(scene.numerics.cells)
    if scene.numerics.model == "section":  # N_y·N_z cells (the column's rates per cell: a lower bound there)
        cells *= scene.numerics.section_cells_y
    states = stored_states(scene)
    values = float(cells) * states
    per_cell, per_stored = _rates(scene, plots, states_in_memory, animate)
    memory = BASE + cells * per_cell + values * per_stored
    states_file = fields(scene) * values * FILE_PER_STORED + cells * FILE_PER_CELL
    disk = states_file + cells * OTHER_FILES_PER_CELL + states * OTHER_FILES_PER_STATE + OTHER_FILES
    return Estimate(cells=cells, states=states, memory=memory, states_file=states_file, disk=disk)


def available_memory() -> float:
    """Bytes this process may still use: ``MemAvailable`` (else the physical memory), within a cgroup limit."""
    available = None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    available = float(line.split()[1]) * 1024
                    break
    except OSError:
        pass
    if available is None:
        try:
            available = float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
        except (ValueError, OSError, AttributeError):  # no sysconf (Windows): nothing to check against
            return math.inf
    for path in ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory/memory.limit_in_bytes"):
        try:
            text = Path(path).read_text().strip()
        except OSError:
            continue
        if text.isdigit():  # "max" means no limit
            available = min(available, float(text))
        break
    return available


def free_disk(out_dir: str | Path) -> float:
    """Free bytes where ``out_dir`` will be: its nearest existing parent (plus a ``states.h5`` a rerun replaces)."""
    out_dir = Path(out_dir)
    free = float(shutil.disk_usage(_first_existing_parent(out_dir.absolute())).free)
    old = out_dir / "states.h5"
    if old.is_file():  # removed before the new one is written
        free += old.stat().st_size
    return free


def check_fits(
    scene: Scene,
    out_dir: str | Path | None,
    *,
    max_memory: float | None = None,
    plots: bool = False,
    animate: bool = False,
    states_in_memory: bool = False,
) -> Estimate:
    """The :func:`estimate` of ``scene``, or :class:`InputError` if it does not fit the machine.

    Memory: the estimate must not exceed :func:`available_memory`, or ``max_memory``
    (bytes; the command line's ``--max-memory GB``) when given — an explicit
    override that lets a run try beyond what this machine seems to have. Disk
    (unless ``out_dir`` is None): the run directory's files must fit the free
    space at ``out_dir``. Called before anything is allocated or written; takes
    microseconds.
    """
    if max_memory is not None and not (isinstance(max_memory, (int, float)) and max_memory > 0):
        raise InputError(
            f"max_memory = {max_memory!r} is invalid: must be a number of bytes > 0 "
            "(--max-memory GB on the command line)"
        )
    est = estimate(scene, plots=plots, animate=animate, states_in_memory=states_in_memory)
    limit = float(max_memory) if max_memory is not None else available_memory()
    if est.memory > limit:
        raise InputError(
            _memory_message(
                scene,
                est,
                limit,
                max_memory is not None,
                plots=plots,
                animate=animate,
                states_in_memory=states_in_memory,
            )
        )
    if out_dir is not None:
        free = free_disk(out_dir)
        if est.disk > free:
            run = scene.run
            raise InputError(
                f"t_store = {run.t_store}, t_end = {run.t_end:g}: {est.states} stored states of {est.cells} cells "
                f"need ≈ {format_bytes(est.disk)} on disk (states.h5 ≈ {format_bytes(est.states_file)}), "
                f"{_first_existing_parent(Path(out_dir).absolute())} has {format_bytes(free)} free; "
                "store fewer states (a larger t_store, a shorter t_end), use fewer cells, or --out on a larger disk"
            )
    return est


def _memory_message(
    scene: Scene, est: Estimate, limit: float, override: bool, *, plots: bool, animate: bool, states_in_memory: bool
) -> str:
    """The one line of a run that does not fit: led by the field to change (cells, or the store times)."""
    have = (
        f"--max-memory allows {format_bytes(limit)}" if override else f"the machine has {format_bytes(limit)} available"
    )
    per_cell, per_stored = _rates(scene, plots, states_in_memory, animate)
    run = scene.run
    needs = f"this run needs ≈ {format_bytes(est.memory)} of memory ({est.states} stored states of {est.cells} cells)"
    if limit <= BASE:  # a tiny --max-memory: no scene fits
        return (
            f"{_cells(scene, est)}: {needs}, {have}; the process alone takes ≈ {format_bytes(BASE)}: give more memory"
        )
    fixes = []
    if (plots or animate) and estimate(scene, states_in_memory=states_in_memory).memory <= limit:
        drop = [option for option, on in (("--no-plots", plots), ("no --animate", animate)) if on]
        fixes.append(f"{' and '.join(drop)} (they draw every stored state)")
    fit = int(max(0.0, limit - BASE) / (per_cell + est.states * per_stored))
    if fit >= 4:
        lead = _cells(scene, est)
        fixes.append(f"at most ≈ {_two_digits(fit)} cells")
    else:  # no number of cells fits: the stored states are too many
        lead = f"t_store = {run.t_store}, t_end = {run.t_end:g}"
    if est.states * per_stored > per_cell or fit < 4:  # the stored states take most of it
        fixes.append("fewer stored states (a larger t_store, a shorter t_end)")
    tail = "" if override else ", or --max-memory GB to try anyway"
    return f"{lead}: {needs}, {have}; use {', or '.join(fixes)}{tail}"


def _cells(scene: Scene, est: Estimate) -> str:
    """The field a message about the cells leads with: ``cells``, or a section's cells in depth × across."""
    num = scene.numerics
    if num.model == "section":
        return (
            f"cells = {num.cells}, cells_y = {num.cells_y or DEFAULT_CELLS_Y} ({est.cells} cells in the section's grid)"
        )
    return f"cells = {est.cells}"


def _two_digits(count: int) -> str:
    """``count`` rounded down to two significant digits: 947312 -> "940000"."""
    scale = 10 ** max(0, len(str(count)) - 2)
    return str(count // scale * scale)
