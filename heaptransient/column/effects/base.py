r"""What every effect shares: the surface state, the Jacobian pieces, the base class, the compiled dispatch.

An effect adds its share of F (a force per unit area on every cell) and, when asked,
its share of the Jacobian (:class:`Bands`):

* ``tri`` — :math:`\partial F/\partial v`, tridiagonal, LAPACK band layout ``tri[0]``
  (super), ``tri[1]`` (diagonal), ``tri[2]`` (sub-diagonal);
* ``col`` — :math:`\partial F/\partial s` at fixed v (moving surface only: θ and ℓ
  depend on s);
* ``adv`` — :math:`\partial F/\partial\dot s` (the advection speed; moving surface only).

The geometry an effect sees is a :class:`SurfaceState`: :math:`\ell(s)`, :math:`\theta(s)`,
their derivatives and :math:`\dot s`; a fixed surface has ℓ = 1, θ fixed, no ∂/∂s, and
the same formulas (a factor ℓ = 1.0 is exact in IEEE arithmetic).

The compiled twin of an effect is a numba function
``add(p, geo, moving, y, n, dest, with_jac)`` (``dest`` = (F, J bands, ∂F/∂ṡ, ∂F/∂s)) on its parameters
``p`` = ``(tag, *fields)``, registered with :func:`compiled_form` (which gives the effect a
tag of a numpy scalar type of its own); :func:`add_terms` dispatches on that type (``numba.extending.overload``), so the assembler compiled for a
tuple of effects contains exactly their code. ``geo`` is the tuple
``(ℓ, dℓ/ds, sin θ, cos θ, dθ/ds, ṡ)``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numba import typeof, types
from numba.extending import overload


class SurfaceState(NamedTuple):
    """The geometry of the column at one surface state (numpy side)."""

    ell: float = 1.0
    dell: float = 0.0
    sin: float = 0.0
    cos: float = 1.0
    dtheta: float = 0.0
    s_dot: float = 0.0
    moving: bool = False


_UNUSED = np.empty(0)


class Bands(NamedTuple):
    """Jacobian pieces: ``tri`` (3, N), and for a moving surface ``col`` = ∂F/∂s and ``adv`` = ∂F/∂ṡ (N,; else unused)."""

    tri: np.ndarray
    col: np.ndarray = _UNUSED
    adv: np.ndarray = _UNUSED


class Effect:
    """One term of F. Subclasses implement :meth:`contribute` and :meth:`compiled`."""

    name = "effect"
    depends_on_u = True
    """False for a body force (gravity, forcing): the compiled assembler adds those first."""
    dissipative = False
    """True for a force that only removes energy (stress, walls): :meth:`dissipation` is its rate."""
    explicit_time = False
    """True when the force depends on t explicitly (:meth:`compiled` then takes t)."""
    reference: SurfaceState = SurfaceState()
    """The surface state of a fixed column (set by the column): the default geometry of the helpers."""
    cells = 0
    """Number of cells of the column (set by the column)."""

    def contribute(
        self, v: np.ndarray, geo: SurfaceState, t: float, rate: np.ndarray, bands: Bands | None = None
    ) -> None:
        """Add this effect's force at the surface state ``geo`` to ``rate`` and, when given, its derivatives to ``bands``."""
        raise NotImplementedError

    def add(self, u: np.ndarray, t: float, rate: np.ndarray, jac: np.ndarray | None = None) -> None:
        """:meth:`contribute` on the fixed column (its :attr:`reference` state): F into ``rate``, ∂F/∂u into the bands ``jac``."""
        self.contribute(u, self.reference, t, rate, None if jac is None else Bands(jac))

    def compiled(self, t: float = 0.0) -> Any:
        """The parameters of the compiled twin: ``(TAG, *fields)``, the effect's tag first."""
        raise NotImplementedError

    def force(self, v: np.ndarray, t: float = 0.0, geo: SurfaceState | None = None) -> np.ndarray:
        """F^e alone."""
        rate = np.zeros_like(np.asarray(v, dtype=float))
        self.contribute(v, self.reference if geo is None else geo, t, rate)
        return rate

    def power(self, u: np.ndarray, t: float = 0.0, geo: SurfaceState | None = None) -> float:
        r"""Power of this force on the column, :math:`\sum_i u_i F^e_i(\ell u)`."""
        geo = self.reference if geo is None else geo
        u = np.asarray(u, dtype=float)
        return float(np.dot(u, self.force(u * geo.ell, t, geo)))

    def dissipation(self, u: np.ndarray, t: float = 0.0) -> float:
        """Rate at which this force removes kinetic energy (−:meth:`power`)."""
        return -self.power(u, t)


def add_terms(p: Any, geo: Any, moving: bool, y: np.ndarray, n: int, dest: Any, with_jac: bool) -> None:
    """Add the terms of the effect with compiled parameters ``p`` into ``dest`` = (F, J bands, ∂F/∂ṡ, ∂F/∂s).

    Compiled code only: numba dispatches on the type of ``p`` to the twin registered with :func:`compiled_form`.
    """
    raise NotImplementedError("add_terms runs compiled only")


_TAG_TYPES = [np.int8, np.int16, np.int32, np.uint8, np.uint16, np.uint32, np.float32, np.complex64, np.uint64]
_COMPILED: dict[Any, Callable[..., Any]] = {}


def new_tag() -> Any:
    """A value of a numpy scalar type no other compiled parameters start with (the type is the tag).

    Compiled parameters are plain tuples ``(tag, *fields)``: numba unboxes a plain tuple
    in about 1 µs where a namedtuple costs 5 µs, and the type of the tag still tells
    the parameters of one effect from another's at compile time.
    """
    if not _TAG_TYPES:
        raise RuntimeError("no tag types left for compiled parameters")
    return _TAG_TYPES.pop(0)(0)


def compiled_form(function: Callable[..., Any]) -> Any:
    """Register ``function`` (a cached njit function) as a compiled twin; returns the tag its parameters start with."""
    tag = new_tag()
    _COMPILED[typeof(tag)] = function
    return tag


@overload(add_terms)
def _add_terms(p, geo, moving, y, n, dest, with_jac):  # type: ignore[no-untyped-def]  # noqa: ANN001  numba compares it, annotations included, with the lambda it returns
    if isinstance(p, types.BaseTuple) and len(p.types) > 0:
        impl = _COMPILED.get(p.types[0])
        if impl is not None:
            return lambda p, geo, moving, y, n, dest, with_jac: impl(p, geo, moving, y, n, dest, with_jac)
    return None
