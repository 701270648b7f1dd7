"""The outcome of a fed run: :class:`FedResult` (time series, profiles on fixed depths, status, events)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from heaptransient.column.fed_model import FedColumnPDE
from heaptransient.run.diagnostics import solver_summary
from heaptransient.theory import steady as st
from heaptransient.theory.fed_steady import regime, threshold_flux


def _tan(deg):
    return math.tan(math.radians(deg))


@dataclass
class FedResult:
    """Outcome of :func:`heaptransient.run.fed_simulation.simulate_fed`: time series, profiles on fixed depths, status, events.

    ``u`` holds the profiles on the fixed depths ``z`` (zero below the bottom of a
    thinner layer); ``diagnostics`` the series of
    :data:`heaptransient.run.fed_simulation.FIELDS`; ``phases`` the kinds and times of the
    phases (``heap``, ``plane``, ``pile``); ``events`` the times of nucleation, of
    passing θ2, of erosion and of arrest.
    """

    scene: object
    pde: FedColumnPDE
    times: np.ndarray
    z: np.ndarray
    u: np.ndarray
    diagnostics: dict
    status: str
    storage: object
    solver_info: dict
    phases: list
    events: dict
    t_steady: float | None = None
    wall_time: float = 0.0
    notes: list = field(default_factory=list)
    t_arrest: float | None = None
    accel_depth: float | None = None
    surface_acceleration: float | None = None

    @property
    def t_accel(self):
        """When the surface passed θ2 (``events["t_accel"]``) if the status is ``accelerating``; None otherwise."""
        return self.events.get("t_accel") if self.status == "accelerating" else None

    @property
    def final(self):
        return {k: float(v[-1]) for k, v in self.diagnostics.items()}

    @property
    def closed_form(self):
        """The closed-form steady state the feed leads to."""
        return self.pde.target

    @property
    def mass_error(self):
        """|∫(Q_in − q)dt − Δ(stored mass)| / ∫Q_in dt over the whole run (at its last stored time)."""
        return float(self.diagnostics["mass_error"][-1])

    @property
    def nucleation(self):
        """``{t, q, q_threshold, relative_error, depth}`` of the static layer's nucleation, or None."""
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

    def closed_form_profile(self, z=None):
        """The steady profile of :attr:`closed_form` at depths ``z`` (default :attr:`z`)."""
        cf = self.closed_form
        z = self.z if z is None else z
        if cf.regime not in ("pile", "plane"):
            return None
        return st.velocity_profile(z, cf.tan_theta, cf.width, self.scene.material, cf.bottom)

    def errors(self):
        """Distance of the final state to the closed form: relative for v_surf, q, h; degrees for θ."""
        cf = self.closed_form
        if cf.regime not in ("pile", "plane"):
            return {"v_surf": None, "q": None, "h": None, "theta_deg": None, "profile": None}
        fin = self.final
        rel = lambda a, b: float(a / b - 1.0) if b else None  # noqa: E731
        exact = self.closed_form_profile()
        return {
            "v_surf": rel(fin["v_surf"], cf.v_surf),
            "q": rel(fin["q"], cf.q),
            "h": rel(fin["h"], cf.h),
            "theta_deg": fin["theta"] - cf.theta_deg,
            "profile": float(np.max(np.abs(self.u[-1] - exact)) / cf.v_surf),
        }

    def summary(self):
        """A JSON-ready dict with the keys of :meth:`heaptransient.run.simulation.Result.summary` and the feed's."""
        cf, fin, info = self.closed_form, self.final, self.solver_info
        s = self.scene
        tan_b = None if s.feed.incline is None else _tan(s.feed.incline)
        return {
            "scene": s.name,
            "status": self.status,
            "regime": cf.regime,
            "t_end": float(self.times[-1]),
            "t_steady": self.t_steady,
            "t_arrest": self.t_arrest,
            "t_accel": self.t_accel,
            "accel_depth": self.accel_depth,
            "surface_acceleration": self.surface_acceleration,
            "theta_deg": fin["theta"],
            "width": s.width,
            "bottom": s.bottom.depth,
            "v_surf": fin["v_surf"],
            "q": fin["q"],
            "h": fin["h"],
            "kinetic_energy": fin["kinetic_energy"],
            "residual": fin["residual"],
            "closed_form": {
                "v_surf": cf.v_surf,
                "q": cf.q,
                "h": cf.h,
                "yield_depth": cf.yield_depth,
                "theta_deg": cf.theta_deg,
            },
            "errors": self.errors(),
            "mass_error": self.mass_error,
            "feed": {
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
            },
            "nucleation": self.nucleation,
            "phases": self.phases,
            "solver": solver_summary(info, s.numerics, self.diagnostics["depth"][-1]),
            "wall_time_s": self.wall_time,
            "notes": list(self.notes),
        }
