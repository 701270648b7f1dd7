r"""One compiled Newton solve of an implicit stage, for any column (tridiagonal or bordered).

It solves :math:`R(y) = My - hF(y) - c = 0` with F from the column's compiled
assembler (:func:`heaptransient.solvers.protocol.assemble`, overloaded by the column
for its parameter type). R is the gradient of a strictly convex function on the
velocities (the stress and the wall friction are monotone, so J is negative
semi-definite and :math:`M - hJ` positive definite). Each Newton direction δ
(from :math:`(M - hJ)\delta = -R`, :func:`heaptransient.solvers.linear.solve_shifted`)
is therefore a descent direction and :math:`g(\lambda) = \delta_v\cdot R_v(y + \lambda\delta)`
increases with λ: the full step is taken unless it overshoots the minimum along δ
(:math:`g(1) > |g(0)|/2`), and then λ comes from the Illinois regula falsi
(:func:`falsi_point`, :func:`falsi_update`). Newton with this line search converges
from any start, even where the regularised stress turns from :math:`-\mu_sP` to
:math:`+\mu_sP` within a shear rate :math:`\dot\gamma_\varepsilon`.

A moving surface adds the rows of s and A, affine in y (:math:`q = w\cdot v`): after
every update they are solved exactly for the current v (:func:`_project`), so
:math:`s/\kappa + A` changes over a stage by exactly :math:`h\,Q_{in}` — for any v,
converged or not: the fed mass is conserved to round-off.

Convergence: the RMS of the last update relative to the error scales ``sc`` (over
v, and s when moving) is ≤ ``tol``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from heaptransient.solvers.linear import solve_shifted
from heaptransient.solvers.protocol import assemble
from heaptransient.tools.compiled import cached_njit

OK, FAILED = 0, 1


@cached_njit
def falsi_point(lo: float, g_lo: float, hi: float, g_hi: float) -> float:
    """The regula falsi point of the bracket [lo, hi] (g(lo) < 0 < g(hi)), kept a little inside it."""
    lam = lo - g_lo * (hi - lo) / (g_hi - g_lo)
    return min(max(lam, lo + 1e-3 * (hi - lo)), hi - 1e-3 * (hi - lo))


@cached_njit
def falsi_update(
    lo: float, g_lo: float, hi: float, g_hi: float, side: int, lam: float, value: float
) -> tuple[float, float, float, float, int]:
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
def _project(
    y: np.ndarray, n: int, const: np.ndarray, scale: float, q_in: float, kappa: float, weights: np.ndarray
) -> None:
    """Solve the affine rows of s and A exactly for the current v (in place; nothing for a fixed surface of N values)."""
    if y.size == n:
        return
    q = 0.0
    for i in range(n):
        q += weights[i] * y[i]
    y[n] = const[n] + scale * kappa * (q_in - q)
    y[n + 1] = const[n + 1] + scale * q


@cached_njit
def _residual(system: Any, y: np.ndarray, const: np.ndarray, scale: float, mass: np.ndarray, q_in: float, kappa: float, weights: np.ndarray, dest: Any, with_jac: bool, res: np.ndarray, project: bool = True) -> None:  # fmt: skip
    """Project (unless not ``project``), then R = M y - scale·F(y) - const into ``res`` (F, J and the border into ``dest`` = (rate, jac, a, c))."""
    rate, jac = dest[0], dest[1]
    if project:
        _project(y, jac.shape[1], const, scale, q_in, kappa, weights)
    assemble(system, y, q_in, dest, with_jac)
    for i in range(y.size):
        res[i] = mass[i] * y[i] - scale * rate[i] - const[i]


@cached_njit
def evaluate_rate(system: Any, y: np.ndarray, q_in: float, out: np.ndarray) -> None:
    """F(y) of the compiled column into ``out`` (no Jacobian: the Newton buffers keep what they hold).

    The rate a step starts from after a stepper call or a resume: the same numbers as the rate a
    Newton solve ends with (the assembler computes F alike with or without J), so a run handed back
    to py-pde, or resumed, takes the steps of one that went on.
    """
    empty = np.empty(0)
    assemble(system, y, q_in, (out, np.empty((3, 0)), empty, empty), False)


def column_rate(column: Any, y: np.ndarray, t: float, piece: int | None = None) -> np.ndarray:
    """F(y, t) of a column of the solver protocol by its compiled assembler (:func:`evaluate_rate`; a new array)."""
    out = np.empty(y.size)
    evaluate_rate(column.compiled(t), np.ascontiguousarray(y, dtype=float), column.feed(t, piece), out)
    return out


@cached_njit
def _line(y: np.ndarray, delta: np.ndarray, lam: float, trial: np.ndarray) -> None:
    for i in range(y.size):
        trial[i] = y[i] + lam * delta[i]


@cached_njit
def _dot(a: np.ndarray, b: np.ndarray, n: int) -> float:
    out = 0.0
    for i in range(n):
        out += a[i] * b[i]
    return out


@cached_njit
def newton(
    system: Any,
    y: np.ndarray,
    const: np.ndarray,
    scale: float,
    mass: np.ndarray,
    sc: np.ndarray,
    tol: float,
    max_iter: int,
    q_in: float,
    kappa: float,
    weights: np.ndarray,
    rate: np.ndarray,
    jac: np.ndarray,
    border: tuple[np.ndarray, np.ndarray],
    counts: np.ndarray,
    evaluated: bool = False,
) -> int:
    """Solve M y - scale·F(y) - const = 0 in place from ``y``; ``rate``, ``jac``, ``border`` end at the solution.

    ``weights`` are the flux weights w of a moving surface (their size is N), ``kappa``
    its κ; a state of N values is a fixed surface. Returns :data:`OK` or :data:`FAILED`
    (no convergence in ``max_iter``, a singular or non-finite step). ``counts`` +=
    (Newton iterations, F evaluations, J evaluations). With ``evaluated``, ``rate``, ``jac``
    and ``border`` already hold F(y), J(y) and its border (the previous stage ended at y on
    the same compiled column, with the same feed): the first evaluation is skipped. The
    start y is evaluated as it is, its rows of s and A not yet solved for the stage (the
    first update solves them, they are affine; every later point is projected), so that
    F and J handed on are the very numbers a first evaluation gives.
    """
    m = y.size
    n = jac.shape[1]
    moving = m > n
    res, res_new, delta, trial, work = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(5 * n)
    a, c = border
    dest = (rate, jac, a, c)
    if evaluated:
        for i in range(m):
            res[i] = mass[i] * y[i] - scale * rate[i] - const[i]
    else:  # at the start as it is (not projected): the same numbers as F and J handed on from where a step ended
        _residual(system, y, const, scale, mass, q_in, kappa, weights, dest, True, res, False)
        counts[1] += 1
        counts[2] += 1
    for _ in range(max_iter):
        for i in range(m):
            res_new[i] = -res[i]
        ok = solve_shifted(mass, scale, jac, a, c, kappa, weights, res_new, delta, work, False)
        counts[0] += 1
        if not ok:
            return FAILED
        size, g0 = 0.0, 0.0  # |δ|² (finite?) and g(0) = δ_v·R_v < 0 (descent), summed in one pass
        for i in range(m):
            size += delta[i] * delta[i]
            if i < n:
                g0 += delta[i] * res[i]
        if not math.isfinite(size):
            return FAILED
        lam = 1.0
        _line(y, delta, lam, trial)
        _residual(system, trial, const, scale, mass, q_in, kappa, weights, dest, True, res_new)
        counts[1] += 1
        counts[2] += 1
        g1 = _dot(delta, res_new, n)
        if g0 < 0 and g1 > 0.5 * abs(g0):
            # regula falsi on the increasing g(λ) = δ_v·R_v(y + λδ)
            lo, g_lo, hi, g_hi, side = 0.0, g0, 1.0, g1, 0
            for _ in range(30):
                lam = falsi_point(lo, g_lo, hi, g_hi)
                _line(y, delta, lam, trial)
                _residual(system, trial, const, scale, mass, q_in, kappa, weights, dest, False, res_new)
                counts[1] += 1
                value = _dot(delta, res_new, n)
                if abs(value) <= 0.5 * abs(g0):
                    break
                lo, g_lo, hi, g_hi, side = falsi_update(lo, g_lo, hi, g_hi, side, lam, value)
            _line(y, delta, lam, trial)
            _residual(system, trial, const, scale, mass, q_in, kappa, weights, dest, True, res_new)
            counts[1] += 1
            counts[2] += 1
        norm = 0.0  # one pass: the new residual finite, the update's norm, y takes the trial (a failure drops y)
        for i in range(m):
            if not math.isfinite(res_new[i]):
                return FAILED
            if i < n or (moving and i == n):
                step = lam * delta[i] / sc[i]
                norm += step * step
            y[i] = trial[i]
        res, res_new = res_new, res
        if math.sqrt(norm / (n + 1 if moving else n)) <= tol:
            return OK
    return FAILED
