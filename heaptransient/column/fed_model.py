r"""The py-pde PDE of a fed column: momentum balance coupled to a moving free surface.

One depth column is discretised on a fixed grid in a reference coordinate
:math:`\zeta` (a :class:`~heaptransient.column.grid.DepthGrid`), with the physical depth
below the free surface :math:`z = \ell(s)\,\zeta`. Besides the N cell values the
state holds a surface variable :math:`s` and the outflux :math:`A = \int q\,dt`:

``heap`` (:class:`HeapGeometry`, the experiment's end plate; also the pile that grows on an incline)
    :math:`s = \sigma = \tan(\theta - \theta_{base})`, :math:`\ell = 1` (the grid is in z):
    the surface pivots about the lip, the stored volume per unit width is
    :math:`m_0 + L^2\sigma/2`, and the column a distance X from the lip sees the
    static bed move down (deposition) at :math:`w = X\dot\sigma`;
``incline`` (:class:`InclineGeometry`, a rough bottom at :math:`\theta_b`, no end plate)
    :math:`s = H`, the depth above the bottom, :math:`\ell = H` (:math:`\zeta = z/H`):
    the surface stays parallel to the bottom, the stored volume is :math:`L H`, and
    the grid stretches with H.

With :math:`\dot s = \kappa\,(Q_{in}(t) - q)`, :math:`\kappa = 2/L^2` (heap) or
:math:`1/L` (incline), mass per unit width is conserved exactly:
:math:`d(m_0 + s/\kappa + A)/dt = Q_{in}`.

The momentum balance (material fixed in the absolute frame: the bed does not
move, the surface does) in ALE form, with :math:`v = \ell u` per unit :math:`\zeta`,

.. math::

    \phi\,\partial_t v\big|_\zeta
      = \phi\sin\theta\,\ell + \partial_\zeta\tau - \ell^2\,\frac{2\mu_w}{W}\,\phi\cos\theta\,\zeta\,\mathrm{sgn}(u)
        - \phi\,\dot s\,\partial_\zeta(\beta\,u),
    \qquad \tau = \tau\!\left(\frac{\partial_\zeta v}{\ell^2},\ \phi\cos\theta\,\ell\zeta\right),

where :math:`\beta(\zeta)\,\dot s` is the speed of the material through the grid:
:math:`\beta = X` on the heap (the bed moves down at :math:`w = X\dot\sigma`) and
:math:`\beta = 1 - \zeta` on the incline (:math:`\dot\zeta = (1-\zeta)\dot H/H` for a
grain at fixed height above the bottom; the mesh-motion term
:math:`-(\zeta\dot H/H)\,\partial_\zeta u` and the surface motion :math:`\dot H\,\partial_z u`
combine into it). The finite-volume form on cell i,

.. math::

    \phi\,\Delta\zeta_i\,\dot v_i = F_i = \phi\sin\theta\,\ell\,\Delta\zeta_i + \tau_{i+1} - \tau_i
      - C_i\cos\theta\,\ell^2 s(u_i) - \phi\,\dot s\,(\beta_{i+1} U_{i+1} - \beta_i U_i),

with :math:`C_i = (2\mu_w/W)\,\phi\,(\zeta_{i+1}^2 - \zeta_i^2)/2`, upwind face values
U (:math:`U_0 = u_0` at the surface: deposited grains come at the surface velocity;
:math:`U_N = 0` when the static bed enters from below) and the discrete geometric
conservation law exact (:math:`\beta` is linear in :math:`\zeta`: a uniform u stays
uniform under mesh motion). The flux is linear in the state,
:math:`q = \int u\,dz = \sum_i \Delta\zeta_i v_i`.

The Jacobian of :math:`(F, \dot s, \dot A)` is a tridiagonal block plus the dense row
:math:`\partial\dot s/\partial v = -\kappa\Delta\zeta`, the dense column
:math:`c = \partial F/\partial s` (θ or ℓ in gravity, pressure, wall friction and
stretching) and the rank-one term :math:`a\,(\partial\dot s/\partial v)^T` with
:math:`a = \partial F/\partial\dot s` (the advection speed depends on q):
:class:`heaptransient.solvers.fed.BorderedJacobian` solves it in O(N).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pde import PDEBase

from heaptransient.column.grid import DepthGrid
from heaptransient.solvers.fed import BorderedJacobian
from heaptransient.theory.rheology import stress, wall_sign


# ------------------------------------------------------------ rheology
def stress_pressure_derivative(gamma, pressure, mu_s, mu_2, i0, eps, kind="sqrt"):
    r""":math:`\partial\tau/\partial P` at fixed :math:`\dot\gamma` of :func:`heaptransient.theory.rheology.stress`.

    With :math:`\mu = \mu_s + \Delta\mu\,g/(I_0\sqrt P + g)`, :math:`g = |\dot\gamma|`,

    .. math:: \frac{\partial(\mu P)}{\partial P} = \mu - \frac{\Delta\mu\,I_0\,g\sqrt P}{2\,(I_0\sqrt P + g)^2},

    times the regularised sign of each kind (``capped``: :math:`\mu_s\dot\gamma/\varepsilon`
    where the cap holds).
    """
    gamma = np.asarray(gamma, dtype=float)
    g = np.abs(gamma)
    sqrt_p = np.sqrt(pressure)
    den = i0 * sqrt_p + g
    dmu = mu_2 - mu_s
    mu = mu_s + dmu * g / den
    d_mu_p = mu - dmu * i0 * g * sqrt_p / (2.0 * den**2)
    if kind == "sqrt":
        return d_mu_p * gamma / np.sqrt(gamma * gamma + eps * eps)
    if kind == "capped":
        capped = mu * eps > mu_s * g
        return np.where(capped, mu_s * gamma / eps, d_mu_p * np.sign(gamma))
    if kind == "papanastasiou":
        return d_mu_p * np.sign(gamma) * (1.0 - np.exp(-g / eps))
    raise ValueError(f"regularisation = {kind!r} is not known")


# ------------------------------------------------------------ geometries
@dataclass(frozen=True)
class HeapGeometry:
    r"""Surface pivoting about a lip: :math:`s = \tan(\theta - \theta_{base})`, column at X, segment length L.

    ``base_mass`` and ``base_height`` are the stored volume and the surface height
    at the column when :math:`\sigma = 0` (zero for the end-plate heap; the plane
    layer :math:`L H_n`, :math:`H_n` for the pile grown on an incline).
    """

    length: float
    position: float
    theta_base: float = 0.0  # radians
    base_mass: float = 0.0
    base_height: float = 0.0
    kind = "heap"

    @property
    def kappa(self):
        return 2.0 / self.length**2

    def angle(self, s):
        """θ and dθ/ds."""
        return self.theta_base + math.atan(s), 1.0 / (1.0 + s * s)

    def scale(self, s):
        """ℓ and dℓ/ds (the grid is in z)."""
        return 1.0, 0.0

    def beta(self, zeta_faces):
        """Material speed through the faces per unit ṡ: the bed moves down at w = X σ̇."""
        return np.full_like(zeta_faces, self.position)

    def stored_mass(self, s):
        return self.base_mass + s / self.kappa

    def surface_height(self, s):
        """Height of the free surface above the bottom (or the lip level) at the column."""
        return self.base_height + self.position * s


@dataclass(frozen=True)
class InclineGeometry:
    r"""Rough incline at :math:`\theta_b` without end plate: :math:`s = H`, :math:`z = H\zeta`, segment length L."""

    length: float
    theta_b: float  # radians
    kind = "incline"

    @property
    def kappa(self):
        return 1.0 / self.length

    def angle(self, s):
        return self.theta_b, 0.0

    def scale(self, s):
        return s, 1.0

    def beta(self, zeta_faces):
        """A grain at fixed height above the bottom crosses the stretching grid at (1 − ζ) Ḣ/H."""
        return 1.0 - zeta_faces

    def stored_mass(self, s):
        return self.length * s

    def surface_height(self, s):
        return s


# ------------------------------------------------------------------ PDE
class FedColumnPDE(PDEBase):
    """Momentum balance of one column under a moving free surface (module docstring).

    Parameters
    ----------
    scene : heaptransient.Scene with a feed
    geometry : :class:`HeapGeometry` or :class:`InclineGeometry`
    grid : :class:`~heaptransient.column.grid.DepthGrid` in ζ (in z for the heap)
    schedule : :class:`heaptransient.theory.feed.FeedSchedule`
    u0, s0, outflux0 : initial velocities, surface variable and outflux
    target : the closed-form steady state the run heads for (sets velocity scales)
    """

    explicit_time_dependence = True
    check_implementation = False
    monitor = None  # called by the solver after each accepted step (heaptransient.run.fed_simulation.PhaseMonitor)

    def __init__(self, scene, geometry, grid, schedule, u0, s0, outflux0=0.0, target=None):
        super().__init__()
        m, num = scene.material, scene.numerics
        self.scene, self.geometry, self.grid, self.schedule = scene, geometry, grid, schedule
        self.target = target
        self.cells = grid.cells
        self.phi = m.phi
        self.zeta_faces = grid.faces
        self.beta = geometry.beta(grid.faces)
        self.stress_params = (m.mu_s, m.mu_2, m.i0, num.eps, num.regularisation)
        self.walls = scene.width is not None
        self.wall_coefficient = (
            2.0 * m.mu_w / scene.width * m.phi * 0.5 * (grid.faces[1:] ** 2 - grid.faces[:-1] ** 2)
            if self.walls
            else np.zeros(grid.cells)
        )
        self.wall_eps = num.wall_velocity_scale
        self.mass = np.concatenate([m.phi * grid.widths, [1.0, 1.0]])
        self.flux_weights = grid.widths
        self.kappa = geometry.kappa
        self.extra = np.array([float(s0), float(outflux0)])
        self._u0 = np.asarray(u0, dtype=float).copy()
        v_ref = getattr(target, "v_surf", None)
        self.velocity_scale = v_ref if v_ref is not None and math.isfinite(v_ref) and v_ref > 0 else 1.0
        self.state_scale = max(abs(float(s0)), 1e-2) if geometry.kind == "incline" else 1.0
        self._padded = np.zeros(grid.cells + 1)

    # ------------------------------------------------------------ py-pde API
    @property
    def field_grid(self):
        """The py-pde grid of the velocities."""
        return self.grid.field_grid

    def make_state(self, u=None, label="u"):
        """The velocity field (the surface state lives in :attr:`extra`)."""
        return self.grid.field(self._u0 if u is None else u, label)

    def evolution_rate(self, state, t=0.0):
        raise NotImplementedError(
            "FedColumnPDE carries its surface state outside the field; solve it with "
            "solver='heap-fed' (heaptransient.solvers.fed), not with py-pde's stock solvers"
        )

    # ----------------------------------------------------------- packing
    @property
    def surface(self):
        """The surface variable s (σ on a heap, H on an incline)."""
        return float(self.extra[0])

    def pack(self, u, extra=None):
        """State vector y = (ℓ u, s, A)."""
        extra = self.extra if extra is None else extra
        scale, _ = self.geometry.scale(extra[0])
        return np.concatenate([scale * np.asarray(u, dtype=float), extra])

    def unpack(self, y):
        """(u, [s, A]) of a state vector."""
        n = self.cells
        scale, _ = self.geometry.scale(y[n])
        return y[:n] / scale, y[n:].copy()

    def flux(self, y):
        r""":math:`q = \int u\,dz = \sum_i \Delta\zeta_i v_i`."""
        return float(np.dot(self.flux_weights, y[: self.cells]))

    def surface_rate(self, y, t, piece=None):
        r""":math:`\dot s = \kappa\,(Q_{in}(t) - q)`."""
        return self.kappa * (self.schedule.value(t, piece) - self.flux(y))

    # ------------------------------------------------------- numerical core
    def rate(self, y, t, piece=None):
        """(F, ṡ, q): the force per unit area on every cell, then the rates of s and A."""
        return self._assemble(y, t, piece, jacobian=False)[0]

    def rate_and_jacobian(self, y, t, piece=None):
        """The rate and its :class:`~heaptransient.solvers.fed.BorderedJacobian`."""
        return self._assemble(y, t, piece, jacobian=True)

    def _assemble(self, y, t, piece, jacobian):
        n, phi = self.cells, self.phi
        v, s = y[:n], y[n]
        theta, dtheta = self.geometry.angle(s)
        sin, cos = math.sin(theta), math.cos(theta)
        ell, dell = self.geometry.scale(s)
        u = v / ell
        s_dot = self.surface_rate(y, t, piece)
        out = np.empty(n + 2)
        rate = out[:n]
        grid = self.grid
        # gravity
        rate[:] = phi * sin * ell * grid.widths
        col = phi * grid.widths * (cos * dtheta * ell + sin * dell) if jacobian else None
        tri = np.zeros((3, n)) if jacobian else None
        # μ(I) stress on faces 1..N (no-slip at the grid bottom)
        padded = self._padded
        padded[:-1] = v
        padded[-1] = 0.0
        spacing = ell * ell * grid.spacing
        gamma = np.diff(padded) / spacing
        pressure = phi * cos * ell * grid.faces[1:]
        tau, dtau = stress(gamma, pressure, *self.stress_params)
        rate += tau
        rate[1:] -= tau[:-1]
        if jacobian:
            k = dtau / spacing
            tri[1] -= k
            tri[1, 1:] -= k[:-1]
            tri[0, 1:] += k[:-1]
            tri[2, :-1] += k[:-1]
            dtau_p = stress_pressure_derivative(gamma, pressure, *self.stress_params)
            dp_ds = phi * grid.faces[1:] * (-sin * dtheta * ell + cos * dell)
            dtau_s = dtau * (-2.0 * gamma * dell / ell) + dtau_p * dp_ds
            col += dtau_s
            col[1:] -= dtau_s[:-1]
        # Coulomb friction on the side walls
        if self.walls:
            sign, dsign = wall_sign(u, self.wall_eps)
            coef = self.wall_coefficient
            rate -= coef * cos * ell * ell * sign
            if jacobian:
                tri[1] -= coef * cos * ell * dsign
                col -= coef * ((-sin * dtheta * ell * ell + 2.0 * cos * ell * dell) * sign - cos * dell * v * dsign)
        # advection of the bed through the surface-following grid, upwind
        beta = self.beta
        face = np.empty(n + 1)  # β_j U_j
        if s_dot >= 0.0:
            face[0] = beta[0] * u[0]
            face[1:] = beta[1:] * u
        else:
            face[:-1] = beta[:-1] * u
            face[-1] = 0.0
        advect = -phi * (face[1:] - face[:-1])  # ∂F/∂ṡ
        rate += s_dot * advect
        if jacobian:
            c = phi * s_dot / ell
            if s_dot >= 0.0:
                tri[1] -= c * beta[1:]
                tri[1, 0] += c * beta[0]
                tri[2, :-1] += c * beta[1:-1]
            else:
                tri[1] += c * beta[:-1]
                tri[0, 1:] -= c * beta[1:-1]
            col -= s_dot * advect * dell / ell
        out[n] = s_dot
        out[n + 1] = self.flux(y)
        if not jacobian:
            return out, None
        return out, BorderedJacobian(tri, advect, col, self.kappa, self.flux_weights)

    # ------------------------------------------------------------ diagnostics
    def residual(self, y, t, piece=None, rate=None):
        r"""Steady residual: the larger of the force imbalance and the feed imbalance :math:`|Q_{in} - q|/Q_{in}`.

        The force imbalance is the depth-weighted RMS of the force density relative to
        the weight, :math:`\sqrt{\sum_i F_i^2/\Delta z_i\,/\,D}\,/\,(\phi\sin\theta)` with
        :math:`\Delta z_i = \ell\Delta\zeta_i`, as
        :meth:`heaptransient.column.model.HeapFlowPDE.force_residual`. ``rate`` is F(y, t) when known.
        """
        f = self.rate(y, t, piece) if rate is None else rate
        n = self.cells
        s = y[n]
        theta, _ = self.geometry.angle(s)
        ell, _ = self.geometry.scale(s)
        density = float(np.dot(f[:n] * f[:n], 1.0 / (ell * self.grid.widths))) / (ell * self.grid.depth)
        momentum = math.sqrt(density) / (self.phi * math.sin(theta))
        q_in = self.schedule.value(t, piece)
        balance = abs(q_in - f[n + 1]) / max(q_in, 1e-300)
        return max(momentum, balance)

    def face_ratio(self, y):
        """|τ|/P on faces 1..N and the face depths z."""
        n = self.cells
        s = y[n]
        theta, _ = self.geometry.angle(s)
        ell, _ = self.geometry.scale(s)
        padded = np.append(y[:n], 0.0)
        gamma = np.diff(padded) / (ell * ell * self.grid.spacing)
        pressure = self.phi * math.cos(theta) * ell * self.grid.faces[1:]
        tau, _ = stress(gamma, pressure, *self.stress_params)
        return np.abs(tau) / pressure, ell * self.grid.faces[1:]

    def bottom_ratio(self, y):
        """|τ|/P on the grid's bottom face: μs or less once the bottom is static."""
        return float(self.face_ratio(y)[0][-1])

    def yield_depth(self, y):
        """Deepest depth where |τ|/P reaches μs (interpolated between faces), in grain diameters."""
        ratio, faces = self.face_ratio(y)
        mu_s = self.scene.material.mu_s
        above = np.nonzero(ratio >= mu_s)[0]
        if above.size == 0:
            return 0.0
        j = above[-1]
        if j == faces.size - 1:
            return float(faces[-1])
        frac = (ratio[j] - mu_s) / (ratio[j] - ratio[j + 1])
        return float(faces[j] + frac * (faces[j + 1] - faces[j]))

    def diagnose(self, y, t):
        """Scalar diagnostics of state ``y`` at time ``t`` (see :data:`heaptransient.run.fed_simulation.FIELDS`)."""
        u, (s, outflux) = self.unpack(y)
        theta, _ = self.geometry.angle(s)
        ell, _ = self.geometry.scale(s)
        widths = ell * self.grid.widths
        return {
            "v_surf": self.grid.surface_value(u),
            "q": self.flux(y),
            "h": self.yield_depth(y),
            "kinetic_energy": 0.5 * self.phi * float(np.dot(widths, u * u)),
            "residual": self.residual(y, t),
            "theta": math.degrees(theta),
            "tan_theta": math.tan(theta),
            "surface": self.geometry.surface_height(s),
            "depth": ell * self.grid.depth,
            "bottom_ratio": float(self.face_ratio(y)[0][-1]),
            "feed": self.schedule.value(t),
            "stored_mass": self.geometry.stored_mass(s),
            "outflux": float(outflux),
            "peak": float(np.max(np.abs(u))),
        }

    def depths(self, s=None):
        """Cell-centre depths z at surface state ``s`` (default: the current one)."""
        ell, _ = self.geometry.scale(self.surface if s is None else s)
        return ell * self.grid.centres

    def grid_in_z(self, s=None):
        """The cell grid in z at surface state ``s``: a :class:`DepthGrid` scaled by ℓ."""
        ell, _ = self.geometry.scale(self.surface if s is None else s)
        return DepthGrid(ell * self.grid.depth, self.grid.cells, self.grid.mapping)
