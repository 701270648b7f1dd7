r"""Compiled kernels of the regularised column: the force, its Jacobian and a whole Newton solve.

:class:`~heaptransient.solver.ImplicitHeapSolver` spends its time in Newton
iterations, each an evaluation of :math:`F(u)` and :math:`J = \partial F/\partial u`
and a tridiagonal solve. In numpy each of those is some forty array operations of
≈ 1 µs overhead on arrays of a few hundred cells; here one Newton solve of an
implicit stage is one compiled call.

:func:`assemble` is the finite-volume force of :mod:`heaptransient.effects`,
cell by cell: the u-independent body force ``body`` (gravity and any forcing,
summed by the caller), the divergence of the regularised μ(I) stress of
:func:`heaptransient.rheology.stress` on faces 1..N (:math:`\tau_0 = 0` at the
surface, u = 0 on the last face) and the regularised wall friction
:math:`-w_i\,u_i/\sqrt{u_i^2 + u_\varepsilon^2}` (skipped without walls), with
:math:`J` in LAPACK band layout. The numpy effects stay the reference: the two
agree to round-off (``tests/test_kernels.py``).

:func:`newton` solves :math:`R(u) = Mu - sF(u) - c = 0` exactly as documented in
:meth:`heaptransient.solver.ImplicitHeapSolver._newton` — the Newton direction
from :math:`(M - sJ)\delta = -R` (symmetric positive definite, so the Thomas
algorithm needs no pivoting), a full step unless it overshoots the minimum along
δ, then the Illinois regula falsi of :func:`heaptransient.solver.line_search`.

Compiled once per machine into an on-disk cache that lives *outside* the installed
package, so that ``pip uninstall`` leaves nothing behind (numba's default, the
``__pycache__`` beside this file, is not in pip's record: the leftover folder
survived an uninstall and then shadowed a later editable install as an empty
namespace package). The directory, :data:`CACHE_DIR`, is the first usable of

1. ``$HEAPTRANSIENT_CACHE_DIR``;
2. ``$NUMBA_CACHE_DIR`` (numba's own setting, respected if the user set it);
3. the per-user cache, ``$XDG_CACHE_HOME/heaptransient/numba`` (default
   ``~/.cache/heaptransient/numba``; ``~/Library/Caches/...`` on macOS,
   ``%LOCALAPPDATA%\heaptransient\numba`` on Windows);
4. a private per-user folder in the system temporary directory;

where "usable" means it can be created and a file written in it. If none is,
:data:`CACHE_DIR` is None and the kernels compile without a disk cache (a few
seconds at the first call in each process) — never into the package. An
explicitly set directory that cannot be used is reported by a warning. Numba
keeps one sub-folder per source location (``heaptransient_<hash>``), so a
checkout and an installed copy do not share entries; deleting the directory
only costs a recompilation. :func:`cached_njit` is the decorator that puts a
function's cache there (:mod:`heaptransient.stock_rhs` uses it too).
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import warnings
from collections.abc import Callable
from pathlib import Path

import numba as nb
import numba.core.config as _nb_config
import numpy as np

CACHE_ENV = "HEAPTRANSIENT_CACHE_DIR"
"""Environment variable naming the directory of the compiled-kernel cache."""


def default_cache_dir() -> Path:
    """The per-user cache directory (step 3 of the module docstring); not created here."""
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    if os.path.isabs(xdg):  # the XDG spec: relative values are to be ignored
        base = Path(xdg)
    elif sys.platform == "win32" and os.environ.get("LOCALAPPDATA"):
        base = Path(os.environ["LOCALAPPDATA"])
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path.home() / ".cache"
    return base / "heaptransient" / "numba"


def _usable(path: Path, private: bool = False) -> bool:
    """Whether ``path`` is (or can be made) a directory a file can be written in.

    The same probe numba's locator makes (``makedirs`` + a temporary file), done
    first so that numba never falls back to the in-package ``__pycache__``.
    ``private``: also require that it is ours and not writable by others — numba's
    cache files are pickles, and loading ones planted in a shared temp folder
    would run someone else's code.
    """
    try:
        path.mkdir(parents=True, exist_ok=True, mode=0o700)
        if private and hasattr(os, "getuid"):
            st = path.stat()
            if st.st_uid != os.getuid() or st.st_mode & 0o022:
                return False
        tempfile.TemporaryFile(dir=path).close()
    except (OSError, RuntimeError):  # RuntimeError: Path.home() without a home
        return False
    return True


def _choose_cache_dir() -> Path | None:
    """The directory of the module docstring's list, or None (no disk cache)."""
    for variable in (CACHE_ENV, "NUMBA_CACHE_DIR"):
        value = os.environ.get(variable, "")
        if value:
            path = Path(value).expanduser().absolute()
            if _usable(path):
                return path
            # a user's explicit choice that fails must not pass silently
            warnings.warn(
                f"{variable}={value}: cannot write there; heaptransient's compiled kernels are "
                "cached elsewhere (or not at all)",
                stacklevel=2,
            )
    try:
        path = default_cache_dir()
        if _usable(path):
            return path
    except RuntimeError:  # no home directory
        pass
    user = os.getuid() if hasattr(os, "getuid") else os.environ.get("USERNAME", "user")
    path = Path(tempfile.gettempdir()) / f"heaptransient-numba-{user}"
    return path if _usable(path, private=True) else None


