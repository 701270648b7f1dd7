"""The outcome of a non-local run: :class:`FluidityResult`, a :class:`~heaptransient.run.result.Result` with the fluidity.

``u`` holds the stored velocity profiles and :attr:`FluidityResult.g` the fluidity profiles at the
depths ``z``; ``diagnostics`` the series of :data:`heaptransient.run.fluidity_diagnostics.FIELDS`.
The status and its times are decided as for a fixed column (:mod:`heaptransient.run.status`).
:meth:`FluidityResult.summary` has the column's keys (``status``, ``theta_deg``, ``t_steady``,
``v_surf``, ``q``, ``h``), the non-local ones (``surface_shear_rate``, ``creep_length``), the law
used (``rheology``), the local law's closed form beside them (``closed_form``) with the run's values
relative to it (``errors``: here the non-local correction, not an error of the run), and the
model's own thresholds (``thresholds``: the stopping thickness of an incline without walls, the
flow threshold of a walled heap, :mod:`heaptransient.theory.fluidity`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from heaptransient.run.diagnostics import relative_error, solver_summary
from heaptransient.run.result import Result
from heaptransient.theory.fluidity import forterre_pouliquen_hstop, heap_threshold, stopping_thickness


def _finite(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None


@dataclass
class FluidityResult(Result):
    """Outcome of a ``rheology=nonlocal`` run (module docstring)."""

    g: np.ndarray | None = None
    """The stored fluidity profiles (count, cells), √(g/d)."""

    def errors(self) -> dict[str, float | None]:
        """The final v_surf, q, h relative to the local law's closed form (None where it has none)."""
        cf = self.closed_form
        if cf.regime not in ("pile", "plane"):
            return dict.fromkeys(("v_surf", "q", "h"))
        fin = self.final
        h_ref = cf.yield_depth if cf.regime == "pile" else cf.h
        return {
            "v_surf": relative_error(fin["v_surf"], cf.v_surf),
            "q": relative_error(fin["q"], cf.q),
            "h": relative_error(fin["h"], h_ref),
        }

    def thresholds(self) -> dict[str, Any]:
        """The model's stopping thickness at the run's slope (no walls) or the heap's flow threshold (walls)."""
        eq, s = self.pde, self.scene
        rh = s.rheology
        if s.width is None:
            bottom = rh.bottom
            return {
                "h_stop": _finite(stopping_thickness(eq.tan_theta, eq.law, surface=rh.surface, bottom=bottom)),
                "h_stop_measured_fit": _finite(float(forterre_pouliquen_hstop(eq.tan_theta, s.material))),
            }
        th = heap_threshold(float(s.width), eq.law, s.material.mu_w, surface=rh.surface)
        return {
            "theta_c_deg": th.theta_c_deg,
            "h_c": th.onset_depth,
            "theta_on_h_stop_line_deg": th.theta_line_deg,
            "h_on_h_stop_line": th.depth_line,
        }

    def rheology_summary(self) -> dict[str, Any]:
        """The law the run used (the scene's ``rheology``)."""
        rh = self.scene.rheology
        return {
            "law": rh.law,
            "a": rh.a,
            "t0": rh.t0,
            "variant": rh.variant,
            "surface": rh.surface,
            "bottom": rh.bottom,
            "seed": rh.seed,
            "floor": rh.floor,
        }  # fmt: skip

    def summary(self) -> dict[str, Any]:
        """A JSON-ready dict: the column's keys and the non-local ones (module docstring)."""
        cf, fin, s, eq = self.closed_form, self.final, self.scene, self.pde
        return {
            **self.status_entries(),
            "model": "column",
            "rheology": self.rheology_summary(),
            "theta_deg": eq.theta_deg,
            "theta_source": eq.theta_source,
            "theta_search": {"local_theta_deg": cf.theta_deg, "steady_solves": eq.steady_solves},
            "width": s.width,
            "bottom": s.bottom.depth,
            **{key: fin[key] for key in ("v_surf", "q", "h", "kinetic_energy", "residual", "max_fluidity")},
            "surface_shear_rate": fin["surface_shear_rate"],
            "creep_length": _finite(fin["creep_length"]),
            "energy": {key: fin[key] for key in ("gravity_power", "dissipation")},
            "closed_form": {"v_surf": cf.v_surf, "q": cf.q, "h": cf.h, "yield_depth": cf.yield_depth},
            "errors": self.errors(),
            "thresholds": self.thresholds(),
            "solver": solver_summary(self.solver_info, s.numerics, eq.grid.depth),
            "wall_time_s": self.wall_time,
            "notes": [*eq.notes, *self.notes],
        }
