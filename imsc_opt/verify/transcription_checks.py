"""The closed-form modal minimum-fuel controls against direct transcription (issue 5).

Two independent sides meet here, and only here: the closed forms of :mod:`imsc_opt.minfuel`
(rigid-body modes, Ch. V.2 and App. B-C; elastic modes, Ch. V.3 and App. D) and the
transcriptions of :mod:`imsc_opt.transcribe`, which never import them (a ZOH linear program
with its duals, a switch-time NLP with exact propagation, and the weak-duality bound).  For
one mode ``xi'' + w^2 xi = N``, ``|N| <= Nhat``, ``x(0) = x0``, at rest by ``T``,
:func:`compare_mode` measures:

(a) **LP value.**  The LP restricts the control to ``K`` zero-order-hold steps, so its value
    ``J_h`` is an upper bound of the continuous optimum ``J*``, and by weak duality
    ``L(nu_h) <= J*`` at the LP's own multiplier: the closed-form fuel must lie in the LP's
    interval ``[L(nu_h), U_h]`` -- with ``U_h`` the fuel of the LP's control after the
    exact correction of the terminal miss ``r_h`` it is accepted with (up to 1e-6 of the
    state; :func:`~imsc_opt.transcribe.certificate.feasible_upper_bound`), a feasible
    control, so ``J* <= U_h`` rigorously (``lp_residual = (U_h - J_h) / J*``).  How far
    above: the step average ``u_bar`` of the
    closed-form control is a ZOH control of no more fuel that misses rest by ``dx``
    (exact propagation), and the grid problem's value is convex in the target with
    subgradient ``-nu_h`` (LP duality), so ``J_h <= J(u_bar) + nu_h . dx`` -- rigorous, and
    to leading order ``sum_s M |sigma'(t_s)| h^2 theta_s (1 - theta_s) / 2 <=
    sum_s M |sigma'(t_s)| h^2 / 8`` over the switches ``t_s = t_k + theta_s h`` of the
    closed form (``sigma`` locally linear across a step, the same Jensen-type term as in
    :mod:`imsc_opt.transcribe.lp`; ``|sigma'| = |eta1|`` for a rigid mode,
    ``w sqrt(P^2 - 1)`` at a stroke end of an elastic one): the order in ``h`` is **2**,
    not 1, with that constant.  Checked: ``J* <= J_h <= J(u_bar) + nu_h . dx`` to the
    LP's solver tolerance (relative ``LP_SLACK``), the measured fraction of the
    leading-order bound, and the observed order.
(b) **Switch times.**  The LP's arc structure (the minimum principle applied to its dual,
    and its primal control) refined by :func:`~imsc_opt.transcribe.nlp.refine_switch_times`
    (durations as variables, exact propagation, IPOPT at 1e-13), re-derived from each
    refinement's own multiplier until an interval closes
    (:func:`~imsc_opt.transcribe.nlp.certified_switch_times`: the NLP is not convex and
    can drop a pulse, e.g. issue 9's elastic mode ``w = 2.5`` at ``5 T_min``): fuel, and
    where the
    optimum is unique the switch times, must agree with the closed form to 1e-8 relative
    (to ``J*`` and to ``T``).  Where it is not unique (a rigid mode in R2/R4 with a horizon
    beyond (5.57): every non-negative control reaching rest costs ``|x2(0)|``, App. B.2) the
    fuel alone is compared.
(c) **Switching function.**  The closed form's costate (``p2 = eta2 - eta1 t`` or
    ``P sin(w t + theta)``, control ``N = -Nhat dez(p2)``) is, in the transcription's
    convention, ``sigma(t) = -b^T p(t) = -p2(t)`` with the same threshold 1 (unit fuel
    weight fixes the scale), so no fitting is needed.  The LP's discrete switching function
    (step averages with its dual ``nu_h``) differs from the closed form's step averages by
    ``O(h)``: each switch of ``sigma_h`` lies in the step holding the continuous switch (its
    step average is exactly the threshold on a partial step), which moves ``sigma`` by at
    most ``|sigma'| h`` there; over a two-parameter family of switching functions this
    spreads to ``|sigma_h - sigma*| <= C_SIGMA h max|sigma'|``.  Where ``|sigma*|`` is
    farther than that from the threshold, the LP's control must be the closed form's
    (at the bound with the sign of ``sigma``, or off).
(d) **Certificate.**  Upper bound: the fuel of the closed-form plan after the exact
    correction of its terminal residual (:func:`~imsc_opt.transcribe.certificate.
    feasible_upper_bound`: a piecewise-constant correction on the plan's own arcs solving
    the exact controllability equations within the bounds, its fuel included; the
    corrected plan's terminal error, by exact propagation, at most 1e-9 of the initial
    state); lower bound: the dual function ``L(nu)`` of the continuous problem at the
    closed-form costate mapped to ``nu = p(T)`` (and at the NLP's multiplier), evaluated
    exactly by :func:`~imsc_opt.transcribe.costate.fuel_lower_bound` minus its error
    bound.  An interval below ``-margin`` (the rounding of the two evaluations,
    :func:`~imsc_opt.transcribe.certificate.rounding_margin`) is a failure, never
    clipped; the relative interval must be below 1e-6 (issue 5).

The ``transcription.*`` checks of ``imsc-opt verify`` run this on the case's excited
controlled modes (bound M = 100, the case horizon) and on a fixed set of rigid and elastic
states covering every region, near the minimum time and for long horizons (:data:`FIXED`).
``verification/minfuel_vs_lp.py`` tabulates the same quantities with timings and the
observed order in ``h`` (``reports/verification_minfuel.md``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from imsc_opt.transcribe.certificate import CERT_TOL as _CERT_TOL
from imsc_opt.verify import check

#: relative tolerance of fuel and switch times after switch-time refinement (issue 5)
SWITCH_TOL = 1e-8
#: relative width of the certified interval (issue 5; one value for the package)
CERT_TOL = _CERT_TOL
#: allowance over the leading-order h^2 bound of the LP gap (see (a) above), for cases
#: whose arcs all span two steps or more (the regime of the leading-order analysis): the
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
    lp_bound: float = float("nan")           # (J(u_bar) + nu_h . dx - J*) / J*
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
    from imsc_opt.transcribe.fuel_problem import fuel_problem, modal_system

    A, B = modal_system([float(omega)], [[1.0]])
    return fuel_problem(A, B, np.asarray(x0, dtype=float), float(T), float(bound))


def lower_bound_cells(problem):
    """Cells of :func:`~imsc_opt.transcribe.costate.fuel_lower_bound`: its default for an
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
    :func:`~imsc_opt.transcribe.nlp.certified_switch_times` (the LP dual's and primal's
    structures, re-derived from each refinement's own multiplier and enriched with
    sub-step coasts until an interval closes), on this module's lower-bound grid.  Not
    required to certify: the comparison measures, its checks judge.

    Returns
    -------
    Refined
    """
    from imsc_opt.transcribe.nlp import certified_switch_times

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
        LP solver (:func:`~imsc_opt.transcribe.lp.solve_fuel_lp`).
    refine : bool
        Run (b) (and the lower bound of (d) at the NLP's multiplier).
    lp_interval : bool
        Also evaluate ``L(nu_h)`` at the LP's dual (the LP's own interval of (a)).
    """
    from imsc_opt.minfuel.synthesis import modal_plan
    from imsc_opt.transcribe.certificate import certify, feasible_upper_bound
    from imsc_opt.transcribe.costate import fuel_lower_bound
    from imsc_opt.transcribe.lp import solve_fuel_lp
    from imsc_opt.transcribe.scaling import transcription_scaling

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
    # results are mapped back exactly (imsc_opt.transcribe.scaling)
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


