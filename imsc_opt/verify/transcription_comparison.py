"""The comparison machinery of the ``transcription.*`` checks: the closed form's costate and
switching function (:func:`plan_sigma`, :func:`sigma_tolerance`), one mode compared with
its LP, NLP refinement and certificate (:func:`compare_mode`, :class:`Comparison`), and
the fixed and per-case sets of modes.  The tolerances and what each comparison measures
are argued in :mod:`imsc_opt.verify.transcription_checks`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from imsc_opt.optimum.certificate import CERT_TOL as _CERT_TOL

#: relative tolerance of fuel and switch times after switch-time refinement (issue 5)
SWITCH_TOL = 1e-8


#: relative width of the certified interval (issue 5; one value for the package)
CERT_TOL = _CERT_TOL


#: allowance over the leading-order h^2 bound of the LP gap (transcription_checks (a)),
#: for cases whose arcs all span two steps or more (the regime of the leading-order analysis): the
#: bound is sharp (a switch mid-step), the 0.5 is room for the O(h^3) remainder
H2_FACTOR = 1.5


#: relative slack for the LP solver's tolerances (HiGHS feasibility 1e-9 on rows scaled
#: to the state, which moves the value by ~1e-9 relative)
LP_SLACK = 1e-8


#: constant of the O(h) switching-function tolerance (:func:`sigma_tolerance`): 2 steps
#: times 1.25 for the slope of ``sigma_h`` against that of ``sigma*``
C_SIGMA = 2.5


#: absolute slack of the switching function for the LP's dual tolerance (HiGHS dual
#: feasibility 1e-9, times the size of the discrete switching function's rows)
SIGMA_ABS = 1e-7


# --------------------------------------------------------------------------- closed form
def plan_nu(plan, T: float) -> np.ndarray:
    """The closed-form costate mapped to the transcription's multiplier ``nu = p(T)``.

    With ``p' = -A^T p`` for ``A = [[0, 1], [-w^2, 0]]``: ``p1 = -p2'``.  Elastic
    ``p2 = P sin(w t + theta)`` gives ``p1 = -P w cos(w t + theta)``; rigid
    ``p2 = eta2 - eta1 t`` gives ``p1 = eta1``.  Evaluated at ``t = T``.
    """
    c = plan.costate
    if plan.omega > 0:
        ph = plan.omega * T + c["theta"]
        return np.array([-c["P"] * plan.omega * np.cos(ph), c["P"] * np.sin(ph)])
    return np.array([c["eta1"], c["eta2"] - c["eta1"] * T])


def plan_sigma(plan, t) -> np.ndarray:
    """Closed-form switching function ``sigma(t) = -p2(t)`` (transcription convention)."""
    t = np.asarray(t, dtype=float)
    c = plan.costate
    if plan.omega > 0:
        return -c["P"] * np.sin(plan.omega * t + c["theta"])
    return -(c["eta2"] - c["eta1"] * t)


def plan_sigma_steps(plan, t) -> np.ndarray:
    """Exact averages of :func:`plan_sigma` over the steps ``[t_k, t_{k+1}]`` of a grid."""
    t = np.asarray(t, dtype=float)
    c = plan.costate
    h = np.diff(t)
    if plan.omega > 0:
        w = plan.omega
        # -(1/h) int P sin(w s + theta) ds, written as a product (no cancellation)
        mid = w * 0.5 * (t[1:] + t[:-1]) + c["theta"]
        return -c["P"] * np.sin(mid) * np.sinc(w * h / (2 * np.pi))
    return plan_sigma(plan, 0.5 * (t[1:] + t[:-1]))


def plan_sigma_slope(plan, t) -> np.ndarray:
    """``|sigma'(t)|`` of the closed form."""
    t = np.asarray(t, dtype=float)
    c = plan.costate
    if plan.omega > 0:
        return np.abs(c["P"] * plan.omega * np.cos(plan.omega * t + c["theta"]))
    return np.full(t.shape, abs(c["eta1"]))


def plan_max_slope(plan, T: float) -> float:
    """``max |sigma'|`` over ``[0, T]`` (``P w`` bounds it for an elastic mode)."""
    if plan.omega > 0:
        return float(plan.costate["P"] * plan.omega)
    return float(abs(plan.costate["eta1"]))


