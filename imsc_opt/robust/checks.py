"""Independent checks of a certified robust plan, and their ``imsc-opt verify`` group.

Nothing here evaluates the closed-form terminal state ``W(omega)`` of
:mod:`imsc_opt.robust.modes` or the interval proof: the plan is propagated exactly, step
by step, with the matrix exponential of the mode's zero-order-hold system

    d/dt [q, q', u] = [[0, 1, 0], [-omega^2, 0, b], [0, 0, 0]] [q, q', u]

(one ``expm`` per frequency, all frequencies at once; the rigid mode likewise with
``[[0, 1, 0], [0, 0, g], [0, 0, 0]]``), and

* :func:`check_scan` evaluates the residual, in the problem's norm, at frequencies of the
  interval that the design never used (a grid offset from the exchange set and from the
  proof's cell ends by an irrational fraction of its spacing), at both end gains, and fails
  on any value above ``epsilon`` (a leak); with a rigid move, also the move's error; with
  an uncertain damping ratio, at seeded random ``(omega, zeta)`` pairs of the rectangle
  and its corners (:func:`damped_scan_points`), the damped mode's system having ``-2 zeta
  omega`` at ``[1, 1]``;
* :func:`check_band` does the same inside a verified band and just outside its ends
  (where the residual must exceed the tolerance, else the band would be wider);
* :func:`check_fuel_certificate` rebuilds the outer relaxation's rows from the same
  propagation and re-evaluates the weak-duality bound at the multipliers the plan carries
  (:attr:`~imsc_opt.robust.exchange.FuelInterval.multipliers`): the reported lower bound
  must not exceed it, and the reported upper bound must be the plan's fuel
  ``sum |u_k| dt`` within ``|u_k| <= M``.

For ``imsc-opt verify`` (:data:`CHECKS`, group ``robust``): on a case with an actuator
set, the controlled mode the case's initial state excites first (lowest elastic) is made
robust over +-5 % (:func:`~imsc_opt.robust.study.study_problem`, 60 steps) and its plan is
checked as above, and so is the nominal plan (the same problem on ``omega0`` alone, the
reference of ``imsc-opt robust``'s "above the nominal minimum fuel"); a case without an
actuator set, or without an excited elastic controlled mode, gets ``n/a`` with the
reason, and so does a case whose robust problem is proven infeasible at its horizon (one
not certified otherwise fails).  The same problem's robust minimum time
(:func:`~imsc_opt.robust.min_time.robust_min_time`, on the grid of step horizon / 60) is
re-certified by :func:`check_min_time`: the plan at ``T_hi`` on a fresh scan, the
infeasibility certificate at ``T_lo`` re-evaluated from propagated rows, the bracket one
step wide.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.errors import CertificationError
from imsc_opt.verify.result import CheckResult, check, not_applicable

__all__ = ["GROUPS", "CHECKS", "SCAN_POINTS", "terminal_states", "independent_residual",
           "rigid_state", "scan_frequencies", "damped_scan_points", "check_scan", "check_band",
           "check_fuel_certificate", "check_infeasibility", "check_min_time",
           "robust_plan_checks", "robust_min_time_checks"]

GROUPS = ("robust",)
#: Frequencies of the verify scan (one 3 x 3 ``expm`` each).
SCAN_POINTS = 4001
#: Relative slack of a residual against its tolerance: the propagation's rounding
#: (``N`` steps of products of entries of size 1, about ``N eps`` relative on the state,
#: hence ``1e-13`` on the residual for ``N <= 1000``), with four orders of margin.
SCAN_SLACK = 1e-9
#: Entry-wise agreement assumed between the propagated rows and exact ones (relative to
#: the largest entry): ``N`` products of ``expm`` entries, each within a few ``eps``.
ROW_ACCURACY = 1e-12
_GOLDEN = (np.sqrt(5.0) - 1) / 2


def _step_maps(omega, dt: float, gain: float, zeta=None):
    """``expm`` of the augmented system over one step, for every frequency (with the
    damping ratio ``zeta``, broadcast against ``omega``: the entry ``-2 zeta omega`` at
    ``[1, 1]``)."""
    from scipy.linalg import expm

    w = np.atleast_1d(np.asarray(omega, dtype=float))
    if zeta is not None:
        w, z = np.broadcast_arrays(w, np.atleast_1d(np.asarray(zeta, dtype=float)))
    A = np.zeros((w.size, 3, 3))
    A[:, 0, 1] = 1.0
    A[:, 1, 0] = -w ** 2
    A[:, 1, 2] = gain
    if zeta is not None:
        A[:, 1, 1] = -2 * z * w
    return expm(A * dt)


def terminal_states(problem, levels, omega, gain: float | None = None,
                    zeta=None) -> np.ndarray:
    """``q(T) + i q'(T) / omega`` of the grid levels at each frequency (and damping ratio
    ``zeta``, broadcast against ``omega``; None: undamped), by exact propagation (module
    docstring)."""
    u = np.asarray(levels, dtype=float)
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    if zeta is not None:
        w = np.broadcast_arrays(w, np.atleast_1d(np.asarray(zeta, dtype=float)))[0]
    E = _step_maps(w, problem.T / u.size, float(problem.gain if gain is None else gain),
                   zeta)
    F, g = E[:, :2, :2], E[:, :2, 2]
    x = np.tile([float(problem.q0), float(problem.v0)], (w.size, 1))
    for uk in u:
        x = np.einsum("nij,nj->ni", F, x) + g * uk
    return x[:, 0] + 1j * x[:, 1] / w


def independent_residual(problem, levels, omega, zeta=None) -> np.ndarray:
    """The residual in the problem's norm (amplitude over the move, or energy over the
    initial energy), the larger of the two end gains, by :func:`terminal_states` (at the
    damping ratios ``zeta``, broadcast against ``omega``, when given)."""
    w = np.atleast_1d(np.asarray(omega, dtype=float))
    if zeta is not None:
        w = np.broadcast_arrays(w, np.atleast_1d(np.asarray(zeta, dtype=float)))[0]
    amp = np.max([np.abs(terminal_states(problem, levels, w, g, zeta))
                  for g in problem.gains], axis=0)
    if problem.norm == "amplitude":
        return amp / abs(float(problem.move))
    return amp ** 2 / (problem.q0 ** 2 + (problem.v0 / w) ** 2)


def rigid_state(problem, levels) -> tuple[float, float]:
    """``(y(T), y'(T))`` of the rigid mode from rest, by exact propagation."""
    from scipy.linalg import expm

    u = np.asarray(levels, dtype=float)
    A = np.zeros((3, 3))
    A[0, 1], A[1, 2] = 1.0, float(problem.rigid_gain)
    E = expm(A * problem.T / u.size)
    x = np.zeros(2)
    for uk in u:
        x = E[:2, :2] @ x + E[:2, 2] * uk
    return float(x[0]), float(x[1])


def scan_frequencies(lo: float, hi: float, points: int = SCAN_POINTS, avoid=()) -> np.ndarray:
    """``points`` frequencies of ``[lo, hi]`` offset from the equal grid (and so from the
    exchange set's ends and the proof's cell ends) by the golden fraction of the spacing;
    any that coincides with a frequency of ``avoid`` is dropped."""
    if hi <= lo:
        return np.array([lo])
    h = (hi - lo) / points
    w = lo + h * (np.arange(points) + _GOLDEN)
    avoid = np.asarray(list(avoid), dtype=float)
    if avoid.size:
        d = np.min(np.abs(w[:, None] - avoid[None, :]), axis=1)
        w = w[d > 1e-12 * hi]
    return w


def damped_scan_points(problem, points: int = SCAN_POINTS, seed: int = 0):
    """``(omega, zeta)``: ``points`` pairs drawn uniformly from the rectangle
    ``[omega_lo, omega_hi] x [0, zeta_max]`` by a seeded generator (the same pairs on any
    machine, none of them the design's), the four corners added."""
    rng = np.random.default_rng(seed)
    lo, hi, zm = float(problem.omega_lo), float(problem.omega_hi), float(problem.zeta_max)
    w = np.concatenate([rng.uniform(lo, hi, points), [lo, lo, hi, hi]])
    z = np.concatenate([rng.uniform(0.0, zm, points), [0.0, zm, 0.0, zm]])
    return w, z


def check_scan(problem, levels, samples=(), points: int = SCAN_POINTS,
               name: str = "robust.independent_scan") -> CheckResult:
    """The plan's residual on a fresh scan of the whole interval (module docstring).

    ``error`` is the largest residual over ``epsilon`` (and, with a rigid move, the move's
    relative error over :data:`~imsc_opt.optimum.certificate.TERMINAL_TOL`, whichever
    is larger); the tolerance is ``1 + SCAN_SLACK``.
    """
    from imsc_opt.optimum.certificate import TERMINAL_TOL

    if problem.zeta_max:
        w, z = damped_scan_points(problem, points)
        r = independent_residual(problem, levels, w, z)
        k = int(np.argmax(r))
        detail = (f"{w.size} random (omega, zeta) pairs of [{problem.omega_lo:.6g}, "
                  f"{problem.omega_hi:.6g}] rad/s x [0, {problem.zeta_max:g}], expm "
                  f"propagation of the damped mode: max residual {r[k]:.6g} at omega = "
                  f"{w[k]:.8g}, zeta = {z[k]:.6g} (epsilon {problem.epsilon:g})")
    else:
        w = scan_frequencies(problem.omega_lo, problem.omega_hi, points, samples)
        r = independent_residual(problem, levels, w)
        k = int(np.argmax(r))
        where = (f"the single frequency {problem.omega0:.8g} rad/s" if
                 problem.omega_hi <= problem.omega_lo else
                 f"{w.size} frequencies of [{problem.omega_lo:.6g}, "
                 f"{problem.omega_hi:.6g}] rad/s not used by the design")
        detail = (f"{where}, expm propagation: max residual {r[k]:.6g} at {w[k]:.8g} "
                  f"(epsilon {problem.epsilon:g})")
    err = float(r[k] / problem.epsilon)
    if problem.move is not None:
        y, v = rigid_state(problem, levels)
        rig = max(abs(y - problem.move), abs(v)) / abs(float(problem.move))
        err = max(err, rig / TERMINAL_TOL)
        detail += f"; rigid move error {rig:.2e} (tolerance {TERMINAL_TOL:g})"
    return check(name, err, 1 + SCAN_SLACK, detail)


def check_band(problem, levels, band, tol: float, points: int = SCAN_POINTS,
               name: str = "robust.verified_band") -> CheckResult:
    """A verified band (``omega / omega0``) re-checked: the residual at most ``tol`` at
    ``points`` frequencies inside, above it just outside each bracketed end (``1e-6``
    relative beyond; an end at the search range's limit has no outside).  ``error`` is
    the largest inside value over ``tol`` or, when an outside value is within ``tol``
    (the band is wider than reported), ``2``."""
    w0 = problem.omega0
    w = scan_frequencies(band.lo * w0, band.hi * w0, points)
    r = independent_residual(problem, levels, w)
    err = float(r.max() / tol)
    ends = [e for e, out in ((band.lo * (1 - 1e-6), band.lo_outside),
                             (band.hi * (1 + 1e-6), band.hi_outside)) if out is not None]
    ro = independent_residual(problem, levels, np.array(ends) * w0) if ends else \
        np.zeros(0)
    if not np.all(ro > tol):
        err = max(err, 2.0)
    return check(name, err, 1 + SCAN_SLACK,
                 f"band [{band.lo:.6g}, {band.hi:.6g}] omega0: max inside {r.max():.6g}, "
                 f"just outside the bracketed ends {', '.join(f'{x:.6g}' for x in ro)} "
                 f"(tolerance {tol:g})")


def _outer_rows(problem, samples, sides: int):
    """The outer polygon rows ``G u <= h`` (and the rigid rows) from propagated unit
    responses: the terminal state is ``Z = Z_free + sum_k u_k Z_k`` and ``W = e^{i w T}
    Z`` (with damping, the rows are on ``Z`` itself at each ``(omega, zeta)`` pair, as
    in :func:`~imsc_opt.robust.damping.damped_rows`); row order as
    :attr:`~imsc_opt.robust.exchange.FuelInterval.multipliers`."""
    from scipy.linalg import expm

    N, dt = problem.N, problem.dt
    rot = np.exp(-2j * np.pi * np.arange(sides) / sides)
    G, h = [], []
    damped = bool(problem.zeta_max)             # samples are (omega, zeta) pairs
    for g in problem.gains:
        for x in samples:
            w, z = (float(x[0]), float(x[1])) if damped else (float(x), None)
            E = _step_maps(w, dt, g, z)[0]
            F, col = E[:2, :2], E[:2, 2]
            resp = np.zeros((N, 2))
            acc = col.copy()
            for k in range(N - 1, -1, -1):           # Z_k = F^(N-1-k) col
                resp[k] = acc
                acc = F @ acc
            free = np.linalg.matrix_power(F, N) @ np.array([problem.q0, problem.v0])
            ph = 1.0 if damped else np.exp(1j * w * problem.T)
            Zk = ph * (resp[:, 0] + 1j * resp[:, 1] / w)
            Zf = ph * (free[0] + 1j * free[1] / w)
            G.append((rot[:, None] * Zk[None, :]).real)
            h.append(float(problem.scale(w)) - (rot * Zf).real)
    Aeq = beq = None
    if problem.move is not None:
        A = np.zeros((3, 3))
        A[0, 1], A[1, 2] = 1.0, float(problem.rigid_gain)
        E = expm(A * dt)
        Aeq = np.zeros((2, N))
        acc = E[:2, 2].copy()
        for k in range(N - 1, -1, -1):
            Aeq[:, k] = acc
            acc = E[:2, :2] @ acc
        beq = np.array([float(problem.move), 0.0])
    return np.vstack(G), np.concatenate(h), Aeq, beq


def _dual_value(problem, samples, sides: int, multipliers):
    """The weak-duality value ``-lam^T h - nu^T beq - M sum_k (|H_k| - dt)_+`` of the outer
    relaxation at ``multipliers``, from propagated rows (:func:`_outer_rows`), and the
    allowance of :data:`ROW_ACCURACY` on it; None when the multipliers do not fit the
    rows."""
    p = problem
    G, h, Aeq, beq = _outer_rows(p, samples, sides)
    mult = np.asarray(multipliers, dtype=float)
    m = G.shape[0]
    if mult.size != m + (0 if Aeq is None else 2):
        return None
    lam, nu = np.maximum(mult[:m], 0.0), mult[m:]
    H = G.T @ lam
    value = -float(lam @ h)
    allow = ROW_ACCURACY * float(np.abs(G).max()) * float(lam.sum()) * (
        float(p.bound) * p.N + 1.0)
    if Aeq is not None:
        H = H + Aeq.T @ nu
        value -= float(nu @ beq)
        allow += ROW_ACCURACY * float(np.abs(Aeq).max()) * float(np.abs(nu).sum()) * (
            float(p.bound) * p.N + 1.0)
    value -= float(p.bound) * float(np.sum(np.maximum(np.abs(H) - p.dt, 0.0)))
    return value, allow


def check_fuel_certificate(plan, name: str = "robust.fuel_certificate") -> list:
    """The robust plan's fuel interval re-evaluated (module docstring): two results,
    ``<name>.lower`` (the reported lower bound against the weak-duality value recomputed
    at the plan's multipliers, with the allowance of :data:`ROW_ACCURACY`) and
    ``<name>.upper`` (the reported fuel against ``sum |u_k| dt``, levels within the
    bound)."""
    p, fi = plan.problem, plan.fuel_interval
    u = np.asarray(plan.levels, dtype=float)
    fuel = float(np.sum(np.abs(u)) * p.dt)
    over = float(max(np.max(np.abs(u)) - float(p.bound), 0.0))
    up = check(f"{name}.upper", (abs(fi.upper - fuel) + over) / max(fuel, 1e-300), 1e-12,
               f"reported fuel {fi.upper:.12g} against sum |u_k| dt = {fuel:.12g}, "
               f"max |u_k| - M = {over:.2e}")
    dual = _dual_value(p, plan.samples, fi.sides, fi.multipliers)
    if dual is None:
        return [up, check(f"{name}.lower", float("nan"), 0.0,
                          f"{len(fi.multipliers)} multipliers for the rows of "
                          f"{len(plan.samples)} frequencies: not re-evaluable")]
    value, allow = dual
    return [up, lower_bound_check(f"{name}.lower", fi.lower, value, allow, fuel)]


def lower_bound_check(name: str, lower: float, value: float, allow: float,
                      fuel: float) -> CheckResult:
    """A reported lower bound against the weak-duality value recomputed from propagated
    rows: it may exceed it by at most the evaluation allowance (relative to the fuel)."""
    excess = max(lower - value, 0.0)
    return check(name, excess / max(fuel, 1e-300), allow / max(fuel, 1e-300),
                 f"reported lower bound {lower:.12g}, weak-duality value recomputed from "
                 f"propagated rows {value:.12g} (allowance {allow:.2e}); interval "
                 f"[{lower:.8g}, {fuel:.8g}]")


def check_infeasibility(cert, name: str = "robust.min_time.infeasibility") -> CheckResult:
    """An infeasibility certificate
    (:class:`~imsc_opt.robust.min_time.InfeasibleHorizon`) re-evaluated: the weak-duality
    value at its multipliers, from propagated rows, less its allowance, must exceed
    ``M T`` (the most fuel any plan of the horizon can spend).  ``error`` is ``M T`` over
    that value (below 1 passes); multipliers that do not fit the rows fail."""
    p = cert.problem
    limit = float(p.bound) * p.T
    dual = _dual_value(p, cert.samples, cert.sides, cert.multipliers)
    if dual is None:
        return check(name, float("nan"), 0.0, f"{len(cert.multipliers)} multipliers for "
                     f"the rows of {len(cert.samples)} frequencies: not re-evaluable")
    value, allow = dual
    proven = value - allow
    err = limit / proven if proven > 0 else float("inf")
    return check(name, err, 1.0,
                 f"T = {p.T:.6g} s ({p.N} steps): weak-duality value recomputed from "
                 f"propagated rows {value:.6g} (allowance {allow:.2e}) against M T = "
                 f"{limit:.6g} at {len(cert.samples)} frequencies: no plan exists")


def check_min_time(result, points: int = SCAN_POINTS, name: str = "robust.min_time"
                   ) -> list:
    """A robust minimum time (:class:`~imsc_opt.robust.min_time.RobustMinTime`)
    re-certified: ``<name>.plan_scan`` (the plan at ``T_hi`` on a fresh scan, exact
    propagation, :func:`check_scan`), ``<name>.fuel_certificate.upper`` and ``.lower``
    (its fuel interval, :func:`check_fuel_certificate`), ``<name>.infeasibility`` (the
    certificate at
    ``T_lo``, :func:`check_infeasibility`) and ``<name>.bracket`` (the two problems are
    the grid's: horizons ``steps dt`` with ``steps`` steps, ``T_lo < T_hi``; ``error`` is
    the bracket's width in steps, at most 1 when certified; an inconsistent bracket
    fails)."""
    p = result.plan.problem
    out = [check_scan(p, result.plan.levels, result.plan.samples, points,
                      name=f"{name}.plan_scan")]
    out += check_fuel_certificate(result.plan, name=f"{name}.fuel_certificate")
    cert = result.infeasible
    if cert is None:
        out.append(check(f"{name}.infeasibility", float("nan"), 0.0,
                         "no infeasibility certificate: the lower end is not proven"))
        return out + [check(f"{name}.bracket", float("nan"), 0.0, "no lower end")]
    out.append(check_infeasibility(cert, name=f"{name}.infeasibility"))
    dt, q = result.dt, cert.problem
    grid = max(abs(p.T - p.N * dt), abs(q.T - q.N * dt), abs(p.T - result.T_hi),
               abs(q.T - result.T_lo)) <= 1e-12 * p.T
    steps = p.N - q.N
    err = float(steps) if grid and steps >= 1 else float("inf")
    out.append(check(f"{name}.bracket", err, 1.0,
                     f"T in ({q.T:.6g}, {p.T:.6g}] s: {steps} step(s) of dt = {dt:.6g} s "
                     f"between the proven infeasible and the proven feasible horizon"))
    return out


def _case_problem(ctx):
    """The robust problem ``imsc-opt verify`` examines on a case (module docstring):
    ``(problem, mode)``, or ``(None, why)`` when none applies."""
    from imsc_opt.robust.study import study_problem

    case = ctx.case
    if not (case.actuators or case.actuator_dofs):
        return None, "no actuator set: no controlled mode to make robust"
    s = ctx.setup
    w = np.asarray(s.omega_controlled, dtype=float)
    excited = [r for r in range(s.c) if w[r] > 0 and
               (s.initial.displacement[r] != 0 or s.initial.velocity[r] != 0)]
    if not excited:
        return None, "no elastic controlled mode is excited by the case's initial state"
    mode = excited[0] + 1
    p, _ = study_problem(case.name, delta=0.05, epsilon=0.01, mode=mode, steps=60, setup=s)
    return p, mode


def _tagged(results, tag: str) -> list:
    return [CheckResult(name=c.name, passed=c.passed, error=c.error, tolerance=c.tolerance,
                        detail=c.detail + tag, status=c.status) for c in results]


def robust_plan_checks(ctx) -> list:
    """The ``robust`` group of ``imsc-opt verify`` (module docstring)."""
    from imsc_opt.robust.baselines import verified_band
    from imsc_opt.robust.exchange import robust_min_fuel

    names = ("robust.independent_scan", "robust.verified_band",
             "robust.fuel_certificate.upper", "robust.fuel_certificate.lower",
             "robust.nominal_scan", "robust.nominal_certificate.upper",
             "robust.nominal_certificate.lower")
    p, mode = _case_problem(ctx)
    if p is None:
        return [not_applicable(n, mode) for n in names]
    try:
        rp = robust_min_fuel(p)
    except CertificationError as exc:
        if "infeasible (proven" not in str(exc):
            raise                               # not certified: the check fails
        return [not_applicable(n, f"the robust problem of mode {mode} has no plan at the "
                                  f"case's horizon (proven): {exc}") for n in names]
    if not rp.robust:
        return [check(n, float("nan"), 0.0, f"mode {mode}: robust plan not certified "
                      f"({rp.proof.reason})") for n in names]
    vb = verified_band(p, rp.plan)
    out = [check_scan(p, rp.levels, rp.samples), check_band(p, rp.levels, vb.band,
                                                            p.epsilon)]
    out += check_fuel_certificate(rp)
    # the nominal plan (omega0 alone), the other end of "above the nominal minimum fuel"
    nom = robust_min_fuel(p.with_band(p.omega0, p.omega0))
    out.append(check_scan(nom.problem, nom.levels, name="robust.nominal_scan"))
    out += check_fuel_certificate(nom, name="robust.nominal_certificate")
    return _tagged(out, f" [mode {mode}, +-5 %]")


def robust_min_time_checks(ctx) -> list:
    """The robust minimum time of the case's robust problem (the one of
    :func:`robust_plan_checks`: its grid step is the case's horizon over 60 steps),
    re-certified by :func:`check_min_time`; when the least feasible horizon is two steps
    (the grid's floor, nothing below it to prove infeasible) the search is repeated on
    the grid of step ``T_hi / 30`` (up to three times).  A bracket left wider than one
    step (a horizon between the two proofs closes neither) is not certified, and the
    command refuses it (exit 3): its rows are ``n/a`` with that reason.  ``n/a`` as there,
    and when the case's horizon has no robust plan (the search starts there)."""
    from imsc_opt.robust.min_time import robust_min_time

    names = ("robust.min_time.plan_scan", "robust.min_time.fuel_certificate.upper",
             "robust.min_time.fuel_certificate.lower", "robust.min_time.infeasibility",
             "robust.min_time.bracket")
    p, mode = _case_problem(ctx)
    if p is None:
        return [not_applicable(n, mode) for n in names]
    try:
        r = robust_min_time(p)
        for _ in range(3):
            if r.steps_lo is not None or r.steps_hi > 2:
                break
            r = robust_min_time(p, tol=r.T_hi / 30, horizon=r.T_hi)
    except CertificationError as exc:
        if "no plan proven robust" not in str(exc):
            raise
        return [not_applicable(n, f"mode {mode}: {exc}") for n in names]
    if not r.certified:
        return [not_applicable(n, f"mode {mode}: the robust minimum time is not certified "
                                  f"on the grid of step {r.dt:.6g} s (T in ({r.T_lo:.6g}, "
                                  f"{r.T_hi:.6g}] s, {r.steps_hi - (r.steps_lo or 0)} "
                                  f"steps: a horizon between the proofs closes neither), "
                                  f"so the command refuses it (exit 3)") for n in names]
    return _tagged(check_min_time(r), f" [mode {mode}, +-5 %, grid step {r.dt:.6g} s]")


#: the damping range of the damped check of :func:`robust_damped_checks`
VERIFY_ZETA_MAX = 0.05


def robust_damped_checks(ctx) -> list:
    """The case's robust problem (that of :func:`robust_plan_checks`) with the damping
    ratio uncertain in ``[0, VERIFY_ZETA_MAX]`` as well (``imsc-opt robust --zeta-max``):
    the certified plan on fresh random ``(omega, zeta)`` pairs by ``expm``
    (:func:`check_scan`) and its fuel interval re-evaluated
    (:func:`check_fuel_certificate`); ``n/a`` as there."""
    import dataclasses

    from imsc_opt.robust.exchange import robust_min_fuel

    names = ("robust.damped_scan", "robust.damped_fuel_certificate.upper",
             "robust.damped_fuel_certificate.lower")
    p, mode = _case_problem(ctx)
    if p is None:
        return [not_applicable(n, mode) for n in names]
    pd = dataclasses.replace(p, zeta_max=VERIFY_ZETA_MAX)
    try:
        rp = robust_min_fuel(pd)
    except CertificationError as exc:
        if "infeasible (proven" not in str(exc):
            raise
        return [not_applicable(n, f"the damped robust problem of mode {mode} has no plan "
                                  f"at the case's horizon (proven): {exc}") for n in names]
    if not rp.robust:
        return [check(n, float("nan"), 0.0, f"mode {mode}: damped robust plan not "
                      f"certified ({rp.proof.reason})") for n in names]
    out = [check_scan(pd, rp.levels, rp.samples, name="robust.damped_scan")]
    out += check_fuel_certificate(rp, name="robust.damped_fuel_certificate")
    return _tagged(out, f" [mode {mode}, +-5 %, zeta in [0, {VERIFY_ZETA_MAX:g}]]")


CHECKS = [robust_plan_checks, robust_min_time_checks, robust_damped_checks]
