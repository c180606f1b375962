"""Minimum fuel over zero-order-hold controls as a linear program (cvxpy / HiGHS).

For a :class:`~imsc_opt.optimum.fuel_problem.FuelProblem`, restrict the control to
``u(t) = u_k`` on ``[k h, (k+1) h)``, ``h = T / K``; with the exact ZOH maps
(:func:`~imsc_opt.transcribe.discretize.zoh`) the terminal state is exact, and

    minimise   sum_k sum_i h w_i |u_ki|
    s.t.       |u_ki| <= M_i,   x_K = x_T

is the continuous problem restricted to piecewise-constant controls: its value is an
**upper bound** of the continuous optimum ``J*``.  The gap is ``O(h^2)`` where the optimal
switching functions cross ``+-w_i`` transversally.  By LP duality the discrete value is
the maximum of the continuous dual function in which each step's ``(|sigma| - w)_+`` is
taken of the step **average** of ``sigma`` (Jensen: never above the continuous term);
the two agree on every step without a switch, and on a step holding a switch at
``t_k + theta h`` (``sigma`` locally linear) they differ by
``M |sigma'| h^2 min(theta, 1-theta)^2 / 2``.  So

    sum_s M |sigma'(t_s)| h^2 min(theta_s, 1-theta_s)^2 / 2  <=  J_h - J*
                                                          <=  sum_s M |sigma'(t_s)| h^2 / 8

to leading order: order 2, with a constant that oscillates with the switches' positions
in the grid (zero when every switch falls on a grid point).  Where the discrete
multiplier can move each switch of ``sigma`` to the middle of its partial step
independently (the double integrator: two switches, two multipliers) the value is
sharp, ``J_h - J* = sum_s M |sigma'(t_s)| h^2 theta_s (1 - theta_s) / 2 + o(h^2)``
(measured in the tests to 1 %).  Rounding the switch times to the grid (bang-off-bang
without partial steps) would cost ``O(h)``; the LP avoids that by the intermediate level
it takes on each step that straddles a switch.

Formulations (split ``u = u+ - u-``, ``0 <= u+-, <= M``: an LP with box bounds on the
variables, no ``|.|`` rows; cvxpy's own reduction of ``abs`` adds an epigraph variable and
``4 K m`` inequality rows, measured 40x slower with the same HiGHS at ``K = 2000``):

* ``"condensed"``: ``G u = d`` with ``G = [Ad^(K-1) Bd, ..., Ad Bd, Bd]`` (``n`` rows,
  ``2 K m`` dense columns; ``G`` built by doubling straight into the LP's column data,
  ``log2 K`` matrix products, :func:`condensed_columns`) and ``d = x_T - expm(A T) x0``.
* ``"sparse"``: the states ``x_1..x_K`` are variables and the recursion
  ``x_{k+1} = Ad x_k + Bd u_k`` is ``K n`` sparse equality rows, plus ``x_K = x_T``.

Which wins (measured in ``benchmarks/bench_lp.py``, 6 modes / 6 actuators): condensed, by
far, for every solver here: HiGHS' dual simplex on ``n = 12`` rows takes ~130-180
iterations whatever ``K`` (0.07 s at ``K = 2000``, 1-1.7 s at ``K = 20000``: each
iteration prices every column), while on the sparse form it needs ~``K n`` iterations
(16 s at ``K = 2000``); Clarabel's interior point takes 0.8 s (condensed) and 1.3 s
(sparse) at ``K = 2000``.  Above :data:`~imsc_opt.optimum.lp_working_set.WARM_MIN_COLUMNS`
columns the direct HiGHS backend solves the condensed LP on its working set instead
(:mod:`imsc_opt.optimum.lp_working_set`: a coarse grid predicts which steps sit at a
bound, HiGHS solves the LP of the few steps near a switch, and the optimality conditions
of the whole LP are checked on every column; the same optimum, ~0.4 s at ``K = 20000``,
``benchmarks/bench_lp_large.py``).  The sparse form is the
better conditioned one when ``expm(A T)`` grows by many orders of magnitude (unstable
modes), because the condensed columns then span that range: ``formulation="auto"`` picks
sparse only when ``exp(T max Re eig(A)) > 1e6`` (never for undamped modes).

Solvers: ``"HIGHS"`` through ``highspy`` directly (``backend="highspy"``: the LP is passed
in standard form with column bounds, presolve off -- measured 3x faster on the condensed
LP -- no modelling layer), or any cvxpy solver (``backend="cvxpy"``: one stacked variable
with bounds and one sparse matrix equality, so canonicalisation stays cheap):
``"CLARABEL"``, ``"HIGHS"``, ``"ECOS"``, ``"SCS"``, ...  ``solver="auto"`` is HiGHS
(direct) when ``highspy`` imports, else Clarabel through cvxpy: Clarabel, the project's
default conic solver, is 10x (K = 2000) to 40x (K = 20000) slower on this LP.

Dual sign conventions (checked by the tests on the double integrator, where the costate
``p_2`` is linear with known slope): cvxpy's equality dual ``y`` enters its Lagrangian as
``f + y^T (A z - b)``, which is this package's ``nu``; HiGHS' ``row_dual`` ``y_h`` has
reduced costs ``c - A^T y_h`` (Lagrangian ``f - y_h^T (A z - b)``), so ``nu = -y_h``.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError, SolverError
from imsc_opt.optimum.costate import discrete_switching_function
from imsc_opt.optimum.fuel_problem import FuelProblem, InfeasibleHorizonError, _steps
from imsc_opt.optimum.lp_model import (  # noqa: F401  (public names kept here)
    _LP,
    _build,
    _columns_csc,
    _new_highs,
    _Raw,
    _solve_highspy,
    condensed_columns,
    condensed_matrix,
)
from imsc_opt.transcribe.discretize import zoh_states

__all__ = ["FuelLPResult", "solve_fuel_lp", "condensed_matrix", "condensed_columns",
           "minimum_time_lp",
           "lp_arcs", "lp_solvers", "HIGHS_DEFAULTS", "CVXPY_DEFAULTS"]

#: HiGHS options of the direct backend (presolve off: measured 3x faster on the
#: condensed LP; feasibility tolerances tightened from 1e-7 so the terminal residual and
#: the duals are good to ~1e-9 relative)
HIGHS_DEFAULTS = {"presolve": "off", "primal_feasibility_tolerance": 1e-9,
                  "dual_feasibility_tolerance": 1e-9}
#: per-solver options of the cvxpy backend (tightened: the LP value is compared with
#: closed forms at its O(h^2) discretisation error, far below the defaults' 1e-6..1e-4)
CVXPY_DEFAULTS = {
    "CLARABEL": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    "ECOS": {"abstol": 1e-10, "reltol": 1e-10, "feastol": 1e-10, "max_iters": 500},
    "SCS": {"eps_abs": 1e-9, "eps_rel": 1e-9, "max_iters": 200_000},
    "HIGHS": dict(HIGHS_DEFAULTS),
}
#: terminal residual (relative to :meth:`FuelProblem.state_scale`) above which a solution
#: is refused as inaccurate: 1e3 times the tightest solver feasibility tolerance above
#: (row scaling and the condensed columns' size ~h spread the absolute residual)
RESIDUAL_TOL = 1e-6


@dataclass(frozen=True)
class FuelLPResult:
    """Solution of the minimum-fuel LP.

    Attributes
    ----------
    fuel : float
        ``sum_k h sum_i w_i |u_ki|`` of the returned control (an upper bound of the
        continuous optimum, for the control's own terminal residual).
    objective : float
        The solver's optimal value.
    u : ndarray, shape (K, m)
        Control on step ``k``, ``[t_k, t_k+1)``.
    x : ndarray, shape (K+1, n)
        States at the grid points, propagated from ``u`` by the exact ZOH recursion.
    t : ndarray, shape (K+1,)
        Grid ``k h``.
    h : float
        Step (s).
    K : int
        Number of steps.
    nu : ndarray, shape (n,)
        Terminal multiplier (``p(T)``, package convention: Lagrangian
        ``J + nu^T (x(T) - x_T)``), converted from the solver's dual.
    sigma : ndarray, shape (K, m)
        Discrete switching function ``-G_k^T nu / h`` (step averages of
        ``sigma_i(t) = -b_i^T p(t)``).
    terminal_residual : float
        ``max |x_K - x_T|`` of the propagated control, relative to the problem's state
        scale.
    status : str
        The solver's own status (``"optimal"`` for cvxpy, ``"Optimal"`` for HiGHS).
    solver : str
        Solver name.
    backend : str
        ``"highspy"`` or ``"cvxpy"``.
    formulation : str
        ``"condensed"`` or ``"sparse"``.
    solve_time : float
        Wall time of the whole call (building and solving), s.
    solver_time : float or None
        The solver's own time, s (cvxpy ``solver_stats.solve_time``, HiGHS run time;
        summed over the coarse and restricted LPs on the working-set route).
    iterations : int or None
        Solver iterations (simplex or interior-point) where reported (summed likewise).
    """

    fuel: float
    objective: float
    u: np.ndarray
    x: np.ndarray
    t: np.ndarray
    h: float
    K: int
    nu: np.ndarray
    sigma: np.ndarray
    terminal_residual: float
    status: str
    solver: str
    backend: str
    formulation: str
    solve_time: float
    solver_time: float | None
    iterations: int | None

    def arcs(self, bounds, tol: float = 1e-6) -> list[list[tuple[float, float, float]]]:
        """Arc structure of the control (:func:`lp_arcs`)."""
        return lp_arcs(self.u, self.h, bounds, tol)


def _auto_formulation(problem: FuelProblem) -> str:
    growth = float(np.max(np.linalg.eigvals(problem.A).real)) * problem.T
    return "sparse" if growth > np.log(1e6) else "condensed"


# --------------------------------------------------------------------------- solving
def lp_solvers() -> list[str]:
    """Solver names :func:`solve_fuel_lp` accepts here (cvxpy's installed solvers; HiGHS
    also directly when ``highspy`` imports)."""
    import cvxpy as cp

    return list(cp.installed_solvers())


def _highspy_available() -> bool:
    try:
        import highspy  # noqa: F401
    except ImportError:
        return False
    return True


def _solve_cvxpy(lp: _LP, solver: str, options: dict) -> _Raw:
    import cvxpy as cp

    z = cp.Variable(lp.c.size, bounds=[lp.lb, lp.ub])
    con = lp.Aeq @ z == lp.beq
    prob = cp.Problem(cp.Minimize(lp.c @ z), [con])
    try:
        with warnings.catch_warnings():
            # cvxpy warns on inaccurate solutions; the status check below raises instead
            warnings.simplefilter("ignore", UserWarning)
            prob.solve(solver=solver, **options)
    except cp.error.SolverError as exc:
        raise SolverError(f"cvxpy/{solver} failed: {exc}") from exc
    stats = prob.solver_stats
    iters = getattr(stats, "num_iters", None)
    if prob.status == cp.OPTIMAL:
        return _Raw(True, False, prob.status, np.asarray(z.value),
                    np.asarray(con.dual_value).reshape(-1), float(prob.value),
                    getattr(stats, "solve_time", None), iters)
    return _Raw(False, prob.status == cp.INFEASIBLE, str(prob.status), None, None,
                float("nan"), getattr(stats, "solve_time", None), iters)


def _resolve_solver(solver: str, backend: str) -> tuple[str, str]:
    import cvxpy as cp

    name = "AUTO" if solver is None else str(solver).upper()
    if name == "AUTO":
        name = "HIGHS" if _highspy_available() else "CLARABEL"
    back = str(backend).lower()
    if back == "auto":
        back = "highspy" if name == "HIGHS" and _highspy_available() else "cvxpy"
    if back == "highspy":
        if name != "HIGHS":
            raise InputError("backend", "'cvxpy' for a solver other than HIGHS", backend)
        if not _highspy_available():
            raise SolverError("HiGHS (highspy) is not installed; installed cvxpy "
                              f"solvers: {', '.join(cp.installed_solvers())}")
    elif back == "cvxpy":
        installed = cp.installed_solvers()
        if name not in installed:
            raise SolverError(f"cvxpy solver {name!r} is not installed; installed "
                              f"solvers: {', '.join(installed)}")
    else:
        raise InputError("backend", "'auto', 'highspy' or 'cvxpy'", backend)
    return name, back


def _highs_options(solver_options: dict | None) -> dict:
    opts = dict(HIGHS_DEFAULTS)
    opts.update(solver_options or {})
    return opts


def _run(lp: _LP, name: str, back: str, solver_options: dict | None) -> _Raw:
    if back == "highspy":
        return _solve_highspy(lp, _highs_options(solver_options))
    opts = dict(CVXPY_DEFAULTS.get(name, {}))
    opts.update(solver_options or {})
    return _solve_cvxpy(lp, name, opts)


def solve_fuel_lp(problem: FuelProblem, K: int, *, solver: str = "auto",
                  backend: str = "auto", formulation: str = "auto",
                  solver_options: dict | None = None, minimum_time: bool = True,
                  residual_tol: float = RESIDUAL_TOL) -> FuelLPResult:
    """Minimum fuel over ZOH controls on ``K`` steps (module docstring).

    Parameters
    ----------
    problem : FuelProblem
    K : int
        Number of steps, ``h = T / K``.
    solver : str, default "auto"
        ``"HIGHS"``, ``"CLARABEL"``, ``"ECOS"``, ``"SCS"`` or another installed cvxpy LP
        solver; ``"auto"``: HiGHS when ``highspy`` imports, else Clarabel.
    backend : {"auto", "highspy", "cvxpy"}
        ``"highspy"`` (HiGHS only) passes the standard-form LP to HiGHS directly (a
        large condensed LP on its working set,
        :func:`~imsc_opt.optimum.lp_working_set.solve_working_set`); ``"cvxpy"``
        goes through cvxpy; ``"auto"``: highspy for HiGHS, cvxpy otherwise.
    formulation : {"auto", "condensed", "sparse"}
        See the module docstring; ``"auto"`` is condensed unless the free response grows
        by more than 1e6 over the horizon.
    solver_options : dict, optional
        Solver options; they update :data:`HIGHS_DEFAULTS` / :data:`CVXPY_DEFAULTS`.
    minimum_time : bool, default True
        On an infeasible horizon, estimate the minimum time (:func:`minimum_time_lp` with
        ``min(K, 1000)`` steps and the default solver) and put it in the exception.
    residual_tol : float
        Largest accepted terminal residual of the propagated control, relative to the
        problem's state scale.

    Returns
    -------
    FuelLPResult

    Raises
    ------
    InfeasibleHorizonError
        If the solver proves the LP infeasible (the horizon is below the minimum time on
        this grid); carries ``minimum_time`` when requested.
    SolverError
        If the solver is not installed (listing the installed ones), fails, ends with any
        other status than optimal (including inaccurate ones: the solver's own status is
        in the message), or returns a control whose propagated terminal residual exceeds
        ``residual_tol``.
    InputError
        On bad arguments.
    """
    t0 = time.perf_counter()
    if not isinstance(problem, FuelProblem):
        raise InputError("problem", "a FuelProblem (see fuel_problem())", type(problem))
    K = _steps(K)
    name, back = _resolve_solver(solver, backend)
    form = str(formulation).lower()
    if form == "auto":
        form = _auto_formulation(problem)
    if form not in ("condensed", "sparse"):
        raise InputError("formulation", "'auto', 'condensed' or 'sparse'", formulation)
    from imsc_opt.budget import check_lp
    from imsc_opt.optimum.lp_working_set import coarse_steps, solve_working_set

    m, N = problem.m, K * problem.m
    on_working_set = (back == "highspy" and form == "condensed"
                      and coarse_steps(K, m) is not None)
    # refuse before building the LP (the working set holds G once: a smaller estimate)
    check_lp("K", K, problem.n, m, "working-set" if on_working_set else form)
    warm = None
    if on_working_set:
        # large LPs: HiGHS on the steps near a switch, optimality checked on every column
        warm = solve_working_set(problem, K, _highs_options(solver_options))
        if warm is None:
            check_lp("K", K, problem.n, m, form)   # the full LP it falls back to
    if warm is not None:
        raw, Ad, Bd, h, s = warm
        zu, nu = raw.z, raw.y.copy()
    else:
        lp = _build(problem, K, form)
        Ad, Bd, h = lp.Ad, lp.Bd, lp.h
        raw = _run(lp, name, back, solver_options)
        if raw.infeasible:
            tmin = None
            if minimum_time:
                # bisection with the default solver (HiGHS' simplex where installed: an
                # interior-point method ends "infeasible_inaccurate" near the boundary)
                # on at most 1000 steps (~25 LPs; still an upper estimate of T_min)
                tmin = minimum_time_lp(problem, min(K, 1000))
            raise InfeasibleHorizonError(problem.T, raw.status, name, tmin)
        if not raw.ok:
            raise SolverError(f"{back}/{name} ended with status {raw.status!r} (not "
                              "optimal); no solution returned")
        zu = raw.z[lp.u_offset:lp.u_offset + 2 * N]
        nu = raw.y[lp.term_rows].copy()
        s = None
    u = (zu[:N] - zu[N:]).reshape(K, m)
    # clip solver round-off beyond the bounds (at most the feasibility tolerance)
    u = np.clip(u, -problem.bounds, problem.bounds)
    x = zoh_states(Ad, Bd, problem.x0, u)
    resid = float(np.abs(x[-1] - problem.target).max() / problem.state_scale())
    if not resid <= residual_tol:
        raise SolverError(f"{back}/{name} reported {raw.status!r} but the propagated "
                          f"control misses the target by {resid:.2e} (relative; accepted "
                          f"<= {residual_tol:.0e}): inaccurate, no solution returned")
    # sigma = -G^T nu / h: from the working set's own G^T nu where it was computed
    sigma = (discrete_switching_function(Ad, Bd, h, K, nu) if s is None
             else -s.reshape(K, m) / h)
    fuel = float(h * np.sum(np.abs(u) * problem.weights))
    return FuelLPResult(fuel=fuel, objective=raw.objective, u=u, x=x,
                        t=h * np.arange(K + 1), h=h, K=K, nu=nu, sigma=sigma,
                        terminal_residual=resid, status=raw.status, solver=name,
                        backend=back, formulation=form,
                        solve_time=time.perf_counter() - t0, solver_time=raw.solver_time,
                        iterations=raw.iterations)


def minimum_time_lp(problem: FuelProblem, K: int = 200, *, rtol: float = 1e-6,
                    solver: str = "auto", backend: str = "auto",
                    solver_options: dict | None = None, max_doublings: int = 40) -> float:
    """**Numerical** minimum time: the least ``T`` for which the ``K``-step LP is feasible.

    Bisection on LP feasibility (the step ``h = T / K`` changes with ``T``).  Because
    piecewise-constant controls are a subset, the result is an upper estimate of the
    continuous minimum time that converges to it as ``K`` grows; it is not a closed form.

    Parameters
    ----------
    problem : FuelProblem
        Its ``T`` is the first trial horizon.
    K : int
        Steps of every trial LP.
    rtol : float
        Relative width of the final bracket.
    solver, backend, solver_options
        As in :func:`solve_fuel_lp`.  The default (HiGHS' dual simplex where installed)
        decides feasibility at a vertex; interior-point solvers tend to end
        ``"infeasible_inaccurate"`` next to the boundary, which is refused.
    max_doublings : int
        Give up (InputError: target unreachable) after doubling ``T`` this many times.

    Returns
    -------
    float
        The upper end of the final bracket (a feasible horizon).

    Raises
    ------
    InputError
        If no feasible horizon is found (the target cannot be reached).
    SolverError
        If a trial LP ends neither optimal nor infeasible.
    """
    K = _steps(K)
    name, back = _resolve_solver(solver, backend)

    def feasible(T: float) -> bool:
        lp = _build(problem.with_horizon(T), K, _auto_formulation(problem.with_horizon(T)))
        raw = _run(lp, name, back, solver_options)
        if raw.ok:
            return True
        if raw.infeasible:
            return False
        raise SolverError(f"{back}/{name} ended with status {raw.status!r} while "
                          f"testing feasibility of T = {T:.6g}")

    lo, hi = 0.0, problem.T
    for _ in range(max_doublings):
        if feasible(hi):
            break
        lo, hi = hi, 2.0 * hi
    else:
        raise InputError("problem", "a target reachable in finite time (no feasible "
                         f"horizon up to {hi:.3g} s)")
    while hi - lo > rtol * hi:
        mid = 0.5 * (lo + hi)
        if feasible(mid):
            hi = mid
        else:
            lo = mid
    return hi


# --------------------------------------------------------------------------- arcs
def lp_arcs(u, h: float, bounds, tol: float = 1e-6) -> list[list[tuple[float, float, float]]]:
    """Arc structure of a ZOH control: per input, contiguous ``(start, end, level)``.

    Steps are classified as off (``|u| <= tol M``), at the bound (``|u| >= (1 - tol) M``)
    or partial.  A partial step becomes the boundary of the arcs it joins, splitting the
    step so its integral is kept: between an arc at level ``P`` and one at ``Q != P`` (one
    of them may be 0), the step is ``P`` for a fraction ``a = (u - Q) / (P - Q)`` then
    ``Q``; a partial step with no matching neighbour becomes a pulse ``M sign(u)`` of
    duration ``|u| h / M`` centred in the step.  Equal neighbours are merged.  The levels
    are ``{-M_i, 0, +M_i}`` (any plan's levels: the same shape as ``Plan`` arcs, as plain
    tuples).

    Parameters
    ----------
    u : array_like, shape (K, m)
    h : float
        Step (s).
    bounds : array_like, shape (m,)
        ``M_i``.
    tol : float
        Relative classification tolerance (a solver's feasibility tolerance).

    Returns
    -------
    list of list of (float, float, float)
        Covering ``[0, K h]``, zero-level arcs included.
    """
    u = np.asarray(u, dtype=float)
    if u.ndim == 1:
        u = u.reshape(-1, 1)
    K, m = u.shape
    M = np.broadcast_to(np.asarray(bounds, dtype=float), (m,))
    return [_input_arcs(u[:, i], h, float(M[i]), tol) for i in range(m)]


def _input_arcs(ui: np.ndarray, h: float, Mi: float, tol: float) -> list:
    """:func:`lp_arcs` of one input: three piece slots per step (a step at a level, or
    the two or three pieces of a partial step), pieces of zero duration dropped, equal
    neighbours merged, the times accumulated piece by piece (``np.cumsum``: the same
    sums as adding the pieces in order)."""
    K = ui.size
    v = ui / Mi
    partial = ~((np.abs(v) <= tol) | (np.abs(v) >= 1 - tol))
    lev = np.where(np.abs(v) <= tol, 0.0, np.sign(v)) * Mi     # levels of the full steps
    dur = np.zeros((K, 3))
    lvl = np.zeros((K, 3))
    dur[:, 0] = h
    lvl[:, 0] = lev
    # the next full step's level after each step (0 after the last)
    idx = np.where(~partial, np.arange(K), K)
    nxt_full = np.minimum.accumulate(idx[::-1])[::-1]         # first full step >= k
    nxt_lev = np.append(lev, 0.0)[np.append(nxt_full[1:], K)]
    last = 0.0                  # level of the last piece before the step
    for k in np.flatnonzero(partial):
        P = last if k == 0 or partial[k - 1] else float(lev[k - 1])
        Q = float(nxt_lev[k])
        uk = float(ui[k])
        if P != Q and min(P, Q) <= uk <= max(P, Q):
            a = (uk - Q) / (P - Q)
            dur[k] = (a * h, (1 - a) * h, 0.0)
            lvl[k] = (P, Q, 0.0)
            last = Q
        else:
            d = abs(uk) / Mi * h
            dur[k] = (0.5 * (h - d), d, 0.5 * (h - d))
            lvl[k] = (0.0, float(np.sign(uk) * Mi), 0.0)
            last = 0.0
    keep = dur.ravel() > 0
    d, lv = dur.ravel()[keep], lvl.ravel()[keep]
    if d.size == 0:
        return []
    ends = np.cumsum(d)
    first = np.flatnonzero(np.r_[True, lv[1:] != lv[:-1]])     # first piece of each arc
    starts = np.r_[0.0, ends[:-1]][first]
    stops = ends[np.r_[first[1:] - 1, d.size - 1]]
    stops[-1] = K * h
    return [(float(a), float(b), float(c)) for a, b, c in zip(starts, stops, lv[first])]
