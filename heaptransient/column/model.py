r"""The py-pde PDE of a heap flow: the momentum balance assembled from effects.

.. math::

    \phi\,\partial_t u = \phi\sin\theta + \partial_z\tau - \frac{2\mu_w P}{W}\,\mathrm{sgn}(u),
    \qquad \tau = \mu(I)\,P\,\frac{\partial_z u}{|\partial_z u|},\quad P = \phi\cos\theta\,z,\quad I = \frac{|\partial_z u|}{\sqrt P},

for u(z, t) in 0 ≤ z ≤ D with τ = 0 at the free surface and u = 0 at the grid
bottom D (a rigid rough bottom z_b, or, for a pile, a depth below the yield depth
where the bed is static). The semi-discrete form
:math:`M\dot u = F(u, t) = \sum_e F^e(u, t)` with the lumped mass
:math:`M_i = \phi\,\Delta z_i` is built by :mod:`heaptransient.column.effects`.

:class:`HeapFlowPDE` is a :class:`pde.PDEBase`: ``evolution_rate`` serves py-pde's
stock solvers (numpy backend), while :class:`heaptransient.solvers.implicit.ImplicitHeapSolver`
uses :meth:`HeapFlowPDE.rate_and_jacobian` directly.
"""

from __future__ import annotations

import math

import numpy as np
from pde import PDEBase, ScalarField

from heaptransient.column.effects import Forcing, Gravity, MuIStress, WallFriction
from heaptransient.column.grid import MAPPINGS, DepthGrid, resolve_mapping
from heaptransient.errors import InputError


class ShallowGridError(InputError):
    """The grid does not reach below the flowing layer."""


def grid_depth(scene, steady=None):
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


def _starts_at_rest(scene):
    run = scene.run
    return run.initial_angle is None and (run.initial == "rest" or run.initial == 0)


def _pile_depth(scene, h):
    """About depth_factor·h, adjusted so that the yield depth h falls exactly on a cell face.

    The profile's second derivative jumps at h; with h on a face the discretisation
    error is a smooth function of N (clean second order) instead of oscillating.
    """
    num = scene.numerics
    name = resolve_mapping(num.grid, rigid_bottom=False)  # a pile's grid bottom is in the static bed
    mapping = MAPPINGS[name]
    xi_front = round(_inverse_mapping(name, 1.0 / num.depth_factor) * num.cells)
    xi_front = min(max(xi_front, 1), num.cells - 1) / num.cells
    return h / mapping(xi_front)


def _inverse_mapping(name, value):
    return math.sqrt(value) if name == "quadratic" else value


def _initial_steady(scene):
    from heaptransient.theory.steady import steady_state

    tan0 = math.tan(math.radians(scene.run.initial_angle))
    return steady_state(scene.material, scene.width, tan_theta=tan0, bottom=scene.bottom.depth)


