"""Section grids and operators shared by the section tests."""

from heaptransient.column.grid import DepthGrid
from heaptransient.config.scene import Material
from heaptransient.section import SectionGrid, SectionPDE

MATERIAL = Material()

CASES = {
    "coulomb": {"wall": "coulomb", "symmetric": False},
    "coulomb half": {"wall": "coulomb", "symmetric": True},
    "no slip": {"wall": "noslip", "symmetric": False},
    "no slip half": {"wall": "noslip", "symmetric": True},
}
"""Side conditions covering the kernel's branches: Coulomb or no-slip walls, with or without the symmetry plane."""


def section(case, ny=6, nz=8, width=10.0, depth=20.0, mapping="quadratic", grading=0.3, **kwargs):
    """A SectionPDE of ``case`` (a key of CASES) at tan θ = 0.45."""
    grid = SectionGrid(DepthGrid(depth, nz, mapping), width, ny, grading=grading, **CASES[case])
    kwargs.setdefault("eps", 1e-2)
    return SectionPDE(grid, MATERIAL, 0.45, **kwargs)
