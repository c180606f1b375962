"""Every minimum-fuel result checks itself before it is printed.

:func:`audit_plan` judges a :class:`~imsc_opt.minfuel.plan.Plan` against the *problem*
(``x0``, ``omega``, ``bound``, ``horizon`` as the user gave them), not against the plan's
own bookkeeping: the plan is propagated exactly (closed-form arcs, 5.47, 5.48, 5.78-5.81,
by :func:`~imsc_opt.minfuel.plan.propagate_arc`) and it passes only if

1. it is a plan of this problem (same ``x0`` and ``omega``), its arcs are finite,
   contiguous from 0 and ordered, and it ends at its claimed final time, no later than
   the horizon;
2. every level obeys ``|N| <= Nhat`` exactly (levels are copies of ``+-Nhat`` or lowered
   from it, so no slack is needed);
3. its terminal error relative to the **initial state** is at most
   :data:`TERMINAL_TOL` (see :func:`terminal_error`);
4. its fuel ``int |N| dt`` is not below the proven lower bound of any control that brings
   the mode from ``x0`` to its actual terminal state, beyond rounding (see
   :func:`fuel_lower_bound`);
5. the infimum it prints is that lower bound.

:func:`certified_plan` builds a plan and audits it, raising
:class:`~imsc_opt.errors.CertificationError` (the CLI exits 3) with the first reason;
:func:`audit_design` does the same for a whole case and its actuator forces.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import CertificationError
from imsc_opt.minfuel.plan import propagate_arc

EPS = float(np.finfo(float).eps)

#: Largest terminal error (relative to the initial state, :func:`terminal_error`) of an
#: audited plan.  The closed forms are exact, so a plan's only error is the float64
#: rounding of its arc boundary times: a boundary at normalised time ``s`` rounded by
#: ``eps s / 2`` moves the rotating-frame moment by at most that much, a terminal error of
#: about ``eps s / rho`` (``rho = r0 w^2 / Nhat``).  For the report's cases (``rho >= 0.01``,
#: ``s <= 200``, ``<= 50`` strokes) this is below 1e-11; 1e-9 keeps a 100x margin and still
#: refuses any plan that misses rest by a billionth of its initial amplitude.
TERMINAL_TOL = 1e-9


def _fuel_margin(n_arcs: int, scale: float) -> float:
    """Rounding of ``sum |N_k| (t_{k+1} - t_k)`` and of the lower bound: each of the
    ``n`` products and sums carries at most ``eps`` relative error, so ``(n + 4) eps``
    bounds the total relative to the larger of the two; doubled for safety."""
    return 2.0 * (n_arcs + 4) * EPS * scale


def state_scale(omega: float, x0, final_time: float) -> tuple[float, float]:
    """Sizes ``(L, V)`` of ``xi`` and ``xi'`` against which the terminal state is judged:
    those of :func:`propagation_scale`, each capped by the initial state itself,
    ``s = max(|xi0|, |xi0'|)`` (the terminal transcription certificate's
    :func:`~imsc_opt.optimum.certificate.initial_scale`).

    Neither the horizon nor a slow frequency may make a miss look small: for a
    near-rigid mode the amplitude ``r0 = |xi0'| / w`` (and for a rigid one the distance
    ``|xi0'| T``) grows without bound, and a plan of ``w = 1e-9``, ``x0 = (0, 1)`` ending
    with ``xi = 0.5`` was judged 5e-10 of it.  With the cap the measure is never looser
    than the certificate's ``max |x_f| / max |x0|``, and no looser than the propagation
    scale's (the residual amplitude for a stiff mode, where ``w r0`` is below ``s``).
    """
    Lp, Vp = propagation_scale(omega, x0, final_time)
    s = max(abs(float(v)) for v in x0)
    return min(Lp, s), min(Vp, s)


def propagation_scale(omega: float, x0, final_time: float) -> tuple[float, float]:
    """The natural sizes ``(L, V)`` of ``xi`` and ``xi'`` of the problem, the units of
    :func:`scaled_terminal_error` and :func:`refine_switches` (the terminal state is
    judged against :func:`state_scale`, these capped by the initial state).

    * Elastic (``w > 0``): ``L = r0 = sqrt(xi0^2 + (xi0'/w)^2)`` (5.86), ``V = w r0``.
      Then ``max(|xi_f| / L, |xi_f'| / V)`` is within ``sqrt 2`` of ``r_f / r0``, the
      residual amplitude relative to the initial one: the mode left with amplitude
      ``r_f`` oscillates with it for ever, whatever the horizon, so this is the
      meaningful miss (the square root of the residual energy ratio).
    * Rigid (``w = 0``): ``L = |xi0| + |xi0'| T``, ``V = L / T`` with ``T`` the final
      time: the distance the plan has to cover and the speed needed to cover it in ``T``.
      Both are fixed by the initial state and the time used, not by the bound (a bound's
      length ``V^2 / Nhat`` would call a plan coasting at the required speed at rest).
      ``T = 0`` (already at rest) gives ``(|xi0|, |xi0'|)``.
    """
    x1, x2 = (abs(float(v)) for v in x0)
    if omega > 0:
        r0 = float(np.hypot(x1, x2 / omega))
        return r0, omega * r0
    if final_time > 0 and np.isfinite(final_time):
        L = x1 + x2 * final_time
        return L, L / final_time
    return x1, x2


def terminal_error(omega: float, x0, final_state, final_time: float) -> float:
    """``max(|xi_f| / L, |xi_f'| / V)`` with :func:`state_scale`; for a state at rest
    (``L = V = 0``) 0 if the final state is exactly 0, else ``inf``.  NaN -> ``inf``."""
    L, V = state_scale(omega, x0, final_time)
    f1, f2 = (abs(float(v)) for v in final_state)
    with np.errstate(divide="ignore", invalid="ignore"):
        e1 = f1 / L if L > 0 else (0.0 if f1 == 0 else np.inf)
        e2 = f2 / V if V > 0 else (0.0 if f2 == 0 else np.inf)
    e = max(e1, e2)
    return float(e) if np.isfinite(e) else float("inf")


def scaled_terminal_error(plan, omega: float, x0, final_time: float) -> float:
    """:func:`terminal_error` of ``plan`` started at ``x0``, propagated exactly by
    :func:`~imsc_opt.minfuel.plan.propagate_arc` in **scaled variables**: state over
    :func:`propagation_scale` ``(L, V)``, time over ``L / V`` (``1 / w`` elastic, the
    final time rigid), control over ``V^2 / L``.  The mode's equation keeps its form (``w``
    becomes 1 or stays 0), every scaled quantity is of order one, and nothing over- or
    underflows for bounds, frequencies, horizons or states at the ends of the float64
    range (where ``u / w^2`` or ``u d^2`` in physical units would).  The scaled final
    state is then judged against :func:`state_scale` (weights ``L / L_s``, ``V / V_s``)."""
    f = _scaled_final(plan, omega, x0, final_time)
    if f is None:
        return terminal_error(omega, x0, plan.final_state, final_time)
    r, wts = f
    e = float(np.max(np.abs(r) * wts))
    return e if np.isfinite(e) else float("inf")


def _scaled_final(plan, omega: float, x0, final_time: float):
    """``(r, weights)``: the plan's final state in the units of :func:`propagation_scale`
    and the weights that turn it into :func:`terminal_error`'s measure; None where a
    scale is 0 or not finite (a state at rest)."""
    L, V = propagation_scale(omega, x0, final_time)
    Ls, Vs = state_scale(omega, x0, final_time)
    if not all(v > 0 and np.isfinite(v) for v in (L, V, Ls, Vs)):
        return None
    tu = L / V
    ws = 1.0 if omega > 0 else 0.0
    x1, x2 = float(x0[0]) / L, float(x0[1]) / V
    with np.errstate(all="ignore"):
        x1, x2 = propagate_arc_seq(ws, x1, x2, (plan.levels / V) * tu,
                                   (plan.ends - plan.starts) / tu)
    return np.array([x1, x2]), np.array([L / Ls, V / Vs])


def scaled_rounding_floor(plan, omega: float, x0, final_time: float) -> float:
    """Size of the rounding of :func:`scaled_terminal_error`'s own propagation, in its
    measure: ``eps`` times the sum over the arcs of what each arc adds to each scaled
    component (displacement ``|x1| + |x2| min(d, 1) + |u| d min(d, 1)``, velocity
    ``|x2| + w |x1| min(d, 1) + |u| d``), each weighted as :func:`state_scale` weights
    it.  Where large increments cancel (a bound of 1e16 over 2e-8 s: velocity increments
    1e6 times the state) the float64 propagation cannot see a miss smaller than this,
    however small the error it reports; 0 where a scale is 0 or not finite."""
    L, V = propagation_scale(omega, x0, final_time)
    Ls, Vs = state_scale(omega, x0, final_time)
    if not all(v > 0 and np.isfinite(v) for v in (L, V, Ls, Vs)):
        return 0.0
    tu = L / V
    ws = 1.0 if omega > 0 else 0.0
    x1, x2 = float(x0[0]) / L, float(x0[1]) / V
    pos = vel = 0.0
    with np.errstate(all="ignore"):
        for u, d in zip((plan.levels / V) * tu, (plan.ends - plan.starts) / tu):
            m = min(d, 1.0)
            pos += abs(x1) + abs(x2) * m + abs(u) * d * m
            vel += abs(x2) + ws * abs(x1) * m + abs(u) * d
            x1, x2 = (float(v) for v in propagate_arc(ws, x1, x2, u, d))
    floor = EPS * max(pos * L / Ls, vel * V / Vs)
    return floor if np.isfinite(floor) else float("inf")


def propagate_arc_seq(omega, x1, x2, levels, durations):
    """State after consecutive arcs (``propagate_arc`` applied in turn)."""
    for u, d in zip(levels, durations):
        x1, x2 = propagate_arc(omega, x1, x2, u, d)
    return float(x1), float(x2)


def fuel_lower_bound(omega: float, x0) -> float:
    """Infimum of ``int |N| dt`` over all controls bringing ``x0`` to rest.

    * Elastic: with ``z = xi + i xi'/w``, ``(z e^{iwt})' = i N e^{iwt} / w``, so
      ``w |z(T) e^{iwT} - z0| = |int N e^{iwt} dt| <= int |N| dt``: rest needs
      ``int |N| >= w r0`` (5.97), and reaching ``|z(T)| = r_f`` needs ``>= w (r0 - r_f)``.
    * Rigid: ``int |N| dt >= |xi'(T) - xi'(0)|``: rest needs ``|xi'(0)|``.
    """
    x1, x2 = (float(v) for v in x0)
    if omega > 0:
        return float(omega * np.hypot(x1, x2 / omega))
    return abs(x2)


@dataclass(frozen=True)
class PlanAudit:
    """Outcome of :func:`audit_plan` (plain data).

    Attributes
    ----------
    passed : bool
        True when every check holds (``reasons`` is empty).
    terminal_error_relative : float
        :func:`terminal_error` of the exactly propagated plan (NaN if no plan exists).
    tolerance : float
        :data:`TERMINAL_TOL`.
    fuel, fuel_lower_bound : float
        The plan's ``int |N| dt`` and :func:`fuel_lower_bound` (the infimum).
    max_level, bound : float
        ``max |N|`` over the arcs, and ``Nhat``.
    final_time, horizon : float
    reasons : tuple of str
        One sentence per failed check.
    """

    passed: bool
    terminal_error_relative: float
    tolerance: float
    fuel: float
    fuel_lower_bound: float
    max_level: float
    bound: float
    final_time: float
    horizon: float
    reasons: tuple

    def to_dict(self) -> dict:
        return {"passed": self.passed, "terminal_error_relative": self.terminal_error_relative,
                "tolerance": self.tolerance, "fuel": self.fuel,
                "fuel_lower_bound": self.fuel_lower_bound, "max_level": self.max_level,
                "bound": self.bound, "final_time": self.final_time, "horizon": self.horizon,
                "reasons": list(self.reasons)}


def audit_plan(plan, x0, omega, bound, horizon=None, final_time=None) -> PlanAudit:
    """Audit ``plan`` as a solution of the problem ``(x0, omega, bound, horizon)``.

    Parameters
    ----------
    plan : Plan
    x0 : sequence of 2 floats
        The initial state the plan must start from.
    omega, bound : float
        The mode's frequency and control bound ``Nhat``.
    horizon : float, optional
        Final time the plan must not exceed (None or inf: free).
    final_time : float, optional
        The final time claimed elsewhere (e.g. a design's common time); default the
        plan's own.

    Returns
    -------
    PlanAudit
        See the module docs for the checks.
    """
    x0 = np.asarray(x0, dtype=float).reshape(-1)
    w, N = float(omega), float(bound)
    T = np.inf if horizon is None else float(horizon)
    reasons = []
    lb = fuel_lower_bound(w, x0)
    if plan.x0.shape != (2,) or not np.array_equal(plan.x0, x0) or plan.omega != w:
        reasons.append(f"the plan is for x0 = {list(plan.x0)}, omega = {plan.omega}, not the "
                       f"problem's x0 = {list(x0)}, omega = {w}")
    inf_ok = np.isfinite(plan.infimum_fuel) and \
        abs(plan.infimum_fuel - lb) <= 4 * EPS * max(lb, abs(plan.infimum_fuel))
    if not inf_ok:
        reasons.append(f"printed infimum fuel {plan.infimum_fuel!r} is not the lower bound "
                       f"{lb!r} ({'r0 w, 5.97' if w > 0 else '|xi0_dot|'})")
    if not plan.exists:
        return PlanAudit(passed=not reasons, terminal_error_relative=float("nan"),
                         tolerance=TERMINAL_TOL, fuel=float("nan"), fuel_lower_bound=lb,
                         max_level=0.0, bound=N, final_time=float("inf"), horizon=T,
                         reasons=tuple(reasons))
    s, e, u = plan.starts, plan.ends, plan.levels
    tf = plan.final_time
    maxlev = float(np.max(np.abs(u))) if u.size else 0.0
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(e)) and np.all(np.isfinite(u))):
        reasons.append("arcs with non-finite times or levels")
    elif s.size and (s[0] != 0.0 or np.any(e <= s) or np.any(s[1:] != e[:-1])):
        reasons.append("arcs not ordered and contiguous from t = 0")
    if maxlev > N:
        reasons.append(f"a level {maxlev!r} exceeds the bound {N!r}")
    if final_time is not None and not tf <= float(final_time) * (1 + 4 * EPS):
        reasons.append(f"the plan ends at {tf!r} s, after the claimed final time "
                       f"{float(final_time)!r} s")
    if np.isfinite(T) and not tf <= T * (1 + 4 * EPS):
        reasons.append(f"the plan ends at {tf!r} s, after the horizon {T!r} s")
    with np.errstate(all="ignore"):
        terr = scaled_terminal_error(plan, w, x0, tf)
    if not terr <= TERMINAL_TOL:
        reasons.append(f"the exactly propagated plan misses rest: terminal error {terr:.3g} "
                       f"of the initial state exceeds {TERMINAL_TOL:g} (float64 times cannot "
                       "resolve its arcs at this bound, frequency, horizon or state size)")
    else:
        with np.errstate(all="ignore"):
            floor = scaled_rounding_floor(plan, w, x0, tf)
        if not floor <= TERMINAL_TOL:
            reasons.append(f"the plan's rest cannot be checked in float64: the rounding of "
                           f"its propagation alone is up to {floor:.3g} of the initial state "
                           f"(above {TERMINAL_TOL:g}; its arcs' increments cancel at this "
                           "bound, frequency and horizon)")
    fuel = plan.fuel
    # any control reaching the plan's actual terminal state needs at least
    # lb (1 - terr) (elastic) or lb - terr V (rigid): see fuel_lower_bound
    L, V = state_scale(w, x0, tf)
    slack = lb * terr if w > 0 else V * terr
    need = lb - (slack if np.isfinite(slack) else 0.0) - _fuel_margin(u.size, max(lb, fuel))
    if not fuel >= need:
        reasons.append(f"fuel {fuel!r} is below the proven lower bound {lb!r} "
                       f"({'r0 w, 5.97' if w > 0 else '|xi0_dot|'})")
    return PlanAudit(passed=not reasons, terminal_error_relative=terr, tolerance=TERMINAL_TOL,
                     fuel=fuel, fuel_lower_bound=lb, max_level=maxlev, bound=N,
                     final_time=tf, horizon=T, reasons=tuple(reasons))


def require(audit, what: str = "plan"):
    """Return ``audit`` if it passed, else raise :class:`CertificationError` naming the
    first reason (one line; the CLI exits 3)."""
    if not audit.passed:
        more = f" (and {len(audit.reasons) - 1} more)" if len(audit.reasons) > 1 else ""
        raise CertificationError(f"{what} failed its audit: {audit.reasons[0]}{more}")
    return audit


def refine_switches(plan, x0, omega: float, horizon=None, iterations: int = 6):
    """The plan with its switch times corrected by Newton's method on the exact dynamics
    so that it ends at rest; levels and arc order unchanged.

    The closed forms are exact, but where the oscillator's period is long against the
    horizon (``w T << 1``) their angles cancel and the switch times carry relative
    errors ``~eps / (w T)^2``.  The terminal state ``x(t_f)`` is a smooth function of the
    boundaries ``t_j``: moving ``t_j`` by ``delta`` changes it by
    ``(u_{j-1} - u_j) Phi(t_f - t_j) [0, 1]^T delta`` (``Phi b = [sin(w r)/w, cos(w r)]``,
    or ``[r, 1]`` rigid), so a minimum-norm Newton step (``2 x n`` Jacobian, in the
    scaled variables of :func:`scaled_terminal_error`) moves the boundaries least.  The
    final time moves only if it is below the horizon.  The fuel changes by the same
    relative order as the closed form's error.  Returns None if a step would reorder
    the arcs or the iteration does not reduce the error.
    """
    from imsc_opt.minfuel.plan import make_plan

    if not plan.exists or plan.n_arcs == 0:
        return None
    x0 = np.asarray(x0, dtype=float)
    tf0 = plan.final_time
    L, V = propagation_scale(omega, x0, tf0)
    Ls, Vs = state_scale(omega, x0, tf0)
    if not all(v > 0 and np.isfinite(v) for v in (L, V, Ls, Vs)):
        return None
    wts = np.array([L / Ls, V / Vs])         # to the measure of terminal_error
    tu = L / V
    ws = 1.0 if omega > 0 else 0.0
    t = np.concatenate([[0.0], plan.ends]) / tu
    u = (plan.levels / V) * tu
    T = np.inf if horizon is None else float(horizon) / tu
    n = u.size
    move_end = t[-1] < T * (1 - 1e-12)

    def final(t):       # weighted: the residual in the audit's own measure
        x1, x2 = propagate_arc_seq(ws, float(x0[0]) / L, float(x0[1]) / V, u, np.diff(t))
        return np.array([x1, x2]) * wts

    best = None
    r = final(t)
    err0 = float(np.max(np.abs(r)))
    for _ in range(iterations):
        rem = t[-1] - t[1:n]
        jump = u[:-1] - u[1:]
        if ws:
            cols = [jump * np.sin(rem), jump * np.cos(rem)]
        else:
            cols = [jump * rem, jump]
        J = np.array(cols)
        if move_end:
            ru = r / wts                            # unweighted: the dynamics' own units
            J = np.column_stack([J, [ru[1], -ws * ru[0] + u[-1]]])
        J = J * wts[:, None]
        if J.size == 0:
            return None
        step, *_ = np.linalg.lstsq(J, -r, rcond=None)
        tn = t.copy()
        tn[1:n] += step[: n - 1]
        if move_end:
            tn[-1] += step[-1]
        if np.any(np.diff(tn) <= 0) or tn[-1] > T * (1 + 4 * EPS) or not np.all(np.isfinite(tn)):
            break
        rn = final(tn)
        if not np.max(np.abs(rn)) < np.max(np.abs(r)):
            break
        t, r = tn, rn
        best = t
        if np.max(np.abs(r)) <= 1e-3 * TERMINAL_TOL:
            break
    if best is None:
        return None
    ts = best * tu
    note = (f"switch times refined by Newton on the exact dynamics (closed form missed "
            f"rest by {err0:.2g} of the initial state)")
    msg = f"{plan.message}; {note}" if plan.message else note
    return make_plan(plan.omega, plan.x0, ts[:-1], ts[1:], plan.levels, bound=plan.bound,
                     horizon=plan.horizon, kind=plan.kind, message=msg,
                     minimum_time=plan.minimum_time, infimum_fuel=plan.infimum_fuel,
                     costate=dict(plan.costate))


def _rounding_miss(plan, audit) -> bool:
    """Whether a failed audit is the closed form's known rounding and nothing else: an
    elastic plan in the near-rigid regime ``S = w t_f < 1`` whose only failure is a miss
    of at most ``1e3 eps / S^2`` of its amplitude ``r0`` (the cancellation of its angles,
    measured in the units of :func:`propagation_scale`).  Only such a plan is refined;
    any other miss (a wrong formula, a tampered plan) is refused."""
    S = plan.omega * plan.final_time
    if not (0 < S < 1) or len(audit.reasons) != 1 or "misses rest" not in audit.reasons[0]:
        return False
    f = _scaled_final(plan, plan.omega, plan.x0, plan.final_time)
    return f is not None and float(np.max(np.abs(f[0]))) <= 1e3 * EPS / S**2


def certified_plan(omega, x0, bound, horizon=None, strokes=None):
    """The minimum-fuel plan of one mode (:func:`~imsc_opt.minfuel.synthesis.modal_plan`)
    and its passed :class:`PlanAudit`; :class:`CertificationError` if the audit fails.

    A closed-form plan that misses rest by its known rounding in the near-rigid limit
    ``w T << 1`` (:func:`_rounding_miss`) is given :func:`refine_switches` once and
    audited again; the message of a refined plan says so."""
    from imsc_opt.minfuel.synthesis import modal_plan

    plan = modal_plan(omega, x0, bound, horizon, strokes)
    # judged against the inputs as given (modal_plan has validated them)
    args = (np.asarray(x0, dtype=float), float(omega), float(bound),
            None if strokes is not None else horizon)
    a = audit_plan(plan, *args)
    if not a.passed and _rounding_miss(plan, a):
        better = refine_switches(plan, args[0], args[1], args[3])
        if better is not None:
            b = audit_plan(better, *args)
            if b.passed:
                return better, b
    return plan, require(a, "plan")


@dataclass(frozen=True)
class DesignAudit:
    """Outcome of :func:`audit_design`: the modal plans' audits and the actuator claims.

    Attributes
    ----------
    passed : bool
    modes : tuple of PlanAudit
    terminal_error_relative : float
        Largest modal terminal error (each relative to its own mode's initial state).
    fuel_lower_bound : float
        Proven lower bound of the actuator fuel: ``modal fuel infimum / ||C||_1``
        (``||N(t)||_1 = ||C F(t)||_1 <= ||C||_1 ||F(t)||_1``, 5.10), and of the modal fuel:
        ``sum`` of the modal infima.
    force_error : float
        Bound on the rounding of the recomputed forces ``F = C^-1 N`` (2.75).
    reasons : tuple of str
    """

    passed: bool
    modes: tuple
    terminal_error_relative: float
    fuel_lower_bound: float
    modal_fuel_lower_bound: float
    force_error: float
    reasons: tuple

    def to_dict(self) -> dict:
        return {"passed": self.passed, "terminal_error_relative": self.terminal_error_relative,
                "fuel_lower_bound": self.fuel_lower_bound,
                "modal_fuel_lower_bound": self.modal_fuel_lower_bound,
                "force_error": self.force_error, "reasons": list(self.reasons),
                "modes": [m.to_dict() for m in self.modes]}


def audit_design(d) -> DesignAudit:
    """Audit a :class:`~imsc_opt.minfuel.synthesis.CaseDesign`.

    Every modal plan is audited (:func:`audit_plan`) against the case's modal state, its
    bound ``Nhat_r`` and the common final time.  The actuator forces are recomputed from
    the plans' controls on the synthesis grid and the claims are re-derived from them:
    each ``|F_i| <= M_i`` flag (true or false) must agree with the recomputed peak beyond
    the forward-error bound of the solve, and so must the sum bound claim and the
    actuator fuel, which must also be at least ``modal infimum / ||C||_1``.
    """
    b, syn = d.bounds, d.synthesis
    reasons = []
    modes = []
    for r, p in enumerate(d.plans):
        a = audit_plan(p, d.x0[r], d.omega[r], b.Nhat[r], d.horizon)
        modes.append(a)
        reasons += [f"mode {r + 1}: {t}" for t in a.reasons]
    terr = max((m.terminal_error_relative for m in modes), default=0.0)
    lb_modal = float(sum(m.fuel_lower_bound for m in modes))
    lb = lb_modal / b.norm1_C
    t = syn.times
    err = 0.0
    if t.size > 1:
        mid = 0.5 * (t[:-1] + t[1:])
        Nm = np.array([p.control(mid) for p in d.plans]).reshape(len(d.plans), mid.size)
        c = b.C.shape[0]
        # The synthesised forces must realise the modal plans: C F_syn = N (2.75), checked
        # by multiplication (no solve, so a faulty solver cannot vouch for itself).  A
        # backward-stable solve leaves a residual of a few c eps ||C||_1 ||F||_1 per
        # interval; 1e3 c eps of that scale is far above rounding and far below any real
        # error (a wrong force differs by O(||F||)).
        Fs = np.asarray(syn.actuator_force, float)
        if Fs.shape == Nm.shape:
            scale = b.norm1_C * np.abs(Fs).sum(axis=0) + np.abs(Nm).sum(axis=0)
            rs = np.abs(b.C @ Fs - Nm).sum(axis=0)
            worst = float(np.max(rs / np.maximum(scale, np.finfo(float).tiny)))
            if worst > 1e3 * c * EPS:
                reasons.append(f"the synthesised actuator forces do not realise the modal "
                               f"plans: ||C F - N||_1 is {worst:.3g} of its scale (2.75)")
        else:
            reasons.append(f"the synthesised forces have shape {Fs.shape}, expected "
                           f"{Nm.shape} (actuators x intervals)")
        F = np.linalg.solve(b.C, Nm)
        # forward error of the solve: |dF| <= ||C^-1||_1 ||C F - N||_1 per interval, plus
        # the rounding of C F itself (c eps ||C||_1 ||F||_1)
        res = np.abs(b.C @ F - Nm).sum(axis=0)
        rel = res / np.maximum(b.norm1_C * np.abs(F).sum(axis=0) + np.abs(Nm).sum(axis=0),
                               np.finfo(float).tiny)
        if float(np.max(rel, initial=0.0)) > 1e3 * c * EPS:
            reasons.append("the recomputed forces C^-1 N do not satisfy C F = N to rounding: "
                           "the linear solver failed")
        err = float(np.max(b.norm1_Cinv * (res + c * EPS * b.norm1_C
                                           * np.abs(F).sum(axis=0))))
        peak = np.abs(F).max(axis=1)
        for i in range(c):
            Mi = float(b.M[i])
            claim = bool(syn.within_bounds[i])
            if claim and peak[i] - err > Mi * (1 + 1e-12):
                reasons.append(f"actuator {i + 1}: |F| <= M claimed but the recomputed peak "
                               f"{peak[i]:.12g} exceeds M = {Mi:g}")
            if not claim and peak[i] + err <= Mi:
                reasons.append(f"actuator {i + 1}: |F| > M claimed but the recomputed peak "
                               f"{peak[i]:.12g} is within M = {Mi:g}")
        ssum = float(np.abs(F).sum(axis=0).max())
        if syn.sum_bound_holds and ssum - c * err > syn.sum_bound * (1 + 1e-12):
            reasons.append(f"sum |F_i| <= sum M_i claimed but the recomputed maximum "
                           f"{ssum:.12g} exceeds {syn.sum_bound:g}")
        fuel = float((np.abs(F) @ np.diff(t)).sum())
        tol = c * err * float(t[-1]) + _fuel_margin(F.size, fuel)
        if abs(fuel - syn.fuel) > tol:
            reasons.append(f"actuator fuel {syn.fuel!r} differs from the recomputed {fuel!r}")
    if not syn.fuel >= lb * (1 - terr) - _fuel_margin(syn.actuator_force.size, lb):
        reasons.append(f"actuator fuel {syn.fuel!r} is below the proven lower bound {lb!r} "
                       "(modal infimum / ||C||_1)")
    return DesignAudit(passed=not reasons, modes=tuple(modes), terminal_error_relative=terr,
                       fuel_lower_bound=lb, modal_fuel_lower_bound=lb_modal,
                       force_error=err, reasons=tuple(reasons))


def certified_design(case=None, *, what: str | None = None, **kwargs):
    """The case's IMSC design (:func:`~imsc_opt.minfuel.synthesis.design_case`, same
    arguments) and its passed :class:`DesignAudit`; :class:`CertificationError` naming
    ``what`` (default ``"IMSC design of <case>"``) if the audit fails (:func:`require`).

    Every command that prints a number of the design (``minfuel``, ``gap``, the atlas)
    obtains it here, so none prints a design that misses rest or breaks a claim."""
    from imsc_opt.minfuel.synthesis import design_case

    d = design_case(case, **kwargs)
    return d, require(audit_design(d), what or f"IMSC design of {d.case}")