# --------------------------------------------------------------------------- checks
def _comparisons(ctx) -> tuple[list, list]:
    cache = ctx.__dict__.setdefault("_transcription", {})
    if not cache:
        cache["case"] = case_comparisons(ctx, lp_interval=True)
        cache["fixed"] = fixed_comparisons(lp_interval=True)
    return cache["case"], cache["fixed"]


def _all(ctx) -> list[Comparison]:
    case, fixed = _comparisons(ctx)
    return case + fixed


def _worst(items, key):
    vals = [(key(c), c) for c in items]
    vals = [(v, c) for v, c in vals if not np.isnan(v)]
    if not vals:
        return float("nan"), None
    return max(vals, key=lambda vc: vc[0])


def _n(ctx) -> str:
    case, fixed = _comparisons(ctx)
    return f"{len(case)} modes of {ctx.case.name} + {len(fixed)} fixed states"


def lp_fuel_bracket(ctx):
    """(a) The closed-form fuel lies in the LP's own interval ``[L(nu_h), U_h]``: ``U_h``
    the fuel of the LP's control after the exact correction of its accepted terminal miss
    ``r_h`` (a feasible control, so an upper bound), weak duality at its dual a lower
    bound, both rigorous.  Error: the worst relative violation on either side; tolerance
    ``LP_SLACK`` (1e-8) for the LP solver's optimality tolerance (HiGHS 1e-9)."""
    err, c = _worst(_all(ctx), lambda c: max((c.lp_lower - c.fuel) / c.fuel,
                                            (c.fuel - c.lp_fuel) / c.fuel - c.lp_residual))
    width = max((c.lp_fuel - c.lp_lower) / c.fuel for c in _all(ctx))
    return check("transcription.lp_fuel_bracket", max(err, 0.0), LP_SLACK,
                 f"L(nu_h) <= J* <= U_h (LP control, corrected) on {_n(ctx)}; widest LP "
                 f"interval {width:.2e} relative; worst: {c.label}")


