"""A run as plain arrays, read back from its directory (:func:`load_run`) or taken from a Result: :class:`RunData`.

:class:`RunData` is the one input of the plots (:mod:`heaptransient.viz.plotting`) and
animations (:mod:`heaptransient.viz.animate`), for fixed and fed runs alike.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from heaptransient.errors import RunFileError
from heaptransient.output.files import (
    DIAGNOSTICS,
    REMAKE,
    STATES,
    SUMMARY,
    check_run_dir,
    read_diagnostics,
    read_summary,
    require_file,
)
from heaptransient.output.storage import PAIR_FIELDS, closed_form_profile, closed_form_record, read_states
from heaptransient.theory.si import Scales
from heaptransient.tools.jsonio import jsonable


@dataclass
class RunData:
    """A stored run as plain arrays: what plots and animations need."""

    name: str
    times: np.ndarray
    z: np.ndarray
    u: np.ndarray  # (len(times), len(z)); a section's (len(times), len(y), len(z))
    diagnostics: dict
    closed_form_u: np.ndarray | None
    closed_form: dict
    summary: dict = field(default_factory=dict)
    scene: dict = field(default_factory=dict)
    z_faces: np.ndarray | None = None  # the faces of the cells (len(z) + 1), where known
    y: np.ndarray | None = None
    """A section's across-channel cell centres (0 at the wall); then u is (len(times), len(y), len(z))."""
    y_faces: np.ndarray | None = None
    g: np.ndarray | None = None
    """A non-local run's fluidity profiles (``rheology=nonlocal``), as ``u``: (len(times), len(z)), in √(g/d)."""

    def to_xarray(self) -> Any:
        """The states and the diagnostics as one :class:`xarray.Dataset` on the stored times.

        The layout of ``states.nc`` (:mod:`heaptransient.output.layout`): coordinates
        ``t`` (t*), ``z`` (z*, positive down) and their SI twins ``t_s``, ``z_m``;
        ``u(t, z)`` (a non-local run's ``g(t, z)`` too), ``closed_form_u(z)`` where a closed form exists, and each
        diagnostic along ``t``; units and long names as attributes, the scene and the
        closed form as global attributes. Needs xarray (``pip install xarray``).
        """
        import xarray as xr

        from heaptransient.output.layout import layout

        lay = layout(self)
        coords = {name: (v.dims, v.data, v.attrs) for name, v in lay.coords.items()}
        variables = {name: (v.dims, v.data, v.attrs) for name, v in lay.variables.items()}
        return xr.Dataset(variables, coords=coords, attrs=lay.attrs)

    def to_dataframe(self) -> Any:
        """The diagnostics as a :class:`pandas.DataFrame`: one row per stored time, indexed by ``t`` (t*).

        Columns: the diagnostics of the run's kind (``v_surf``, ``q``, ``h``, …, in the
        units of :mod:`heaptransient.output.layout`) and ``t_s``, the time in seconds.
        """
        import pandas as pd

        frame = pd.DataFrame(
            {name: np.asarray(values) for name, values in self.diagnostics.items()},
            index=pd.Index(np.asarray(self.times), name="t"),
        )
        frame["t_s"] = frame.index.to_numpy() * self.scales.factor("time")
        return frame

    @property
    def scales(self) -> Scales:
        """The SI value of one unit of each kind for the run's grains (:mod:`heaptransient.theory.si`)."""
        material = self.scene.get("material", {})
        return Scales(material.get("d_mm", 0.53) * 1e-3, rho_s=material.get("rho_s", 2450.0))

    @property
    def status(self) -> str:
        return self.summary.get("status", "unfinished")

    def status_at(self, t: float) -> str:
        """The regime shown at time t: the final status from the time it was reached, else relaxing."""
        s = self.summary
        for status, key in (("steady", "t_steady"), ("arrested", "t_arrest"), ("accelerating", "t_accel")):
            when = s.get(key)
            if s.get("status") == status and when is not None and t >= when:
                return status
        return "interrupted" if s.get("status") == "interrupted" and t >= self.times[-1] else "relaxing"

    @classmethod
    def from_result(cls, result: Any) -> RunData:
        """The RunData of an in-memory Result of either kind (``result.closed_form`` is its steady state)."""
        profile = closed_form_profile(result.closed_form, np.asarray(result.z), result.scene)
        return cls(
            name=result.scene.name,
            times=np.asarray(result.times),
            z=np.asarray(result.z),
            u=np.asarray(result.u),
            diagnostics={k: np.asarray(v) for k, v in result.diagnostics.items()},
            closed_form_u=None if profile is None else np.asarray(profile),
            closed_form=jsonable(closed_form_record(result.closed_form)),
            summary=jsonable(result.summary()),
            scene=jsonable(result.scene.to_dict()),
            y=getattr(result, "y", None),
            y_faces=None if getattr(result, "y", None) is None else np.asarray(result.pde.grid.y_faces),
            g=None if getattr(result, "g", None) is None else np.asarray(result.g),
        )


