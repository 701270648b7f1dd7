"""The outcome of a section run: :class:`SectionResult`, a :class:`~heaptransient.run.result.Result` of u(y, z, t).

``u`` holds the stored fields, shape (count, N_y, N_z), at the depths ``z`` and across-channel
positions :attr:`SectionResult.y`; ``diagnostics`` the series of
:data:`heaptransient.run.section_diagnostics.FIELDS`. The status and its times are decided as
for a fixed column (:mod:`heaptransient.run.status`). :meth:`SectionResult.summary` has the
column's keys — ``status``, ``theta_deg``, ``t_steady``, ``q`` (width-averaged), ``v_surf`` and
``h`` (on the centre line; h the flowing depth from the velocity,
:mod:`heaptransient.section.flowing_depth`) — and ``v_wall``, ``h_wall`` (at the wall),
``h_yield``, ``h_yield_wall`` (the regularised yield surface |τ| = μs P), the energy budget, the
final V_surf(y), h(y) and h_yield(y) (``across``), the closed form of the 1-D column beside them
(``closed_form``, with ``h_velocity``: the closed form's depth by the same velocity criterion,
what h is compared with) and the section's values relative to it (``errors``, here the 2-D
correction, not an error of the run), ``theta_source``: where the slope came from, with the
column's angle and the steady solves of the θ(Q) search and the depth check (``theta_search``).

The closed form is the paper's 1-D column, whose side walls are Coulomb (smooth, μw P): the
only 1-D model there is. With ``wall=noslip`` it is still reported, labelled
(``closed_form.wall = "coulomb"``), but ``errors`` are None: the difference from it is that of
the walls, not the 2-D correction of the same model (:data:`NOSLIP_NOTE`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from heaptransient.run.diagnostics import relative_error, solver_summary
from heaptransient.run.result import Result
from heaptransient.run.section_diagnostics import profiles_across
from heaptransient.section.flowing_depth import closed_form_flowing_depth

NOSLIP_NOTE = (
    "wall=noslip: closed_form is the 1-D column with smooth Coulomb walls (μw P; there is no 1-D model of rough "
    "walls), shown for scale only; no errors relative to it are given"
)
"""The note of a no-slip section run on what its closed form is."""


@dataclass
class SectionResult(Result):
    """Outcome of a ``model=section`` run (module docstring)."""

    @property
    def y(self) -> np.ndarray:
        """Across-channel positions of the cell centres (0 at the wall; up to W/2 on the half channel)."""
        return np.array(self.pde.grid.y_centres)

    def closed_form_flowing_depth(self) -> float | None:
        """The closed form's h by the section's velocity criterion (None where it has no steady flow)."""
        cf = self.closed_form
        if cf.regime not in ("pile", "plane"):
            return None
        return closed_form_flowing_depth(cf.tan_theta, cf.width, self.scene.material, cf.bottom)

    def errors(self) -> dict[str, float | None]:
        """The section's final v_surf, q, h relative to the column's closed form (None where it has none, or on no-slip walls).

        h against the closed form's depth by the same velocity criterion (:meth:`closed_form_flowing_depth`).
        """
        cf = self.closed_form
        if cf.regime not in ("pile", "plane") or self.scene.channel.wall != "coulomb":
            return dict.fromkeys(("v_surf", "q", "h"))
        fin = self.final
        return {
            "v_surf": relative_error(fin["v_surf"], cf.v_surf),
            "q": relative_error(fin["q"], cf.q),
            "h": relative_error(fin["h"], self.closed_form_flowing_depth()),
        }

    def summary(self) -> dict[str, Any]:
        """A JSON-ready dict: the column's keys (centre line, width-averaged q) and the section's (module docstring)."""
        return self.section_summary(profiles_across(self.pde, self.u[-1]), self.pde.column.steady.theta_deg)

    def section_summary(self, across: dict[str, np.ndarray], column_theta_deg: float) -> dict[str, Any]:
        """:meth:`summary` from the final state's profiles across (``y``, ``v_surf``, ``h``, ``h_yield``) and the column's θ."""
        cf, fin, s, eq = self.closed_form, self.final, self.scene, self.pde
        return {
            **self.status_entries(),
            "model": "section",
            "theta_deg": eq.theta_deg,
            "theta_source": eq.theta_source,
            "theta_search": {"column_theta_deg": column_theta_deg, "steady_solves": eq.steady_solves},
            "width": s.width,
            "wall": s.channel.wall,
            "bottom": s.bottom.depth,
            **{
                key: fin[key]
                for key in (
                    "v_surf",
                    "q",
                    "h",
                    "v_wall",
                    "h_wall",
                    "h_yield",
                    "h_yield_wall",
                    "kinetic_energy",
                    "residual",
                )
            },
            "energy": {
                key: fin[key]
                for key in ("gravity_power", "dissipation", "bulk_dissipation", "wall_dissipation", "wall_share")
            },
            "across": {key: values.tolist() for key, values in across.items()},
            "closed_form": {
                "v_surf": cf.v_surf,
                "q": cf.q,
                "h": cf.h,
                "yield_depth": cf.yield_depth,
                "h_velocity": self.closed_form_flowing_depth(),
                "wall": "coulomb",
            },
            "errors": self.errors(),
            "solver": {
                **solver_summary(self.solver_info, s.numerics, eq.grid.depth.depth),
                "cells_y": eq.grid.cells_y,
                "half": eq.grid.symmetric,
            },
            "wall_time_s": self.wall_time,
            "notes": [*eq.notes, *self.notes, *self._grid_notes(), *self._wall_notes()],
        }

    def _wall_notes(self) -> list[str]:
        """:data:`NOSLIP_NOTE` on no-slip walls."""
        return [NOSLIP_NOTE] if self.scene.channel.wall == "noslip" else []

    def _grid_notes(self) -> list[str]:
        """A note when the flowing layer of a pile reaches the grid's bottom (its no-slip face shapes the flow)."""
        depth = self.pde.grid.depth.depth
        if getattr(self.pde, "depth_noted", False):
            return []  # the section's set-up says why already (the creep of the regularised bed)
        if self.scene.bottom.depth is None and len(self.times) and self.final["h"] >= depth * (1 - 1e-9):
            return [
                f"the flowing layer reaches the grid's bottom (h = D = {depth:.4g}): deepen the grid "
                "(depth_factor=… or grid_depth=…)"
            ]
        return []