def lp_fuel_h2(ctx):
    """(a) How far above: ``J_h <= J(u_bar) + nu_h . dx`` (module docstring: the step
    average of the closed-form control on the LP's grid, its exact terminal miss ``dx``
    and the LP's multiplier; rigorous by convexity of the grid problem's value in the
    target), whose leading order is ``sum_s M |sigma'(t_s)| h^2 theta(1-theta)/2``.
    Error: the worst excess of ``J_h - J*`` over it, relative to ``J*``; tolerance
    ``LP_SLACK``.  The detail gives the largest measured fraction of
    ``sum_s M |sigma'| h^2 / 8`` (order 2 in h)."""
    items = _all(ctx)
    err, c = _worst(items, lambda c: c.lp_gap - c.lp_bound - c.lp_residual)
    frac, cf = _worst([c for c in items if c.h2_bound > 0],
                      lambda c: c.lp_gap / c.h2_bound)
    zero = [c for c in items if c.h2_bound == 0]
    z = max((abs(c.lp_gap) for c in zero), default=0.0)
    return check("transcription.lp_fuel_h2", max(err, 0.0), LP_SLACK,
                 f"J_h - J* <= J(u_bar) - J* + nu_h.dx on {_n(ctx)} (worst {c.label}); "
                 f"J_h - J* at most {frac:.3f} of sum M|sigma'|h^2/8 ({cf.label}); "
                 f"App. B.2 (sigma' = 0): |J_h - J*|/J* <= {z:.1e}")


#: the case and grids of the measured order (12 switches: the positions of the switches
#: in the grid, which set the constant of each one, average out)
ORDER_CASE = ("elastic outside sector", 2.0, (1.0, 0.0), 1.0, 3.0)
ORDER_K = (300, 600, 1200, 2400)


def measured_order(case=ORDER_CASE, Ks=ORDER_K):
    """Least-squares slope of ``log(J_h - J*)`` against ``log h`` (and the gaps)."""
    from imsc_opt.minfuel.synthesis import modal_minimum_time, modal_plan
    from imsc_opt.transcribe.lp import solve_fuel_lp

    _, w, x0, N, f = case
    T = f * modal_minimum_time(w, x0, N)
    J = modal_plan(w, x0, N, T).fuel
    prob = mode_problem(w, x0, N, T)
    gaps = np.array([(solve_fuel_lp(prob, K).fuel - J) / J for K in Ks])
    h = T / np.asarray(Ks, dtype=float)
    slope = float(np.polyfit(np.log(h), np.log(gaps), 1)[0])
    return slope, gaps


def lp_order(ctx):
    """(a) Observed order of ``J_h - J*`` in ``h``: 2 (the Jensen gap of the step
    averages at each switch; module docstring), fitted over K = 300..2400 on an elastic
    mode with 12 switches.  Error ``|p - 2|``; tolerance 0.25: each switch's constant
    ``min(theta, 1 - theta)^2`` moves with its position ``theta`` in its step, and with
    twelve switches at unrelated positions the sum varies by ~10 % between grids (log2 of
    that is < 0.15 in the slope); an O(h) law (rounding switches to the grid) gives 1."""
    p, gaps = measured_order()
    return check("transcription.lp_order", abs(p - 2.0), 0.25,
                 f"observed order {p:.3f} in h (gaps {', '.join(f'{g:.2e}' for g in gaps)} "
                 f"at K = {', '.join(str(k) for k in ORDER_K)})")


