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
    state; :func:`~imsc_opt.optimum.certificate.feasible_upper_bound`), a feasible
    control, so ``J* <= U_h`` rigorously (``lp_residual = (U_h - J_h) / J*``).  How far
    above: the step average ``u_bar`` of the
    closed-form control is a ZOH control of no more fuel that misses rest by ``dx``
    (exact propagation), and the grid problem's value is convex in the target with
    subgradient ``-nu_h`` (LP duality), so ``J_h <= J(u_bar) + nu_h^T dx`` -- rigorous, and
    to leading order ``sum_s M |sigma'(t_s)| h^2 theta_s (1 - theta_s) / 2 <=
    sum_s M |sigma'(t_s)| h^2 / 8`` over the switches ``t_s = t_k + theta_s h`` of the
    closed form (``sigma`` locally linear across a step, the same Jensen-type term as in
    :mod:`imsc_opt.optimum.lp`; ``|sigma'| = |eta1|`` for a rigid mode,
    ``w sqrt(P^2 - 1)`` at a stroke end of an elastic one): the order in ``h`` is **2**,
    not 1, with that constant.  Checked: ``J* <= J_h <= J(u_bar) + nu_h^T dx`` to the
    LP's solver tolerance (relative ``LP_SLACK``), the measured fraction of the
    leading-order bound, and the observed order.
(b) **Switch times.**  The LP's arc structure (the minimum principle applied to its dual,
    and its primal control) refined by :func:`~imsc_opt.optimum.nlp.refine_switch_times`
    (durations as variables, exact propagation, IPOPT at 1e-13), re-derived from each
    refinement's own multiplier until an interval closes
    (:func:`~imsc_opt.optimum.nlp.certified_switch_times`: the NLP is not convex and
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
    correction of its terminal residual (:func:`~imsc_opt.optimum.certificate.
    feasible_upper_bound`: a piecewise-constant correction on the plan's own arcs solving
    the exact controllability equations within the bounds, its fuel included; the
    corrected plan's terminal error, by exact propagation, at most 1e-9 of the initial
    state); lower bound: the dual function ``L(nu)`` of the continuous problem at the
    closed-form costate mapped to ``nu = p(T)`` (and at the NLP's multiplier), evaluated
    exactly by :func:`~imsc_opt.optimum.dual_bound.fuel_lower_bound` minus its error
    bound.  An interval below ``-margin`` (the rounding of the two evaluations,
    :func:`~imsc_opt.optimum.certificate.rounding_margin`) is a failure, never
    clipped; the relative interval must be below 1e-6 (issue 5).

The ``transcription.*`` checks of ``imsc-opt verify`` run this on the case's excited
controlled modes (bound M = 100, the case horizon) and on a fixed set of rigid and elastic
states covering every region, near the minimum time and for long horizons (:data:`FIXED`).
``verification/minfuel_vs_lp.py`` tabulates the same quantities with timings and the
observed order in ``h`` (``reports/verification_minfuel.md``).
"""

from __future__ import annotations

import numpy as np

from imsc_opt.verify.result import check

# the comparison machinery, re-exported: the checks' tolerances and measurements by name
from imsc_opt.verify.transcription_comparison import (
    C_SIGMA,
    CASE_K,
    CERT_TOL,
    FIXED_K,
    H2_FACTOR,
    LP_SLACK,
    MODE_FLOOR,
    SIGMA_ABS,
    SWITCH_TOL,
    Comparison,
    Refined,
    case_comparisons,
    compare_mode,
    fixed_comparisons,
    level_changes,
    lower_bound_cells,
    mode_problem,
    on_switch_curve,
    plan_is_unique,
    plan_max_slope,
    plan_nu,
    plan_sigma,
    plan_sigma_slope,
    plan_sigma_steps,
    refine_from_lp,
    sigma_tolerance,
    step_average,
)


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
    """(a) How far above: ``J_h <= J(u_bar) + nu_h^T dx`` (module docstring: the step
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
    from imsc_opt.optimum.lp import solve_fuel_lp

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

__all__ = [
    "CASE_K",
    "CERT_TOL",
    "CHECKS",
    "C_SIGMA",
    "Comparison",
    "FIXED_K",
    "H2_FACTOR",
    "LP_SLACK",
    "MODE_FLOOR",
    "ORDER_CASE",
    "ORDER_K",
    "Refined",
    "SIGMA_ABS",
    "SWITCH_TOL",
    "case_comparisons",
    "certificate",
    "compare_mode",
    "costate_multiplier",
    "fixed_comparisons",
    "level_changes",
    "lower_bound_cells",
    "lp_fuel_bracket",
    "lp_fuel_h2",
    "lp_order",
    "measured_order",
    "mode_problem",
    "on_switch_curve",
    "plan_is_unique",
    "plan_max_slope",
    "plan_nu",
    "plan_sigma",
    "plan_sigma_slope",
    "plan_sigma_steps",
    "refine_from_lp",
    "sigma_tolerance",
    "step_average",
    "switch_fuel",
    "switch_times",
    "switching_function",
]
