"""heaptransient: transient dense granular flows on heaps between smooth side walls.

The depth-resolved momentum balance of Jop, Forterre & Pouliquen (J. Fluid Mech. 541,
2005) with the μ(I) rheology and Coulomb side-wall friction, solved in time on
py-pde. Start with :class:`Scene` and :func:`simulate`; the paper's closed-form
steady state is in :mod:`heaptransient.theory.steady`.

Heavy imports (py-pde, numba) happen on first use of :func:`simulate` or the PDE.
"""

from __future__ import annotations

from typing import Any

from heaptransient.config.scene import Bottom, Channel, Drive, Material, Numerics, Run, Scene, SceneError

__version__ = "0.1.0"

__all__ = [
    "Bottom",
    "Channel",
    "Drive",
    "Material",
    "Numerics",
    "Run",
    "Scene",
    "SceneError",
    "simulate",
    "HeapFlowPDE",
    "ImplicitHeapSolver",
    "steady",
]


def __getattr__(name: str) -> Any:
    if name == "simulate":
        from heaptransient.run.simulation import simulate

        return simulate
    if name == "HeapFlowPDE":
        from heaptransient.column.model import HeapFlowPDE

        return HeapFlowPDE
    if name == "ImplicitHeapSolver":
        from heaptransient.solvers.implicit import ImplicitHeapSolver

        return ImplicitHeapSolver
    if name == "steady":
        import importlib

        return importlib.import_module(".theory.steady", __name__)  # the closed forms, moved there by the re-layout
    raise AttributeError(f"module 'heaptransient' has no attribute {name!r}")
