r"""Exact yield: a backward-Euler step with the μ(I) threshold and Coulomb wall friction treated exactly.

One implicit step of :math:`M\dot u = g + D^T\tau - w\,\mathrm{sgn}(u)` from
:math:`u^0` over :math:`h` minimises the strictly convex incremental energy

.. math::

    E(u) = \sum_i \frac{M_i (u_i - u^0_i)^2}{2h} - g_i u_i + w_i |u_i|
           + \sum_j \Delta_j \big(\mu_s P_j |\dot\gamma_j| + \psi_j(\dot\gamma_j)\big),
    \qquad \psi_j(\dot\gamma) = \Delta\mu P_j\Big(|\dot\gamma| - I_0\sqrt{P_j}\,\ln\big(1 + \tfrac{|\dot\gamma|}{I_0\sqrt{P_j}}\big)\Big),

the kinetic term, the work of gravity, the wall friction (:math:`w_i = (2\mu_w/W)\int_{cell}P`)
and the dissipation potential of μ(I) on faces of spacing :math:`\Delta_j`
(:math:`\psi_j' = \Delta\mu P_j I/(I_0+I)`, so :math:`\partial\Phi_j = \tau_j`). Its minimiser is
unique; a face is either *sheared* (:math:`\dot\gamma_j \ne 0`,
:math:`\tau_j = \mu_s P_j\,\mathrm{sgn}\dot\gamma_j + \psi_j'(\dot\gamma_j)`) or *rigid*
(:math:`\dot\gamma_j = 0`, :math:`|\tau_j| \le \mu_s P_j`), and a cell either moves
(:math:`\mathrm{sgn}\,u_i` known) or is stationary (:math:`u_i = 0` exactly, friction
:math:`|r_i| \le w_i`).

**Method: a primal–dual active set on plugs.** Cells joined by rigid faces form
plugs that move as one; plugs are separated by sheared faces. Given the sets, the
moving plugs' velocities solve a smooth, strictly convex, tridiagonal problem
(Newton with a line search). The dual then decides the sets: inside a moving plug
the stresses follow from its cell balances and must satisfy
:math:`|\tau| \le \mu_s P`; for a stationary plug the admissible stresses form an
interval carried cell by cell, :math:`I_{k+1} = (I_k + f_i + [-w_i, w_i]) \cap [-\mu_s P, \mu_s P]`,
which must stay non-empty and reach the stress of the face below. A violated
condition switches that face or plug, and the loop repeats until nothing changes —
then the step is the exact minimiser: static cells are exactly zero, with no
regularisation parameter. The sets start from a regularised Newton step (the
predictor), so the loop usually ends after one or two passes; if it does not
converge the step is reported as failed and retried smaller.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.linalg.lapack import dgtsv

from heaptransient.solvers.schemes import STOPPED, Scheme
from heaptransient.tools import interrupt

if TYPE_CHECKING:
    from heaptransient.solvers.protocol import YieldProblem


class ExactStep:
    """Exact backward-Euler steps of a column given as a :class:`~heaptransient.solvers.protocol.YieldProblem`.

    ``body_force(t)`` is the u-independent force g(t) (gravity, forcing).
    """

    def __init__(
        self, problem: YieldProblem, body_force: Callable[[float], np.ndarray], max_passes: int | None = None
    ) -> None:
        self.mass = problem.mass
        self.pressure = problem.pressure  # faces 1..N
        self.spacing = problem.spacing
        self.yield_stress = problem.mu_s * self.pressure
        self.dmu, self.i0 = problem.dmu, problem.i0
        self.scale = self.i0 * np.sqrt(self.pressure)  # I0 √P: shear rate at which I = I0
        self.wall = problem.wall
        self.body_force = body_force
        self.n = self.mass.size
        # a pass moves a stationary front by at least a cell: a front that has to cross
        # the whole grid in one step needs as many passes as there are cells
        self.max_passes = max_passes if max_passes is not None else 40 + self.n
        self.passes = 0

    # ------------------------------------------------------------ pieces

    def _rate_stress(self, gamma: np.ndarray, faces: Any = slice(None)) -> tuple[np.ndarray, np.ndarray]:
        """ψ'(γ̇) and ψ''(γ̇) on the faces ``faces`` (indices into faces 1..N)."""
        a = np.abs(gamma)
        scale, pressure = self.scale[faces], self.pressure[faces]
        den = scale + a
        return self.dmu * pressure * a / den * np.sign(gamma), self.dmu * pressure * scale / den**2

    def shear_rates(self, u: np.ndarray) -> np.ndarray:
        padded = np.append(u, 0.0)
        return np.diff(padded) / self.spacing

    # ------------------------------------------------------------- plugs
    def _plugs(self, sheared: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Start and end cells of the plugs: a plug ends at a sheared face or at the wall."""
        ends = np.nonzero(sheared[:-1])[0]  # face k+1 (index k) sheared -> plug ends at cell k
        starts = np.concatenate([[0], ends + 1])
        stops = np.concatenate([ends, [self.n - 1]])
        return starts, stops

    def _solve_plugs(self, u0: Any, h: Any, g: Any, sheared: Any, sigma: Any, moving: Any, rho: Any, guess: Any) -> Any:
        """Velocities of the moving plugs (others 0) for fixed sets; None if Newton fails."""
        starts, stops = self._plugs(sheared)
        count = starts.size
        cell_plug = np.repeat(np.arange(count), stops - starts + 1)
        mass_p = np.add.reduceat(self.mass, starts) / h
        rhs_p = np.add.reduceat(self.mass * u0 / h + g, starts) - np.add.reduceat(self.wall, starts) * rho
        # the faces below plugs (index stops): sheared ones couple plug p to p+1 (or the wall)
        below = stops
        below_sheared = sheared[below]
        below_yield = self.yield_stress[below] * sigma[below] * below_sheared
        rhs_p = rhs_p + below_yield - np.concatenate([[0.0], below_yield[:-1]])
        spacing = self.spacing[below]
        U = np.where(
            moving, np.bincount(cell_plug, weights=guess * self.mass) / np.bincount(cell_plug, weights=self.mass), 0.0
        )

        def residual(U: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            nxt = np.append(U[1:], 0.0)  # plug below (the wall after the last)
            gamma = (nxt - U) / spacing
            dpsi, d2psi = self._rate_stress(gamma, below)
            dpsi = dpsi * below_sheared
            d2psi = d2psi * below_sheared
            # R_p = M U/h - rhs - (τ_below - τ_above) with τ = μs P σ (in rhs) + ψ'
            res = mass_p * U - rhs_p - dpsi + np.concatenate([[0.0], dpsi[:-1]])
            k = d2psi / spacing
            diag = mass_p + k + np.concatenate([[0.0], k[:-1]])
            off = -k[:-1]
            return np.where(moving, res, 0.0), diag, off

        res, diag, off = residual(U)
        for _ in range(50):
            d = np.where(moving, diag, 1.0)
            o = np.where(moving[:-1] & moving[1:], off, 0.0)
            if count == 1:
                delta = -res / d
            else:
                _, _, _, delta, info = dgtsv(o.copy(), d.copy(), o.copy(), -res)
                if info != 0:
                    return None
            g0 = float(np.dot(delta, res))
            lam = 1.0
            res_new, diag_new, off_new = residual(U + delta)
            if g0 < 0 and float(np.dot(delta, res_new)) > 0.5 * abs(g0):
                lo, hi = 0.0, 1.0
                for _ in range(60):
                    lam = 0.5 * (lo + hi)
                    res_new, diag_new, off_new = residual(U + lam * delta)
                    gl = float(np.dot(delta, res_new))
                    if abs(gl) <= 0.5 * abs(g0):
                        break
                    lo, hi = (lam, hi) if gl < 0 else (lo, lam)
            U = U + lam * delta
            res, diag, off = res_new, diag_new, off_new
            if np.max(np.abs(lam * delta)) <= 1e-14 * max(1.0, np.max(np.abs(U))):
                return U, starts, stops
        return None

    # -------------------------------------------------------------- step
    def step(
        self, u0: np.ndarray, h: float, t: float, guess: np.ndarray, tol_gamma: float, tol_u: float
    ) -> np.ndarray | None:
        """Exact BE step from ``u0`` over ``h`` at time ``t`` (sets seeded by ``guess``); None on failure."""
        g = self.body_force(t)
        gamma = self.shear_rates(guess)
        # a flow within a few decades of the thresholds (just above θs) is seeded relative
        # to itself: too few moving cells cost a pass per cell the front has to advance,
        # too many cost one pass in all (they stop together)
        gamma_max, u_max = float(np.max(np.abs(gamma), initial=0.0)), float(np.max(np.abs(guess), initial=0.0))
        if gamma_max < 1e3 * tol_gamma:
            tol_gamma = 1e-6 * gamma_max
        if u_max < 1e3 * tol_u:
            tol_u = 1e-6 * u_max
        sheared = np.abs(gamma) > tol_gamma
        # a face at rest is given the sense the drive would shear it in (u falls with depth
        # under a downslope force); the other sense makes every resting cell look held
        # by a stress of the wrong sign, and the flow front then advances a cell per pass
        at_rest = -1.0 if np.sum(g) >= 0 else 1.0
        sigma = np.where(gamma > 0, 1.0, np.where(gamma < 0, -1.0, at_rest))
        prev_starts = prev_moving = prev_rho = None  # the plug states of the previous pass
        for passes in range(1, self.max_passes + 1):
            starts, stops = self._plugs(sheared)
            plug_u = np.add.reduceat(guess * self.mass, starts) / np.add.reduceat(self.mass, starts)
            if passes == 1:
                moving = np.abs(plug_u) > tol_u
                rho = np.where(plug_u >= 0, 1.0, -1.0)
            else:
                moving, rho = self._carry_plug_states(starts, prev_starts, prev_moving, prev_rho, plug_u)
            moving = moving & ~((stops == self.n - 1) & ~sheared[-1])  # welded to the wall
            out = self._solve_plugs(u0, h, g, sheared, sigma, moving, rho, guess)
            if out is None:
                return None
            U, starts, stops = out
            u = np.repeat(U, stops - starts + 1)
            changed, sheared, sigma, moving_new, rho_new = self._update(
                u0, h, g, u, U, starts, stops, sheared, sigma, moving, rho
            )
            self.passes += 1
            if not changed:
                return u
            guess = u
            prev_starts, prev_moving, prev_rho = starts, moving_new, rho_new
        return None

    @staticmethod
    def _carry_plug_states(starts: Any, prev_starts: Any, prev_moving: Any, prev_rho: Any, plug_u: Any) -> Any:
        """Plug states for a new partition: a plug inherits from the old plug holding its first cell."""
        owner = np.searchsorted(prev_starts, starts, side="right") - 1
        return prev_moving[owner], prev_rho[owner]

    def _update(
        self,
        u0: Any,
        h: Any,
        g: Any,
        u: Any,
        U: Any,
        starts: Any,
        stops: Any,
        sheared: Any,
        sigma: Any,
        moving: Any,
        rho: Any,
    ) -> Any:
        """Check the dual conditions; return (changed, sets...) with the violations switched."""
        sheared, sigma = sheared.copy(), sigma.copy()
        moving_new, rho_new = moving.copy(), rho.copy()
        changed = False
        gamma = self.shear_rates(u)
        dpsi, _ = self._rate_stress(gamma)
        tau_face = self.yield_stress * sigma + dpsi  # stress of sheared faces
        # 1. a sheared face next to a moving plug must shear in its assumed direction.
        #    Between two stationary plugs (γ̇ = 0) a face at its yield stress is an
        #    admissible certificate; the plugs' own checks decide whether they move.
        cell_moving = np.repeat(moving, stops - starts + 1)
        next_moving = np.append(cell_moving[1:], False)
        wrong = sheared & (gamma * sigma <= 0) & (cell_moving | next_moving)
        if np.any(wrong):
            sheared[wrong] = False
            changed = True
        # 2. plugs: moving ones keep their sign and stay below yield inside;
        #    stationary ones must be holdable by admissible stresses and friction
        f = self.mass * (u - u0) / h - g  # τ_{i+1} = τ_i + f_i + w_i r_i
        sizes = stops - starts + 1
        flipped = moving & (U * rho <= 0)
        if np.any(flipped):
            moving_new[flipped] = False
            changed = True
        tau_top = np.where(starts == 0, 0.0, tau_face[np.maximum(starts - 1, 0)])
        wall_end = (stops == self.n - 1) & ~sheared[-1]
        # stresses below every cell of a moving plug, from its cell balances (vectorised)
        inc = f + self.wall * np.repeat(rho, sizes)
        csum = np.cumsum(inc)
        before = np.where(starts == 0, 0.0, csum[np.maximum(starts - 1, 0)])
        tau_cells = np.repeat(tau_top - before, sizes) + csum
        internal = np.ones(self.n, dtype=bool)
        internal[stops] = False
        internal[stops[wall_end]] = True
        check = internal & np.repeat(moving & ~flipped, sizes)
        ratio = np.where(check, np.abs(tau_cells) / self.yield_stress, 0.0)
        for p in np.unique(np.repeat(np.arange(starts.size), sizes)[ratio > 1 + 1e-12]):
            s, e = starts[p], stops[p]
            k = s + int(np.argmax(ratio[s : e + 1]))
            sheared[k], sigma[k] = True, math.copysign(1.0, tau_cells[k])
            changed = True
        for p in np.nonzero(~moving)[0]:
            s, e = starts[p], stops[p]
            lo = hi = tau_top[p]
            for i in range(s, e + 1):
                lo, hi = lo + f[i] - self.wall[i], hi + f[i] + self.wall[i]
                bound = self.yield_stress[i]
                if i < e or wall_end[p]:
                    if lo > bound or hi < -bound:
                        # the face must yield: shear it and carry on below it with
                        # its yield stress, so one pass finds every such face
                        side = 1.0 if lo > bound else -1.0
                        sheared[i], sigma[i] = True, side
                        changed = True
                        lo = hi = side * bound
                        continue
                    lo, hi = max(lo, -bound), min(hi, bound)
                else:
                    tau_b = tau_face[e]
                    slack = 1e-12 * max(abs(lo), abs(hi), abs(tau_b))
                    if tau_b > hi + slack or tau_b < lo - slack:
                        moving_new[p], rho_new[p] = True, (1.0 if tau_b > hi else -1.0)
                        changed = True
        return changed, sheared, sigma, moving_new, rho_new


class ExactEuler(Scheme):
    r"""Adaptive exact-yield backward Euler: every step is :meth:`ExactStep.step`.

    The active sets of a step are seeded by a regularised backward-Euler Newton step
    (the column's regularised stress, the predictor only); the local error is
    estimated from the second difference of successive states,
    :math:`\tfrac12\,|\Delta u_n - (h_n/h_{n-1})\Delta u_{n-1}|` (none for the first
    step). Backward Euler of a convex energy is unconditionally stable and, with the
    drive off, never raises the kinetic energy, for any step. The steady residual of
    an accepted step is that of its force :math:`M\Delta u/h`.
    """

    label = "exact-euler"
    order = 1
    needs_rate = False

    def __init__(self, solver: Any) -> None:
        super().__init__(solver)
        pde = solver.pde
        self.exact = ExactStep(pde.yield_problem(), pde.body_force)
        self.tol_gamma, self.tol_u = pde.yield_tolerances()
        self.memory: dict[str, Any] = {"t": None, "du": None, "dt": None}

    @property
    def exponent(self) -> float:
        return -0.5

    def counters(self) -> dict[str, Any]:
        return {"active_set_passes": 0}

    def restore(self, resume_state: dict[str, Any]) -> None:
        if resume_state.get("du") is not None:
            self.memory.update(
                t=float(resume_state["t"]),
                du=np.asarray(resume_state["du"], dtype=float),
                dt=float(resume_state["dt_prev"]),
            )

    def begin(self, t: float) -> None:
        if self.memory["t"] != t:
            self.memory.update(du=None, dt=None)

    def state(self, t: float) -> dict[str, Any]:
        self.memory["t"] = t
        return {"du": self.memory["du"], "dt_prev": self.memory["dt"]}

    def step(self, y0: np.ndarray, f0: np.ndarray | None, t: float, dt: float, piece: int | None) -> Any:
        solver, info = self.solver, self.solver.info
        sc = self._scales(y0)
        out = solver._newton(y0.copy(), t + dt, piece, solver.pde.mass * y0, dt, sc)
        guess = y0 if out is None else out[0]
        if interrupt.requested:  # after the predictor's Newton: drop the step, stop at its start
            return STOPPED
        passes = self.exact.passes
        u1 = self.exact.step(y0, dt, t + dt, guess, self.tol_gamma, self.tol_u)
        info["active_set_passes"] += self.exact.passes - passes
        if u1 is None or not np.all(np.isfinite(u1)):
            return None
        err = 0.0
        if solver.adaptive and self.memory["du"] is not None:
            est = 0.5 * ((u1 - y0) - (dt / self.memory["dt"]) * self.memory["du"])
            err = solver.error_norm(est, self._scales(y0, u1))
        return u1, None, err

    def accept(self, y0: np.ndarray, y1: np.ndarray, f1: Any, t1: float, dt: float, piece: int | None) -> float:
        du = y1 - y0
        self.memory.update(du=du, dt=dt)
        return self.solver.pde.step_residual(y1, t1, piece, self.solver.pde.mass * du / dt)
