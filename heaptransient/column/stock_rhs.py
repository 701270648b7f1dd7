r"""A compiled right-hand side of the heap flow, so that py-pde's *own* solvers run at full speed.

py-pde's stock solvers ("explicit", "implicit", "scipy") call the right-hand side
millions of times from numba-compiled loops, and a fair comparison must give them a
compiled one. py-pde 0.59 picks the backend in :meth:`pde.PDEBase.determine_backend`:
with ``backend="auto"`` it tries ``numba`` first and uses it when the PDE implements
``make_evolution_rate(state, backend)`` returning a function ``rhs(state_data, t) -> rate_data``
(which the numba backend jit-compiles, see ``pde/backends/numba/backend.py``, ``make_pde_rhs``).

:class:`StockHeapFlowPDE` is that PDE. Its kernel :func:`heap_rate` is the column's
compiled assembler (:func:`heaptransient.column.assembler.assemble_column`, built from
the same compiled effects heaptransient's own solvers use) divided by the mass, so it
agrees with :meth:`~heaptransient.column.model.ColumnPDE.evolution_rate` to round-off
(tested in ``tests/column/test_stock_rhs.py``). The kernel is compiled once per machine
(numba's disk cache); the closure around it is compiled by py-pde for every solver,
as it would be for any py-pde equation.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numba as nb
import numpy as np
from numba import types
from numba.extending import intrinsic

from heaptransient.column import freshness
from heaptransient.column.assembler import assemble_column
from heaptransient.column.model import HeapFlowPDE
from heaptransient.tools.compiled import cached_njit

if TYPE_CHECKING:
    from pde import ScalarField


@cached_njit
def heap_rate(system: Any, u: np.ndarray, mass: np.ndarray, out: np.ndarray) -> np.ndarray:
    r"""Write :math:`\dot u_i = F_i(u)/M_i` into ``out`` (F of the compiled column ``system``)."""
    unused = np.empty(0)  # no Jacobian (with_jac False)
    assemble_column(system, u, 0.0, (out, np.empty((3, 0)), unused, unused), False)
    for i in range(u.size):
        out[i] /= mass[i]
    return out


# heap_rate inlines the assembler and the effects: recompile it when one of them changed
freshness.refresh("stock-rhs", [*freshness.column_sources(), sys.modules[__name__]], [heap_rate])


@intrinsic
def _int64_pointer(typingctx: Any, address: Any) -> tuple[Any, Callable[..., Any]]:
    """Reinterpret an integer address as ``int64*`` (a counter the compiled rhs can bump)."""
    sig = types.CPointer(types.int64)(types.intp)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.int64)))

    return sig, codegen


class StockHeapFlowPDE(HeapFlowPDE):
    """:class:`~heaptransient.column.model.HeapFlowPDE` with a numba right-hand side for py-pde's stock solvers.

    ``eq.solve(state, t_range, solver="explicit", adaptive=True)`` (or ``"implicit"``,
    ``"scipy"``) then compiles and runs it. ``rhs_calls[0]`` counts right-hand-side
    evaluations of both backends (reset it to zero before a run). An explicitly
    time-dependent effect (a forcing) has no stock form: NotImplementedError.
    """

    def __init__(self, scene: Any, *, drive: bool = True, extra_effects: Any = ()) -> None:
        super().__init__(scene, drive=drive, extra_effects=extra_effects)
        self.rhs_calls = np.zeros(1, dtype=np.int64)
        if self.explicit_time_dependence:
            names = ", ".join(e.name for e in self.effects if e.explicit_time)
            raise NotImplementedError(
                f"effect {names!r} depends on t explicitly: the compiled stock rhs has no form for it"
            )
        self._system = self.compiled()
        self._mass = self.mass.copy()

    def evolution_rate(self, state: ScalarField, t: float = 0.0) -> ScalarField:  # type: ignore[override]  # as ColumnPDE's
        """du/dt as a field (numpy backend); counted in ``rhs_calls``."""
        self.rhs_calls[0] += 1
        return super().evolution_rate(state, t)

    def compiled_rate(self, u: np.ndarray, t: float = 0.0) -> np.ndarray:
        """du/dt from the numba kernel (for checks; py-pde uses :meth:`make_evolution_rate`)."""
        return heap_rate(self._system, np.asarray(u, dtype=float), self._mass, np.empty(self.grid.cells))

    def make_evolution_rate(self, state: ScalarField, backend: Any) -> Callable[[np.ndarray, float], np.ndarray]:
        """``rhs(state_data, t) -> du/dt``, compiled by py-pde's numba backend (the only one supported)."""
        if getattr(backend, "name", backend) != "numba":
            raise NotImplementedError(f"StockHeapFlowPDE has no {getattr(backend, 'name', backend)} rhs")
        system, mass = self._system, self._mass
        address = self.rhs_calls.ctypes.data  # the array lives as long as the PDE

        def pde_rhs(state_data: np.ndarray, t: float) -> np.ndarray:
            counter = nb.carray(_int64_pointer(address), 1)  # type: ignore[call-arg]  # numba passes typingctx
            counter[0] += 1
            out = np.empty_like(state_data)
            return heap_rate(system, state_data, mass, out)

        return pde_rhs
