"""Costates from transcription multipliers, switching functions and the weak-duality bound.

Conventions (shared by :mod:`~imsc_opt.transcribe.lp` and :mod:`~imsc_opt.transcribe.nlp`,
see :mod:`~imsc_opt.transcribe.fuel_problem`): the terminal multiplier ``nu`` enters the
Lagrangian as ``J + nu^T (x(T) - x_T)``; the costate is

    p(t) = expm(A^T (T - t)) nu,                                   (p' = -A^T p, p(T) = nu)

and the switching function of input ``i`` is ``sigma_i(t) = -b_i^T p(t)``: Pontryagin's
minimum of ``w_i |u_i| - sigma_i u_i`` over ``|u_i| <= M_i`` gives ``u_i = 0`` where
``|sigma_i| < w_i`` and ``u_i = M_i sign(sigma_i)`` where ``|sigma_i| > w_i`` (the report's
``N = -Nhat dez(b^T p)`` (5.33) with unit weight).

**LP duals.** The condensed LP (:mod:`~imsc_opt.transcribe.lp`) is
``min sum_k h w |u_k|`` s.t. ``G u = d`` with ``G_k = Ad^(K-1-k) Bd`` and
``G u - d = x_K - x_T``.  Its KKT condition for step ``k`` reads
``0 in h w_i d|u_ki| + G_ki^T nu + N_box``, so the discrete switching function

    sigma_k = -G_k^T nu / h = (1/h) int_{t_k}^{t_k+1} -B^T expm(A^T (T - s)) nu ds

is the **step average** of the continuous ``sigma`` with the same ``nu`` (no rescaling:
the ``h`` in the LP's cost and the ``h`` in ``G_k ~ h`` cancel, so the LP's multiplier
*is* ``p(T)``).  Stationarity: ``|sigma_k| <= w`` where ``u_k = 0``, ``|sigma_k| = w``
where ``0 < |u_k| < M``, ``sign(u_k) sigma_k >= w`` where ``|u_k| = M``.  Each solver's
own dual sign is converted to this convention in :mod:`~imsc_opt.transcribe.lp`; the tests
check it on the double integrator, whose ``p_2`` is linear in ``t`` with known slope.

**Weak duality.** For any ``nu``, minimising the Lagrangian pointwise over
``|u_i| <= M_i`` gives the dual function of the continuous problem

    L(nu) = nu^T (expm(A T) x0 - x_T) - sum_i M_i int_0^T (|g_i(t)| - w_i)_+ dt,
    g_i(t) = b_i^T expm(A^T (T - t)) nu = -sigma_i(t),

and ``L(nu) <= J*`` (:func:`fuel_lower_bound`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy.optimize import brentq

from imsc_opt.errors import InputError
from imsc_opt.transcribe.discretize import zoh
from imsc_opt.transcribe.fuel_problem import FuelProblem

__all__ = ["discrete_switching_function", "costate", "switching_function",
           "SwitchingCheck", "check_switching", "LowerBound", "fuel_lower_bound"]


def _nu(problem: FuelProblem, nu) -> np.ndarray:
    try:
        v = np.asarray(nu, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InputError("nu", f"a real vector of length {problem.n}", nu) from exc
    if v.shape != (problem.n,) or not np.all(np.isfinite(v)):
        raise InputError("nu", f"a finite vector of length {problem.n}", nu)
    return v


def _powers_applied(M: np.ndarray, v: np.ndarray, count: int) -> np.ndarray:
    """Rows ``M^j v`` for ``j = 0..count-1`` by doubling (log2(count) matrix products)."""
    V = v.reshape(1, -1)
    P = M.copy()
    while V.shape[0] < count:
        V = np.vstack([V, V @ P.T])
        P = P @ P
    return V[:count]


def discrete_switching_function(Ad, Bd, h: float, K: int, nu) -> np.ndarray:
    """Switching function of a ZOH transcription: ``sigma_k = -Bd^T (Ad^T)^(K-1-k) nu / h``.

    Parameters
    ----------
    Ad, Bd : ndarray, shapes (n, n), (n, m)
        Exact ZOH maps of one step.
    h : float
        Step (s).
    K : int
        Number of steps.
    nu : array_like, shape (n,)
        Terminal multiplier in this package's convention (module docstring).

    Returns
    -------
    ndarray, shape (K, m)
        ``sigma[k, i]``: step average over ``[k h, (k+1) h)`` of ``sigma_i(t)``.
    """
    Ad, Bd = np.asarray(Ad, dtype=float), np.asarray(Bd, dtype=float)
    V = _powers_applied(Ad.T, np.asarray(nu, dtype=float), K)   # (Ad^T)^j nu
    return -(V @ Bd)[::-1] / h


def costate(problem: FuelProblem, nu, t) -> np.ndarray:
    """Continuous costate ``p(t) = expm(A^T (T - t)) nu``.

    Parameters
    ----------
    problem : FuelProblem
    nu : array_like, shape (n,)
        Terminal multiplier (``p(T)``).
    t : array_like
        Times (s).

    Returns
    -------
    ndarray, shape ``t.shape + (n,)``
    """
    v = _nu(problem, nu)
    t = np.asarray(t, dtype=float)
    flat = t.reshape(-1)
    E = sla.expm((problem.T - flat)[:, None, None] * problem.A.T[None])
    return (E @ v).reshape(t.shape + (problem.n,))


def switching_function(problem: FuelProblem, nu, t) -> np.ndarray:
    """``sigma_i(t) = -b_i^T p(t)``, shape ``t.shape + (m,)`` (module docstring)."""
    return -costate(problem, nu, t) @ problem.B


@dataclass(frozen=True)
class SwitchingCheck:
    """How well a piecewise-constant control and a switching function satisfy the
    minimum principle (all violations are >= 0, in units of the weights).

    Attributes
    ----------
    off_violation : float
        ``max (|sigma| - w)_+`` over steps with ``u = 0`` (should be ~0).
    bang_violation : float
        ``max (w - sign(u) sigma)_+`` over steps at the bound (should be ~0).
    partial_violation : float
        ``max | |sigma| - w |`` over steps strictly inside the bounds (should be ~0).
    sign_violation : float
        ``max (-sign(u) sigma)_+`` over steps with ``u != 0`` (wrong-sign switching).
    n_off, n_bang, n_partial : int
        Number of (step, input) pairs in each class.
    """

    off_violation: float
    bang_violation: float
    partial_violation: float
    sign_violation: float
    n_off: int
    n_bang: int
    n_partial: int

    @property
    def max_violation(self) -> float:
        return max(self.off_violation, self.bang_violation, self.partial_violation,
                   self.sign_violation)


def check_switching(u, sigma, bounds, weights=None, tol: float = 1e-7) -> SwitchingCheck:
    """Check the minimum principle of a ZOH control against a switching function.

    Parameters
    ----------
    u : array_like, shape (K, m)
        Control on each step.
    sigma : array_like, shape (K, m)
        Switching function on each step (:func:`discrete_switching_function`).
    bounds : array_like, shape (m,)
        ``M_i``.
    weights : array_like, shape (m,), optional
        ``w_i`` (default 1).
    tol : float
        Relative tolerance classifying a step as off (``|u| <= tol M``) or at the bound
        (``|u| >= (1 - tol) M``).

    Returns
    -------
    SwitchingCheck
    """
    u = np.asarray(u, dtype=float)
    sigma = np.asarray(sigma, dtype=float)
    M = np.broadcast_to(np.asarray(bounds, dtype=float), u.shape)
    w = np.broadcast_to(np.asarray(1.0 if weights is None else weights, dtype=float),
                        u.shape)
    a = np.abs(u) / M
    off = a <= tol
    bang = a >= 1 - tol
    part = ~off & ~bang
    s = np.sign(u)

    def mx(x):
        return float(x.max()) if x.size else 0.0

    return SwitchingCheck(
        off_violation=mx(np.maximum(np.abs(sigma[off]) - w[off], 0.0)),
        bang_violation=mx(np.maximum(w[bang] - s[bang] * sigma[bang], 0.0)),
        partial_violation=mx(np.abs(np.abs(sigma[part]) - w[part])),
        sign_violation=mx(np.maximum(-s[~off] * sigma[~off], 0.0)),
        n_off=int(off.sum()), n_bang=int(bang.sum()), n_partial=int(part.sum()))


# --------------------------------------------------------------------------- weak duality
@dataclass(frozen=True)
class LowerBound:
    """The dual function of the continuous minimum-fuel problem at one ``nu``.

    Attributes
    ----------
    value : float
        ``L(nu)`` (module docstring): a lower bound of the optimal fuel, up to
        ``error_bound``.
    linear_term : float
        ``nu^T (expm(A T) x0 - x_T)``.
    penalty : float
        ``sum_i M_i int_0^T (|g_i| - w_i)_+ dt``.
    error_bound : float
        Bound on the quadrature error of ``penalty`` (from cells where an undetected pair
        of extrema of ``g_i`` could hide a crossing of ``|g_i| = w_i``; see
        :func:`fuel_lower_bound`).  ``value - error_bound`` is the certified bound.
    cells : int
        Number of grid cells.
    crossings : int
        Number of roots of ``|g_i| = w_i`` located.
    """

    value: float
    linear_term: float
    penalty: float
    error_bound: float
    cells: int
    crossings: int

    @property
    def certified(self) -> float:
        """``value - error_bound``."""
        return self.value - self.error_bound


def _integral_map(A: np.ndarray, tau) -> np.ndarray:
    """``S(tau) = int_0^tau expm(-A s) ds`` (shape (n, n), or (N, n, n) for an array)."""
    n = A.shape[0]
    tau = np.atleast_1d(np.asarray(tau, dtype=float))
    out = np.zeros((tau.size, n, n))
    pos = tau > 0
    if pos.any():
        out[pos] = zoh(-A, np.eye(n), tau[pos])[1]
    return out


def fuel_lower_bound(problem: FuelProblem, nu, cells: int | None = None) -> LowerBound:
    """Weak-duality lower bound of the optimal fuel from a terminal multiplier ``nu``.

    Evaluates ``L(nu) = nu^T (expm(A T) x0 - x_T) - sum_i M_i int (|g_i| - w_i)_+ dt``
    (module docstring); ``L(nu) <= J*`` for every ``nu``, with equality at an optimal
    multiplier.  Any ``nu`` is allowed (an LP dual, NLP multipliers, a closed form's
    costate), so a plan of fuel ``F`` with negligible terminal error certifies
    ``L(nu) <= J* <= F``.

    Parameters
    ----------
    problem : FuelProblem
    nu : array_like, shape (n,)
        Terminal multiplier in this package's convention.
    cells : int, optional
        Grid cells on ``[0, T]``; default ``max(2048, 32 T rho(A))`` with ``rho`` the
        spectral radius (at least ``32 / (2 pi)`` ~ 5 cells per radian of the fastest mode).

    Returns
    -------
    LowerBound

    Notes
    -----
    The integral is evaluated **exactly** (to rounding), not by quadrature: ``g_i`` is
    computed on a grid (``q(t) = expm(A^T (T - t)) nu`` at anchors every 64 cells by
    ``expm``, in between by the one-step map), each cell is split at the roots of
    ``g_i'`` (sign changes at the cell ends, located by ``brentq``), so ``g_i`` is
    monotone on each piece and ``|g_i| = w_i`` has at most one root per piece and level
    (``brentq``, ``xtol`` 1e-15 T: a root error ``e`` changes the integral by ``O(e^2)``
    because the integrand vanishes there).  On each piece where ``|g_i| > w_i`` the
    integral of ``s g_i - w_i`` (``s = sign g_i``) is ``s b_i^T [S(b) - S(a)]^T q_j -
    w_i (b - a)`` with ``S(tau) = int_0^tau expm(-A r) dr`` (exact ZOH integral maps).

    What can be missed: a pair of roots of ``g_i'`` inside one cell (no sign change at its
    ends).  Within a cell, ``g_i`` is within ``delta^2 max|g_i''| / 8`` of its chord, so
    cells whose end values are farther than that from ``w_i`` are decided correctly;
    ``error_bound`` sums ``M_i delta`` times the possible excess over the remaining
    (undecided) cells, with ``max|g_i''| <= |A^2 b_i| max_grid |q|`` (the grid maximum of
    ``|q|`` stands in for the true maximum: exact for undamped modes, where ``|q|`` is
    bounded by its values on any grid finer than the periods up to a factor
    ``1 + O(delta^2)``).
    """
    v = _nu(problem, nu)
    A, B, T = problem.A, problem.B, problem.T
    n, m = problem.n, problem.m
    if cells is None:
        rho = float(np.abs(np.linalg.eigvals(A)).max())
        cells = int(min(max(2048, np.ceil(32 * T * rho)), 2_000_000))
    if isinstance(cells, bool) or not isinstance(cells, (int, np.integer)) or cells < 1:
        raise InputError("cells", "a positive integer", cells)
    N = int(cells)
    delta = T / N
    t = np.linspace(0.0, T, N + 1)
    # q_j = expm(A^T (T - t_j)) nu: exact at anchors, one-step map in between
    E1 = sla.expm(-A.T * delta)
    anchors = np.arange(0, N + 1, 64)
    Qa = sla.expm((T - t[anchors])[:, None, None] * A.T[None]) @ v
    Q = np.empty((N + 1, n))
    for a_idx, j0 in enumerate(anchors):
        j1 = min(j0 + 64, N + 1)
        blk = _powers_applied(E1, Qa[a_idx], j1 - j0)
        Q[j0:j1] = blk
    g = Q @ B                     # (N+1, m)
    gp = -Q @ (A @ B)             # g' = -(A b)^T q
    S1 = _integral_map(A, delta)[0]
    cell_int = (Q[:-1] @ S1) @ B  # int over cell j of g_i (exact): b^T S^T q_j -> q_j^T S b
    qmax = float(np.linalg.norm(Q, axis=1).max())
    c2 = np.linalg.norm(A @ A @ B, axis=0) * qmax   # bound of |g_i''|
    slack = delta**2 * c2 / 8.0

    linear = float(v @ (problem.free_response() - problem.target))
    penalty = 0.0
    err = 0.0
    crossings = 0
    xtol = 1e-15 * max(T, 1.0)
    for i in range(m):
        w = float(problem.weights[i])
        Mi = float(problem.bounds[i])
        bi = B[:, i]
        Abi = A @ bi
        gi, gpi = g[:, i], gp[:, i]
        ag = np.abs(gi)
        lo_end, hi_end = np.minimum(ag[:-1], ag[1:]), np.maximum(ag[:-1], ag[1:])
        crit = np.sign(gpi[:-1]) * np.sign(gpi[1:]) < 0
        cross = ((gi[:-1] - w) * (gi[1:] - w) < 0) | ((gi[:-1] + w) * (gi[1:] + w) < 0)
        # cells entirely above w (monotone or not): both ends above, no crossing flagged
        full = (lo_end > w) & ~crit & ~cross
        s = np.sign(gi[:-1])
        penalty_i = float(np.sum(s[full] * cell_int[full, i] - w * delta))
        special = np.flatnonzero(crit | cross)
        # error bound: undecided cells that were not examined in detail
        und_above = full & (lo_end - slack[i] < w)
        und_below = ~full & ~crit & ~cross & (hi_end + slack[i] > w)
        err += Mi * delta * float(np.sum(np.maximum(w - (lo_end[und_above] - slack[i]), 0))
                                  + np.sum(np.maximum(hi_end[und_below] + slack[i] - w, 0)))
        for j in special:
            qj = Q[j]

            def gfun(tau, qj=qj, bi=bi):
                return float(bi @ q_at_vec(A, tau, qj))

            def gpfun(tau, qj=qj, Abi=Abi):
                return float(-Abi @ q_at_vec(A, tau, qj))

            pts = [0.0, delta]
            if crit[j]:
                pts.insert(1, brentq(gpfun, 0.0, delta, xtol=xtol))
            pieces = []
            for a, b in zip(pts[:-1], pts[1:]):
                ga, gb = gfun(a), gfun(b)
                sub = [a]
                for lev in (w, -w):
                    if (ga - lev) * (gb - lev) < 0:
                        sub.append(brentq(lambda tau, lev=lev: gfun(tau) - lev, a, b,
                                          xtol=xtol))
                        crossings += 1
                sub.append(b)
                sub.sort()
                pieces.extend(zip(sub[:-1], sub[1:]))
            for a, b in pieces:
                if b <= a:
                    continue
                gm = gfun(0.5 * (a + b))
                if abs(gm) <= w:
                    continue
                Sa, Sb = _integral_map(A, np.array([a, b]))
                integral = float(qj @ (Sb - Sa) @ bi)
                penalty_i += np.sign(gm) * integral - w * (b - a)
        penalty += Mi * penalty_i
    return LowerBound(value=linear - penalty, linear_term=linear, penalty=penalty,
                      error_bound=float(err), cells=N, crossings=crossings)


def q_at_vec(A: np.ndarray, tau: float, qj: np.ndarray) -> np.ndarray:
    """``expm(-A^T tau) q_j``: the costate ``tau`` after a grid point."""
    return sla.expm(-A.T * tau) @ qj
