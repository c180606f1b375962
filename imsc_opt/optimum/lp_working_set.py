"""The large condensed minimum-fuel LP solved on its working set (the steps near a switch).

The condensed LP of :mod:`imsc_opt.optimum.lp` has ``n`` rows and ``2 K m`` columns
``+-g_ki`` (``g_ki`` column ``k m + i`` of ``G``, i.e. column ``i`` of
``Ad^(K-1-k) Bd``).  HiGHS' dual simplex needs ~130-180 iterations whatever ``K``, but
each costs ``O(K m)``: 1.0-1.7 s at ``K = 20000`` (6 modes, 6 actuators).  At an optimum
with multiplier ``nu``, the reduced costs of ``u+_ki`` and ``u-_ki`` are
``h w_i + s_ki`` and ``h w_i - s_ki`` with ``s_ki = g_ki^T nu = -h sigma_ki``: every step
whose switching function clears ``+-w_i`` is at a bound (``u = 0`` where
``|sigma| < w``, ``u = +-M`` where ``+-sigma > w``), and only the few steps next to a
switch are not decided by ``nu``.  So:

1. the same problem on a coarse grid (:data:`COARSE_COLUMNS` columns) gives ``nu0``;
2. every step with ``| |s_ki(nu0)| - h w_i | > WARM_MARGIN h w_i`` is predicted at the
   bound ``nu0`` says, the others form the working set ``W``;
3. the LP restricted to ``W`` (the predicted steps moved to the right-hand side, the same
   ``n`` rows) is solved by HiGHS: ``z_W`` and the row duals ``nu``;
4. the full LP's optimality conditions are checked on every column: the predicted steps'
   reduced costs under ``nu`` must have the sign of their bound (``>= -tol`` at the
   lower, ``<= tol`` at the upper, ``tol`` the HiGHS dual feasibility tolerance); the
   columns of ``W`` are HiGHS' own.  A predicted step that fails joins ``W`` and step 3
   runs again; an infeasible restricted LP (too many steps predicted at a bound) widens
   the margin by :data:`WIDEN` (at most :data:`WARM_ROUNDS` restricted solves).

A pair passing step 4 is primal feasible (the restricted LP's rows are the full rows),
dual feasible and complementary on every column of the full LP, to the tolerances HiGHS
itself certifies: an optimal primal-dual pair of the same LP, same value, not an
approximation; only the route differs.  When the coarse or a restricted LP is not
optimal (e.g. infeasible near the minimum time, or the rounds run out) ``None`` is
returned and the caller solves the full LP from HiGHS' own start, which decides.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.optimum.fuel_problem import FuelProblem
from imsc_opt.transcribe.blocked import matmul_rows

__all__ = ["WARM_MIN_COLUMNS", "COARSE_COLUMNS", "WARM_MARGIN", "WARM_ROUNDS", "WIDEN",
           "coarse_steps", "solve_working_set", "solve_on_working_set"]

#: LP columns (``2 K m``) above which :func:`solve_working_set` is used (measured 3-5x
#: faster at ``K = 20000``, 6 x 6; no gain at ``K = 2000``, 24,000 columns)
WARM_MIN_COLUMNS = 20_000
#: columns of the coarse LP (``K0 = COARSE_COLUMNS // (2 m)``, 1000 steps for 6 inputs)
COARSE_COLUMNS = 12_000
#: ... or ``K / COARSE_FACTOR`` steps where that is more (many inputs: at 60 inputs
#: ``COARSE_COLUMNS`` is 100 steps, too coarse a grid for its multiplier to predict the
#: bounds of a 3,200-step LP)
COARSE_FACTOR = 4
#: relative margin ``| |sigma| - w | / w`` under the coarse multiplier within which a
#: step is left to the restricted LP (the coarse margins are off by ~1e-3 on the Ch. VI
#: case at ``K0 = 1000``)
WARM_MARGIN = 0.02
#: restricted solves before giving up to the full LP
WARM_ROUNDS = 12
#: at least this many columns, or as many as the working set has, are freed per round
#: (the most violated predictions; :func:`solve_on_working_set`)
GROW_MIN = 1000
#: factor on the margin after an infeasible restricted LP
WIDEN = 4.0


def coarse_steps(K: int, m: int) -> int | None:
    """Steps of the coarse LP for the ``K``-step one, or None when the ``K``-step LP is
    small enough (``2 K m <= WARM_MIN_COLUMNS``) to solve directly or the coarse grid
    would be no coarser.  The coarse LP is itself solved on its working set where it is
    large (:func:`solve_working_set`): a ladder of grids ``COARSE_FACTOR`` apart."""
    if 2 * K * m <= WARM_MIN_COLUMNS:
        return None
    K0 = max(1, COARSE_COLUMNS // (2 * m), K // COARSE_FACTOR)
    return K0 if K0 < K else None


def solve_working_set(problem: FuelProblem, K: int, options: dict):
    """Condensed ``K``-step LP by HiGHS on its working set (module docstring).

    Parameters
    ----------
    problem : FuelProblem
    K : int
        Steps.
    options : dict
        HiGHS options (:data:`~imsc_opt.optimum.lp.HIGHS_DEFAULTS` updated); the
        check of step 4 uses their ``dual_feasibility_tolerance``.

    Returns
    -------
    tuple or None
        ``(raw, Ad, Bd, h, s)``: ``raw`` the solver answer in the full LP's variables
        (``z = [u+, u-]``, ``y = nu``, ``iterations`` and ``solver_time`` summed over the
        coarse and restricted solves), the step's maps, and ``s = G^T nu`` (shape
        ``(K m,)``).  None when :func:`coarse_steps` is None or the route fails.
    """
    from imsc_opt.optimum.lp_model import _build, _solve_highspy, condensed_columns

    m = problem.m
    K0 = coarse_steps(K, m)
    if K0 is None:
        return None
    d = problem.target - problem.free_response()      # the same for every grid
    coarse = solve_working_set(problem, K0, options)  # itself on its working set
    if coarse is not None:
        raw = coarse[0]
    else:
        raw = _solve_highspy(_build(problem, K0, "condensed", d), options)
    if not raw.ok:
        return None
    iters, stime = raw.iterations or 0, raw.solver_time or 0.0
    Ad, Bd, h = problem.discretize(K)
    Gt = condensed_columns(Ad, Bd, K)                 # row k m + i: g_ki
    out = solve_on_working_set(Gt, np.tile(h * problem.weights, K),
                               np.tile(problem.bounds, K), d, raw.y, options)
    if out is None:
        return None
    full, s = out
    full.iterations = (full.iterations or 0) + iters
    full.solver_time = (full.solver_time or 0.0) + stime
    return full, Ad, Bd, h, s


def solve_on_working_set(Gt: np.ndarray, cost: np.ndarray, cap: np.ndarray,
                         d: np.ndarray, nu0: np.ndarray, options: dict):
    """Steps 2-4 of the module docstring for any LP of this shape.

    ``min sum_k cost_k |u_k|`` s.t. ``sum_k g_k u_k = d``, ``|u_k| <= cap_k`` (rows
    ``g_k`` of ``Gt``), with the multiplier ``nu0`` predicting the columns at a bound
    (``u_k = 0`` where ``|g_k . nu0| < cost_k``, else ``-cap_k sign(g_k . nu0)``).

    Returns
    -------
    tuple or None
        ``(raw, s)``: the answer in the full LP's variables ``z = [u+, u-]`` (``y = nu``,
        iterations and solver time summed over the restricted solves) and
        ``s = Gt nu``; None when a restricted LP is not optimal or the rounds run out.
    """
    from imsc_opt.optimum.lp_model import _LP, _columns_csc, _Raw, _solve_highspy

    N, n = Gt.shape
    hw, Mv = cost, cap
    tol = float(options.get("dual_feasibility_tolerance", 1e-7))
    iters, stime = 0, 0.0
    s0 = matmul_rows(Gt, nu0)
    level = np.where(np.abs(s0) < hw, 0.0, -np.sign(s0))   # predicted u / M
    margin = WARM_MARGIN
    free = np.abs(np.abs(s0) - hw) <= margin * hw
    for _ in range(WARM_ROUNDS):
        W = np.flatnonzero(free)
        u_fixed = np.where(free, 0.0, level * Mv)
        cols = np.empty((2 * W.size, n))
        np.take(Gt, W, axis=0, out=cols[:W.size])
        np.negative(cols[:W.size], out=cols[W.size:])
        red = _LP(c=np.concatenate([hw[W], hw[W]]), Aeq=_columns_csc(cols),
                  beq=d - Gt.T @ u_fixed, lb=np.zeros(2 * W.size),
                  ub=np.concatenate([Mv[W], Mv[W]]), u_offset=0, term_rows=slice(0, n),
                  Ad=None, Bd=None, h=float("nan"))
        raw = _solve_highspy(red, options)
        iters += raw.iterations or 0
        stime += raw.solver_time or 0.0
        if raw.infeasible or (not raw.ok and W.size == 0):
            # too many steps predicted at a bound to reach the target: widen the margin
            margin *= WIDEN
            free |= np.abs(np.abs(s0) - hw) <= margin * hw
            continue
        if not raw.ok:
            return None
        s = matmul_rows(Gt, raw.y)
        # reduced costs of the predicted steps: u = 0 needs |s| - h w <= tol (both
        # columns at the lower bound), u = +M needs h w + s <= tol, u = -M h w - s <= tol
        viol = np.where(free, -np.inf, np.where(level == 0, np.abs(s) - hw, hw + level * s))
        bad = viol > tol
        if not bad.any():
            z = np.zeros(2 * N)
            z[:N] = np.maximum(u_fixed, 0.0)
            z[N:] = np.maximum(-u_fixed, 0.0)
            z[W] = raw.z[:W.size]
            z[N + W] = raw.z[W.size:]
            objective = raw.objective + float(hw @ np.abs(u_fixed))
            return _Raw(True, False, raw.status, z, raw.y, objective, stime, iters), s
        cap_new = max(W.size, GROW_MIN)
        if bad.sum() > cap_new:
            # a column generation step: free only the most violated predictions (a
            # multiplier far from the full LP's wrongs most of them at once: freeing all
            # makes the restricted LP the full one)
            bad = np.zeros_like(bad)
            bad[np.argpartition(viol, -cap_new)[-cap_new:]] = True
        free |= bad
    return None