class HeapFlowPDE(PDEBase):
    """Depth-resolved momentum balance of a heap flow between smooth side walls.

    Parameters
    ----------
    scene : heaptransient.Scene
    drive : bool
        include gravity (``False`` gives the free spin-down used in energy tests).
    extra_effects : sequence of :class:`heaptransient.column.effects.Effect`
        further terms (e.g. a manufactured forcing).
    """

    explicit_time_dependence = False
    check_implementation = False

    def __init__(self, scene, *, drive=True, extra_effects=()):
        super().__init__()
        self.scene = scene
        self.steady = scene.steady()
        m, num = scene.material, scene.numerics
        self.tan_theta = self.steady.tan_theta
        theta = math.atan(self.tan_theta)
        self.sin_theta, self.cos_theta = math.sin(theta), math.cos(theta)
        depth = grid_depth(scene, self.steady)
        self.grid = DepthGrid(depth, num.cells, num.grid, rigid_bottom=depth == scene.bottom.depth)
        self.mass = m.phi * self.grid.widths
        effects = []
        if drive:
            effects.append(Gravity(self.grid, m.phi, self.sin_theta))
        self.exact = num.regularisation == "exact"
        # the exact mode keeps a regularised stress: it seeds the active sets of each step
        kind = "sqrt" if self.exact else num.regularisation
        self.stress = MuIStress(self.grid, m.phi, self.cos_theta, m, num.eps, kind)
        self.step_residual = math.inf  # set by the exact solver after each step
        effects.append(self.stress)
        if scene.width is not None:
            effects.append(WallFriction(self.grid, m.phi, self.cos_theta, m.mu_w, scene.width, num.wall_velocity_scale))
        effects.extend(extra_effects)
        self.effects = tuple(effects)
        self.explicit_time_dependence = any(isinstance(e, Forcing) for e in self.effects)
        self._body = None  # the u-independent force (cached when it does not depend on t)
        self._force_scale = m.phi * self.sin_theta
        v_ref = self.steady.v_surf if (self.steady.v_surf or 0) > 0 and math.isfinite(self.steady.v_surf) else 1.0
        if not self.exact:
            v_ref = max(v_ref, num.creep_velocity(self.grid.depth))  # no tolerance can ask for less
        self.velocity_scale = v_ref

    # ------------------------------------------------------------ py-pde API
    @property
    def field_grid(self):
        """The py-pde grid of the state (ξ ∈ [0, 1])."""
        return self.grid.field_grid

    def make_state(self, u=None, label="u"):
        """A :class:`pde.ScalarField` holding the cell velocities ``u`` (default: the scene's initial profile)."""
        return self.grid.field(self.initial_velocity() if u is None else u, label)

    def evolution_rate(self, state, t=0.0):
        """du/dt = M⁻¹ F(u) as a field (for py-pde's stock solvers)."""
        return ScalarField(state.grid, self.rate(state.data, t) / self.mass, label="du/dt")

    # ------------------------------------------------------- numerical core
    def rate(self, u, t=0.0):
        """F(u, t): the force per unit area on every cell."""
        out = np.zeros_like(u)
        for effect in self.effects:
            effect.add(u, t, out)
        return out

    def rate_and_jacobian(self, u, t=0.0):
        """F(u, t) and ∂F/∂u in LAPACK band layout (3, N)."""
        out = np.zeros_like(u)
        jac = np.zeros((3, u.size))
        for effect in self.effects:
            effect.add(u, t, out, jac)
        return out, jac

    def body_force(self, t=0.0):
        """The u-independent part of F (gravity, forcing) at time t: what the compiled Newton adds to the stress."""
        if self._body is None or self.explicit_time_dependence:
            body = np.zeros(self.grid.cells)
            for effect in self.effects:
                if not effect.depends_on_u:
                    effect.add(None, t, body)
            if self.explicit_time_dependence:
                return body
            self._body = body
        return self._body

    @property
    def kernel_arguments(self):
        """(spacing, pressure, wall, μs, μ2, I0, γ̇ε, kind code, uε) of :func:`heaptransient.column.kernels.assemble`.

        uε = 0 means no side walls (the kernel then skips the wall term). Raises
        TypeError for an effect that depends on u and has no compiled form.
        """
        from heaptransient.column.kernels import KINDS

        wall, eps_u = np.zeros(self.grid.cells), 0.0
        for effect in self.effects:
            if isinstance(effect, WallFriction):
                wall, eps_u = effect.coefficient, effect.eps_u
            elif effect.depends_on_u and effect is not self.stress:
                raise TypeError(f"effect {effect.name!r} depends on u and has no compiled form")
        mu_s, mu_2, i0, eps, kind = self.stress.params
        return (
            self.stress.spacing,
            self.stress.pressure,
            wall,
            float(mu_s),
            float(mu_2),
            float(i0),
            float(eps),
            KINDS[kind],
            float(eps_u),
        )

    def residual(self, u, t=0.0):
        r"""Relative residual of the steady equation (:meth:`force_residual` of F(u)).

        In the exact mode F is multivalued; the residual is then :math:`\max_i\phi|\dot u_i|/(\phi\sin\theta)`
        of the last exact step, which the solver records.
        """
        if self.exact:
            return self.step_residual
        return self.force_residual(self.rate(u, t))

    def force_residual(self, rate):
        r"""Force imbalance relative to the weight: :math:`\sqrt{\sum_i F_i^2/\Delta z_i \,/\, D}\,/\,(\phi\sin\theta)`.

        The depth-weighted RMS of the force density F_i/Δz_i: the roundoff of F in the
        tiny cells at the surface of a fine grid does not dominate it.
        """
        density = np.dot(rate * rate, 1.0 / self.grid.widths) / self.grid.depth
        return float(math.sqrt(density) / self._force_scale)

    def explicit_dt_limit(self, u, t=0.0):
        r"""Largest stable explicit-Euler step at ``u``: :math:`2/
        ho(M^{-1}J)`.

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

    # --------------------------------------------------------- initial data
    def initial_velocity(self):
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

    def closed_form(self, z=None):
        """The paper's steady profile at depths ``z`` (default: the cell centres)."""
        from heaptransient.theory.steady import velocity_profile

        z = self.grid.centres if z is None else z
        s = self.scene
        return velocity_profile(z, self.tan_theta, s.width, s.material, s.bottom.depth)