def sigma_tolerance(plan, switches, T: float, h: float) -> float:
    """The O(h) tolerance of the LP's switching function against the closed form's.

    Each switch ``t_s`` of ``sigma*`` has a switch of ``sigma_h`` in the same or the next
    step (the LP's control is the continuous one with the switch steps partial), so
    ``|sigma_h(t_s) - sigma*(t_s)| <= 2 h |sigma'(t_s)| (1 + O(h))``.  Both are members of
    the mode's two-parameter family (``{1, t}`` rigid, ``{sin wt, cos wt}`` elastic), so
    for any two switches ``a, b`` the difference is ``d(t_a) l_a(t) + d(t_b) l_b(t)``
    with the family's interpolation basis ``l_a, l_b``, and
    ``|sigma_h - sigma*| <= 2 h max(|sigma'(t_a)|, |sigma'(t_b)|) Lambda_ab``,
    ``Lambda_ab = max_[0,T] (|l_a| + |l_b|)``.  The best pair (among neighbours and
    next-but-one) is taken, times :data:`C_SIGMA` / 2 for the ``O(h)`` slope difference,
    plus :data:`SIGMA_ABS` for the LP's dual tolerance.  ``Lambda`` is what makes the
    comparison honest near the minimum time (rigid: ``tw - tz -> 0``, the multiplier
    grows like ``1/(tw - tz)``) and for thin strokes (elastic: the two ends of a stroke
    are ``2 beta / w`` apart, ``Lambda ~ 1/sin 2 beta``, but ``|sigma'| ~ w tan beta``
    there, so the product stays ``~ w``).

    Returns NaN where the closed form's multiplier is not determined by its switches
    (fewer than two, or every pair dependent, or a rigid state on ``gamma``: then the dual
    optimum is not unique and the LP may return another one), and :data:`SIGMA_ABS`
    where ``sigma*`` is constant (rigid App. B.2: ``sigma = 1``; the dual is unique
    there, see :func:`plan_is_unique`).
    """
    sw = np.asarray(switches, dtype=float)
    if on_switch_curve(plan):
        # one arc {+-N}: p2 may be -+1 throughout or cross the threshold anywhere after
        # the arc with any slope up to 2 / (T - t1), a family of multipliers
        return float("nan")
    if plan_max_slope(plan, T) == 0.0:
        return SIGMA_ABS
    if sw.size < 2:
        return float("nan")
    w = plan.omega

    def basis(t):
        t = np.asarray(t, dtype=float)
        if w > 0:
            return np.stack([np.sin(w * t), np.cos(w * t)], axis=-1)
        return np.stack([np.ones_like(t), t / T], axis=-1)

    tt = np.linspace(0.0, T, int(max(4001, 40 * w * T)))
    Phi = basis(tt)
    slopes = plan_sigma_slope(plan, sw)
    best = np.inf
    for i in range(sw.size):
        for j in (i + 1, i + 2):
            if j >= sw.size:
                continue
            Mab = basis(sw[[i, j]])
            if np.linalg.cond(Mab) > 1e12:
                continue
            L = Phi @ np.linalg.inv(Mab)
            lam = float(np.max(np.abs(L[:, 0]) + np.abs(L[:, 1])))
            best = min(best, lam * max(slopes[i], slopes[j]))
    if not np.isfinite(best):
        return float("nan")
    return C_SIGMA * h * best + SIGMA_ABS


def step_average(plan, t) -> tuple[np.ndarray, np.ndarray]:
    """The closed-form control averaged over the steps of the grid ``t``, and the terminal
    state it reaches at ``t[-1]`` (exact arc-by-arc propagation of the ZOH control)."""
    from imsc_opt.minfuel.plan import plan_from_zoh

    t = np.asarray(t, dtype=float)
    edges = np.concatenate([[0.0], plan.ends]) if plan.n_arcs else np.zeros(1)
    F = np.concatenate([[0.0], np.cumsum(plan.levels * (plan.ends - plan.starts))])
    cum = np.interp(t, edges, F, right=F[-1]) if plan.n_arcs else np.zeros_like(t)
    h = float(t[1] - t[0])
    ub = np.diff(cum) / h
    ub = np.clip(ub, -plan.bound, plan.bound)
    return ub, plan_from_zoh(plan.omega, plan.x0, h, ub).final_state


