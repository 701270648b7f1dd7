"""The outcome of a non-local section run: :class:`SectionFluidityResult`, the section's result with the fluidity.

``u`` holds the stored fields u(y, z), shape (count, N_y, N_z), and :attr:`SectionFluidityResult.g`
the fluidity g(y, z) (√(g/d)); ``diagnostics`` the series of
:data:`heaptransient.run.section_fluidity_diagnostics.FIELDS`. :meth:`SectionFluidityResult.summary`
has the section's keys (:class:`~heaptransient.run.section_result.SectionResult`: ``v_surf``, ``h``
on the centre line, ``q`` width-averaged, the wall's values, the energy budget, ``across``: V_surf(y),
h(y) and the static depth h_yield(y), the column's closed form and the section's values relative
to it in ``errors``: here the 2-D and the non-local correction together) and the fluidity
column's that apply (:class:`~heaptransient.run.fluidity_result.FluidityResult`: ``rheology``,
``surface_shear_rate`` and ``creep_length`` on the centre line, ``max_fluidity``, and in
``thresholds`` the fluidity *column's* flow threshold θc(W) at the section's width, for scale).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from heaptransient.run.fluidity_result import FluidityResult, _finite
from heaptransient.run.section_fluidity_diagnostics import profiles_across
from heaptransient.run.section_result import SectionResult


@dataclass
class SectionFluidityResult(FluidityResult, SectionResult):
    """Outcome of a ``model=section rheology=nonlocal`` run (module docstring)."""

    errors = SectionResult.errors  # against the column's closed form, h by the velocity criterion

    def summary(self) -> dict[str, Any]:
        """A JSON-ready dict: the section's keys and the non-local ones (module docstring)."""
        fin, eq = self.final, self.pde
        section = self.section_summary(profiles_across(eq, self.stored_state(-1)), eq.steady.theta_deg)
        return {
            **section,
            "rheology": self.rheology_summary(),
            "max_fluidity": fin["max_fluidity"],
            "surface_shear_rate": fin["surface_shear_rate"],
            "creep_length": _finite(fin["creep_length"]),
            "thresholds": self.thresholds(),
        }

    def stored_state(self, index: int) -> np.ndarray:
        """The stored state y = (u, g) at ``index``, flat."""
        assert self.g is not None
        return np.concatenate([np.ravel(self.u[index]), np.ravel(self.g[index])])
