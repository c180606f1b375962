"""Switch-time refinement (:func:`refine_switch_times`): for a given arc structure the arc
durations are the variables and the terminal state is propagated exactly in closed form
(superposition over uncoupled blocks, :mod:`imsc_opt.optimum.nlp`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError, SolverError
from imsc_opt.optimum.fuel_problem import (
    FuelProblem,
    arcs_fuel,
    arcs_terminal_state,
    modal_blocks,
)
from imsc_opt.optimum.lp import lp_arcs
from imsc_opt.optimum.nlp.ipopt import (
    IPOPT_SWITCH_DEFAULTS,
    RESIDUAL_TOL,
    _check_stats,
    _ipopt_options,
)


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
        (:func:`~imsc_opt.optimum.fuel_problem.arcs_terminal_state`: matrix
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


#: Largest structure (arc durations, all inputs) whose switch-time NLP is built: CasADi's
#: ``nlpsol`` on the SX graph took 0.57 s at 300 durations, 3.9 s at 600 and 39 s at
#: 1,200 (3 modes, measured here), and an atlas point of the free lattice sat over 10
#: minutes and 2.8 GB in it; beyond, :func:`refine_switch_times` refuses (SolverError) and
#: the certified path goes on with its other candidates (the refined LP).
MAX_DURATIONS = 1000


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
    if nd > MAX_DURATIONS:
        raise SolverError(f"{nd} arc durations: above {MAX_DURATIONS} the switch-time NLP "
                          "is not built (CasADi's symbolic derivatives grow as ~nd^3: "
                          "0.6 s at 300, 39 s at 1,200, minutes and GBs beyond)")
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
