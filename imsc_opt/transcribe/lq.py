"""Finite-horizon LQ problems with piecewise-constant inputs, transcribed three ways.

The problem (free final state, optional terminal weight ``Qf``):

    minimise  J(u) = int_0^T x^T Q x + u^T R u dt + x(T)^T Qf x(T)
    s.t.      x' = A x + B u,  x(0) = x0,  u(t) = u_k on [k h, (k+1) h),  h = T / K.

With the exact zero-order-hold maps and the exact step weight ``W`` of
:mod:`imsc_opt.transcribe.discretize`, the discrete problem

    minimise  sum_k [x_k; u_k]^T W [x_k; u_k] + x_K^T Qf x_K
    s.t.      x_{k+1} = Ad x_k + Bd u_k,  x_0 = x0

has *exactly* the continuous cost of each piecewise-constant control: it is the
continuous problem restricted to piecewise-constant inputs, so its optimum is an upper
bound on the continuous optimum that converges to it as ``h -> 0`` (at order ``h^2``
for a smooth optimal control: the cost is quadratic about the optimum and the best
piecewise-constant approximation of a smooth function is ``O(h)`` away).

Three independent solutions of the same discrete problem:

* :func:`solve_lq_qp`  -- cvxpy QP (states as variables, equality dynamics), default
  Clarabel;
* :func:`solve_lq_nlp` -- CasADi ``Opti`` with IPOPT, multiple shooting on the exact maps;
* :func:`discrete_riccati_cost` -- backward Riccati recursion (exact, cheap reference).

All return an :class:`LQResult`.  Block-diagonal systems (several modes transcribed at
once) and coupled systems are handled alike: nothing here is specialised to 2 x 2.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

from imsc_opt.errors import InputError, SolverError
from imsc_opt.transcribe.discretize import check_system, check_weights, zoh, zoh_cost

__all__ = ["LQProblem", "LQResult", "discretize_lq", "solve_lq_qp", "solve_lq_nlp",
           "discrete_riccati_cost", "available_casadi_nlpsols"]

#: Clarabel tolerances used unless the caller overrides them (defaults are 1e-8; the
#: three transcriptions are compared at 1e-8 relative, so the QP is solved tighter)
CLARABEL_DEFAULTS = {"tol_gap_abs": 1e-12, "tol_gap_rel": 1e-12, "tol_feas": 1e-12,
                     "tol_ktratio": 1e-10}
#: IPOPT options used unless the caller overrides them (silent; the problem is a QP)
IPOPT_DEFAULTS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                  "ipopt.tol": 1e-12, "ipopt.hessian_constant": "yes",
                  "ipopt.jac_c_constant": "yes", "ipopt.jac_d_constant": "yes"}
#: CasADi NLP plugins probed when listing what is available
_CASADI_NLPSOLS = ("ipopt", "sqpmethod", "fatrop", "madnlp", "blocksqp", "bonmin", "knitro",
                   "snopt", "worhp", "alpaqa", "feasiblesqpmethod")


@dataclass(frozen=True)
class LQProblem:
    """A discretised finite-horizon LQ problem (see module docstring).

    Attributes
    ----------
    Ad, Bd : ndarray, shapes (n, n), (n, m)
        Exact ZOH maps of one step.
    W : ndarray, shape (n + m, n + m)
        Exact step weight, ``sum_k z_k^T W z_k`` with ``z_k = [x_k; u_k]``.
    Qf : ndarray, shape (n, n)
        Terminal weight (zero for a free final state without terminal cost).
    x0 : ndarray, shape (n,)
        Initial state.
    T : float
        Horizon (s).
    K : int
        Number of steps.
    h : float
        Step ``T / K`` (s).
    """

    Ad: np.ndarray
    Bd: np.ndarray
    W: np.ndarray
    Qf: np.ndarray
    x0: np.ndarray
    T: float
    K: int
    h: float

    @property
    def n(self) -> int:
        return int(self.Ad.shape[0])

    @property
    def m(self) -> int:
        return int(self.Bd.shape[1])

    def simulate(self, u: np.ndarray) -> np.ndarray:
        """States ``x_0..x_K`` (shape (K+1, n)) under the inputs ``u`` (shape (K, m))."""
        x = np.empty((self.K + 1, self.n))
        x[0] = self.x0
        for k in range(self.K):
            x[k + 1] = self.Ad @ x[k] + self.Bd @ u[k]
        return x

    def cost(self, u: np.ndarray) -> float:
        """Exact continuous cost of the piecewise-constant input ``u`` (shape (K, m))."""
        x = self.simulate(u)
        z = np.hstack([x[:-1], u])
        return float(np.einsum("ki,ij,kj->", z, self.W, z) + x[-1] @ self.Qf @ x[-1])


@dataclass(frozen=True)
class LQResult:
    """Solution of a discretised finite-horizon LQ problem.

    Attributes
    ----------
    cost : float
        Exact cost of the returned input, ``J(u)``: ``x`` re-simulated from ``u`` with the
        exact ZOH maps and the exact step weights (so it is the continuous cost of a
        feasible control, whatever the solver's constraint tolerance).
    u : ndarray, shape (K, m)
        Input held on step ``k``, ``[k h, (k+1) h)``.
    x : ndarray, shape (K+1, n)
        States at the step boundaries, simulated from ``u``.
    status : str
        The solver's own status (``"optimal"`` for cvxpy, IPOPT's return status, or
        ``"optimal"`` for the Riccati recursion).
    solve_time : float
        Wall-clock time of the whole call (transcription and solve), s.
    iterations : int or None
        Solver iterations where the solver reports them (steps ``K`` for the recursion).
    solver : str
        Backend name (``"CLARABEL"``, ``"ipopt"``, ``"riccati"``, ...).
    objective : float
        The method's own optimal value (solver objective, or ``x0^T P_0 x0``).
    dynamics_residual : float
        ``max |x_solver - x|``: how far the solver's states are from the simulation of its
        inputs (0 for the recursion).
    solver_time : float or None
        Time of the solve proper (s): cvxpy's ``solver_stats.solve_time``, CasADi's
        ``t_wall_total`` or else the wall time of ``opti.solve()``; None for the recursion.
    h : float
        Step length (s).
    """

    cost: float
    u: np.ndarray
    x: np.ndarray
    status: str
    solve_time: float
    iterations: int | None
    solver: str
    objective: float
    dynamics_residual: float
    solver_time: float | None
    h: float


# --------------------------------------------------------------------------- set-up
def discretize_lq(A, B, Q, R, x0, T, K, Qf=None) -> LQProblem:
    """Validate the data and build the exact discrete problem.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m) or (n,)
    Q : array_like, shape (n, n)
        Symmetric positive semidefinite state weight.
    R : array_like, shape (m, m) or scalar
        Symmetric positive definite input weight.
    x0 : array_like, shape (n,)
        Initial state.
    T : float
        Horizon (s), positive.
    K : int
        Number of steps, ``h = T / K``.
    Qf : array_like, shape (n, n), optional
        Terminal weight (PSD); default zero (free final state, no terminal cost).

    Returns
    -------
    LQProblem
    """
    A, B = check_system(A, B)
    n, m = B.shape
    Q, R = check_weights(Q, R, n, m)
    Qf = np.zeros((n, n)) if Qf is None else check_weights(Qf, np.eye(1), n, 1,
                                                          name_q="Qf")[0]
    try:
        x0 = np.asarray(x0, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError("x0", f"a real vector of length {n}", x0) from exc
    if x0.ndim == 0:
        x0 = x0.reshape(1)
    if x0.shape != (n,) or not np.all(np.isfinite(x0)):
        raise InputError("x0", f"a finite vector of length {n}", x0)
    if not isinstance(T, Real) or isinstance(T, bool) or not np.isfinite(T) or T <= 0:
        raise InputError("T", "a positive finite horizon", T)
    if not isinstance(K, Integral) or isinstance(K, bool) or K < 1:
        raise InputError("K", "a positive integer number of steps", K)
    K = int(K)
    h = float(T) / K
    Ad, Bd = zoh(A, B, h)
    W = zoh_cost(A, B, Q, R, h)
    return LQProblem(Ad=Ad, Bd=Bd, W=W, Qf=Qf, x0=x0, T=float(T), K=K, h=h)


def _psd_factor(M: np.ndarray) -> np.ndarray:
    """``L`` with ``L L^T = M`` up to eigenvalues below rounding level.

    Eigen-factor rather than Cholesky, so a PSD-but-singular ``M`` (e.g. ``Q`` with a zero
    diagonal entry, or rounding making a tiny eigenvalue negative) is handled: eigenvalues
    below ``p eps max(eig)`` are dropped, which changes ``z^T M z`` by at most that
    fraction of ``max(eig) ||z||^2``.
    """
    lam, V = np.linalg.eigh(0.5 * (M + M.T))
    top = float(lam.max()) if lam.size else 0.0
    if top <= 0:
        return np.zeros((M.shape[0], 0))
    keep = lam > M.shape[0] * np.finfo(float).eps * top
    return V[:, keep] * np.sqrt(lam[keep])


def _result(prob: LQProblem, u, x_solver, status, t0, iterations, solver, objective,
            solver_time) -> LQResult:
    u = np.asarray(u, dtype=float).reshape(prob.K, prob.m)
    x = prob.simulate(u)
    dyn = 0.0 if x_solver is None else float(np.abs(np.asarray(x_solver) - x).max())
    return LQResult(cost=prob.cost(u), u=u, x=x, status=str(status),
                    solve_time=time.perf_counter() - t0, iterations=iterations,
                    solver=solver, objective=float(objective), dynamics_residual=dyn,
                    solver_time=solver_time, h=prob.h)


# --------------------------------------------------------------------------- cvxpy QP
def solve_lq_qp(A, B, Q, R, x0, T, K, solver: str = "CLARABEL", Qf=None,
                solver_options: dict | None = None) -> LQResult:
    """Solve the discretised LQ problem as a cvxpy QP.

    States and inputs are variables, the dynamics equality constraints (the sparse, not
    the condensed, form: better conditioned on long horizons and oscillatory modes).  The
    objective is ``sum_squares(Z L)`` with ``Z = [x_0..x_{K-1} | u]`` and ``L L^T = W``
    an eigen-factor of the PSD step weight (robust when ``W`` is singular), so cvxpy
    sees a DCP-convex quadratic.

    Parameters
    ----------
    A, B, Q, R, x0, T, K, Qf
        As in :func:`discretize_lq`.
    solver : str, default "CLARABEL"
        A cvxpy solver name (case-insensitive), e.g. "CLARABEL", "OSQP", "SCS".
    solver_options : dict, optional
        Keyword options passed to the solver; for Clarabel they update
        :data:`CLARABEL_DEFAULTS`.

    Returns
    -------
    LQResult
        ``status`` is cvxpy's status (always "optimal" when returned).

    Raises
    ------
    SolverError
        If the solver is not installed (the message lists the installed ones), fails, or
        ends with any status other than "optimal" (including "optimal_inaccurate").
    """
    import cvxpy as cp

    t0 = time.perf_counter()
    prob = discretize_lq(A, B, Q, R, x0, T, K, Qf)
    name = str(solver).upper()
    installed = cp.installed_solvers()
    if name not in installed:
        raise SolverError(f"cvxpy solver {name!r} is not installed; installed solvers: "
                          f"{', '.join(installed)}")
    opts = dict(CLARABEL_DEFAULTS) if name == "CLARABEL" else {}
    opts.update(solver_options or {})
    n, m, N = prob.n, prob.m, prob.K
    X = cp.Variable((N + 1, n))
    U = cp.Variable((N, m))
    cons = [X[0] == prob.x0, X[1:] == X[:-1] @ prob.Ad.T + U @ prob.Bd.T]
    Z = cp.hstack([X[:-1], U])
    obj = cp.sum_squares(Z @ _psd_factor(prob.W))
    Lf = _psd_factor(prob.Qf)
    if Lf.shape[1]:
        obj = obj + cp.sum_squares(X[N] @ Lf)
    problem = cp.Problem(cp.Minimize(obj), cons)
    try:
        with warnings.catch_warnings():
            # cvxpy warns on an inaccurate solution; the status check below raises instead
            warnings.simplefilter("ignore", UserWarning)
            problem.solve(solver=name, **opts)
    except cp.error.SolverError as exc:
        raise SolverError(f"cvxpy/{name} failed: {exc}") from exc
    if problem.status != cp.OPTIMAL:
        raise SolverError(f"cvxpy/{name} ended with status {problem.status!r} "
                          "(not 'optimal'); no solution returned")
    stats = problem.solver_stats
    return _result(prob, U.value, X.value, problem.status, t0,
                   getattr(stats, "num_iters", None), name, problem.value,
                   getattr(stats, "solve_time", None))


# --------------------------------------------------------------------------- CasADi NLP
def available_casadi_nlpsols() -> list[str]:
    """The CasADi NLP plugins (among the usual ones) that load in this installation."""
    import casadi as ca

    return [s for s in _CASADI_NLPSOLS if ca.has_nlpsol(s)]


def solve_lq_nlp(A, B, Q, R, x0, T, K, solver: str = "ipopt", Qf=None,
                 solver_options: dict | None = None) -> LQResult:
    """Solve the discretised LQ problem with CasADi ``Opti`` (multiple shooting).

    Decision variables are the states at every step boundary and the inputs; the shooting
    constraints ``x_{k+1} = Ad x_k + Bd u_k`` use the exact ZOH maps (the "integrator" of
    each shooting interval is exact), and the objective is the Frobenius inner product
    ``<Z, W Z>`` with ``Z = [x_0..x_{K-1}; u]`` (smooth, no absolute values).

    Parameters
    ----------
    A, B, Q, R, x0, T, K, Qf
        As in :func:`discretize_lq`.
    solver : str, default "ipopt"
        A CasADi NLP plugin name.
    solver_options : dict, optional
        CasADi/plugin options; for IPOPT they update :data:`IPOPT_DEFAULTS` (silent).

    Returns
    -------
    LQResult
        ``status`` is the plugin's return status (IPOPT: "Solve_Succeeded").

    Raises
    ------
    SolverError
        If the plugin is not available, or the solve fails (the message carries the
        plugin's return status).
    """
    import casadi as ca

    t0 = time.perf_counter()
    prob = discretize_lq(A, B, Q, R, x0, T, K, Qf)
    name = str(solver).lower()
    if not ca.has_nlpsol(name):
        raise SolverError(f"CasADi NLP solver {solver!r} is not available; available: "
                          f"{', '.join(available_casadi_nlpsols())}")
    if name == "ipopt":
        opts = dict(IPOPT_DEFAULTS)
    else:
        opts = {"print_time": False}
        if name == "sqpmethod":
            opts.update({"print_header": False, "print_iteration": False,
                         "print_status": False, "qpsol": "qrqp",
                         "qpsol_options": {"print_iter": False, "print_header": False,
                                           "error_on_fail": False}})
    opts.update(solver_options or {})
    n, m, N = prob.n, prob.m, prob.K
    opti = ca.Opti()
    X = opti.variable(n, N + 1)
    U = opti.variable(m, N)
    opti.subject_to(X[:, 0] == ca.DM(prob.x0))
    opti.subject_to(X[:, 1:] == ca.mtimes(ca.DM(prob.Ad), X[:, :-1])
                    + ca.mtimes(ca.DM(prob.Bd), U))
    Z = ca.vertcat(X[:, :-1], U)
    obj = ca.dot(Z, ca.mtimes(ca.DM(prob.W), Z))
    if np.any(prob.Qf):
        obj = obj + ca.bilin(ca.DM(prob.Qf), X[:, N], X[:, N])
    opti.minimize(obj)
    try:
        opti.solver(name, opts)
    except RuntimeError as exc:
        raise SolverError(f"CasADi/{name}: could not create the solver: {exc}") from exc
    t_solve = time.perf_counter()
    try:
        sol = opti.solve()
    except RuntimeError as exc:
        stats = opti.stats()
        status = stats.get("return_status", "unknown")
        raise SolverError(f"CasADi/{name} failed with status {status!r}: "
                          f"{str(exc).splitlines()[-1] if str(exc) else ''}") from exc
    t_solve = time.perf_counter() - t_solve
    stats = sol.stats()
    if not stats.get("success", False):
        raise SolverError(f"CasADi/{name} ended with status "
                          f"{stats.get('return_status', 'unknown')!r}")
    u = np.asarray(sol.value(U), dtype=float).reshape(m, N).T
    x_solver = np.asarray(sol.value(X), dtype=float).reshape(n, N + 1).T
    iters = stats.get("iter_count")
    return _result(prob, u, x_solver, stats.get("return_status", "success"), t0,
                   None if iters is None else int(iters), name, float(sol.value(obj)),
                   stats.get("t_wall_total", t_solve))


# --------------------------------------------------------------------------- Riccati
def discrete_riccati_cost(A, B, Q, R, x0, T, K, Qf=None) -> LQResult:
    """Exact optimum of the discretised LQ problem by the backward Riccati recursion.

    With ``W = [[Wxx, Wxu], [Wux, Wuu]]`` and ``P_K = Qf``, for ``k = K-1, ..., 0``:

        S_k = Wuu + Bd^T P Bd,   M_k = Wux + Bd^T P Ad,   L_k = S_k^-1 M_k,
        P_k = Wxx + Ad^T P Ad - M_k^T L_k,

    the optimal input is ``u_k = -L_k x_k`` and the optimal value ``x0^T P_0 x0``
    (dynamic programming; ``S_k >= Wuu > 0``, so every step is well posed).

    Parameters
    ----------
    A, B, Q, R, x0, T, K, Qf
        As in :func:`discretize_lq`.

    Returns
    -------
    LQResult
        ``solver="riccati"``, ``status="optimal"``, ``iterations=K``,
        ``objective = x0^T P_0 x0``, ``dynamics_residual = 0``.
    """
    t0 = time.perf_counter()
    prob = discretize_lq(A, B, Q, R, x0, T, K, Qf)
    n, N = prob.n, prob.K
    Ad, Bd, W = prob.Ad, prob.Bd, prob.W
    Wxx, Wxu, Wuu = W[:n, :n], W[:n, n:], W[n:, n:]
    P = prob.Qf.copy()
    gains = np.empty((N, prob.m, n))
    for k in range(N - 1, -1, -1):
        PB = P @ Bd
        S = Wuu + Bd.T @ PB
        Mk = Wxu.T + PB.T @ Ad
        Lk = np.linalg.solve(S, Mk)
        P = Wxx + Ad.T @ P @ Ad - Mk.T @ Lk
        P = 0.5 * (P + P.T)
        gains[k] = Lk
    u = np.empty((N, prob.m))
    x = prob.x0.copy()
    for k in range(N):
        u[k] = -gains[k] @ x
        x = Ad @ x + Bd @ u[k]
    return _result(prob, u, None, "optimal", t0, N, "riccati",
                   float(prob.x0 @ P @ prob.x0), None)