_PLOTTED = ("v_surf", "q", "h")  # the diagnostics the plots and animations draw (fixed and fed runs have them)


def load_run(run_dir: str | Path) -> RunData:
    """Read a run directory (complete or interrupted) into a :class:`RunData`.

    Reads ``states.h5`` (:func:`~heaptransient.output.storage.read_states`),
    ``diagnostics.csv`` (:func:`~heaptransient.output.files.read_diagnostics`) and, if
    present, ``summary.json`` (:func:`~heaptransient.output.files.read_summary`), and
    checks that they agree: a state is written before its row, so the table holds a
    row for every state but perhaps the last (a kill between the two writes), at the
    same times. A path that is no run directory, a missing, truncated, corrupt,
    foreign or newer file, or files of different runs raise one
    :class:`~heaptransient.errors.RunFileError` naming the file; a storage that is
    intact but empty (a run stopped before its first state) says it holds no stored
    states yet.
    """
    run_dir = check_run_dir(run_dir, "a heaptransient run directory")
    states_path, diag_path = run_dir / STATES, run_dir / DIAGNOSTICS
    states = read_states(states_path)
    n = len(states.times)
    if n == 0:
        raise RunFileError(
            states_path,
            "holds no stored states yet: the run stopped before it stored its first state; run the scene again",
        )
    require_file(diag_path, "a run writes it before its first state, so this is no complete run directory")
    diagnostics = read_diagnostics(diag_path, required=_PLOTTED)
    rows = len(diagnostics["t"])
    if rows > n:
        raise RunFileError(
            states_path,
            f"holds {n} states for the {rows} rows of {DIAGNOSTICS}: it lost states, or "
            f"the files are of different runs; {REMAKE}",
        )
    if rows < n - 1:
        raise RunFileError(
            diag_path, f"holds {rows} rows for the {n} states of {STATES}: it is truncated or damaged; {REMAKE}"
        )
    if rows == 0:  # intact: killed between the first state and its row
        raise RunFileError(
            diag_path, "holds no rows yet: the run stopped before it wrote its first; run the scene again"
        )
    if not np.array_equal(diagnostics["t"], states.times[:rows]):
        raise RunFileError(
            diag_path,
            f"its times are not those of the states in {STATES}: the files are of different runs, or damaged; {REMAKE}",
        )
    # keep the states and the rows that both files hold (an interrupt may fall between the two writes)
    times, u = states.times[:rows], states.u[:rows]
    g = None
    if states.info.get("fields") == list(PAIR_FIELDS):  # a non-local run's pairs (u, g), checked by read_states
        u, g = u[:, 0], u[:, 1]
    diagnostics.pop("t")
    summary = read_summary(run_dir / SUMMARY) if (run_dir / SUMMARY).is_file() else {}
    info = states.info
    cf_u = info.get("closed_form_u")
    return RunData(
        name=info.get("scene", {}).get("name", run_dir.name),
        times=times,
        z=np.asarray(info["z"]),
        u=u,
        diagnostics=diagnostics,
        closed_form_u=None if cf_u is None else np.asarray(cf_u),
        closed_form=info.get("closed_form", {}),
        summary=summary,
        scene=info.get("scene", {}),
        z_faces=None if info.get("z_faces") is None else np.asarray(info["z_faces"]),
        y=None if info.get("y") is None else np.asarray(info["y"]),
        y_faces=None if info.get("y_faces") is None else np.asarray(info["y_faces"]),
        g=g,
    )
