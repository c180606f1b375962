"""Checks of ``imsc-opt verify`` for the sensitivities (:mod:`imsc_opt.sensitivity`).

Each compares a number the ``sensitivity`` command prints with something computed
without its formula: the switch-time, fuel and final-time derivatives with central
differences of the closed forms re-solved at ``p +- h``; the terminal-offset derivatives
with differences of the plans' own arc-by-arc propagation
(:attr:`~imsc_opt.minfuel.plan.Plan.final_state`); the tolerated frequency errors' brackets
and roots, and the jitter rates, by that same propagation.  Registered in
:data:`imsc_opt.verify.CHECK_MODULES` (group ``sensitivity``).
"""

from __future__ import annotations

import numpy as np

from imsc_opt.verify.result import check, not_applicable

GROUPS = ("sensitivity",)
#: relative step of the central differences (see derivative_vs_difference)
STEP = 1e-7


def case_results(ctx):
    """``(design, CaseSensitivity)`` of the context's case with the command's defaults,
    computed once per context: what these checks check, and what the report's
    sensitivity section shows."""
    cache = ctx.__dict__.setdefault("_sensitivity", {})
    if not cache:
        from imsc_opt.minfuel.synthesis import design_case
        from imsc_opt.sensitivity import plan_sensitivity

        d = design_case(setup=ctx.setup)
        cache["design"] = d
        cache["result"] = plan_sensitivity(design=d)
    return cache["design"], cache["result"]


def _live(ctx):
    d, r = case_results(ctx)
    return [(p, m) for p, m in zip(d.plans, r.modes) if m.sensitivity.derivatives]


def _observe(omega, x1, x2, N, T):
    """Every stroke edge (start and end of each arc of non-zero control), the fuel and
    the final time of the closed-form plans at arrays of parameters, from the solvers
    and their own plans (:meth:`ElasticSolution.plan`, :meth:`RigidSolution.plan`; no derivative
    computed).  A list of 1-D arrays, one per row."""
    from imsc_opt.minfuel.elastic import elastic_solve
    from imsc_opt.minfuel.rigid import rigid_solve

    elastic = bool(np.all(np.asarray(omega) > 0))
    sol = elastic_solve(x1, x2, omega, N, T) if elastic else rigid_solve(x1, x2, N, T)
    out = []
    for i in range(np.size(x1)):
        p = sol.plan(i)
        on = p.levels != 0
        edges = np.column_stack([p.starts[on], p.ends[on]]).ravel()
        # the solver's fuel (its closed form), not the plan's sum over rounded times
        out.append(np.concatenate([edges, [float(sol.fuel.ravel()[i]), p.final_time]]))
    return out


def derivative_vs_difference(ctx):
    """Every printed (unflagged) derivative of every stroke edge, the fuel and the final
    time agrees with central differences of the closed form (step 1e-7 of the
    parameter's scale).  Error: ``|fd - d| / (|d| + size / scale)``, ``size`` the final time (edges)
    or the quantity itself.
    Tolerance 1e-6: truncation ``(h / dist)^2 <= 1e-8`` for a derivative at least
    ``1e-3`` of the scale from a structure change (nearer ones are flagged, not printed),
    rounding ``~eps / h``; a wrong derivative shows as its own relative error."""
    live = _live(ctx)
    if not live:
        return not_applicable("sensitivity.derivative_vs_difference",
                              "no excited controlled mode")
    errs, n = [], 0
    for _, m in live:
        s = m.sensitivity
        vals = {"omega": s.omega, "bound": s.bound, "x1": s.x0[0], "x2": s.x0[1],
                "T": s.horizon}
        ds = [d for d in s.derivatives if not d.flagged]
        if not ds:
            continue
        # every stencil point of the plan in one vectorised solve: row 0 the plan, then
        # p + h, p - h for each derivative
        cols = {k: [v] for k, v in vals.items()}
        for d in ds:
            for sg in (1, -1):
                for k in cols:
                    cols[k].append(vals[k] + (sg * STEP * d.scale if k == d.parameter
                                              else 0.0))
        q = _observe(*(np.array(cols[k]) for k in ("omega", "x1", "x2", "bound", "T")))
        for i, d in enumerate(ds):
            h = STEP * d.scale
            an = np.array([*d.edges, d.fuel, d.final_time])
            if not q[1 + 2 * i].size == q[2 + 2 * i].size == an.size:
                errs.append(float("inf"))        # the stencil left the structure
                continue
            fd = (q[1 + 2 * i] - q[2 + 2 * i]) / (2 * h)
            # each quantity's own size: the final time for the edges, the fuel, t_f
            size = np.concatenate([np.full(an.size - 2, q[0][-1]), q[0][-2:]])
            errs.append(float(np.max(np.abs(fd - an) / (np.abs(an) + size / d.scale))))
            n += 1
    if not errs:
        return not_applicable("sensitivity.derivative_vs_difference",
                              "every derivative is flagged (near a structure change)")
    return check("sensitivity.derivative_vs_difference", max(errs), 1e-6,
                 f"{n} derivatives of {len(live)} plans against central differences of "
                 "the re-solved closed forms")