def level_changes(arcs, T: float, tol: float = 0.0) -> np.ndarray:
    """Times in ``(0, T)`` where a piecewise-constant control ``(start, end, level)``
    changes level (a control that ends before ``T`` is followed by a coast)."""
    out, prev, t_end = [], None, 0.0
    for a, b, lv in arcs:
        if b - a <= tol:
            continue
        if prev is not None and lv != prev:
            out.append(a)
        prev, t_end = lv, b
    if prev not in (None, 0.0) and t_end < T * (1 - 1e-14):
        out.append(t_end)
    return np.array([s for s in out if 0.0 < s < T])


def on_switch_curve(plan) -> bool:
    """Whether a rigid mode starts on the switch curve ``gamma`` (5.53), to rounding."""
    if plan.omega > 0 or not np.isfinite(plan.bound):
        return False
    x1, x2 = (float(v) for v in plan.x0)
    L = plan.state_scale[0]
    return abs(x1 + x2 * abs(x2) / (2.0 * plan.bound)) <= 1e-12 * L


def plan_is_unique(plan) -> bool:
    """Whether the closed form's optimum is unique: always for an elastic mode (D, the
    fixed-time problem's extremal is unique), for a rigid mode except the coast-first plans
    of R2/R4 with a horizon beyond (5.57), where every non-negative control reaching rest
    costs ``|x2(0)|`` (App. B.2) -- unless the state is on ``gamma`` itself: then the
    control mass ``|x2|`` must have its centroid at ``|x2| / (2 Nhat)``, the earliest
    possible, and only the single arc ``{+-N}`` does that."""
    if plan.omega > 0 or on_switch_curve(plan):
        return True
    return not (plan.costate.get("eta1", 1.0) == 0.0)


# --------------------------------------------------------------------------- comparison
@dataclass
class Comparison:
    """Everything measured for one mode (see the module docstring, (a)-(d)).

    Relative errors are to the closed-form fuel ``J*`` (fuel), to the horizon ``T``
    (switch times), to ``h max|sigma'|`` (switching function: the ratio is the constant
    of the O(h) term).
    """

    label: str
    omega: float
    x0: tuple
    bound: float
    horizon: float
    K: int
    kind: str
    unique: bool
    fuel: float
    minimum_time: float
    terminal_error: float
    # (a)
    lp_fuel: float = float("nan")
    lp_lower: float = float("nan")
    lp_gap: float = float("nan")             # (J_h - J*) / J*
    lp_residual: float = float("nan")        # (U_h - J_h) / J*: fuel of correcting r_h
    lp_bound: float = float("nan")           # (J(u_bar) + nu_h^T dx - J*) / J*
    h2_bound: float = float("nan")           # sum M |sigma'| h^2 / 8 / J*
    min_arc_steps: float = float("nan")      # shortest arc of the closed form, in steps
    # (b)
    nlp_fuel_error: float = float("nan")     # |J_nlp - J*| / J*
    switch_error: float = float("nan")       # max |t_nlp - t*| / T (nan: not compared)
    n_switches: int = 0
    n_switches_nlp: int = 0
    nlp_source: str = ""
    nu_error: float = float("nan")           # |nu_nlp - nu*|_inf / |nu*|_inf
    # (c)
    sigma_error: float = float("nan")        # max_k |sigma_h - sigma*| (absolute; threshold 1)
    sigma_tol: float = float("nan")          # sigma_tolerance (nan: dual not unique)
    class_mismatch: int = 0                  # steps away from the threshold with another control
    # (d)
    upper: float = float("nan")
    lower: float = float("nan")
    lower_nlp: float = float("nan")
    interval: float = float("nan")           # (upper - lower) / upper, closed-form costate
    interval_nlp: float = float("nan")       # same with the NLP multiplier
    upper_terminal_error: float = float("nan")   # corrected plan, of the initial state
    cert_valid: bool = False                 # feasible upper, no negative interval
    cert_reason: str = ""                    # why not valid
    nlp_certified: bool = False              # the refinement's own certificate
    seconds: dict = field(default_factory=dict)

    @property
    def h(self) -> float:
        return self.horizon / self.K

    @property
    def sigma_ratio(self) -> float:
        """``sigma_error / sigma_tol`` (<= 1 passes; NaN where not compared)."""
        return self.sigma_error / self.sigma_tol


