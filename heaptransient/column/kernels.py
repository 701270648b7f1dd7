r"""Compiled kernels of the regularised column: the force, its Jacobian and a whole Newton solve.

:class:`~heaptransient.solvers.implicit.ImplicitHeapSolver` spends its time in Newton
iterations, each an evaluation of :math:`F(u)` and :math:`J = \partial F/\partial u`
and a tridiagonal solve. In numpy each of those is some forty array operations of
≈ 1 µs overhead on arrays of a few hundred cells; here one Newton solve of an
implicit stage is one compiled call.

:func:`assemble` is the finite-volume force of :mod:`heaptransient.column.effects`,
cell by cell: the u-independent body force ``body`` (gravity and any forcing,
summed by the caller), the divergence of the regularised μ(I) stress of
:func:`heaptransient.theory.rheology.stress` on faces 1..N (:math:`\tau_0 = 0` at the
surface, u = 0 on the last face) and the regularised wall friction
:math:`-w_i\,u_i/\sqrt{u_i^2 + u_\varepsilon^2}` (skipped without walls), with
:math:`J` in LAPACK band layout. The numpy effects stay the reference: the two
agree to round-off (``tests/test_kernels.py``).

:func:`newton` solves :math:`R(u) = Mu - sF(u) - c = 0` exactly as documented in
:meth:`heaptransient.solvers.implicit.ImplicitHeapSolver._newton` — the Newton direction
from :math:`(M - sJ)\delta = -R` (symmetric positive definite, so the Thomas
algorithm needs no pivoting), a full step unless it overshoots the minimum along
δ, then the Illinois regula falsi of :func:`heaptransient.solvers.implicit.line_search`.

Compiled with :func:`heaptransient.tools.compiled.cached_njit` (its disk cache lives outside
the package).
"""

from __future__ import annotations

import math

import numpy as np

from heaptransient.tools.compiled import cached_njit

KINDS = {"sqrt": 0, "capped": 1, "papanastasiou": 2}
"""Regularisation names of :func:`heaptransient.theory.rheology.stress` -> codes of the kernels."""

OK, FAILED = 0, 1


@cached_njit
def face_stress(gamma, p, mu_s, mu_2, i0, eps, kind, with_jac):
    """τ(γ̇, P) and (with ``with_jac``, else 0) ∂τ/∂γ̇ of the regularised μ(I) law on one face.

    The law of :func:`heaptransient.theory.rheology.stress`; the rate alone (py-pde's stock
    solvers, :mod:`heaptransient.column.stock_rhs`) does not pay for the derivative.
    """
    g_abs = abs(gamma)
    sqrt_p = math.sqrt(p)
    den = i0 * sqrt_p + g_abs
    frac = g_abs / den if den > 0 else 1.0
    mu = mu_s + (mu_2 - mu_s) * frac
    sign = 1.0 if gamma > 0 else (-1.0 if gamma < 0 else 0.0)
    p_dmu = 0.0
    if with_jac:
        p_dmu = (mu_2 - mu_s) * i0 * sqrt_p * p / (den * den) if den > 0 else 0.0
    dtau = 0.0
    if kind == 0:
        root = math.sqrt(gamma * gamma + eps * eps)
        tau = mu * p * (gamma / root)
        if with_jac:
            dtau = p_dmu * g_abs / root + mu * p * eps * eps / (root * root * root)
    elif kind == 1:
        eta_max = mu_s * p / eps
        if mu * eps > mu_s * g_abs:
            tau, dtau = eta_max * gamma, eta_max
        else:
            tau, dtau = mu * p * sign, p_dmu
    else:
        decay = math.exp(-g_abs / eps)
        tau = mu * p * sign * (1.0 - decay)
        if with_jac:
            dtau = p_dmu * (1.0 - decay) + mu * p * decay / eps
    return tau, dtau


@cached_njit
def assemble(u, body, spacing, pressure, wall, mu_s, mu_2, i0, eps, kind, eps_u, out, jac, with_jac):
    """F(u) into ``out`` and, with ``with_jac``, J into ``jac`` (3, N) band layout; eps_u ≤ 0: no walls."""
    n = u.size
    tau_above = 0.0
    k_above = 0.0
    for i in range(n):
        below = u[i + 1] if i + 1 < n else 0.0
        gamma = (below - u[i]) / spacing[i]
        tau, dtau = face_stress(gamma, pressure[i], mu_s, mu_2, i0, eps, kind, with_jac)
        rate = body[i] + tau - tau_above
        k = dtau / spacing[i]  # dτ_j/du_j = -k, dτ_j/du_{j+1} = k (face below cell j)
        diag = -k - k_above
        if eps_u > 0:
            v = u[i]
            root = math.sqrt(v * v + eps_u * eps_u)
            rate -= wall[i] * (v / root)
            if with_jac:
                diag -= wall[i] * eps_u * eps_u / (root * root * root)
        out[i] = rate
        if with_jac:
            jac[1, i] = diag
            jac[0, i] = k_above  # ∂F_{i-1}/∂u_i, LAPACK super-diagonal (column i)
            jac[2, i] = k if i + 1 < n else 0.0  # ∂F_{i+1}/∂u_i, sub-diagonal (column i)
        tau_above, k_above = tau, k
    return out


