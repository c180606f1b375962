"""Minimum fuel as a multiple-shooting NLP on ``K`` equal steps (:func:`solve_fuel_nlp`): the
LP's discrete problem solved independently by CasADi/IPOPT.  The multipliers are
described in :mod:`imsc_opt.optimum.nlp`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError, SolverError
from imsc_opt.optimum.costate import discrete_switching_function
from imsc_opt.optimum.fuel_problem import (
    FuelProblem,
    _steps,
)
from imsc_opt.optimum.nlp.ipopt import IPOPT_LP_DEFAULTS, _check_stats, _ipopt_options


# --------------------------------------------------------------------------- shooting
@dataclass(frozen=True)
class FuelNLPResult:
    """Solution of the multiple-shooting minimum-fuel NLP.

    Attributes
    ----------
    fuel : float
        ``sum_k h sum_i w_i |u_ki|`` of the returned control.
    objective : float
        IPOPT's objective ``sum h w (u+ + u-)``.
    u : ndarray, shape (K, m)
        ``u+ - u-`` on each step.
    x : ndarray, shape (K+1, n)
        States propagated from ``u`` by the exact ZOH recursion.
    t : ndarray, shape (K+1,)
        Grid.
    h : float
    K : int
    nu : ndarray, shape (n,)
        Terminal multiplier (package convention), from ``lam_g`` of ``x_K - x_T = 0``.
    costate : ndarray, shape (K+1, n)
        ``p(t_k) = -lambda_k`` from the shooting multipliers (module docstring).
    sigma : ndarray, shape (K, m)
        Discrete switching function from ``nu`` (as for the LP).
    terminal_residual : float
        Relative terminal residual of the propagated control.
    status : str
        IPOPT's return status.
    solver : str
        ``"ipopt"``.
    solve_time : float
        Wall time of the call, s.
    solver_time : float or None
        Wall time of ``opti.solve()`` (CasADi's ``t_wall_total`` where it is recorded).
    iterations : int or None
        IPOPT iterations.
    """

    fuel: float
    objective: float
    u: np.ndarray
    x: np.ndarray
    t: np.ndarray
    h: float
    K: int
    nu: np.ndarray
    costate: np.ndarray
    sigma: np.ndarray
    terminal_residual: float
    status: str
    solver: str
    solve_time: float
    solver_time: float | None
    iterations: int | None


def solve_fuel_nlp(problem: FuelProblem, K: int, *, solver_options: dict | None = None,
                   residual_tol: float = 1e-7) -> FuelNLPResult:
    """Multiple-shooting transcription solved by IPOPT (module docstring).

    Parameters
    ----------
    problem : FuelProblem
    K : int
        Number of steps.
    solver_options : dict, optional
        IPOPT options (``"tol"`` or ``"ipopt.tol"``), updating
        :data:`IPOPT_LP_DEFAULTS`.
    residual_tol : float
        Largest accepted relative terminal residual of the propagated control (IPOPT's
        ``constr_viol_tol`` 1e-10 on the unscaled rows, times the growth of a residual
        through ``K`` exact but rounded steps: 1e-7 leaves three orders of margin).

    Returns
    -------
    FuelNLPResult

    Raises
    ------
    SolverError
        If IPOPT does not succeed (its return status is in the message) or the returned
        control misses the target by more than ``residual_tol``.
    """
    import casadi as ca

    t0 = time.perf_counter()
    if not isinstance(problem, FuelProblem):
        raise InputError("problem", "a FuelProblem (see fuel_problem())", type(problem))
    K = _steps(K)
    Ad, Bd, h = problem.discretize(K)
    n, m = problem.n, problem.m
    opti = ca.Opti()
    X = opti.variable(n, K + 1)
    Up = opti.variable(m, K)
    Um = opti.variable(m, K)
    Mcol = ca.DM(np.tile(problem.bounds.reshape(-1, 1), (1, K)))
    c_init = X[:, 0] - ca.DM(problem.x0)
    c_dyn = X[:, 1:] - (ca.mtimes(ca.DM(Ad), X[:, :-1]) + ca.mtimes(ca.DM(Bd), Up - Um))
    c_term = X[:, K] - ca.DM(problem.target)
    con_init, con_dyn, con_term = c_init == 0, c_dyn == 0, c_term == 0
    opti.subject_to(con_init)
    opti.subject_to(con_dyn)
    opti.subject_to(con_term)
    opti.subject_to(opti.bounded(0, Up, Mcol))
    opti.subject_to(opti.bounded(0, Um, Mcol))
    w = ca.DM(problem.weights)
    obj = h * ca.sum2(ca.mtimes(w.T, Up + Um))
    opti.minimize(obj)
    opti.solver("ipopt", _ipopt_options(IPOPT_LP_DEFAULTS, solver_options))
    t_solve = time.perf_counter()
    try:
        sol = opti.solve()
    except RuntimeError as exc:
        status = opti.stats().get("return_status", "unknown")
        raise SolverError(f"CasADi/ipopt (multiple shooting) failed with status "
                          f"{status!r}") from exc
    t_solve = time.perf_counter() - t_solve
    stats = sol.stats()
    status = _check_stats(stats, "multiple shooting")
    u = (np.asarray(sol.value(Up)).reshape(m, K) - np.asarray(sol.value(Um)).reshape(m, K)).T
    u = np.clip(u, -problem.bounds, problem.bounds)
    x = np.empty((K + 1, n))
    x[0] = problem.x0
    for k in range(K):
        x[k + 1] = Ad @ x[k] + Bd @ u[k]
    resid = float(np.abs(x[-1] - problem.target).max() / problem.state_scale())
    if not resid <= residual_tol:
        raise SolverError(f"CasADi/ipopt reported {status!r} but the propagated control "
                          f"misses the target by {resid:.2e} (relative): inaccurate")
    nu = np.asarray(sol.value(opti.dual(con_term))).reshape(-1)
    lam0 = np.asarray(sol.value(opti.dual(con_init))).reshape(n)
    lam = np.asarray(sol.value(opti.dual(con_dyn))).reshape(n, K, order="F").T
    costate = -np.vstack([lam0, lam])
    sigma = discrete_switching_function(Ad, Bd, h, K, nu)
    iters = stats.get("iter_count")
    return FuelNLPResult(fuel=float(h * np.sum(np.abs(u) * problem.weights)),
                         objective=float(sol.value(obj)), u=u, x=x, t=h * np.arange(K + 1),
                         h=h, K=K, nu=nu, costate=costate, sigma=sigma,
                         terminal_residual=resid, status=status, solver="ipopt",
                         solve_time=time.perf_counter() - t0,
                         solver_time=float(stats.get("t_wall_total", t_solve)),
                         iterations=None if iters is None else int(iters))
