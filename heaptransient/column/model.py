r"""The py-pde PDE of a column: the momentum balance assembled from effects, under a fixed or moving surface.

.. math::

    \phi\,\partial_t u = \phi\sin\theta + \partial_z\tau - \frac{2\mu_w P}{W}\,\mathrm{sgn}(u)
        \;[-\,\phi\,\dot s\,\partial_\zeta(\beta u)],
    \qquad \tau = \mu(I)\,P\,\frac{\partial_z u}{|\partial_z u|},\quad P = \phi\cos\theta\,z,\quad I = \frac{|\partial_z u|}{\sqrt P},

for u(z, t) in 0 ≤ z ≤ D with τ = 0 at the free surface and u = 0 at the grid
bottom D (a rigid rough bottom z_b, or, for a pile, a depth below the yield depth
where the bed is static). One class, :class:`ColumnPDE`, for every column: the
surface is a strategy (:mod:`heaptransient.column.surface`) and the terms are the
effects a scene switches on (:mod:`heaptransient.column.effects`; an effect that is
off is not in :attr:`ColumnPDE.effects`, nor in the compiled assembler,
:mod:`heaptransient.column.assembler`). On the grid in ζ (:math:`z = \ell\zeta`) the
state is :math:`y = v = \ell u` for a fixed surface (ℓ = 1) and :math:`y = (v, s, A)`
for a moving one (the surface variable and the outflux :math:`A = \int q\,dt`), with
:math:`M\dot y = F(y, t)`, :math:`M = \mathrm{diag}(\phi\Delta\zeta, 1, 1)`.

:class:`HeapFlowPDE` builds the fixed-drive column of a scene; :class:`FedColumnPDE`
the fed one (:mod:`heaptransient.column.fed_setup` makes its phases). Both are
:class:`ColumnPDE`; the solvers of :mod:`heaptransient.solvers` step them through the
protocol :class:`heaptransient.solvers.protocol.Column` (``"heap-implicit"``,
``"heap-exact"``, ``"heap-fed"``); ``evolution_rate`` of a fixed column serves py-pde's
stock solvers.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from pde import PDEBase, ScalarField

from heaptransient.column import freshness
from heaptransient.column.assembler import body_first, column_params
from heaptransient.column.effects import Advection, Bands, Effect, Gravity, MuIStress, SurfaceState, WallFriction
from heaptransient.column.grid import MAPPINGS, DepthGrid, resolve_mapping
from heaptransient.column.surface import FixedSurface, HeapGeometry, InclineGeometry
from heaptransient.errors import InputError
from heaptransient.solvers.linear import BorderedJacobian
from heaptransient.solvers.newton import column_rate
from heaptransient.solvers.protocol import Border, YieldProblem
from heaptransient.tools.crossings import deepest_crossing
from heaptransient.tools.reductions import weighted_squares

if TYPE_CHECKING:
    from collections.abc import Sequence

    from heaptransient.config.scene import Scene
    from heaptransient.theory.steady import SteadyState

_compiled_sources_checked = False


def _check_compiled_sources() -> None:
    """Once per process: recompile the cached column code if one of its sources changed (:mod:`.freshness`)."""
    global _compiled_sources_checked
    if not _compiled_sources_checked:
        _compiled_sources_checked = True
        sources = freshness.column_sources()
        freshness.refresh("column", sources, freshness.cached_functions(sources))


class ShallowGridError(InputError):
    """The grid does not reach below the flowing layer."""


def grid_depth(scene: Scene, steady: SteadyState | None = None) -> float:
    """Depth D of the computational domain for ``scene``.

    A rigid bottom sets it. On a pile it is ``numerics.depth``, or
    ``numerics.depth_factor`` times the deepest yield depth the run will meet (of the
    scene and of the initial profile).
    """
    bottom = scene.bottom.depth
    if bottom is not None:
        steady = steady or scene.steady()
        if steady.regime == "plane" or scene.run.initial_angle is not None or not math.isfinite(steady.yield_depth):
            return bottom
        # a bottom far below the yield depth changes nothing (§6.2): stop the grid at
        # the static bed a pile would have, where the no-slip condition holds as well
        if scene.numerics.depth is None and bottom > 2.0 * scene.numerics.depth_factor * steady.yield_depth > 0:
            return _pile_depth(scene, steady.yield_depth)
        return bottom
    if scene.numerics.depth is not None:
        steady = steady or scene.steady()
        need = steady.yield_depth
        if math.isfinite(need) and need > 0 and scene.numerics.depth <= need:
            raise ShallowGridError(
                f"numerics.depth = {scene.numerics.depth:g} is invalid: the flowing layer is "
                f"h = {need:.6g} deep; the grid must reach below it (e.g. grid_depth={1.25 * need:.4g})"
            )
        return scene.numerics.depth
    steady = steady or scene.steady()
    depths = [steady.yield_depth]
    if scene.run.initial_angle is not None:
        depths.append(_initial_steady(scene).yield_depth)
    finite = [d for d in depths if math.isfinite(d) and d > 0]
    if not finite and steady.regime == "accelerating" and scene.drive.flux is not None:
        raise InputError(steady.reason)  # flux above Q_max: no angle to run at
    if not finite and steady.regime == "arrested" and scene.width is not None and _starts_at_rest(scene):
        # nothing flows and nothing will: a static pile one channel width deep (the depth over
        # which wall friction matters) shows it, arrested from t = 0
        return float(scene.width)
    if not finite:
        raise ShallowGridError(
            f"numerics.depth is needed: the scene (θ = {steady.theta_deg:.4g}°) has no flowing "
            "layer to size a pile's grid from; give numerics.depth (grid_depth=…) in grain diameters"
        )
    deepest = max(finite)
    if deepest != steady.yield_depth:
        return scene.numerics.depth_factor * deepest
    return _pile_depth(scene, deepest)


def _starts_at_rest(scene: Scene) -> bool:
    run = scene.run
    return run.initial_angle is None and (run.initial == "rest" or run.initial == 0)


def _pile_depth(scene: Scene, h: float) -> float:
    """About depth_factor·h, adjusted so that the yield depth h falls exactly on a cell face.

    The profile's second derivative jumps at h; with h on a face the discretisation
    error is a smooth function of N (clean second order) instead of oscillating.
    """
    num = scene.numerics
    name = resolve_mapping(num.grid, rigid_bottom=False)  # a pile's grid bottom is in the static bed
    mapping = MAPPINGS[name]
    cell_front = round(_inverse_mapping(name, 1.0 / num.depth_factor) * num.cells)
    xi_front = min(max(cell_front, 1), num.cells - 1) / num.cells
    return h / mapping(xi_front)


def _inverse_mapping(name: str, value: float) -> float:
    return math.sqrt(value) if name == "quadratic" else value


def _initial_steady(scene: Scene) -> SteadyState:
    from heaptransient.theory.steady import steady_state

    assert scene.run.initial_angle is not None  # called only for a scene with an initial angle
    tan0 = math.tan(math.radians(scene.run.initial_angle))
    return steady_state(scene.material, scene.width, tan_theta=tan0, bottom=scene.bottom.depth)


class ColumnPDE(PDEBase):
    """One depth column under a fixed or moving free surface (module docstring).

    Parameters
    ----------
    scene : heaptransient.Scene
    grid : :class:`~heaptransient.column.grid.DepthGrid` in ζ (in z when ℓ = 1)
    geometry : :class:`~heaptransient.column.surface.FixedSurface`, :class:`HeapGeometry` or :class:`InclineGeometry`
    effects : the effects that are on (:class:`heaptransient.column.effects.Effect`)
    u0 : initial velocities; ``surface0`` = (s, A) of a moving surface
    schedule : the feed :class:`heaptransient.theory.feed.FeedSchedule` of a moving surface
    velocity_scale, state_scale : reference sizes of u and s for the error control
    exact : the exact-yield mode (the regularised stress then only seeds each step)
    """

    explicit_time_dependence = False
    check_implementation = False
    monitor: Any = None
    """None, or ``monitor(y0, t0, y1, t1)`` seen by the solver before each step is accepted."""
    solver_state: dict[str, Any] | None = None
    """Written by the solver at every step boundary it hands back (the resume state of checkpoints)."""
    solver_info: dict[str, Any] | None = None
    """The running solver's counters (read by checkpoints between steps)."""

    def __init__(
        self,
        scene: Any,
        grid: DepthGrid,
        geometry: Any,
        effects: list[Effect] | tuple[Effect, ...],
        *,
        u0: np.ndarray | None = None,
        surface0: tuple[float, float] | None = None,
        schedule: Any = None,
        velocity_scale: float = 1.0,
        state_scale: float = 1.0,
        exact: bool = False,
    ) -> None:
        super().__init__()
        _check_compiled_sources()
        self.scene, self.grid, self.geometry, self.schedule = scene, grid, geometry, schedule
        self.cells = grid.cells
        self.phi = scene.material.phi
        self.exact = exact
        self.velocity_scale, self.state_scale = velocity_scale, state_scale
        self.moving = geometry.extra > 0
        self.effects = tuple(effects)
        self.stress = next(e for e in self.effects if isinstance(e, MuIStress))
        self.extra = np.empty(0)
        if self.moving:
            assert surface0 is not None, "a moving surface starts from surface0 = (s, A)"
            self.extra = np.array([float(surface0[0]), float(surface0[1])])
        reference = geometry.state(self.extra[0]) if self.moving else geometry.state()
        for effect in self.effects:
            effect.reference = reference
            effect.cells = grid.cells
        self.explicit_time_dependence = self.moving or any(e.explicit_time for e in self.effects)
        widths = grid.widths
        self.mass = np.concatenate([self.phi * widths, [1.0, 1.0]]) if self.moving else self.phi * widths
        self.flux_weights = widths
        self.border = Border(geometry.kappa, np.ascontiguousarray(widths, dtype=float)) if self.moving else None
        # the compiled assembler adds the body forces first, then the u-dependent effects (as the kernel always did)
        self._compiled_order = body_first(self.effects)
        if next(e for e in self._compiled_order if e.depends_on_u) is not self.stress:
            raise ValueError("the μ(I) stress must be the first effect that depends on u (it sets the Jacobian bands)")
        self._surface_params = geometry.params(widths)
        self._time_dependent = any(e.explicit_time for e in self.effects)
        self._compiled: Any = None
        self._body: np.ndarray | None = None
        self._u0 = None if u0 is None else np.asarray(u0, dtype=float).copy()
        self._exact_record: tuple[np.ndarray, float] | None = None
        self._inverse_widths: tuple[float, np.ndarray] = (math.nan, widths)  # (ℓ, 1/(ℓ Δζ)) of the last residual
        self._absolute_at: tuple[tuple[float, ...] | None, np.ndarray] = (None, np.empty(0))

    # ------------------------------------------------------------ py-pde API
    @property
    def field_grid(self) -> Any:
        """The py-pde grid of the velocities (ξ ∈ [0, 1])."""
        return self.grid.field_grid

    def make_state(self, u: np.ndarray | None = None, label: str = "u") -> ScalarField:
        """A :class:`pde.ScalarField` of cell velocities ``u`` (default: the initial profile)."""
        return self.grid.field(self.initial_velocity() if u is None else u, label)

    def initial_velocity(self) -> np.ndarray:
        """The initial cell velocities."""
        assert self._u0 is not None
        return self._u0

    # py-pde declares the rate generic in the field type; a column's state is one scalar field
    def evolution_rate(self, state: ScalarField, t: float = 0.0) -> ScalarField:  # type: ignore[override]
        """du/dt = M⁻¹ F(u) as a field (for py-pde's stock solvers; a fixed surface only)."""
        if self.moving:
            raise NotImplementedError(
                "a column with a moving surface carries its surface state outside the field; solve it with "
                "solver='heap-fed' (heaptransient.solvers.fed), not with py-pde's stock solvers"
            )
        return ScalarField(state.grid, self.rate(state.data, t) / self.mass, label="du/dt")

    # ----------------------------------------------------------- the state
    @property
    def surface(self) -> float:
        """The surface variable s (σ on a heap, H on an incline) of a moving surface."""
        return float(self.extra[0])

    def pack(self, u: np.ndarray, extra: np.ndarray | None = None) -> np.ndarray:
        """State vector y = (ℓ u, s, A) (y = u for a fixed surface)."""
        if not self.moving:
            return np.array(u, dtype=float)
        extra = self.extra if extra is None else extra
        scale, _ = self.geometry.scale(extra[0])
        return np.concatenate([scale * np.asarray(u, dtype=float), extra])

    def unpack(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, [s, A]) of a state vector."""
        n = self.cells
        if not self.moving:
            return np.array(y[:n]), np.empty(0)
        scale, _ = self.geometry.scale(y[n])
        return y[:n] / scale, y[n:].copy()

    def unpack_into(self, y: np.ndarray, u: np.ndarray) -> None:
        """u[...] = the velocities of y; the surface unknowns of y become :attr:`extra`."""
        if not self.moving:  # y is u (every stored time asks: no copies)
            u[...] = y
            return
        n = self.cells
        np.divide(y[:n], self.geometry.scale(y[n])[0], out=u)  # unpack's numbers, without its copies
        self.extra[...] = y[n:]

    def geometry_at(self, y: np.ndarray, t: float = 0.0, piece: int | None = None) -> SurfaceState:
        """The :class:`~heaptransient.column.effects.SurfaceState` of y (ṡ from the feed at t)."""
        if not self.moving:
            return self.stress.reference
        return self.geometry.state(float(y[self.cells]), self.surface_rate(y, t, piece))

    def flux(self, y: np.ndarray) -> float:
        r""":math:`q = \int u\,dz = \sum_i \Delta\zeta_i v_i`."""
        return float(np.dot(self.flux_weights, y[: self.cells]))

    def surface_rate(self, y: np.ndarray, t: float, piece: int | None = None) -> float:
        r""":math:`\dot s = \kappa\,(Q_{in}(t) - q)`."""
        return self.geometry.kappa * (self.schedule.value(t, piece) - self.flux(y))

    # ------------------------------------------------------- numpy forms
    def rate(self, y: np.ndarray, t: float = 0.0, piece: int | None = None) -> np.ndarray:
        """F(y, t): the force per unit area on every cell (then ṡ and q for a moving surface)."""
        return self._assemble(y, t, piece, False)[0]

    def compiled_force(self, y: np.ndarray, t: float = 0.0, piece: int | None = None) -> np.ndarray:
        """F(y, t) of :meth:`rate` by the compiled column (:meth:`compiled`): the numbers a compiled Newton
        solve ends with, to the last bit; the numpy form agrees to round-off. ≈ 2 µs on 100 cells, the
        numpy form ≈ 100 µs: the steady residual of every stored state of a fed run is taken from it."""
        return column_rate(self, y, t, piece)

    def rate_and_jacobian(self, y: np.ndarray, t: float = 0.0, piece: int | None = None) -> tuple[np.ndarray, Any]:
        """F and its Jacobian: the (3, N) bands (fixed surface) or a :class:`~heaptransient.solvers.linear.BorderedJacobian`."""
        return self._assemble(y, t, piece, True)

    def _assemble(self, y: np.ndarray, t: float, piece: int | None, jacobian: bool) -> tuple[np.ndarray, Any]:
        n = self.cells
        geo = self.geometry_at(y, t, piece)
        out = np.zeros(n + self.geometry.extra)
        rate = out[:n]
        v = y[:n]
        bands = None
        if jacobian:
            bands = Bands(np.zeros((3, n)), np.zeros(n), np.zeros(n)) if self.moving else Bands(np.zeros((3, n)))
        for effect in self.effects:
            effect.contribute(v, geo, t, rate, bands)
        if not self.moving:
            return out, None if bands is None else bands.tri
        out[n] = geo.s_dot
        out[n + 1] = self.flux(y)
        if bands is None:
            return out, None
        return out, BorderedJacobian(bands.tri, bands.adv, bands.col, self.geometry.kappa, self.flux_weights)

    def body_force(self, t: float = 0.0) -> np.ndarray:
        """The u-independent part of F (gravity, forcing) at time t, on the fixed surface."""
        if self._body is None or self._time_dependent:
            body = np.zeros(self.cells)
            reference = self.stress.reference
            for effect in self.effects:
                if not effect.depends_on_u:
                    effect.contribute(body, reference, t, body)
            if self._time_dependent:
                return body
            self._body = body
        return self._body

    # ------------------------------------------------- the solver protocol
    def compiled(self, t: float = 0.0) -> Any:
        """The compiled column at time t (:func:`~heaptransient.column.assembler.column_params`)."""
        if self._compiled is None or self._time_dependent:
            system = column_params(tuple(e.compiled(t) for e in self._compiled_order), self._surface_params)
            if self._time_dependent:
                return system
            self._compiled = system
        return self._compiled

    def feed(self, t: float, piece: int | None = None) -> float:
        """Q_in(t) (0 for a fixed surface)."""
        return float(self.schedule.value(t, piece)) if self.moving else 0.0

    def next_breakpoint(self, t: float) -> float:
        """The feed's next knot after t (inf for a fixed surface)."""
        return self.schedule.next_breakpoint(t) if self.moving else math.inf

    def piece_of_step(self, t0: float, t1: float) -> int | None:
        """The feed's piece of the step [t0, t1] (None for a fixed surface)."""
        return self.schedule.piece_of_step(t0, t1) if self.moving else None

    def error_scale(self, y0: np.ndarray, y1: np.ndarray | None, atol: float, rtol: float) -> np.ndarray:
        """atol·ℓ·v_ref + rtol·|v| on cells, atol·s_ref + rtol·|s| on s, inf on A (not error-controlled)."""
        if self.moving and rtol == 0.0 and y1 is None:
            return self._absolute_scale(y0, atol)
        mag = np.abs(y0) if y1 is None else np.maximum(np.abs(y0), np.abs(y1))
        if not self.moving:
            return atol * self.velocity_scale + rtol * mag
        n = self.cells
        ell, _ = self.geometry.scale(y0[n])
        sc = np.empty_like(y0)
        sc[:n] = atol * ell * self.velocity_scale + rtol * mag[:n]
        sc[n] = atol * self.state_scale + rtol * mag[n]
        sc[n + 1] = math.inf  # the outflux follows q
        return sc

    def _absolute_scale(self, y0: np.ndarray, atol: float) -> np.ndarray:
        """:meth:`error_scale` with rtol = 0 of a moving surface, kept for the last ℓ and atol: the solver asks every step.

        The same values (rtol·|y| adds exact zeros to finite scales); the caller only reads the array.
        """
        ell, _ = self.geometry.scale(float(y0[self.cells]))
        key = (ell, atol, self.velocity_scale, self.state_scale)
        cached, base = self._absolute_at
        if key != cached:
            n = self.cells
            base = np.empty(n + 2)
            base[:n] = atol * ell * self.velocity_scale
            base[n] = atol * self.state_scale
            base[n + 1] = math.inf  # the outflux follows q
            self._absolute_at = (key, base)
        return base

    def step_residual(self, y: np.ndarray, t: float, piece: int | None, rate: np.ndarray) -> float:
        """Residual of the accepted state y whose force is ``rate`` (exact mode: remembered for :meth:`residual`)."""
        value = self.residual(y, t, piece, rate=rate) if self.moving else self.force_residual(rate)
        if self.exact:
            self._exact_record = (np.array(y), value)
        return value

    def yield_problem(self) -> YieldProblem:
        """The column as an incremental energy for the exact-yield step (fixed surface)."""
        m = self.scene.material
        walls = [e for e in self.effects if isinstance(e, WallFriction)]
        return YieldProblem(
            self.mass,
            self.stress.pressure,
            self.stress.spacing,
            m.mu_s,
            m.mu_2 - m.mu_s,
            m.i0,
            walls[0].coefficient if walls else np.zeros_like(self.mass),
        )

    def yield_tolerances(self) -> tuple[float, float]:
        """Shear rate and velocity below which the predictor's faces and cells seed as rigid and at rest."""
        num = self.scene.numerics
        return 10.0 * num.eps, 10.0 * num.wall_velocity_scale

    # ------------------------------------------------------------ residuals
    def residual(
        self, y: np.ndarray, t: float = 0.0, piece: int | None = None, rate: np.ndarray | None = None
    ) -> float:
        r"""Steady residual of state y: the force imbalance (:meth:`force_residual`), and for a moving surface
        the larger of it and the feed imbalance :math:`|Q_{in} - q|/Q_{in}`.

        In the exact mode F is multivalued: the residual of a state is that of the
        force :math:`M\Delta u/h` of the exact step that ended at it (:meth:`step_residual`
        records it), and infinite for a state no exact step ended at (the initial one:
        a column at rest just above θs has a tiny imbalance but is not steady).
        """
        if self.exact:
            return self._exact_residual(y, t)
        f = self.compiled_force(y, t, piece) if rate is None else rate
        if not self.moving:
            return self.force_residual(f)
        n = self.cells
        geo = self.geometry.state(float(y[n]))  # its ℓ and θ: the force's weight (ṡ is not needed)
        momentum = self.force_residual(f[:n], geo)
        q_in = self.schedule.value(t, piece)
        balance = abs(q_in - f[n + 1]) / max(q_in, 1e-300)
        return max(momentum, balance)

    def force_residual(self, rate: np.ndarray, geo: SurfaceState | None = None) -> float:
        r"""Force imbalance relative to the weight: :math:`\sqrt{\sum_i F_i^2/\Delta z_i \,/\, D}\,/\,(\phi\sin\theta)`.

        The depth-weighted RMS of the force density F_i/Δz_i (:math:`\Delta z_i = \ell\Delta\zeta_i`):
        the roundoff of F in the tiny cells at the surface of a fine grid does not dominate it.
        """
        geo = self.stress.reference if geo is None else geo
        ell = geo.ell
        if self._inverse_widths[0] != ell:  # a fixed surface computes them once (every step asks)
            self._inverse_widths = (ell, 1.0 / (ell * self.grid.widths))
        density = weighted_squares(rate, self._inverse_widths[1]) / (ell * self.grid.depth)
        return math.sqrt(density) / (self.phi * geo.sin)

    def _exact_residual(self, u: np.ndarray, t: float) -> float:
        record = self._exact_record
        if record is not None and np.array_equal(record[0], u):
            return record[1]
        return math.inf  # no exact step ended at u: its residual is not known (and not small)

    def explicit_dt_limit(self, u: np.ndarray, t: float = 0.0) -> float:
        r"""Largest stable explicit-Euler step at ``u``: :math:`2/\rho(M^{-1}J)` (fixed surface).

        :math:`M^{-1}J` is similar to the symmetric tridiagonal
        :math:`M^{-1/2} J M^{-1/2}`, whose spectrum is computed exactly: the whole of
        it up to 10⁴ cells, beyond only its two ends (by bisection, to round-off).
        """
        from scipy.linalg import eigvalsh_tridiagonal

        _, jac = self.rate_and_jacobian(u, t)
        root = np.sqrt(self.mass)
        diag = jac[1] / self.mass
        off = jac[0, 1:] / (root[1:] * root[:-1])
        n = diag.size
        if n <= 10_000:
            eig = eigvalsh_tridiagonal(diag, off)
        else:  # the full spectrum costs O(N²): 100 s on 10^5 cells, hours on 10^6 (in every run summary)
            eig = np.concatenate([eigvalsh_tridiagonal(diag, off, select="i", select_range=(k, k)) for k in (0, n - 1)])
        return 2.0 / float(np.max(np.abs(eig)))

    # ------------------------------------------------- moving-surface diagnostics
    def face_ratio(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """|τ|/P on faces 1..N and the face depths z."""
        geo = self.geometry_at(y) if not self.moving else self.geometry.state(float(y[self.cells]))
        return self.stress.face_ratio(y[: self.cells], geo), geo.ell * self.grid.faces[1:]

    def bottom_ratio(self, y: np.ndarray) -> float:
        """|τ|/P on the grid's bottom face: μs or less once the bottom is static."""
        return float(self.face_ratio(y)[0][-1])

    def diagnose_rows(
        self, ys: np.ndarray, times: Sequence[float], residuals: Sequence[float | None] | None = None
    ) -> dict[str, np.ndarray]:
        r"""The scalar diagnostics of every state ``ys[k]`` (count, N + 2) of a moving surface at ``times[k]``, as arrays
        keyed by :data:`heaptransient.run.fed_simulation.FIELDS` (the same values whatever the rows beside).

        With :math:`y = (v, s, A)`, :math:`u = v/\ell(s)`: :math:`q = \sum_i w_i v_i`, the kinetic
        energy :math:`\tfrac12\phi\,\ell\sum_i\Delta\zeta_i u_i^2`, the yield depth
        :math:`h = \ell\,\zeta^*` with ζ* the deepest face where :math:`|\tau|/P` reaches μs
        (interpolated), the depth :math:`\ell D`. The surface's geometry, the steady residual
        (:meth:`residual`, the compiled force; or the row's entry of ``residuals`` where one is
        given: what the solver recorded for the state a step ended at) are taken state by state,
        the face ratios in one compiled call, the rest for all rows at once.
        """
        ys = np.asarray(ys, dtype=float)
        n, geometry = self.cells, self.geometry
        s, outflux = ys[:, n], ys[:, n + 1]
        angles = [geometry.angle(x)[0] for x in s.tolist()]
        ell = np.array([geometry.scale(x)[0] for x in s.tolist()])
        theta = np.array(angles)
        u = ys[:, :n] / ell[:, None]
        # cos θ by math.cos, as the surface's state has it (numpy's may differ in the last bit)
        ratio = self.stress.face_ratio_rows(ys, ell, np.array([math.cos(a) for a in angles]), n)
        known = list(residuals) if residuals is not None else [None] * len(ys)
        residual = [self.residual(y, t) if r is None else r for y, t, r in zip(ys, times, known)]
        return {
            "v_surf": np.asarray(self.grid.surface_value(u)),
            "q": np.sum(ys[:, :n] * self.flux_weights, axis=-1),
            "h": ell * deepest_crossing(self.grid.faces[1:], ratio, self.scene.material.mu_s),
            "kinetic_energy": 0.5 * self.phi * ell * np.asarray(self.grid.integrate(u * u)),
            "residual": np.array(residual, dtype=float),
            "theta": np.degrees(theta),
            "tan_theta": np.tan(theta),
            "surface": np.array([geometry.surface_height(x) for x in s.tolist()]),
            "depth": ell * self.grid.depth,
            "bottom_ratio": ratio[:, -1],
            "feed": np.array([self.schedule.value(t) for t in times], dtype=float),
            "stored_mass": np.array([geometry.stored_mass(x) for x in s.tolist()]),
            "outflux": outflux,
            "peak": np.max(np.abs(u), axis=-1),
        }

    def grid_in_z(self, s: float | None = None) -> DepthGrid:
        """The cell grid in z at surface state ``s``: a :class:`DepthGrid` scaled by ℓ."""
        ell, _ = self.geometry.scale(self.surface if s is None else s) if self.moving else (1.0, 0.0)
        return DepthGrid(ell * self.grid.depth, self.grid.cells, self.grid.mapping)


class HeapFlowPDE(ColumnPDE):
    """The fixed-drive column of a scene: a heap or plane at the scene's angle between smooth side walls.

    Parameters
    ----------
    scene : heaptransient.Scene
    drive : bool
        include gravity (``False`` gives the free spin-down used in energy tests).
    extra_effects : sequence of :class:`heaptransient.column.effects.Effect`
        further terms (e.g. a manufactured forcing).
    """

    def __init__(self, scene: Any, *, drive: bool = True, extra_effects: Any = ()) -> None:
        steady = scene.steady()
        m, num = scene.material, scene.numerics
        depth = grid_depth(scene, steady)
        grid = DepthGrid(depth, num.cells, num.grid, rigid_bottom=depth == scene.bottom.depth)
        exact = num.regularisation == "exact"
        effects: list[Effect] = [Gravity(grid, m.phi)] if drive else []
        # the exact mode keeps a regularised stress: it seeds the active sets of each step
        effects.append(MuIStress(grid, m.phi, m, num.eps, "sqrt" if exact else num.regularisation))
        if scene.width is not None:
            effects.append(WallFriction(grid, m.phi, m.mu_w, scene.width, num.wall_velocity_scale))
        effects.extend(extra_effects)
        v_ref = steady.v_surf if (steady.v_surf or 0) > 0 and math.isfinite(steady.v_surf) else 1.0
        if not exact:
            creep = num.creep_velocity(grid.depth)
            if steady.regime == "arrested":
                # nothing flows at the end: the run's answer is when peak|u| falls to the creep velocity
                # u_c (heaptransient.run.events), so the absolute tolerance is rtol·u_c, which places that
                # crossing to about rtol in time (with atol·1: to atol/u_c, 3 % of the last decay)
                v_ref = num.rtol * creep / num.atol
            v_ref = max(v_ref, creep)  # no tolerance can ask for less
        super().__init__(scene, grid, FixedSurface(steady.tan_theta), effects, velocity_scale=v_ref, exact=exact)
        self.steady = steady
        self.tan_theta = steady.tan_theta
        theta = math.atan(self.tan_theta)
        self.sin_theta, self.cos_theta = math.sin(theta), math.cos(theta)

    def initial_velocity(self) -> np.ndarray:
        """Cell velocities of the scene's initial condition (``run.initial``, ``run.initial_angle``)."""
        from heaptransient.theory.steady import velocity_profile

        run = self.scene.run
        z = self.grid.centres
        # a number scales the steady profile; "rest" with an initial angle means that profile as it is
        factor = run.initial if not isinstance(run.initial, str) else 1.0
        if run.initial_angle is not None:
            tan0 = _initial_steady(self.scene).tan_theta
            return factor * velocity_profile(z, tan0, self.scene.width, self.scene.material, self.scene.bottom.depth)
        if run.initial == "rest":
            return np.zeros_like(z)
        if self.steady.regime not in ("pile", "plane"):
            raise InputError(
                f"run.initial = {run.initial!r} needs a steady profile, but the scene's regime is "
                f"{self.steady.regime!r}; use initial='rest' or set run.initial_angle"
            )
        return factor * self.closed_form(z)

    def closed_form(self, z: np.ndarray | None = None) -> np.ndarray:
        """The paper's steady profile at depths ``z`` (default: the cell centres)."""
        from heaptransient.theory.steady import velocity_profile

        z = self.grid.centres if z is None else z
        s = self.scene
        return velocity_profile(z, self.tan_theta, s.width, s.material, s.bottom.depth)


class FedColumnPDE(ColumnPDE):
    """The column of a fed scene under a moving surface (``geometry`` a :class:`HeapGeometry` or :class:`InclineGeometry`).

    ``u0, s0, outflux0`` are the initial velocities, surface variable and outflux;
    ``target`` the closed-form steady state the run heads for (it sets the velocity scale).
    """

    def __init__(
        self,
        scene: Any,
        geometry: Any,
        grid: DepthGrid,
        schedule: Any,
        u0: np.ndarray,
        s0: float,
        outflux0: float = 0.0,
        target: Any = None,
    ) -> None:
        m, num = scene.material, scene.numerics
        effects: list[Effect] = [Gravity(grid, m.phi), MuIStress(grid, m.phi, m, num.eps, num.regularisation)]
        if scene.width is not None:
            effects.append(WallFriction(grid, m.phi, m.mu_w, scene.width, num.wall_velocity_scale))
        effects.append(Advection(geometry.beta(grid.faces), m.phi))
        v_ref = getattr(target, "v_surf", None)
        super().__init__(
            scene,
            grid,
            geometry,
            effects,
            u0=u0,
            surface0=(s0, outflux0),
            schedule=schedule,
            velocity_scale=v_ref if v_ref is not None and math.isfinite(v_ref) and v_ref > 0 else 1.0,
            state_scale=max(abs(float(s0)), 1e-2) if geometry.kind == "incline" else 1.0,
        )
        self.target = target


__all__ = [
    "ColumnPDE", "FedColumnPDE", "HeapFlowPDE", "HeapGeometry", "InclineGeometry", "ShallowGridError", "grid_depth",
]  # fmt: skip