def _final(plan, omega):
    from imsc_opt.minfuel.plan import make_plan

    return make_plan(omega, plan.x0, plan.starts, plan.ends, plan.levels).final_state


def offset_predictor(ctx):
    """The frequency offset's first and second derivatives (exact propagation
    differentiated) agree with central differences of the plan's own propagation on the
    perturbed mode (steps 1e-6 and 1e-4 of omega).  Error: the larger of the first's
    relative error / 1e-6 and the second's / 1e-3 (energy norm ``|(w x1, x2)|``), tolerance
    1: truncation ``(w t_f h)^2`` and rounding ``eps / h^k`` stay below both."""
    live = [(p, m) for p, m in _live(ctx) if p.omega > 0 and m.offsets]
    if not live:
        return not_applicable("sensitivity.offset_predictor", "no excited elastic mode")
    worst = 0.0
    for p, m in live:
        o = m.offsets[0]
        w = p.omega
        sc = np.array([w, 1.0])
        h1, h2 = 1e-6, 1e-4
        d1 = (_final(p, w * (1 + h1)) - _final(p, w * (1 - h1))) / (2 * h1)
        d2 = (_final(p, w * (1 + h2)) - 2 * p.final_state + _final(p, w * (1 - h2))) / h2**2
        e1 = np.linalg.norm((np.array(o.first) - d1) * sc) / np.linalg.norm(d1 * sc)
        e2 = np.linalg.norm((np.array(o.second) - d2) * sc) / np.linalg.norm(d2 * sc)
        worst = max(worst, e1 / 1e-6, e2 / 1e-3)
    return check("sensitivity.offset_predictor", worst, 1.0,
                 f"terminal-offset derivatives of {len(live)} elastic plans against "
                 "differences of their exact propagation (normalised: 1 = tolerance)")


def _fraction(plan, eps):
    w = plan.omega * (1 + eps)
    x = _final(plan, w)
    e0 = plan.x0[1] ** 2 + (w * plan.x0[0]) ** 2
    return float((x[1] ** 2 + (w * x[0]) ** 2) / e0)


def tolerance_bracket(ctx):
    """Each tolerated frequency error is bracketed on both sides by a sign change of
    ``E/E0 - level`` recomputed by the plan's own propagation, and the root leaves
    ``level`` to 1e-8.  Error: ``max(f_in, -f_out, 0) + |f(root)|``, tolerance 1e-8."""
    d, r = case_results(ctx)
    rows = [(p, m) for p, m in zip(d.plans, r.modes) if m.tolerance is not None]
    if not rows:
        return not_applicable("sensitivity.tolerance_bracket", "no excited elastic mode")
    worst, n = 0.0, 0
    for p, m in rows:
        t = m.tolerance
        for root, br in ((t.minus, t.bracket_minus), (t.plus, t.bracket_plus)):
            if not br:
                worst = max(worst, np.inf)   # a side without a bracket is not proven
                continue
            lo, hi = br[0], br[1]
            f_in, f_out = _fraction(p, lo) - t.level, _fraction(p, hi) - t.level
            worst = max(worst, f_in, -f_out, 0.0) + abs(_fraction(p, root) - t.level)
            n += 1
    return check("sensitivity.tolerance_bracket", worst, 1e-8,
                 f"{n} tolerated-error roots: brackets and roots by exact propagation")


def jitter_rate(ctx):
    """The jitter rate ``c`` (``E/E0 ~ c dt^2``) of every switch agrees with the plan
    propagated with that switch moved by ``dt = 1e-4 / w`` (its own propagation), and the
    printed ``dt`` for the level leaves it to 1e-8.  Error: relative (the rate's
    ``O((w dt)^2) = 1e-8`` truncation included), tolerance 1e-6."""
    from imsc_opt.minfuel.plan import make_plan

    d, r = case_results(ctx)
    rows = [(p, m) for p, m in zip(d.plans, r.modes) if m.jitter]
    if not rows:
        return not_applicable("sensitivity.jitter_rate", "no excited elastic mode")
    worst, n = 0.0, 0

    def moved(p, t, dt):
        s = np.where(p.starts == t, p.starts + dt, p.starts)
        e = np.where(p.ends == t, p.ends + dt, p.ends)
        x = make_plan(p.omega, p.x0, s, e, p.levels).final_state
        return float((x[1] ** 2 + (p.omega * x[0]) ** 2)
                     / (p.x0[1] ** 2 + (p.omega * p.x0[0]) ** 2))

    for p, m in rows:
        for j in m.jitter:
            dt = 1e-4 / p.omega
            worst = max(worst, abs(moved(p, j.time, dt) / dt**2 - j.rate) / j.rate)
            if np.isfinite(j.late):
                worst = max(worst, abs(moved(p, j.time, j.late) - r.level) / 1e-2)
            n += 1
    return check("sensitivity.jitter_rate", worst, 1e-6,
                 f"{n} switches: jitter rates and budgets by exact propagation of the "
                 "plan with the switch moved")


CHECKS = [derivative_vs_difference, offset_predictor, tolerance_bracket, jitter_rate]