CACHE_DIR: Path | None = _choose_cache_dir()
"""Where the compiled kernels are cached (module docstring); None: not cached on disk."""


def cached_njit(func: Callable) -> Callable:
    """``numba.njit(cache=True)`` with the cache in :data:`CACHE_DIR` instead of ``__pycache__``.

    Numba picks a function's cache locator once, when the decorator runs
    (``numba.core.caching.CacheImpl`` tries ``UserProvidedCacheLocator``, which
    reads ``numba.config.CACHE_DIR``, before the in-tree ``__pycache__`` one, and
    the locator keeps the path it computed). So ``CACHE_DIR`` is set for the
    decoration only and restored after: other numba code in the process keeps
    its own setting. The locator list is restricted to that one locator too
    (``CACHE_LOCATOR_CLASSES``, read by numba 0.68; a numba without it ignores
    the attribute), so that a directory that became unwritable since
    :data:`CACHE_DIR` was chosen raises instead of falling back into the
    package — and then the function is compiled without a disk cache.
    (The swap is process-global for the instant of one decoration: only a
    thread decorating its own cached function at that very moment could see it.)

    The functions release the GIL (``nogil``: they touch no Python object): one
    Newton solve runs seconds on 10^6 cells, and meanwhile the thread that
    acknowledges Ctrl-C / SIGTERM (:mod:`heaptransient.interrupt`) can run.
    """
    if CACHE_DIR is None:
        return nb.njit(nogil=True)(func)
    saved = _nb_config.CACHE_DIR, getattr(_nb_config, "CACHE_LOCATOR_CLASSES", "")
    try:
        _nb_config.CACHE_DIR = str(CACHE_DIR)
        _nb_config.CACHE_LOCATOR_CLASSES = "UserProvidedCacheLocator"
        return nb.njit(cache=True, nogil=True)(func)
    except RuntimeError:  # "cannot cache function ...: no locator available"
        return nb.njit(nogil=True)(func)
    finally:
        _nb_config.CACHE_DIR, _nb_config.CACHE_LOCATOR_CLASSES = saved


KINDS = {"sqrt": 0, "capped": 1, "papanastasiou": 2}
"""Regularisation names of :func:`heaptransient.rheology.stress` -> codes of the kernels."""

OK, FAILED = 0, 1


@cached_njit
def face_stress(gamma, p, mu_s, mu_2, i0, eps, kind, with_jac):
    """τ(γ̇, P) and (with ``with_jac``, else 0) ∂τ/∂γ̇ of the regularised μ(I) law on one face.

    The law of :func:`heaptransient.rheology.stress`; the rate alone (py-pde's stock
    solvers, :mod:`heaptransient.stock_rhs`) does not pay for the derivative.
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