def mode_problem(omega: float, x0, bound: float, T: float):
    """The transcription's one-mode problem (``B = [0; 1]``, unit fuel weight)."""
    from imsc_opt.optimum.fuel_problem import fuel_problem, modal_system

    A, B = modal_system([float(omega)], [[1.0]])
    return fuel_problem(A, B, np.asarray(x0, dtype=float), float(T), float(bound))


def lower_bound_cells(problem):
    """Cells of :func:`~imsc_opt.optimum.dual_bound.fuel_lower_bound`: its default for an
    elastic mode; 256 for a rigid one, whose switching function is a straight line, so
    each cell's Taylor polynomial is exact whatever the grid (and a constant ``sigma = 1``,
    App. B.2, makes every cell a candidate for a crossing)."""
    return 256 if not np.any(problem.A[1]) else None


@dataclass
class Refined:
    """A switch-time refinement with its own weak-duality certificate."""

    source: str
    result: object
    lower: float          # L(nu_nlp), certified (error bound subtracted)
    gap: float            # (U - lower) / U, U the corrected refined plan's fuel
    attempts: dict
    certified: bool = False
    reason: str = ""


def refine_from_lp(problem, lp) -> Refined:
    """Switch-time refinement of the LP's arc structure (no closed form involved):
    :func:`~imsc_opt.optimum.nlp.certified_switch_times` (the LP dual's and primal's
    structures, re-derived from each refinement's own multiplier and enriched with
    sub-step coasts until an interval closes), on this module's lower-bound grid.  Not
    required to certify: the comparison measures, its checks judge.

    Returns
    -------
    Refined
    """
    from imsc_opt.optimum.nlp import certified_switch_times

    c = certified_switch_times(problem, lp, cells=lower_bound_cells(problem), require=False)
    return Refined(source=c.source, result=c.solution, lower=c.lower.certified, gap=c.gap,
                   attempts=c.attempts, certified=c.certified, reason=c.reason)