def switch_fuel(ctx):
    """(b) The LP's structure refined with exact propagation (switch times as variables,
    IPOPT at 1e-13) reproduces the closed-form fuel, in every case including the
    non-unique rigid optima of App. B.2.  Tolerance 1e-8 relative (issue 5); the
    continuous optimum of a structure is reached to IPOPT's tolerance, ~1e-13."""
    err, c = _worst(_all(ctx), lambda c: c.nlp_fuel_error)
    return check("transcription.switch_fuel", err, SWITCH_TOL,
                 f"|J_nlp - J*|/J* on {_n(ctx)}; worst {c.label}")


def switch_times(ctx):
    """(b) Switch times of the refinement against the closed form's, relative to the
    horizon, where the optimum is unique (every elastic case; rigid cases with
    ``{-+N, 0, +-N}``); a different number of switches counts as infinite.  Tolerance
    1e-8 (issue 5): the switches solve the terminal equations, whose Jacobian is of order
    ``Nhat`` (times ``sin(2 beta)`` for thin strokes), at IPOPT's 1e-13."""
    items = [c for c in _all(ctx) if c.unique]
    err, c = _worst(items, lambda c: c.switch_error)
    skipped = [c.label for c in _all(ctx) if not c.unique]
    n = sum(c.n_switches for c in items)
    return check("transcription.switch_times", err, SWITCH_TOL,
                 f"max |t_nlp - t*|/T over {n} switches of {len(items)} unique optima; "
                 f"worst {c.label}; fuel only (App. B.2, not unique): {', '.join(skipped)}")


def switching_function(ctx):
    """(c) The closed-form costate's switching function ``-p2`` against the LP-recovered
    one (step averages, same threshold 1: no scaling, no sign fitting), within the
    ``O(h)`` tolerance of :func:`sigma_tolerance`; and away from the threshold by more
    than that, the LP's control is the closed form's.  Error: the worst
    ``|sigma_h - sigma*| / tol`` plus 1 per step with another control; tolerance 1."""
    items = [c for c in _all(ctx) if np.isfinite(c.sigma_tol)]
    err, c = _worst(items, lambda c: c.sigma_ratio + c.class_mismatch)
    emax = max(c.sigma_error for c in items)
    return check("transcription.switching_function", err, 1.0,
                 f"max |sigma_h - sigma*| = {emax:.2e} (at most {err:.3f} of the O(h) "
                 f"tolerance, {c.label}) on {len(items)} cases")


def costate_multiplier(ctx):
    """(c) The switch-time NLP's terminal multiplier (CasADi ``lam_g``, package
    convention ``p(T)``) equals the closed-form costate mapped to ``nu``
    (:func:`plan_nu`) where the optimum and its multiplier are unique.  Tolerance 1e-6
    relative: the multiplier solves the NLP's stationarity in the durations, a linear
    system conditioned like the switch pairs of :func:`sigma_tolerance` (``~1/sin 2 beta``,
    up to ~3e2 for the thin strokes of Ch. VI), at IPOPT's dual tolerance 1e-11."""
    items = [c for c in _all(ctx) if np.isfinite(c.nu_error)]
    err, c = _worst(items, lambda c: c.nu_error)
    return check("transcription.costate_multiplier", err, 1e-6,
                 f"|nu_nlp - nu*|/|nu*| on {len(items)} cases; worst {c.label}")


def certificate(ctx):
    """(d) A certificate for every modal optimum: upper bound the closed-form plan's fuel
    after the exact correction of its terminal residual (a feasible control: terminal
    error by exact propagation within 1e-9 of the initial state), lower bound the exact
    dual function at the closed-form costate and at the NLP's multiplier (minus its error
    bound).  Error: the widest relative interval, infinite where the upper bound is not
    feasible or an interval is negative beyond rounding; tolerance 1e-6 (issue 5)."""
    items = _all(ctx)
    err, c = _worst(items, lambda c: max(c.interval, c.interval_nlp)
                    if c.cert_valid else float("inf"))
    case, _ = _comparisons(ctx)
    iv = "; ".join(f"{m.label.rsplit(' ', 1)[-1]}: [{m.lower:.12g}, {m.upper:.12g}]"
                   for m in case)
    bad = [m for m in items if not m.cert_valid]
    why = f"; NOT VALID: {bad[0].label}: {bad[0].cert_reason}" if bad else ""
    return check("transcription.certificate", err, CERT_TOL,
                 f"widest interval {err:.1e} ({c.label}) on {_n(ctx)}; {ctx.case.name} "
                 f"modes {iv}{why}")


CHECKS = [lp_fuel_bracket, lp_fuel_h2, lp_order, switch_fuel, switch_times,
          switching_function, costate_multiplier, certificate]
