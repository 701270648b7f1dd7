r"""The physical effects of the momentum balance, one module each.

The finite-volume form of the momentum balance on the cells of a
:class:`~heaptransient.column.grid.DepthGrid` in the reference coordinate ζ
(:math:`z = \ell\zeta`; ℓ = 1 for a fixed surface), for :math:`v = \ell u`, is

.. math::  \phi\,\Delta\zeta_i\,\dot v_i = F_i(v, s, \dot s, t) = \sum_{\text{effects } e} F^e_i,

with :math:`F` a force per unit area on cell i. The effects, each in its module:
:mod:`~heaptransient.column.effects.gravity`, :mod:`~heaptransient.column.effects.stress`
(μ(I)), :mod:`~heaptransient.column.effects.walls` (Coulomb side walls),
:mod:`~heaptransient.column.effects.advection` (bed advection through a
surface-following grid) and :mod:`~heaptransient.column.effects.forcing` (explicit f(t)).
Each holds its equation, its numpy form (:meth:`Effect.contribute`: the readable reference and
the test oracle) and its compiled twin (registered with :func:`compiled_form`), which
the column's compiled assembler (:mod:`heaptransient.column.assembler`) calls for the
effects a scene switches on. :mod:`~heaptransient.column.effects.base` holds what they share.
"""

from heaptransient.column.effects.advection import Advection
from heaptransient.column.effects.base import Bands, Effect, SurfaceState
from heaptransient.column.effects.forcing import Forcing
from heaptransient.column.effects.gravity import Gravity
from heaptransient.column.effects.stress import MuIStress
from heaptransient.column.effects.walls import WallFriction

__all__ = ["Advection", "Bands", "Effect", "Forcing", "Gravity", "MuIStress", "SurfaceState", "WallFriction"]
