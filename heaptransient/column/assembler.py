r"""The compiled assembler of a column, built from the effects that are on.

:func:`assemble_column` evaluates :math:`F(y)` (and with ``with_jac`` the
tridiagonal :math:`\partial F/\partial v`, and for a moving surface
:math:`a = \partial F/\partial\dot s`, :math:`c = \partial F/\partial s`) of a
:func:`column_params`: the tuple of the compiled parameters of the effects a scene
switches on (each tagged with a type of its own, :mod:`heaptransient.column.effects`)
and the surface's :data:`~heaptransient.column.surface.SurfaceParams`. The loop over the
effects is unrolled at compile time (``numba.literal_unroll``) and each step calls
the effect's compiled twin (:func:`heaptransient.column.effects.base.add_terms`):
numba compiles one specialisation per set of effects, and an effect that is off is
absent from its machine code. For a moving surface the last two rows are
:math:`\dot s = \kappa(Q_{in} - q)` and :math:`\dot A = q`, :math:`q = \sum_i\Delta\zeta_i v_i`.

The body forces come first (gravity, forcing), then the u-dependent effects in the
column's order, the μ(I) stress first (it sets the tridiagonal bands, the others add
to them): on a fixed surface this is the force the numpy effects compute, in their order,
to round-off (the μ(I) face law multiplies by reciprocals where the numpy form divides).

The solvers reach it through :func:`heaptransient.solvers.protocol.assemble`, which
this module overloads for the type of :func:`column_params`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import literal_unroll, typeof, types
from numba.extending import overload

# the compiled twins register themselves with effects.base when their modules are imported
from heaptransient.column.effects import advection, forcing, gravity, stress, walls  # noqa: F401
from heaptransient.column.effects.base import add_terms, new_tag
from heaptransient.column.surface import FIXED, flux_of, surface_state
from heaptransient.solvers import protocol
from heaptransient.tools.compiled import cached_njit

COLUMN = new_tag()
"""The tag of a compiled column ``(COLUMN, effects, surface)`` (:func:`column_params`)."""


def body_first(effects: Any) -> tuple[Any, ...]:
    """The effects in the compiled assembler's order: the body forces (u-independent) first, then the rest as given."""
    return tuple(e for e in effects if not e.depends_on_u) + tuple(e for e in effects if e.depends_on_u)


def column_params(effects: tuple[Any, ...], surface: Any) -> tuple[Any, tuple[Any, ...], Any]:
    """The compiled column: the effects' parameters and the surface's :data:`~heaptransient.column.surface.SurfaceParams`."""
    return (COLUMN, effects, surface)


@cached_njit
def assemble_column(system: Any, y: np.ndarray, q_in: float, dest: Any, with_jac: bool) -> None:
    """F (and the surface rows) into ``out``; with ``with_jac`` J into ``jac`` (3, N) and (a, c); ``dest`` = (out, jac, a, c)."""
    out, jac, a, c = dest
    _, effects, sp = system
    moving = sp[0] != FIXED
    n = out.size - 2 if moving else out.size
    q = flux_of(sp, y)  # once: the geometry's ṡ and the row of A (0 when fixed)
    geo = surface_state(sp, y, n, q_in, q)
    for i in range(n):
        out[i] = 0.0
    if with_jac and moving:
        for i in range(n):
            a[i] = 0.0
            c[i] = 0.0
    for effect in literal_unroll(effects):
        add_terms(effect, geo, moving, y, n, dest, with_jac)
    if moving:
        out[n] = geo[5]
        out[n + 1] = q


@overload(protocol.assemble)
def _assemble(system, y, q_in, dest, with_jac):  # type: ignore[no-untyped-def]  # noqa: ANN001  numba compares it, annotations included, with the lambda it returns
    if isinstance(system, types.BaseTuple) and len(system.types) == 3 and system.types[0] == typeof(COLUMN):
        return lambda system, y, q_in, dest, with_jac: assemble_column(system, y, q_in, dest, with_jac)
    return None


_NO_JACOBIAN = np.empty((3, 0))
_NO_BORDER = (np.empty(0), np.empty(0))


def evaluate(system: Any, y: np.ndarray, q_in: float = 0.0, with_jac: bool = False) -> Any:
    """F(y) (and J, (a, c)) of the compiled column, from Python (tests, checks)."""
    surface = system[2]
    n = surface[5].size if surface[0] != FIXED else y.size
    out = np.empty(y.size)
    jac = np.zeros((3, n)) if with_jac else _NO_JACOBIAN  # zeros: without a stress nothing sets the bands
    border = (np.empty(n), np.empty(n)) if (with_jac and surface[0] != FIXED) else _NO_BORDER
    assemble_column(system, np.ascontiguousarray(y, dtype=float), float(q_in), (out, jac, *border), with_jac)
    return (out, jac, border) if with_jac else out