def compare_mode(omega: float, x0, bound: float, horizon: float, K: int, *,
                 label: str = "", plan=None, solver: str = "auto", refine: bool = True,
                 lp_interval: bool = False) -> Comparison:
    """Measure (a)-(d) of the module docstring for one mode.

    Parameters
    ----------
    omega, x0, bound, horizon
        The mode (``omega = 0``: rigid body), its initial state, ``Nhat`` and ``T``.
    K : int
        LP steps.
    plan : Plan, optional
        The closed-form plan (default :func:`imsc_opt.minfuel.synthesis.modal_plan`; the
        tests pass a tampered one to show the comparison fails).
    solver : str
        LP solver (:func:`~imsc_opt.optimum.lp.solve_fuel_lp`).
    refine : bool
        Run (b) (and the lower bound of (d) at the NLP's multiplier).
    lp_interval : bool
        Also evaluate ``L(nu_h)`` at the LP's dual (the LP's own interval of (a)).
    """
    from imsc_opt.minfuel.synthesis import modal_plan
    from imsc_opt.optimum.certificate import certify, feasible_upper_bound
    from imsc_opt.optimum.dual_bound import fuel_lower_bound
    from imsc_opt.optimum.lp import solve_fuel_lp
    from imsc_opt.optimum.scaling import transcription_scaling

    T = float(horizon)
    p = plan if plan is not None else modal_plan(omega, x0, bound, T)
    secs = {}
    J = p.fuel
    c = Comparison(label=label, omega=float(omega), x0=tuple(float(v) for v in x0),
                   bound=float(bound), horizon=T, K=int(K), kind=p.kind,
                   unique=plan_is_unique(p), fuel=J, minimum_time=p.minimum_time,
                   terminal_error=p.terminal_error)
    prob = mode_problem(omega, x0, bound, T)
    sw = level_changes(p.arcs, T)
    c.n_switches = int(sw.size)
    # (a) -------------------------------------------------------------------------------
    t0 = time.perf_counter()
    # the transcriptions run in powers-of-two units (the mode itself for Ch. VI), their
    # results are mapped back exactly (imsc_opt.optimum.scaling)
    sc = transcription_scaling(prob)
    lp_s = solve_fuel_lp(sc.problem, int(K), solver=solver)
    lp = sc.lp_result(lp_s)
    secs["lp"] = time.perf_counter() - t0
    c.lp_fuel = lp.fuel
    c.lp_gap = (lp.fuel - J) / J
    # the LP's control misses rest by r_h (its feasibility tolerance): the fuel of its
    # exact correction makes it a feasible control, U_h = J_h + lp_residual J* >= J*
    steps = [[(k * lp.h, (k + 1) * lp.h, float(u)) for k, u in enumerate(lp.u[:, 0])]]
    ub_h = feasible_upper_bound(prob, steps)
    c.lp_residual = (ub_h.fuel - lp.fuel) / J if ub_h.feasible else float("inf")
    c.h2_bound = float(np.sum(bound * plan_sigma_slope(p, sw)) * lp.h**2 / 8.0) / J
    ub, dx = step_average(p, lp.t)
    c.lp_bound = (lp.h * float(np.sum(np.abs(ub))) + float(lp.nu @ dx) - J) / J
    durations = np.diff(np.concatenate([[0.0], sw, [p.final_time]]))
    c.min_arc_steps = float(durations[durations > 0].min() / lp.h) if sw.size else np.inf
    if lp_interval:
        c.lp_lower = fuel_lower_bound(prob, lp.nu, lower_bound_cells(prob)).certified
    # (c) -------------------------------------------------------------------------------
    s_cf = plan_sigma_steps(p, lp.t)
    s_lp = lp.sigma[:, 0]
    c.sigma_tol = sigma_tolerance(p, sw, T, lp.h)
    if np.isfinite(c.sigma_tol):
        c.sigma_error = float(np.max(np.abs(s_lp - s_cf)))
        # away from the threshold by more than the tolerance, sigma_h is on the same side,
        # so the LP's control must be the closed form's (at the bound, or off)
        u = lp.u[:, 0] / bound
        on = np.abs(s_cf) > 1.0 + c.sigma_tol
        off = np.abs(s_cf) < 1.0 - c.sigma_tol
        c.class_mismatch = int(np.sum(on & (np.abs(u - np.sign(s_cf)) > 1e-6))
                               + np.sum(off & (np.abs(u) > 1e-6)))
    # (b) -------------------------------------------------------------------------------
    if refine:
        t0 = time.perf_counter()
        ref = refine_from_lp(sc.problem, lp_s)
        secs["nlp"] = time.perf_counter() - t0
        c.nlp_source, r = ref.source, ref.result
        c.lower_nlp = sc.fuel(ref.lower)
        c.nlp_certified = ref.certified
        c.nlp_fuel_error = abs(sc.fuel(r.fuel) - J) / J
        sw_n = level_changes(sc.arcs(r.arcs)[0], T)
        c.n_switches_nlp = int(sw_n.size)
        if c.unique and np.isfinite(c.sigma_tol):
            nu_cf = plan_nu(p, T)
            c.nu_error = float(np.max(np.abs(sc.nu(r.nu) - nu_cf)) / np.max(np.abs(nu_cf)))
        if c.unique:
            c.switch_error = (float(np.max(np.abs(sw_n - sw), initial=0.0)) / T
                              if sw_n.size == sw.size else float("inf"))
    # (d) -------------------------------------------------------------------------------
    t0 = time.perf_counter()
    cert = certify(prob, [p.arcs], plan_nu(p, T), cells=lower_bound_cells(prob))
    secs["lower"] = time.perf_counter() - t0
    c.upper = cert.upper.fuel
    c.upper_terminal_error = cert.upper.terminal_error
    c.lower = cert.lower.certified
    c.interval = cert.width
    c.cert_reason = cert.reason if not cert.valid else ""
    if np.isfinite(c.lower_nlp):
        c.interval_nlp = (c.upper - c.lower_nlp) / c.upper
        if not c.cert_reason and not c.interval_nlp >= -cert.margin:
            c.cert_reason = (f"negative interval with the NLP multiplier: "
                             f"{c.interval_nlp:.2e} (rounding allows {cert.margin:.1e})")
    c.cert_valid = not c.cert_reason
    c.seconds = secs
    return c


