r"""A compiled right-hand side of the heap flow, so that py-pde's *own* solvers run at full speed.

:class:`~heaptransient.column.model.HeapFlowPDE` evaluates :math:`\dot u = M^{-1}F(u)` with
numpy, which is what :class:`~heaptransient.solvers.implicit.ImplicitHeapSolver` needs (it
calls :meth:`~heaptransient.column.model.HeapFlowPDE.rate_and_jacobian` a few hundred
times). py-pde's stock solvers ("explicit", "implicit", "scipy") instead call the
right-hand side millions of times from numba-compiled loops, and a fair comparison
must give them a compiled one. py-pde 0.59 picks the backend in
:meth:`pde.PDEBase.determine_backend`: with ``backend="auto"`` it tries ``numba``
first and uses it when the PDE implements ``make_evolution_rate(state, backend)``
returning a function ``rhs(state_data, t) -> rate_data`` (which the numba backend
jit-compiles, see ``pde/backends/numba/backend.py``, ``make_pde_rhs``).

:class:`StockHeapFlowPDE` is that PDE. Its kernel :func:`heap_rate` is
:func:`heaptransient.column.kernels.assemble` — the force heaptransient's own solver uses,
the same finite-volume sum as :mod:`heaptransient.column.effects` written cell by cell —
divided by the mass, so it agrees with :meth:`HeapFlowPDE.evolution_rate` to
round-off (tested in ``tests/test_stock_rhs.py``). The kernel is compiled once per machine (numba's disk
cache); the closure around it, holding the grid's arrays, is compiled by py-pde for
every solver, as it would be for any py-pde equation.

Like :mod:`heaptransient.column.kernels`, it imports numba; :mod:`heaptransient.column.model` stays
free of it.
"""

from __future__ import annotations

import numba as nb
import numpy as np
from numba import types
from numba.extending import intrinsic

from heaptransient.column.effects import Gravity, MuIStress, WallFriction
from heaptransient.column.kernels import KINDS, assemble
from heaptransient.column.model import HeapFlowPDE
from heaptransient.tools.compiled import cached_njit


@cached_njit  # numba's disk cache, kept outside the package (heaptransient.column.kernels)
def heap_rate(u, force, spacing, pressure, wall, mass, mu_s, mu_2, i0, eps, kind, eps_u, out):
    r"""Write :math:`\dot u_i = F_i(u)/M_i` into ``out`` (F from :func:`heaptransient.column.kernels.assemble`).

    ``force`` is gravity per cell (zeros without drive), ``spacing`` and ``pressure``
    live on faces 1..N (the last face is the no-slip bottom, u = 0 there), ``wall``
    is the wall-friction coefficient per cell (zeros and ``eps_u = 0`` without
    walls), ``kind`` a code of :data:`KINDS`.
    """
    no_jacobian = np.empty((3, 0))  # not written (with_jac False)
    assemble(u, force, spacing, pressure, wall, mu_s, mu_2, i0, eps, kind, eps_u, out, no_jacobian, False)
    for i in range(u.size):
        out[i] /= mass[i]
    return out


@intrinsic
def _int64_pointer(typingctx, address):
    """Reinterpret an integer address as ``int64*`` (a counter the compiled rhs can bump)."""
    sig = types.CPointer(types.int64)(types.intp)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.int64)))

    return sig, codegen


class StockHeapFlowPDE(HeapFlowPDE):
    """:class:`~heaptransient.column.model.HeapFlowPDE` with a numba right-hand side for py-pde's stock solvers.

    ``eq.solve(state, t_range, solver="explicit", adaptive=True)`` (or ``"implicit"``,
    ``"scipy"``) then compiles and runs it. ``rhs_calls[0]`` counts right-hand-side
    evaluations of both backends (reset it to zero before a run).
    """

    def __init__(self, scene, *, drive=True):
        super().__init__(scene, drive=drive)
        self.rhs_calls = np.zeros(1, dtype=np.int64)
        self._kernel_args = self._kernel_arguments()

    def _kernel_arguments(self):
        n = self.grid.cells
        force, wall = np.zeros(n), np.zeros(n)
        stress, eps_u = None, 0.0
        for effect in self.effects:
            if isinstance(effect, Gravity):
                force = effect.force
            elif isinstance(effect, MuIStress):
                stress = effect
            elif isinstance(effect, WallFriction):
                wall, eps_u = effect.coefficient, effect.eps_u
                if not eps_u > 0:
                    raise ValueError(f"numerics.wall_eps = {eps_u!r} is invalid here: the compiled rhs needs it > 0")
            else:
                raise NotImplementedError(f"effect {effect.name!r} has no compiled form")
        if stress is None:
            raise NotImplementedError("the compiled rhs needs the μ(I) stress")
        mu_s, mu_2, i0, eps, kind = stress.params
        return (
            np.ascontiguousarray(force, dtype=float),
            stress.spacing.copy(),
            stress.pressure.copy(),
            np.ascontiguousarray(wall, dtype=float),
            self.mass.copy(),
            float(mu_s),
            float(mu_2),
            float(i0),
            float(eps),
            KINDS[kind],
            float(eps_u),
        )

    def evolution_rate(self, state, t=0.0):
        """du/dt as a field (numpy backend); counted in ``rhs_calls``."""
        self.rhs_calls[0] += 1
        return super().evolution_rate(state, t)

    def compiled_rate(self, u, t=0.0):
        """du/dt from the numba kernel (for checks; py-pde uses :meth:`make_evolution_rate`)."""
        return heap_rate(np.asarray(u, dtype=float), *self._kernel_args, np.empty(self.grid.cells))

    def make_evolution_rate(self, state, backend):
        """``rhs(state_data, t) -> du/dt``, compiled by py-pde's numba backend (the only one supported)."""
        if getattr(backend, "name", backend) != "numba":
            raise NotImplementedError(f"StockHeapFlowPDE has no {getattr(backend, 'name', backend)} rhs")
        force, spacing, pressure, wall, mass, mu_s, mu_2, i0, eps, kind, eps_u = self._kernel_args
        address = self.rhs_calls.ctypes.data  # the array lives as long as the PDE

        def pde_rhs(state_data, t):
            counter = nb.carray(_int64_pointer(address), 1)
            counter[0] += 1
            out = np.empty_like(state_data)
            return heap_rate(state_data, force, spacing, pressure, wall, mass, mu_s, mu_2, i0, eps, kind, eps_u, out)

        return pde_rhs