@cached_njit
def solve_shifted(mass, scale, jac, rhs, x, work):
    r"""x = (diag(mass) - scale·J)⁻¹ rhs by the Thomas algorithm; False if a pivot vanishes."""
    n = rhs.size
    c = work
    b = mass[0] - scale * jac[1, 0]
    if not b != 0.0:
        return False
    c[0] = (-scale * jac[0, 1] / b) if n > 1 else 0.0
    x[0] = rhs[0] / b
    for i in range(1, n):
        a = -scale * jac[2, i - 1]
        b = mass[i] - scale * jac[1, i] - a * c[i - 1]
        if not b != 0.0:
            return False
        c[i] = (-scale * jac[0, i + 1] / b) if i + 1 < n else 0.0
        x[i] = (rhs[i] - a * x[i - 1]) / b
    for i in range(n - 2, -1, -1):
        x[i] -= c[i] * x[i + 1]
    return True


@cached_njit
def falsi_point(lo, g_lo, hi, g_hi):
    """The regula falsi point of the bracket [lo, hi] (g(lo) < 0 < g(hi)), kept a little inside it."""
    lam = lo - g_lo * (hi - lo) / (g_hi - g_lo)
    return min(max(lam, lo + 1e-3 * (hi - lo)), hi - 1e-3 * (hi - lo))


@cached_njit
def falsi_update(lo, g_lo, hi, g_hi, side, lam, value):
    """The bracket after g(lam) = value; Illinois: the end kept twice in a row has its value halved."""
    if value < 0:
        lo, g_lo = lam, value
        if side == -1:
            g_hi *= 0.5
        side = -1
    else:
        hi, g_hi = lam, value
        if side == 1:
            g_lo *= 0.5
        side = 1
    return lo, g_lo, hi, g_hi, side


@cached_njit
def _residual(u, const, scale, mass, body, params, rate, jac, with_jac, res):
    """R = M u - scale·F(u) - const into ``res`` (F, and J with ``with_jac``, into ``rate``, ``jac``)."""
    assemble(u, body, *params, rate, jac, with_jac)
    for i in range(u.size):
        res[i] = mass[i] * u[i] - scale * rate[i] - const[i]


@cached_njit
def _line(u, delta, lam, trial):
    for i in range(u.size):
        trial[i] = u[i] + lam * delta[i]


@cached_njit
def _dot(a, b):
    out = 0.0
    for i in range(a.size):
        out += a[i] * b[i]
    return out


@cached_njit
def newton(u, const, scale, mass, sc, tol, max_iter, body, params, rate, jac, counts):
    """Solve M u - scale·F(u) - const = 0 in place from ``u``; ``rate``, ``jac`` end at the solution.

    ``params`` = (spacing, pressure, wall, μs, μ2, I0, γ̇ε, kind, uε) of :func:`assemble`.
    Returns :data:`OK` or :data:`FAILED` (no convergence in ``max_iter``, a singular
    or non-finite step). ``counts`` += (Newton iterations, F evaluations, J evaluations).
    """
    n = u.size
    res, res_new, delta, trial, work = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    _residual(u, const, scale, mass, body, params, rate, jac, True, res)
    counts[1] += 1
    counts[2] += 1
    for _ in range(max_iter):
        for i in range(n):
            res_new[i] = -res[i]
        ok = solve_shifted(mass, scale, jac, res_new, delta, work)
        counts[0] += 1
        if not ok or not math.isfinite(_dot(delta, delta)):
            return FAILED
        g0 = _dot(delta, res)  # < 0: descent
        lam = 1.0
        _line(u, delta, lam, trial)
        _residual(trial, const, scale, mass, body, params, rate, jac, True, res_new)
        counts[1] += 1
        counts[2] += 1
        g1 = _dot(delta, res_new)
        if g0 < 0 and g1 > 0.5 * abs(g0):
            # regula falsi on the increasing g(λ) = δ·R(u + λδ), as solver.line_search
            lo, g_lo, hi, g_hi, side = 0.0, g0, 1.0, g1, 0
            for _ in range(30):
                lam = falsi_point(lo, g_lo, hi, g_hi)
                _line(u, delta, lam, trial)
                _residual(trial, const, scale, mass, body, params, rate, jac, False, res_new)
                counts[1] += 1
                value = _dot(delta, res_new)
                if abs(value) <= 0.5 * abs(g0):
                    break
                lo, g_lo, hi, g_hi, side = falsi_update(lo, g_lo, hi, g_hi, side, lam, value)
            _residual(trial, const, scale, mass, body, params, rate, jac, True, res_new)
            counts[1] += 1
            counts[2] += 1
        norm = 0.0
        for i in range(n):
            if not math.isfinite(res_new[i]):
                return FAILED
            step = lam * delta[i] / sc[i]
            norm += step * step
            u[i] = trial[i]
            res[i] = res_new[i]
        if math.sqrt(norm / n) <= tol:
            return OK
    return FAILED
