"""ZOH minimum-fuel LP with extra linear box rows on the input, and the scaled
feasibility LP (extension points beside :mod:`imsc_opt.optimum.lp`).

**Box LP** (:func:`solve_box_lp`): the ZOH transcription of a
:class:`~imsc_opt.optimum.fuel_problem.FuelProblem` (``K`` equal steps, condensed
terminal rows ``G (u+ - u-) = x_T - expm(A T) x0``, :func:`~imsc_opt.optimum.lp.
condensed_matrix`) with, at every step, the rows ``|R u_k| <= rhat`` (for IMSC's modal box
(5.23): ``R = C``, ``rhat = Nhat``).  The control is piecewise constant, so a box
satisfied on the steps holds for every ``t`` of the continuous-time control.  Returns the
control, the terminal multiplier ``nu`` (package convention, Lagrangian ``J + nu^T (x(T) -
x_T)``) and the box multipliers as densities ``y_k`` (so that ``int y^T R u dt`` is the
Lagrangian term), for the continuous-time dual of :mod:`imsc_opt.anatomy.box`.

**Scaled feasibility LP** (:func:`scaled_feasibility_lp`): ``min s`` such that the ZOH
control with ``|u_ki| <= s M_i`` reaches the target; ``s* > 1`` proves the ``K``-step LP
infeasible, and its multiplier is the seed of a continuous-time Farkas certificate
(:mod:`imsc_opt.anatomy.min_time`).

Solved by HiGHS through :func:`scipy.optimize.linprog` (dual simplex; the box LP also
by the interior point method).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from imsc_opt.errors import InputError, SolverError
from imsc_opt.optimum.fuel_problem import FuelProblem, InfeasibleHorizonError

__all__ = ["BoxLPResult", "solve_box_lp", "scaled_feasibility_lp"]

#: HiGHS methods of :func:`solve_box_lp` (scipy's names): the dual simplex, and the
#: interior point method with crossover (a vertex solution as well).
BOX_METHODS = ("highs-ds", "highs-ipm")


@dataclass(frozen=True)
class BoxLPResult:
    """Solution of the box LP.

    Attributes
    ----------
    u : ndarray, shape (K, m)
        Control on step ``[k h, (k+1) h)``.
    h : float
    K : int
    fuel : float
        ``h sum |u|`` (weights 1).
    objective : float
        The LP value.
    nu : ndarray, shape (n,)
        Terminal multiplier.
    y : ndarray, shape (K, rows)
        Box multiplier densities (positive on an upper row, negative on a lower one).
    status : str
    seconds : float
    """

    u: np.ndarray
    h: float
    K: int
    fuel: float
    objective: float
    nu: np.ndarray
    y: np.ndarray
    status: str
    seconds: float


def _check(problem, K) -> int:
    if not isinstance(problem, FuelProblem):
        raise InputError("problem", "a FuelProblem (see fuel_problem())", type(problem))
    if not isinstance(K, (int, np.integer)) or K < 1:
        raise InputError("K", "a whole number of steps >= 1", K)
    if np.any(problem.weights != 1.0):
        raise InputError("problem", "unit fuel weights (the box LP's fuel is sum |u|)",
                         problem.weights)
    return int(K)


def _terminal_rows(problem: FuelProblem, K: int):
    """Terminal rows ``G du = x_T - expm(A T) x0``, each row scaled to unit max (the
    returned multiplier is unscaled by :func:`_unscale`), and ``h``."""
    from imsc_opt.optimum.integrals import free_terminal_offset
    from imsc_opt.optimum.lp import condensed_matrix

    Ad, Bd, h = problem.discretize(K)
    G = condensed_matrix(Ad, Bd, K)
    rs = np.abs(G).max(axis=1)
    rs = np.where(rs > 0, rs, 1.0)
    return G / rs[:, None], -free_terminal_offset(problem) / rs, h, rs


#: HiGHS tolerances: the terminal rows must hold far below the exact correction's reach
HIGHS_OPTIONS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}


def solve_box_lp(problem: FuelProblem, K: int, R, rhat, *,
                 shrink: float = 0.0, method: str = "highs-ds") -> BoxLPResult:
    """Minimum fuel over ZOH controls with ``|u_i| <= (1 - shrink) M_i`` and
    ``|R u| <= (1 - shrink) rhat`` on every step (module docstring).

    ``shrink`` leaves room for the exact terminal correction of
    :func:`imsc_opt.anatomy.box.box_optimum` (the LP meets its terminal rows only to the
    solver tolerance).  ``method`` (:data:`BOX_METHODS`): the dual simplex by default;
    the interior point method for feasibility verdicts near a minimum time, where HiGHS'
    dual simplex took 1-26 s to declare a 1000-step horizon of the free lattice (0.003-
    0.006 s at 200-400 lbf) infeasible after 130-215 iterations and the interior point
    method 0.2-0.3 s (feasible ones: 0.2 s and 0.3-0.5 s).

    Raises
    ------
    InfeasibleHorizonError
        HiGHS proves the LP infeasible (no ZOH control within the bounds and the box).
    SolverError
        Any other status than optimal.
    """
    from scipy.optimize import linprog

    t0 = time.perf_counter()
    K = _check(problem, K)
    if method not in BOX_METHODS:
        raise InputError("method", f"one of {', '.join(BOX_METHODS)}", method)
    m = problem.m
    R = np.atleast_2d(np.asarray(R, float))
    rhat = np.asarray(rhat, float).reshape(-1)
    if R.shape[1] != m or rhat.size != R.shape[0] or np.any(~np.isfinite(R)) \
            or np.any(~np.isfinite(rhat)) or np.any(rhat < 0):
        raise InputError("box", f"rows R of shape (r, {m}) and r bounds >= 0", R.shape)
    if not 0.0 <= shrink < 0.1:
        raise InputError("shrink", "a relative margin in [0, 0.1)", shrink)
    G, beq, h, rs = _terminal_rows(problem, K)
    N = K * m
    Rk = sp.kron(sp.eye(K, format="csr"), sp.csr_matrix(R), format="csr")
    Aub = sp.vstack([sp.hstack([Rk, -Rk]), sp.hstack([-Rk, Rk])], format="csr")
    bub = np.tile((1 - shrink) * rhat, 2 * K)
    Mv = np.tile((1 - shrink) * problem.bounds, K)
    res = linprog(np.full(2 * N, h), A_ub=Aub, b_ub=bub, A_eq=np.hstack([G, -G]),
                  b_eq=beq, bounds=np.column_stack([np.zeros(2 * N),
                                                    np.concatenate([Mv, Mv])]),
                  method=method, options=HIGHS_OPTIONS)
    if res.status == 2:
        raise InfeasibleHorizonError(problem.T, res.message, f"scipy/{method}")
    if res.status != 0:
        raise SolverError(f"box LP (scipy/{method}) ended with status {res.status}: "
                          f"{res.message}")
    u = (res.x[:N] - res.x[N:]).reshape(K, m)
    nu = -np.asarray(res.eqlin.marginals, float) / rs
    lam = -np.asarray(res.ineqlin.marginals, float)
    rows = R.shape[0]
    y = (lam[:K * rows] - lam[K * rows:]).reshape(K, rows) / h
    return BoxLPResult(u=u, h=h, K=K, fuel=float(h * np.abs(u).sum()),
                       objective=float(res.fun), nu=nu, y=y, status=str(res.message),
                       seconds=time.perf_counter() - t0)


def scaled_feasibility_lp(problem: FuelProblem, K: int) -> tuple[float, np.ndarray]:
    """``s* = min s`` with a ZOH control ``|u_ki| <= s M_i`` on ``K`` steps reaching the
    target, and a multiplier ``nu`` attaining it (module docstring).

    Solved in its dual form (``n`` free variables instead of ``2 K m + 1``, much faster
    for the simplex): ``1 / s* = min sum_(k,i) M_i |G_ki^T nu|`` subject to
    ``nu . (x_T - expm(A T) x0) = 1``, with ``G_ki`` the step's column of the exact ZOH
    map (LP duality of ``min s``).  ``nu`` is returned with ``nu . d = -1`` scaled away
    (sign convention of :func:`imsc_opt.anatomy.min_time.farkas_certificate`, which
    tries both signs anyway).

    Returns
    -------
    s : float
        ``inf`` when the minimum is 0 (a direction no control moves: unreachable).
    nu : ndarray, shape (n,)
    """
    from scipy.optimize import linprog

    K = _check(problem, K)
    m, n = problem.m, problem.n
    G, beq, _, rs = _terminal_rows(problem, K)
    Gt = sp.csr_matrix(G.T)                                  # (K m, n), scaled rows
    N = K * m
    eye = sp.eye(N, format="csr")
    # z = [mu (n, free), t (N >= 0)];  mu = rs * nu (scaled rows)
    Aub = sp.vstack([sp.hstack([Gt, -eye]), sp.hstack([-Gt, -eye])], format="csr")
    c = np.concatenate([np.zeros(n), np.tile(problem.bounds, K)])
    Aeq = np.concatenate([beq, np.zeros(N)])[None, :]
    bounds = [(None, None)] * n + [(0, None)] * N
    failures = []
    # the dual simplex first; HiGHS' interior point where the simplex reports numerical
    # trouble (status 4, seen on near-impulsive minimum times of ~0.01 s).  Neither
    # answer is trusted: T_up gets an exactly corrected control, T_lo a Farkas vector
    # checked in exact arithmetic (imsc_opt.anatomy.min_time).
    for method in ("highs-ds", "highs-ipm"):
        res = linprog(c, A_ub=Aub, b_ub=np.zeros(2 * N), A_eq=Aeq, b_eq=[1.0],
                      bounds=bounds, method=method, options=HIGHS_OPTIONS)
        if res.status == 0:
            break
        failures.append(f"scipy/{method} status {res.status}: {res.message}")
    else:
        raise SolverError("scaled feasibility LP not solved (" + "; ".join(failures) + ")")
    val = float(res.fun)
    return (1.0 / val if val > 0 else float("inf")), res.x[:n] / rs
