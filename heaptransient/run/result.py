"""The outcome of a run, fixed or fed: :class:`Result` (time series, profiles, status and its times, events).

One class for both kinds of column. A fixed-drive run (no ``scene.feed``) compares
with the paper's steady state of the scene (:attr:`Result.closed_form` is
``pde.steady``) and stores its profiles on its own grid; a fed run compares with the
steady state the feed leads to (``pde.target``), stores its profiles on fixed output
depths (zero below the bottom of a thinner layer) and adds its ``phases`` (kinds and
times: ``heap``, ``plane``, ``pile``), ``events`` (nucleation, passing θ2, erosion,
arrest) and the mass balance. :meth:`Result.summary` gives the JSON keys of each kind
(the CLI prints them, the golden check compares them); a status carries only its own
times (:mod:`heaptransient.run.status`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from heaptransient.run.diagnostics import relative_error, solver_summary
from heaptransient.theory import steady as st
from heaptransient.theory.fed_steady import regime, threshold_flux


def _tan(deg: float) -> float:
    return math.tan(math.radians(deg))


@dataclass
class Result:
    """Outcome of :func:`heaptransient.run.simulation.simulate` (module docstring).

    ``u`` holds the stored profiles at depths ``z`` (rows at ``times``);
    ``diagnostics`` the series of :data:`heaptransient.run.diagnostics.FIELDS` (fixed)
    or :data:`heaptransient.run.fed_simulation.FIELDS` (fed).
    """

    scene: Any
    pde: Any
    times: np.ndarray
    z: np.ndarray
    u: np.ndarray
    diagnostics: dict
    status: str
    storage: Any
    solver_info: dict
    phases: list = field(default_factory=list)
    events: dict = field(default_factory=dict)
    t_steady: float | None = None
    t_arrest: float | None = None
    t_accel: float | None = None
    accel_depth: float | None = None
    surface_acceleration: float | None = None
    wall_time: float = 0.0
    notes: list = field(default_factory=list)
    stopped_at: tuple | None = None
    """``(t, state)`` of the step boundary where a stop (Ctrl-C, SIGTERM) ended a fixed run; None otherwise."""

    @property
    def fed(self) -> bool:
        """Whether the run is of a fed column (a moving surface)."""
        return self.scene.feed is not None

    @property
    def final(self) -> dict[str, float]:
        """Diagnostics of the last stored state."""
        return {k: float(v[-1]) for k, v in self.diagnostics.items()}

    @property
    def closed_form(self) -> Any:
        """The closed-form steady state: the paper's for the scene, or the one the feed leads to."""
        return self.pde.target if self.fed else self.pde.steady

    @property
    def mass_error(self) -> float:
        """|∫(Q_in − q)dt − Δ(stored mass)| / ∫Q_in dt over a fed run (at its last stored time)."""
        return float(self.diagnostics["mass_error"][-1])

    @property
    def nucleation(self) -> dict[str, Any] | None:
        """``{t, q, q_threshold, relative_error, depth}`` of a static layer's nucleation on an incline, or None."""
        ev = self.events
        if "t_nucleation" not in ev:
            return None
        s = self.scene
        q_b = threshold_flux(_tan(s.feed.incline), s.width, s.material)
        return {
            "t": ev["t_nucleation"],
            "q": ev["q_nucleation"],
            "q_threshold": q_b,
            "relative_error": ev["q_nucleation"] / q_b - 1.0 if math.isfinite(q_b) and q_b > 0 else None,
            "depth": ev["depth_nucleation"],
        }

    def closed_form_profile(self, z: np.ndarray | None = None) -> np.ndarray | None:
        """The steady profile of :attr:`closed_form` at depths ``z`` (default :attr:`z`); None without one."""
        cf = self.closed_form
        z = self.z if z is None else z
        if cf.regime not in ("pile", "plane"):
            return None
        if not self.fed:
            return self.pde.closed_form(z)
        return st.velocity_profile(z, cf.tan_theta, cf.width, self.scene.material, cf.bottom)

    def errors(self) -> dict[str, float | None]:
        """Relative distance of the final state to the closed form (None where none exists); a fed run adds θ in degrees."""
        cf = self.closed_form
        keys = ("v_surf", "q", "h", "theta_deg", "profile") if self.fed else ("v_surf", "q", "h", "profile")
        if cf.regime not in ("pile", "plane"):
            return dict.fromkeys(keys)
        fin = self.final
        # a fixed plane flows as a whole: compare the yield depth of the stress there
        h_ref = cf.yield_depth if cf.regime == "pile" and not self.fed else cf.h
        out = {
            "v_surf": relative_error(fin["v_surf"], cf.v_surf),
            "q": relative_error(fin["q"], cf.q),
            "h": relative_error(fin["h"], h_ref),
        }
        if self.fed:
            out["theta_deg"] = fin["theta"] - cf.theta_deg
        out["profile"] = float(np.max(np.abs(self.u[-1] - self.closed_form_profile())) / cf.v_surf)
        return out

    def status_entries(self) -> dict[str, Any]:
        """The head of :meth:`summary`: the scene's name, the status and its times, the closed form's regime."""
        return {
            "scene": self.scene.name,
            "status": self.status,
            "regime": self.closed_form.regime,
            "t_end": float(self.times[-1]),
            "t_steady": self.t_steady,
            "t_arrest": self.t_arrest,
            "t_accel": self.t_accel,
            "accel_depth": self.accel_depth,
            "surface_acceleration": self.surface_acceleration,
        }

    def summary(self) -> dict[str, Any]:
        """A JSON-ready dict: status, its times, final values, closed form, errors (and a fed run's feed entries)."""
        cf, fin, info, s = self.closed_form, self.final, self.solver_info, self.scene
        closed = {"v_surf": cf.v_surf, "q": cf.q, "h": cf.h, "yield_depth": cf.yield_depth}
        out: dict[str, Any] = {
            **self.status_entries(),
            "theta_deg": fin["theta"] if self.fed else cf.theta_deg,
            "width": s.width,
            "bottom": s.bottom.depth,
            "v_surf": fin["v_surf"],
            "q": fin["q"],
            "h": fin["h"],
            "kinetic_energy": fin["kinetic_energy"],
            "residual": fin["residual"],
            "closed_form": {**closed, "theta_deg": cf.theta_deg} if self.fed else closed,
            "errors": self.errors(),
        }
        if self.fed:
            out.update(mass_error=self.mass_error, feed=self._feed_summary(), nucleation=self.nucleation)
            out["phases"] = self.phases
            out["solver"] = solver_summary(info, s.numerics, self.diagnostics["depth"][-1])
        else:
            out["solver"] = {
                **solver_summary(info, s.numerics, self.pde.grid.depth),
                "dt_over_explicit_limit": info.get("dt_max_accepted", 0.0) / self.pde.explicit_dt_limit(self.u[-1]),
            }
        out["wall_time_s"] = self.wall_time
        out["notes"] = list(self.notes)
        return out

    def _feed_summary(self) -> dict[str, Any]:
        """The ``"feed"`` entry of a fed run's summary: the feed, the mass balance, the thresholds and the regime."""
        s, fin = self.scene, self.final
        tan_b = None if s.feed.incline is None else _tan(s.feed.incline)
        return {
            "kind": s.feed.kind,
            "q_in_final": self.pde.schedule.final,
            "length": s.feed.length,
            "position": s.feed.column_position,
            "incline": s.feed.incline,
            "fed_mass": fin["fed_mass"],
            "stored_mass_change": fin["stored_mass"] - self.diagnostics["stored_mass"][0],
            "outflux": fin["outflux"],
            "surface": fin["surface"],
            "q_threshold": None if tan_b is None else threshold_flux(tan_b, s.width, s.material),
            "q_max": st.max_flux(s.width, s.material) if s.width is not None else None,
            "predicted_regime": regime(self.pde.schedule.final, s.width, s.material, tan_b),
        }


FedResult = Result
"""The result of a fed run is a :class:`Result` (the name of the time the two were separate classes)."""
