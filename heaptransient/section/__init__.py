"""The cross-channel section u(y, z, t): grid, operator, PDE and the ``"heap-section"`` solver."""

from heaptransient.section.grid import SectionGrid
from heaptransient.section.model import SectionPDE
from heaptransient.section.solver import SectionSolver

__all__ = ["SectionGrid", "SectionPDE", "SectionSolver"]