# --------------------------------------------------------------------------- fixed set
def _fixed_cases():
    """``(label, omega, x0, bound, horizon factor of T_min[, K])``: every rigid region (R1-R4,
    with R2/R4 both below and beyond the coast-first time (5.57)), the elastic patterns
    inside and outside the control sector, near the minimum time and long horizons."""
    return [
        ("rigid R1", 0.0, (1.0, 0.5), 1.0, 2.0),
        ("rigid R1 near T_min", 0.0, (0.6, 0.2), 2.0, 1.03),
        ("rigid R3", 0.0, (-0.8, -0.3), 0.7, 1.6),
        ("rigid R4 T<T4", 0.0, (1.0, -0.5), 1.0, 1.15),
        ("rigid R2 T<T4", 0.0, (-2.0, 0.5), 1.0, 1.3),
        ("rigid R4 T>T4 (B.2)", 0.0, (1.0, -0.5), 1.0, 3.0, 40),
        ("rigid R2 long (B.2)", 0.0, (-0.7, 0.9), 1.3, 12.0, 40),
        ("elastic outside sector", 2.0, (1.0, 0.0), 1.0, 3.0),
        ("elastic outside, last cut", 2.0, (1.0, 0.0), 1.0, 2.2),
        ("elastic inside sector", 1.5, (0.05, 2.0), 1.0, 2.5),
        ("elastic inside, first cut", 1.5, (0.05, 2.0), 1.0, 3.9),
        ("elastic near T_min", 3.0, (0.3, -1.1), 2.0, 1.04),
        ("elastic long", 1.2, (-0.4, 0.7), 0.5, 15.0),
    ]


#: the fixed set's LP steps (h resolves the shortest arc of every case by >= 20 steps);
#: the App. B.2 cases use 40: there the LP value is the optimum on any grid (a
#: non-negative control with the right moments exists), and the simplex's vertex, one
#: of many optima, scatters full-bound steps over the horizon, each a pair of switches
#: for the refinement
FIXED_K = 800


def fixed_comparisons(K: int = FIXED_K, **kw) -> list[Comparison]:
    from imsc_opt.minfuel.synthesis import modal_minimum_time

    out = []
    for label, w, x0, N, f, *k in _fixed_cases():
        T = f * modal_minimum_time(w, x0, N)
        out.append(compare_mode(w, x0, N, T, k[0] if k else K, label=label, **kw))
    return out


#: LP steps for the case's modes (h = 2.5 ms at T = 5 s: the impulsive first strokes of
#: the Ch. VI case last ~0.1-1.4 ms, i.e. they sit inside one step)
CASE_K = 2000


#: modes whose fuel infimum (``r0 w``, ``|xi0'|``) is below this fraction of the case's
#: largest are not excited, only rounding from the modal projection (the free case's
#: antisymmetric modes carry ~1e-12): their LP would be asked for a terminal residual far
#: below its feasibility tolerance
MODE_FLOOR = 1e-8


def case_comparisons(ctx, K: int = CASE_K, bound: float = 100.0, **kw) -> list[Comparison]:
    """(a)-(d) for the case's excited controlled modes (design of Ch. V.2 at the case
    horizon, modal bounds (5.23) from the actuator bound ``bound``; see
    :data:`MODE_FLOOR`)."""
    from imsc_opt.minfuel.synthesis import design_case

    d = design_case(setup=ctx.setup, bound=bound, horizon="case")
    out = []
    scale = max(p.infimum_fuel for p in d.plans)
    for r, p in enumerate(d.plans):
        if not p.infimum_fuel > MODE_FLOOR * scale:
            continue
        out.append(compare_mode(p.omega, p.x0, p.bound, d.horizon, K,
                                label=f"{ctx.case.name} mode {r + 1}", plan=p, **kw))
    return out
