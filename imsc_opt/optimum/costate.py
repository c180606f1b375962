"""Costates from transcription multipliers, and the switching functions they give.

Conventions (shared by :mod:`~imsc_opt.optimum.lp` and :mod:`~imsc_opt.optimum.nlp`,
see :mod:`~imsc_opt.optimum.fuel_problem`): the terminal multiplier ``nu`` enters the
Lagrangian as ``J + nu^T (x(T) - x_T)``; the costate is

    p(t) = expm(A^T (T - t)) nu,                                   (p' = -A^T p, p(T) = nu)

and the switching function of input ``i`` is ``sigma_i(t) = -b_i^T p(t)``: Pontryagin's
minimum of ``w_i |u_i| - sigma_i u_i`` over ``|u_i| <= M_i`` gives ``u_i = 0`` where
``|sigma_i| < w_i`` and ``u_i = M_i sign(sigma_i)`` where ``|sigma_i| > w_i`` (the report's
``N = -Nhat dez(b^T p)`` (5.33) with unit weight).

**LP duals.** The condensed LP (:mod:`~imsc_opt.optimum.lp`) is
``min sum_k h w |u_k|`` s.t. ``G u = d`` with ``G_k = Ad^(K-1-k) Bd`` and
``G u - d = x_K - x_T``.  Its KKT condition for step ``k`` reads
``0 in h w_i d|u_ki| + G_ki^T nu + N_box``, so the discrete switching function

    sigma_k = -G_k^T nu / h = (1/h) int_{t_k}^{t_k+1} -B^T expm(A^T (T - s)) nu ds

is the **step average** of the continuous ``sigma`` with the same ``nu`` (no rescaling:
the ``h`` in the LP's cost and the ``h`` in ``G_k ~ h`` cancel, so the LP's multiplier
*is* ``p(T)``).  Stationarity: ``|sigma_k| <= w`` where ``u_k = 0``, ``|sigma_k| = w``
where ``0 < |u_k| < M``, ``sign(u_k) sigma_k >= w`` where ``|u_k| = M``.  Each solver's
own dual sign is converted to this convention in :mod:`~imsc_opt.optimum.lp`; the tests
check it on the double integrator, whose ``p_2`` is linear in ``t`` with known slope.

The exact transition maps behind them are :mod:`~imsc_opt.optimum.transition`; the
weak-duality bound a multiplier gives, and the arcs it induces, are
:mod:`~imsc_opt.optimum.dual_bound`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from imsc_opt.errors import InputError
from imsc_opt.optimum.fuel_problem import FuelProblem
from imsc_opt.optimum.transition import _powers_applied

__all__ = ["SwitchingCheck", "check_switching", "costate", "discrete_switching_function",
           "switching_function"]


def _nu(problem: FuelProblem, nu) -> np.ndarray:
    try:
        v = np.asarray(nu, dtype=float).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise InputError("nu", f"a real vector of length {problem.n}", nu) from exc
    if v.shape != (problem.n,) or not np.all(np.isfinite(v)):
        raise InputError("nu", f"a finite vector of length {problem.n}", nu)
    return v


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
