"""Minimum fuel as CasADi/IPOPT nonlinear programs: direct transcription and switch times.

Two transcriptions of a :class:`~imsc_opt.transcribe.fuel_problem.FuelProblem`:

* :func:`solve_fuel_nlp` -- multiple shooting on ``K`` equal steps: states at every grid
  point and split controls ``u = u+ - u-`` (``0 <= u+-, <= M``) are the variables, the
  shooting constraints ``x_{k+1} = Ad x_k + Bd (u+_k - u-_k)`` use the exact ZOH maps,
  the objective ``sum_k h w^T (u+_k + u-_k)`` is smooth (no ``|.|``: IPOPT needs
  derivatives).  The same discrete problem as the LP, solved independently.
* :func:`refine_switch_times` -- given an arc structure (per input, a sequence of levels,
  e.g. from :func:`~imsc_opt.transcribe.lp.lp_arcs` or any plan), the arc durations are
  the variables and the terminal state is propagated **exactly** in closed form, so the
  optimum is the continuous one for that structure and switch times are resolved to
  IPOPT's tolerance, not to a grid.  Optionally with free final time and the cost
  ``fuel + k T``.

Multipliers (package convention, :mod:`~imsc_opt.transcribe.fuel_problem`: Lagrangian
``J + nu^T (x(T) - x_T)``).  CasADi's ``lam_g`` enters its Lagrangian as
``f + lam_g^T g``; with the terminal constraint written ``g = x(T) - x_T`` it is ``nu``
itself (checked by the tests on the double integrator, whose costate is linear in ``t``
with known slope).  In the multiple-shooting NLP the multiplier ``lambda_{k+1}`` of
``x_{k+1} - Ad x_k - Bd u_k = 0`` (and ``lambda_0`` of ``x_0 - x0 = 0``) gives the
costate at the grid points, ``p(t_k) = -lambda_k`` (stationarity in ``x_K``:
``lambda_K + nu = 0``; in ``x_k``: ``lambda_k = Ad^T lambda_{k+1}``).

Exact propagation in the switch-time NLP, by superposition (the inputs' arcs need not
share switch times, so no ordering of switch times across inputs enters):

    x(T) = expm(A T) x0 + sum_i sum_j l_ij [F_i(tau_i,j-1) - F_i(tau_ij)],
    F_i(tau) = int_0^tau expm(A s) ds b_i,   tau_ij = sum_{j' > j} d_ij'

(``tau_ij`` is the time left after arc ``j`` of input ``i``).  CasADi has no symbolic
matrix exponential here (its ``expm`` needs the absent SLICOT plugin), so ``A`` must be
made of uncoupled blocks, detected in any state order (:func:`modal_blocks`): undamped
modes ``[[0, 1], [-w^2, 0]]`` (``expm = [[c, s/w], [-w s, c]]``,
``int expm = [[s/w, (1-c)/w^2], [-(1-c), s/w]]``, ``1 - c = 2 sin^2(w tau / 2)`` without
cancellation), double integrators (``[[1, tau], [0, 1]]``, ``[[tau, tau^2/2], [0, tau]]``)
and scalars ``a`` (``e^(a tau)``, ``expm1(a tau)/a``).  The input matrix ``B`` is
arbitrary (coupled actuators ``B = [0; C]``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError, SolverError
from imsc_opt.transcribe.costate import discrete_switching_function
from imsc_opt.transcribe.fuel_problem import (
    FuelProblem,
    _steps,
    arcs_fuel,
    arcs_terminal_state,
    modal_blocks,
)
from imsc_opt.transcribe.lp import lp_arcs

__all__ = ["FuelNLPResult", "SwitchTimeResult", "CertifiedOptimum", "Candidate",
           "solve_fuel_nlp", "refine_switch_times", "certified_switch_times", "enrich",
           "arcs_from_lp", "IPOPT_LP_DEFAULTS", "IPOPT_SWITCH_DEFAULTS"]

#: IPOPT options of the multiple-shooting NLP (silent; it is an LP, so constant
#: derivatives; tol 1e-10 on the scaled KKT error)
IPOPT_LP_DEFAULTS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                     "ipopt.tol": 1e-10, "ipopt.constr_viol_tol": 1e-10,
                     "ipopt.hessian_constant": "yes", "ipopt.jac_c_constant": "yes",
                     "ipopt.jac_d_constant": "yes", "ipopt.mu_strategy": "adaptive",
                     "ipopt.max_iter": 1000}
#: IPOPT options of the switch-time NLP: tight (switch times are compared at 1e-8), and
#: ``bound_relax_factor = 0`` (IPOPT otherwise relaxes ``d >= 0`` by 1e-8, which would
#: let a duration go negative by exactly the size of the tolerance we need)
IPOPT_SWITCH_DEFAULTS = {"ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False,
                         "ipopt.tol": 1e-13, "ipopt.constr_viol_tol": 1e-13,
                         "ipopt.dual_inf_tol": 1e-11, "ipopt.compl_inf_tol": 1e-13,
                         "ipopt.acceptable_iter": 0, "ipopt.bound_relax_factor": 0.0,
                         "ipopt.max_iter": 500}
#: terminal residual (relative to the state scale) above which a solution is refused
RESIDUAL_TOL = 1e-9


def _ipopt_options(defaults: dict, solver_options: dict | None) -> dict:
    opts = dict(defaults)
    for k, v in (solver_options or {}).items():
        opts[k if "." in k or k in ("print_time", "expand") else f"ipopt.{k}"] = v
    return opts


def _check_stats(stats: dict, what: str) -> str:
    status = str(stats.get("return_status", "unknown"))
    if not stats.get("success", False):
        raise SolverError(f"CasADi/ipopt ({what}) ended with status {status!r}; "
                          "no solution returned")
    return status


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


# --------------------------------------------------------------------------- switch times
@dataclass(frozen=True)
class SwitchTimeResult:
    """Continuous-time optimum of a given arc structure.

    Attributes
    ----------
    fuel : float
        ``sum_i w_i sum_j |l_ij| d_ij`` of the returned arcs.
    objective : float
        ``fuel + time_weight * T``.
    T : float
        Final time (s): the horizon, or the optimal one for free final time.
    arcs : list of list of (float, float, float)
        Per input, contiguous ``(start, end, level)`` covering ``[0, T]``, arcs shorter
        than ``drop_tol`` removed and neighbours of equal level merged.
    switch_times : list of ndarray
        Per input, the interior arc boundaries (where the level changes).
    durations : list of ndarray
        Per input, the optimal durations of the given structure (before dropping).
    levels : list of ndarray
        Per input, the structure's levels.
    nu : ndarray, shape (n,)
        Terminal multiplier (package convention), from IPOPT's ``lam_g``.
    terminal_error : float
        ``max |x(T) - x_T|`` of :attr:`arcs` by exact ZOH propagation
        (:func:`~imsc_opt.transcribe.fuel_problem.arcs_terminal_state`: matrix
        exponentials, independent of the closed forms inside the NLP), relative to the
        state scale.
    free_time : bool
    time_weight : float
        ``k`` of ``fuel + k T``.
    status : str
        IPOPT's return status.
    solver : str
        ``"ipopt"``.
    solve_time : float
        Wall time of the call (s).
    solver_time : float or None
        Wall time of the IPOPT call (CasADi's ``t_wall_total`` where it is recorded).
    iterations : int or None
    """

    fuel: float
    objective: float
    T: float
    arcs: list
    switch_times: list
    durations: list
    levels: list
    nu: np.ndarray
    terminal_error: float
    free_time: bool
    time_weight: float
    status: str
    solver: str
    solve_time: float
    solver_time: float | None
    iterations: int | None


def arcs_from_lp(result, problem: FuelProblem, tol: float = 1e-6) -> list:
    """Arc structure of an LP (or shooting NLP) solution: :func:`lp_arcs` of its ``u``."""
    return lp_arcs(result.u, result.h, problem.bounds, tol)


def _structure(problem: FuelProblem, arcs, T: float) -> tuple[list, list]:
    """Per input: levels and initial durations covering ``[0, T]`` (gaps -> level 0)."""
    if len(arcs) != problem.m:
        raise InputError("arcs", f"one sequence of (start, end, level) per input "
                         f"({problem.m})", f"{len(arcs)} sequences")
    levels, durs = [], []
    for i, seq in enumerate(arcs):
        a = np.asarray(seq, dtype=float).reshape(-1, 3) if len(seq) else np.zeros((0, 3))
        if not np.all(np.isfinite(a)) or np.any(a[:, 1] < a[:, 0]):
            raise InputError(f"arcs[{i}]", "finite (start, end, level) with start <= end",
                             seq)
        if np.any(np.abs(a[:, 2]) > problem.bounds[i] * (1 + 1e-9)):
            raise InputError(f"arcs[{i}]", f"levels within the bound {problem.bounds[i]}",
                             seq)
        lv, du = [], []
        t = 0.0
        for s, e, level in a:
            if s > t:
                lv.append(0.0), du.append(s - t)
            if e > max(s, t):
                lv.append(float(level)), du.append(e - max(s, t))
            t = max(t, e)
        if t < T:
            lv.append(0.0), du.append(T - t)
        # merge equal neighbours
        ml, md = [], []
        for level, d in zip(lv, du):
            if ml and ml[-1] == level:
                md[-1] += d
            else:
                ml.append(level), md.append(d)
        if not ml:
            ml, md = [0.0], [T]
        levels.append(np.array(ml))
        durs.append(np.array(md) * (T / max(sum(md), np.finfo(float).tiny)))
    return levels, durs


def _block_maps(ca, kind: tuple, tau):
    """Symbolic ``(expm(A_b tau), int_0^tau expm(A_b s) ds)`` of one block."""
    if kind[0] == "scalar":
        a = kind[2]
        if a == 0.0:
            return ca.SX(1), tau
        e = ca.exp(a * tau)
        return e, ca.expm1(a * tau) / a
    w = kind[3]
    if w == 0.0:
        E = ca.vertcat(ca.horzcat(1, tau), ca.horzcat(0, 1))
        S = ca.vertcat(ca.horzcat(tau, tau**2 / 2), ca.horzcat(0, tau))
        return E, S
    c, s = ca.cos(w * tau), ca.sin(w * tau)
    omc = 2 * ca.sin(w * tau / 2) ** 2
    E = ca.vertcat(ca.horzcat(c, s / w), ca.horzcat(-w * s, c))
    S = ca.vertcat(ca.horzcat(s / w, omc / w**2), ca.horzcat(-omc, s / w))
    return E, S


def _terminal_state_expr(ca, problem: FuelProblem, blocks, levels, D, T):
    """Symbolic ``x(T)`` by superposition (module docstring)."""
    n = problem.n
    parts = [None] * n
    for kind in blocks:
        idx = [kind[1]] if kind[0] == "scalar" else [kind[1], kind[2]]
        E, _ = _block_maps(ca, kind, T)
        xb = ca.mtimes(E, ca.DM(problem.x0[idx]))
        for i, (lv, d) in enumerate(zip(levels, D)):
            bi = ca.DM(problem.B[idx, i])
            if not np.any(problem.B[idx, i]):
                continue
            J = lv.size
            # tau_j (after arc j) = sum_{j' > j} d_j'; tau_{-1} = sum of all
            suffix = [None] * (J + 1)
            suffix[J] = ca.SX(0)
            for j in range(J - 1, -1, -1):
                suffix[j] = suffix[j + 1] + d[j]
            Fs = [ca.mtimes(_block_maps(ca, kind, suffix[j])[1], bi) for j in range(J + 1)]
            for j in range(J):
                if lv[j] != 0.0:
                    xb = xb + lv[j] * (Fs[j] - Fs[j + 1])
        for r, k in enumerate(idx):
            parts[k] = xb[r]
    return ca.vertcat(*parts)


def refine_switch_times(problem: FuelProblem, arcs, *, free_time: bool = False,
                        time_weight: float = 0.0, solver_options: dict | None = None,
                        drop_tol: float = 1e-10, residual_tol: float = RESIDUAL_TOL,
                        max_polish: int = 3) -> SwitchTimeResult:
    """Optimise the arc durations of a given structure, with exact propagation.

    Minimise ``sum_i w_i sum_j |l_ij| d_ij + k T`` over ``d_ij >= 0`` subject to
    ``sum_j d_ij = T`` for every input and ``x(T) = x_T`` (closed-form propagation, module
    docstring); ``T`` is the horizon, or a variable when ``free_time``.

    Parameters
    ----------
    problem : FuelProblem
        ``A`` must be made of uncoupled modal or scalar blocks (:func:`modal_blocks`).
    arcs : sequence of length m
        Per input, ``(start, end, level)`` triples: the levels define the structure, the
        durations are the initial guess (rescaled to ``problem.T``); gaps are level 0.
    free_time : bool
        Final time free (then ``time_weight`` should be > 0, or the infimum may be
        approached only as ``T -> inf``).
    time_weight : float
        ``k >= 0`` in ``fuel + k T``.
    solver_options : dict, optional
        IPOPT options updating :data:`IPOPT_SWITCH_DEFAULTS`.
    drop_tol : float
        Arcs shorter than ``drop_tol * T`` are removed and the reduced structure is solved
        again from the current point (an interior point leaves a vanished arc at
        1e-14..1e-12 s rather than 0; at a level of 100 that is an impulse of 1e-10,
        which would show in the terminal error).
    max_polish : int
        At most this many such re-solves.
    residual_tol : float
        Largest accepted terminal error of the returned arcs (exact propagation, relative
        to the state scale).  Default 1e-9: IPOPT's ``constr_viol_tol`` is 1e-13, the
        exact ZOH check adds rounding of ~1e-15 per arc.

    Returns
    -------
    SwitchTimeResult

    Raises
    ------
    InputError
        If ``A`` is not block-modal, or the arcs are malformed.
    SolverError
        If IPOPT does not succeed (its status is in the message) or the returned arcs miss
        the target by more than ``residual_tol``.
    """
    import casadi as ca

    t0 = time.perf_counter()
    if not isinstance(problem, FuelProblem):
        raise InputError("problem", "a FuelProblem (see fuel_problem())", type(problem))
    blocks = modal_blocks(problem.A)
    if blocks is None:
        raise InputError("problem.A", "uncoupled blocks: undamped modes [[0, 1], [-w^2, 0]],"
                         " double integrators or scalars (in any state order); switch-time "
                         "propagation is in closed form")
    k_w = float(time_weight)
    if not np.isfinite(k_w) or k_w < 0:
        raise InputError("time_weight", "a finite number >= 0", time_weight)
    levels, durs0 = _structure(problem, arcs, problem.T)
    sizes = [lv.size for lv in levels]
    nd = int(sum(sizes))
    # variables are the durations relative to their initial guesses, d = d0 * z (and
    # T = T0 * z_T): a bang arc of 1e-3 s and a coast of 4 s then both start at z = 1, so
    # IPOPT's barrier on d >= 0 perturbs them alike (unscaled, it swamps the short arcs)
    d0 = np.concatenate(durs0)
    scale = np.maximum(d0, 1e-9 * problem.T)
    z = ca.SX.sym("z", nd + (1 if free_time else 0))
    D, off = [], 0
    for s in sizes:
        D.append([scale[off + j] * z[off + j] for j in range(s)])
        off += s
    T = problem.T * z[nd] if free_time else ca.SX(problem.T)
    fuel = sum(problem.weights[i] * abs(lv[j]) * D[i][j]
               for i, lv in enumerate(levels) for j in range(lv.size) if lv[j] != 0.0)
    fuel = ca.SX(0) + fuel
    obj = fuel + k_w * T if free_time else fuel
    xT = _terminal_state_expr(ca, problem, blocks, levels, D, T)
    # terminal rows in units of the state scale: IPOPT's tolerances (1e-13) are absolute,
    # and unscaled rows of a large state (x(T) summing terms of ~1e3) have a rounding
    # floor above them, so IPOPT would never stop (Maximum_Iterations_Exceeded)
    s_term = problem.state_scale()
    g_term = (xT - ca.DM(problem.target)) / s_term
    g_sum = ca.vertcat(*[sum(D[i], ca.SX(0)) - T for i in range(problem.m)])
    nlp = {"x": z, "f": obj, "g": ca.vertcat(g_term, g_sum)}
    solver = ca.nlpsol("switch_times", "ipopt", nlp,
                       _ipopt_options(IPOPT_SWITCH_DEFAULTS, solver_options))
    x0 = np.concatenate([d0 / scale] + ([np.ones(1)] if free_time else []))
    lbx = np.zeros(z.numel())
    ubx = np.full(z.numel(), np.inf)
    ng = problem.n + problem.m
    t_solve = time.perf_counter()
    sol = solver(x0=x0, lbx=lbx, ubx=ubx, lbg=np.zeros(ng), ubg=np.zeros(ng))
    t_solve = time.perf_counter() - t_solve
    stats = solver.stats()
    status = _check_stats(stats, "switch times")
    zs = np.asarray(sol["x"]).reshape(-1)
    Tf = float(problem.T * zs[nd]) if free_time else problem.T
    durations, off = [], 0
    for s in sizes:
        durations.append(np.maximum(scale[off:off + s] * zs[off:off + s], 0.0))
        off += s
    out_arcs, switches = [], []
    for lv, d in zip(levels, durations):
        acc, t = [], 0.0
        for level, dj in zip(lv, d):
            if dj <= drop_tol * Tf:
                continue
            if acc and acc[-1][2] == level:
                acc[-1][1] = t + dj
            else:
                acc.append([t, t + dj, float(level)])
            t += dj
        if acc:
            acc[-1][1] = Tf
        out_arcs.append([(float(a), float(b), float(c)) for a, b, c in acc])
        switches.append(np.array([a[0] for a in acc[1:]]))
    vanished = any(np.any(d <= drop_tol * Tf) for d in durations)
    if vanished and max_polish > 0 and Tf > 0:
        return refine_switch_times(problem.with_horizon(Tf) if free_time else problem,
                                   out_arcs, free_time=free_time, time_weight=time_weight,
                                   solver_options=solver_options, drop_tol=drop_tol,
                                   residual_tol=residual_tol, max_polish=max_polish - 1)
    pT = problem.with_horizon(Tf) if Tf > 0 else problem
    err = float(np.abs(arcs_terminal_state(pT, out_arcs, Tf) - problem.target).max()
                / pT.state_scale())
    if not err <= residual_tol:
        raise SolverError(f"CasADi/ipopt (switch times) reported {status!r} but the arcs "
                          f"miss the target by {err:.2e} (relative, exact propagation; "
                          f"accepted <= {residual_tol:.0e}): inaccurate")
    fuel_v = arcs_fuel(pT, out_arcs)
    nu = np.asarray(sol["lam_g"]).reshape(-1)[:problem.n] / s_term
    iters = stats.get("iter_count")
    return SwitchTimeResult(fuel=fuel_v, objective=fuel_v + (k_w * Tf if free_time else 0.0),
                            T=Tf, arcs=out_arcs, switch_times=switches, durations=durations,
                            levels=levels, nu=nu, terminal_error=err, free_time=free_time,
                            time_weight=k_w, status=status, solver="ipopt",
                            solve_time=time.perf_counter() - t0,
                            solver_time=float(stats.get("t_wall_total", t_solve)),
                            iterations=None if iters is None else int(iters))


# --------------------------------------------------------------------------- certificate
#: relative fuel difference under which two refined structures tie (IPOPT at 1e-13 on a
#: scaled problem: refined fuels of one optimum agree to ~1e-13..1e-12); within it the
#: structure with fewer switches wins (a spurious arc of ~1e-9 s survives the polishing)
FUEL_TIE = 1e-10
#: IPOPT options of the second attempt at a structure: the monotone barrier update can
#: stall at 'acceptable' on a degenerate structure (a face of optima, App. B.2); the
#: adaptive one does not
ADAPTIVE_MU = {"mu_strategy": "adaptive"}
#: relative width under which the search for a better structure stops (optimal structures
#: measure 1e-15..1e-10: the lower bound's own rounding); a wider certified interval
#: (<= 1e-6) may still hide a wrong structure whose fuel is off by more than 1e-8
SEARCH_WIDTH = 1e-9
#: rounds of re-derivation (:func:`certified_switch_times`)
ROUNDS = 3


def enrich(arcs, T: float, h: float) -> list:
    """An arc structure with the coasts a grid of step ``h`` cannot show, per input:
    before a bang arc starting at 0, after one ending at ``T``, and between adjacent bang
    arcs of opposite sign (each of duration ``<= h/2``, taken from the neighbouring bang
    arc).  The refinement keeps a coast the optimum has and drops one it has not."""
    return [_enrich_one(seq, T, h) for seq in arcs]


def _enrich_one(arcs, T: float, h: float) -> list:
    out = [list(a) for a in arcs if a[1] > a[0]]
    if not out:
        return list(arcs)
    res = []
    for k, (a, b, lv) in enumerate(out):
        if lv != 0.0 and k == 0 and a == 0.0:
            d = min(h / 2, (b - a) / 3)
            res.append([a, a + d, 0.0])
            a += d
        if lv != 0.0 and res and res[-1][2] == -lv:
            d = min(h / 2, (b - a) / 3)
            res.append([a, a + d, 0.0])
            a += d
        res.append([a, b, lv])
    if res[-1][2] != 0.0 and res[-1][1] >= T * (1 - 1e-14):
        a, b, lv = res.pop()
        d = min(h / 2, (b - a) / 3)
        res.extend([[a, b - d, lv], [b - d, b, 0.0]])
    return [tuple(r) for r in res]


#: source name of the candidate from :func:`~imsc_opt.transcribe.refined_lp.refined_certificate`
REFINED = "refined-lp"


def _refined_candidate(problem: FuelProblem, lp_result, cells, wtol: float,
                       attempts: dict):
    """:func:`~imsc_opt.transcribe.refined_lp.refined_certificate` of the grid solution
    as a :class:`Candidate` (its ``solution`` carries the corrected plan and the
    certificate's multiplier), or None (the reason in ``attempts``)."""
    from imsc_opt.transcribe.refined_lp import refined_certificate

    if not hasattr(lp_result, "u") or np.asarray(lp_result.u).ndim != 2:
        attempts[REFINED] = "skipped: no grid control"
        return None
    try:
        ref = refined_certificate(problem, lp_result, cells=cells, width_tol=wtol)
    except (SolverError, InputError) as exc:
        attempts[REFINED] = f"failed: {exc}"
        return None
    cert = ref.certificate
    ub = cert.upper
    arcs = [list(seq) for seq in ub.arcs]
    sol = SwitchTimeResult(
        fuel=float(ub.fuel), objective=float(ub.fuel), T=problem.T, arcs=arcs,
        switch_times=[np.array([a[0] for a in seq[1:]]) for seq in arcs],
        durations=[np.array([a[1] - a[0] for a in seq]) for seq in arcs],
        levels=[np.array([a[2] for a in seq]) for seq in arcs], nu=cert.nu.copy(),
        terminal_error=float(ub.terminal_error), free_time=False, time_weight=0.0,
        status=f"refined LP: {ref.rounds} rounds, {ref.pieces} pieces", solver="highs",
        solve_time=float(ref.seconds), solver_time=None, iterations=None)
    attempts[REFINED] = {"fuel": ub.fuel, "lower": cert.lower.certified,
                         "width": cert.width, "certified": cert.certified,
                         "reason": cert.reason}
    return Candidate(REFINED, sol, cert)


def _switch_count(arcs) -> int:
    """Level changes between consecutive arcs, summed over the inputs."""
    return int(sum(sum(1 for a, b in zip(seq, seq[1:]) if a[2] != b[2]) for seq in arcs))


@dataclass(frozen=True)
class Candidate:
    """One refined arc structure and its certificate."""

    source: str
    solution: SwitchTimeResult
    certificate: object


@dataclass(frozen=True)
class CertifiedOptimum:
    """A refined minimum-fuel solution with its weak-duality certificate.

    Attributes
    ----------
    solution : SwitchTimeResult
        The refined arcs kept.
    certificate : Certificate
        :func:`~imsc_opt.transcribe.certificate.certify` of :attr:`solution` at its own
        multiplier: upper bound the fuel of the arcs after the exact correction of their
        terminal residual, lower bound ``L(solution.nu)``.
    lower : LowerBound
        ``certificate.lower`` (evaluated at ``certificate.nu == solution.nu``).
    upper : float
        ``certificate.upper.fuel``.
    gap : float
        ``certificate.width``: ``(upper - lower.certified) / upper``, not clipped.
    certified : bool
        The kept certificate is certified and no other candidate's lower bound lies above
        its upper bound beyond rounding.
    reason : str
        Why not certified ("" when certified).
    source : str
        Which arc structure won: ``"costate"`` (the minimum principle applied to the LP
        dual), ``"primal"`` (the LP control, :func:`lp_arcs`), then ``">costate"`` (the
        minimum principle applied to a refinement's own multiplier) and ``"+enriched"``
        (:func:`enrich`) appended to the structure they came from, or
        :data:`REFINED` (the LP on refined partitions: ``solution`` then holds its
        corrected plan, with ``status`` naming the rounds and pieces).
    attempts : dict
        ``source ->`` ``{"fuel", "lower", "width", "certified", "reason"}`` for every
        structure refined, or the failure's message.
    candidates : list of Candidate
    """

    solution: SwitchTimeResult
    certificate: object
    lower: object
    upper: float
    gap: float
    certified: bool
    reason: str
    source: str
    attempts: dict
    candidates: list


def certified_switch_times(problem: FuelProblem, lp_result, *,
                           solver_options: dict | None = None,
                           cells: int | None = None, width_tol: float | None = None,
                           rounds: int = ROUNDS, require: bool = True) -> CertifiedOptimum:
    """Refine an LP solution to the continuous optimum and certify it by weak duality.

    Candidate arc structures: the minimum principle applied to the LP's dual
    (:func:`~imsc_opt.transcribe.costate.arcs_from_costate`: continuous-time switch
    estimates) and the LP's own control (:func:`arcs_from_lp`, when its levels differ).
    Each is refined by :func:`refine_switch_times` (again with adaptive ``mu`` if IPOPT
    fails) and certified at its own multiplier
    (:func:`~imsc_opt.transcribe.certificate.certify`).  The refinement is a non-convex
    NLP and can lock onto a wrong structure (a pulse driven to zero duration and dropped:
    a KKT point of the reduced structure, not the optimum; its interval shows it).  While
    no candidate's interval is below :data:`SEARCH_WIDTH`, the most promising new
    candidate (valid, least upper bound) spawns two more, up to ``rounds`` times: the
    minimum principle applied to its own refined multiplier (the structure that
    multiplier proves optimal) and its :func:`enrich`-ed structure (coasts shorter than a
    step).  Before those rounds, when no seed's interval is below :data:`SEARCH_WIDTH`,
    the LP on locally refined partitions
    (:func:`~imsc_opt.transcribe.refined_lp.refined_certificate`, source
    :data:`REFINED`) certifies without any arc structure: a degenerate optimum
    (symmetric actuators trading fuel, singular arcs, near-impulsive pulses) has no
    isolated switch times to refine.  When it is certified, the structure the minimum
    principle gives at its (accurate) multiplier is refined once more (source
    ``"refined-lp>costate"``: where the optimum has isolated switches this closes the
    interval to rounding) and neither the enriched seeds nor the rounds are tried.

    The kept candidate is, among the certified ones (else the valid ones), the one of least
    upper bound (within :data:`FUEL_TIE`: fewer switches).  Every lower bound is a lower
    bound, so one above any feasible candidate's upper bound beyond rounding is an error:
    then nothing is certified.

    Parameters
    ----------
    problem : FuelProblem
    lp_result : FuelLPResult or FuelNLPResult
        A grid solution of the same problem (``u``, ``h``, ``nu``).
    solver_options : dict, optional
        IPOPT options for :func:`refine_switch_times`.
    cells : int, optional
        Grid of the lower bound and of the costate arcs (:func:`fuel_lower_bound`).
    width_tol : float, optional
        Largest certified relative width (default
        :data:`~imsc_opt.transcribe.certificate.CERT_TOL`, 1e-6).
    rounds : int
        Rounds of re-derivation (above).
    require : bool
        Raise :class:`SolverError` unless certified (default); else return the best
        candidate with ``certified = False`` and the reason.

    Returns
    -------
    CertifiedOptimum

    Raises
    ------
    SolverError
        If no structure could be refined, or (``require``) none is certified: one line
        with the reason.
    """
    from imsc_opt.transcribe.certificate import CERT_TOL, certify, rounding_margin
    from imsc_opt.transcribe.costate import arcs_from_costate

    wtol = CERT_TOL if width_tol is None else float(width_tol)
    T = problem.T
    h = float(getattr(lp_result, "h", T / 100))
    nu_lp = np.asarray(lp_result.nu, float)
    if nu_lp.shape != (problem.n,) or not np.all(np.isfinite(nu_lp)) \
            or not np.all(np.isfinite(np.asarray(lp_result.u, float))):
        # a solver's output, not the user's input: a fault of the solver (exit 3)
        raise SolverError("the grid solution handed to the switch-time refinement is not "
                          "finite (its multiplier nu or its control u): the LP/NLP solver "
                          "returned garbage")
    dual = arcs_from_costate(problem, nu_lp, cells)
    primal = arcs_from_lp(lp_result, problem)
    seeds = [("costate", dual)]
    if [[a[2] for a in seq] for seq in primal] != [[a[2] for a in seq] for seq in dual]:
        seeds.append(("primal", primal))
    cands, attempts = [], {}

    def attempt(name, arcs):
        nd = sum(len(seq) for seq in arcs)
        if nd < problem.n + problem.m or not any(a[2] != 0.0 for seq in arcs for a in seq):
            # fewer durations than equations (terminal state and their sums): generically
            # infeasible (e.g. the App. B.2 dual, |sigma| = 1 throughout, gives one arc)
            attempts[name] = f"skipped: {nd} arcs"
            return None
        try:
            r = refine_switch_times(problem, arcs, solver_options=solver_options)
        except (SolverError, InputError) as exc:
            try:
                r = refine_switch_times(problem, arcs,
                                        solver_options={**ADAPTIVE_MU,
                                                        **(solver_options or {})})
            except (SolverError, InputError) as exc2:
                attempts[name] = f"failed: {exc}; with adaptive mu: {exc2}"
                return None
        cert = certify(problem, r.arcs, r.nu, cells=cells, width_tol=wtol)
        attempts[name] = {"fuel": cert.upper.fuel, "lower": cert.lower.certified,
                          "width": cert.width, "certified": cert.certified,
                          "reason": cert.reason}
        c = Candidate(name, r, cert)
        cands.append(c)
        return c

    new = [c for c in (attempt(n_, a) for n_, a in seeds) if c is not None]
    refined = None
    if not any(c.certificate.valid and c.certificate.width <= SEARCH_WIDTH for c in cands):
        # no structure certified tightly: a degenerate optimum (symmetric actuators
        # trading fuel, singular arcs, pulses the grid cannot split) has none to find;
        # the LP on refined partitions needs no structure
        refined = _refined_candidate(problem, lp_result, cells, wtol, attempts)
        if refined is not None:
            cands.append(refined)
    done = refined is not None and refined.certificate.certified
    if done:
        # the structure the minimum principle gives at the refined LP's multiplier (an
        # accurate one: the interval is certified); where the optimum has isolated
        # switches it is that structure, and its refinement closes the interval to
        # rounding, else it fails or stays wider and the refined LP is kept
        n_ = REFINED + ">costate"
        attempt(n_, arcs_from_costate(problem, refined.solution.nu, cells))
    if not new and not done:
        # IPOPT can end short of its tolerance on a nearly degenerate structure (App. B.2
        # close to gamma); the enriched structure starts it elsewhere
        new = [c for c in (attempt(n_ + "+enriched", enrich(a, T, h)) for n_, a in seeds)
               if c is not None]
    # a refined LP certified without a structure leaves no structure to search for
    for _ in range(0 if done else max(int(rounds), 0)):
        if any(c.certificate.valid and c.certificate.width <= SEARCH_WIDTH for c in cands):
            break
        nxt = []
        # the most promising new candidate only (valid first, then least upper bound):
        # at most 2 + 2 rounds refinements (8) when nothing certifies
        for c in sorted(new, key=lambda c: (not c.certificate.valid,
                                            c.certificate.upper.fuel))[:1]:
            for n_, a in ((c.source + ">costate",
                           arcs_from_costate(problem, c.solution.nu, cells)),
                          (c.source + "+enriched", enrich(c.solution.arcs, T, h))):
                if n_ not in attempts:
                    d = attempt(n_, a)
                    if d is not None:
                        nxt.append(d)
        if not nxt:
            break
        new = nxt
    if not cands:
        raise SolverError("switch-time refinement failed for every arc structure: "
                          + "; ".join(f"{k}: {v}" for k, v in attempts.items()))

    def key(c):
        return c.certificate.upper.fuel

    pool = ([c for c in cands if c.certificate.certified]
            or [c for c in cands if c.certificate.valid] or cands)
    best = min(pool, key=key)
    for c in pool:   # ties: fewer switches
        if (abs(key(c) - key(best)) <= FUEL_TIE * abs(key(best))
                and _switch_count(c.solution.arcs) < _switch_count(best.solution.arcs)):
            best = c
    cert = best.certificate
    reason = cert.reason
    if cert.valid:
        top = max(cands, key=lambda c: c.certificate.lower.certified)
        excess = top.certificate.lower.certified - cert.upper.fuel
        allow = max(rounding_margin(top.certificate.lower, cert.upper.fuel),
                    rounding_margin(cert.lower, cert.upper.fuel))
        if excess > allow:
            lo = top.certificate.lower.certified
            reason = (f"negative interval: the lower bound {lo:.17g} of structure "
                      f"{top.source!r} is above the upper bound {cert.upper.fuel:.17g} "
                      f"of {best.source!r}")
    certified = not reason
    if require and not certified:
        raise SolverError(f"minimum fuel not certified ({best.source} structure): {reason}")
    return CertifiedOptimum(solution=best.solution, certificate=cert, lower=cert.lower,
                            upper=float(cert.upper.fuel), gap=float(cert.width),
                            certified=certified, reason=reason, source=best.source,
                            attempts=attempts, candidates=cands)
