"""Checks of the closed-form minimum-fuel controls (report Ch. V, App. B-D).

Each check compares a closed form with something independent of it: exact propagation of
the plan (the plan's arcs, not the formulas that made them), a lower bound any admissible
control must respect, a Lagrangian dual value computed by quadrature from the costate
alone, the support function of the reachable set, or the report's own formula where it is
right.  Tolerances: plans are propagated in double precision over at most a few dozen
arcs, so terminal errors are ~1e-13 relative; 1e-10 leaves room without hiding a wrong
switch time, which shows as O(1e-3) or more.  Quadrature (scipy ``quad``, 1e-13) bounds
the dual checks at 1e-8.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import quad
from scipy.optimize import brentq

from imsc_opt.verify.result import check, not_applicable

BOUNDS = (100.0, 180.0, 200.0)


def _designs(ctx):
    cache = ctx.__dict__.setdefault("_minfuel_designs", {})
    if not cache:
        from imsc_opt.minfuel.synthesis import design_case

        for M in BOUNDS:
            for T in ("case", None):
                cache[(M, T)] = design_case(setup=ctx.setup, bound=M, horizon=T)
    return cache


def case_terminal_error(ctx):
    """Every modal plan of the case (M = 100, 180, 200; the case horizon and the shortest
    common one) rests at its final time: exact propagation.

    The terminal state is measured relative to the case's largest modal initial state
    (per component), not each mode's own: a mode excited only by round-off (an
    antisymmetric mode under the symmetric impulse, at ~1e-10 of the others) cannot be
    planned to its own relative precision (``elastic.py`` documents the limit ~eps/size),
    and its absolute miss is what matters for the structure.  Tolerance 1e-10: a plan of
    a few dozen arcs propagated in double precision misses rest by ~1e-13 relative; a
    wrong switch time shows as 1e-3 or more.  A plan whose last arc ends after the common
    horizon adds 1 (simultaneous arrival, Ch. V.2).  ``n/a`` when no controlled mode is
    excited."""
    ds = _designs(ctx)
    errs, n = [], 0
    for d in ds.values():
        live = [p for p in d.plans if np.any(np.asarray(p.x0) != 0)]
        if not live:
            continue
        s1 = max(p.state_scale[0] for p in live)
        s2 = max(p.state_scale[1] for p in live)
        for p in live:
            f = p.final_state
            late = p.final_time > d.horizon * (1 + 1e-12)  # at rest, but after T
            errs.append(max(abs(f[0]) / s1, abs(f[1]) / s2) + (1.0 if late else 0.0))
            n += 1
    if not errs:
        return not_applicable("minfuel.case_terminal_error",
                              "no controlled mode of the case is excited")
    return check("minfuel.case_terminal_error", max(errs), 1e-10,
                 f"max terminal error of {n} modal plans by exact arc-by-arc propagation, "
                 "+1 per plan ending after the horizon")


def _inverse_columns(C):
    """``C^-1 e_r`` for every ``r`` by LU with partial pivoting (scipy's ``getrf/getrs``,
    not the inverse the design uses), and the residual ``max |C X - I|``."""
    import scipy.linalg as sla

    lu = sla.lu_factor(C)
    X = sla.lu_solve(lu, np.eye(C.shape[0]))
    return lu, X, float(np.abs(C @ X - np.eye(C.shape[0])).max())


#: largest number of controlled modes for which the 2^c vertices of the modal box are
#: enumerated (4096 at c = 12); beyond it the L1-ball bound of the box is used
BOX_VERTICES_MAX_C = 12


def modal_bounds_5_23(ctx):
    """The modal bounds the plans use are those of (5.22, 5.23), recomputed from ``C``.

    Independent of :mod:`imsc_opt.minfuel.bounds`: from the case's ``C`` alone (LU solves
    of ``C X = I``, :func:`_inverse_columns`), the largest total ``t*`` such that every
    modal force with ``||N||_1 <= t*`` gives ``sum |F_i| = ||C^-1 N||_1 <= sum M_i`` is
    ``sum M_i / max_r ||C^-1 e_r||_1`` (the maximum of a convex function on the L1 ball is
    at a vertex ``+-t e_r``).  Three errors, the largest reported:

    * tightness: ``|sum_r Nhat_r / t* - 1|`` with ``Nhat_r`` the bound each modal plan was
      built with (the weights sum to 1, 5.17, so (5.23) gives ``sum Nhat_r = t*``);
      a design built with ``||C||_1`` in place of ``||C^-1||_1`` misses by
      ``||C^-1||_1/||C||_1 - 1`` (-45 % on Ch. VI);
    * guarantee: ``max ||C^-1 N||_1 / sum M_i - 1`` (positive part) over the ``2^c``
      vertices of the modal box ``|N_r| <= Nhat_r``, which holds every modal control;
    * admissibility of the plans: ``max_r max |N_r(t)| / Nhat_r - 1`` (positive part) over
      every arc.

    Tolerance ``max(1e-12, 10 c cond_1(C) eps)``: the LU solve's forward error is at most
    ``~c cond_1(C) eps`` relative (1.8e-14 on Ch. VI, ``cond_1 = 8``), the design's
    ``inv`` the same; a wrong norm or weight is an O(1) difference.
    """
    C = np.asarray(ctx.setup.C, dtype=float)
    c = C.shape[0]
    _, X, resid = _inverse_columns(C)
    col = np.abs(X).sum(axis=0)  # ||C^-1 e_r||_1
    cond = float(np.abs(C).sum(axis=0).max() * col.max())
    tol = max(1e-12, 10.0 * c * cond * np.finfo(float).eps)
    worst, what = 0.0, ""
    signs = (np.array(np.meshgrid(*[[-1.0, 1.0]] * c, indexing="ij")).reshape(c, -1)
             if c <= BOX_VERTICES_MAX_C else None)
    for (M, _T), d in _designs(ctx).items():
        sumM = float(np.sum(np.broadcast_to(M, (c,))))
        t_star = sumM / float(col.max())
        nhat = np.array([p.bound for p in d.plans], dtype=float)
        errs = {"tightness": abs(float(nhat.sum()) / t_star - 1.0)}
        if signs is not None:
            box = float(np.abs(X @ (signs * nhat[:, None])).sum(axis=0).max())
        else:  # the box lies in the L1 ball of radius sum Nhat
            box = float(nhat.sum() * col.max())
        errs["guarantee"] = max(box / sumM - 1.0, 0.0)
        lev = max((float(np.max(np.abs(p.levels)) / p.bound) for p in d.plans if p.n_arcs),
                  default=0.0)
        errs["admissibility"] = max(lev - 1.0, 0.0)
        k = max(errs, key=errs.get)
        if errs[k] > worst or not what:
            worst, what = errs[k], f"{k} at M = {M:g}"
    return check("minfuel.modal_bounds_5_23", worst, tol,
                 f"sum Nhat_r vs sum M_i / ||C^-1||_1 (LU, residual {resid:.1e}), the modal "
                 f"box's max sum|F_i| vs sum M_i, |N_r| <= Nhat_r; worst: {what}; "
                 f"||C^-1||_1 = {col.max():.6g}")


#: relative to the horizon, switch times closer than this are one (rounding, not an arc)
SLIVER = 1e-12


def case_sum_bound(ctx):
    """Synthesised forces ``F = C^-1 N`` (2.75) respect ``sum |F_i| <= sum M_i`` (the
    guarantee of 5.22), recomputed independently of the synthesis.

    The check rebuilds the actuator forces from the modal plans' controls at the midpoint
    of every interval between their switch times (the forces are piecewise constant
    there; times within :data:`SLIVER` of the horizon of each other are one) by LU
    solves with ``C`` (:func:`_inverse_columns`), and compares them with the
    synthesis's forces (what the reports plot) and ``sum |F_i|`` with ``sum M_i``.  Error:
    the larger of the sum-bound violation (relative, positive part) and
    ``max |F_syn - F| / max |F|``; tolerance 1e-12 (both solves carry
    ``~c cond_1(C) eps`` ~ 2e-14 relative on Ch. VI).  The individual bounds ``|F_i| <=
    M_i`` are reported in the detail (5.21 does not imply them)."""
    C = np.asarray(ctx.setup.C, dtype=float)
    lu, _, _ = _inverse_columns(C)
    import scipy.linalg as sla

    worst, peak, n = 0.0, 0.0, 0
    for (M, _T), d in _designs(ctx).items():
        Mv = np.broadcast_to(np.asarray(M, dtype=float), (C.shape[0],))
        times = np.unique(np.concatenate([[0.0]] + [np.concatenate([p.starts, p.ends])
                                                    for p in d.plans]))
        # switch times of different modes that agree to rounding (two modes ending
        # together at the minimum time, 2e-18 s apart) are one: no sliver interval whose
        # count would depend on the rounding
        times = times[np.concatenate([[True], np.diff(times) > SLIVER * times[-1]])]
        mid = 0.5 * (times[:-1] + times[1:])
        N = np.array([p.control(mid) for p in d.plans]).reshape(C.shape[0], mid.size)
        F = sla.lu_solve(lu, N)
        F_syn = d.synthesis.force_at(mid)
        scale = max(float(np.abs(F).max()), np.finfo(float).tiny)
        worst = max(worst, float(np.abs(F_syn - F).max()) / scale,
                    float(np.abs(F).sum(axis=0).max()) / float(Mv.sum()) - 1.0)
        peak = max(peak, float((np.abs(F).max(axis=1) / Mv).max()))
        n += mid.size
    return check("minfuel.case_sum_bound", max(worst, 0.0), 1e-12,
                 f"sum|F_i| <= sum M_i and F_synthesis = C^-1 N on {n} intervals of "
                 f"{len(_designs(ctx))} designs; max |F_i|/M_i = {peak:.4f} (individual "
                 f"bounds {'hold' if peak <= 1 + 1e-12 else 'VIOLATED'})")


def rigid_fuel_lower_bound(ctx):
    """Rigid mode: fuel >= |x2(0)| everywhere (any admissible control), equality for R2/R4
    with a long horizon, and the App. B.1 relation fuel = |x2(0)| + 2 eps at the horizon
    (B1.7) for R1/R3.  Error: worst relative violation over a grid of states.

    ``|x2(0)|`` is the speed the control must remove (``int |u| >= |int u|``), computed
    from the state; tolerance 1e-12, since the fuels are sums of two or three arc terms
    (a few ulps) and a fuel below the bound by more is impossible."""
    from imsc_opt.minfuel.rigid import approach_horizon, rigid_minimum_time, rigid_solve

    g = np.linspace(-2.0, 2.0, 21)
    x1, x2 = (a.ravel() for a in np.meshgrid(g, g))
    N = 0.7
    tmin = rigid_minimum_time(x1, x2, N)
    worst = 0.0
    for f in (1.0, 1.5, 4.0, 100.0):
        sol = rigid_solve(x1, x2, N, np.maximum(tmin * f, 1e-9))
        viol = (np.abs(x2) - sol.fuel) / np.maximum(np.abs(x2), 1e-300)
        worst = max(worst, float(np.max(np.where(np.abs(x2) > 0, viol, 0.0))))
    for x0, eps in (([1.0, 0.5], 0.2), ([-1.5, -0.3], 0.05), ([0.8, 0.0], 0.01)):
        T = approach_horizon(x0, N, eps)
        f = float(rigid_solve(x0[0], x0[1], N, T).fuel)
        worst = max(worst, abs(f - (abs(x0[1]) + 2 * eps)) / (abs(x0[1]) + 2 * eps))
    return check("minfuel.rigid_fuel_lower_bound", worst, 1e-12,
                 "fuel >= |x2(0)| on a 21x21 grid x 4 horizons; fuel = |x2|+2 eps at T(eps) "
                 "of (B1.7)")


def elastic_fuel_lower_bound(ctx):
    """Elastic mode: fuel >= r0 w (5.97) and the fixed-time fuel is non-increasing in the
    horizon (a plan may arrive early and rest).  Error: worst relative violation.

    ``r0 w = |(w x1, x2)|`` is computed here from the initial state (any control of
    fuel ``J`` changes ``|(w x1, x2)|`` by at most ``J``), never taken from the solver.
    Tolerance 1e-12: the fuels are sums of a few dozen stroke terms in double precision
    (~1e-15 relative); a plan below the infimum by more is wrong."""
    from imsc_opt.minfuel.elastic import elastic_minimum_time, elastic_solve

    rng = np.random.default_rng(2)
    n = 400
    w = rng.uniform(0.5, 20.0, n)
    N = rng.uniform(0.1, 10.0, n)
    z = (N / w**2) * 10.0 ** rng.uniform(-2, 2, n) * np.exp(1j * rng.uniform(-np.pi, np.pi, n))
    x1, x2 = z.real, z.imag * w
    tmin = elastic_minimum_time(x1, x2, w, N)
    r0w = np.hypot(w * x1, x2)  # r0 w from the state, not from the solver's internals
    worst, prev = 0.0, None
    for f in (1.0, 1.2, 2.0, 5.0, 20.0):
        sol = elastic_solve(x1, x2, w, N, tmin * f)
        worst = max(worst, float(np.max((r0w - sol.fuel) / r0w)))
        if prev is not None:
            worst = max(worst, float(np.max((sol.fuel - prev) / prev)))
        prev = sol.fuel
    return check("minfuel.elastic_fuel_lower_bound", max(worst, 0.0), 1e-12,
                 f"fuel >= r0 w and fuel(T) non-increasing, {n} states x 5 horizons")


def _dual(w, x0, N, T, P, theta):
    """Lagrangian dual ``mu^T Phi(T) x0 - N int (|p2| - 1)_+`` with ``p2 = P sin(wt + theta)``
    (weak duality: <= the minimum fuel)."""
    phi = w * T + theta
    mu = np.array([-P * w * np.cos(phi), P * np.sin(phi)])
    c, s = np.cos(w * T), np.sin(w * T)
    free = np.array([x0[0] * c + x0[1] * s / w, -w * x0[0] * s + x0[1] * c])

    def f(t):
        return abs(P * np.sin(w * t + theta)) - 1.0

    grid = np.linspace(0.0, T, max(64, int(64 * w * T / np.pi)) + 1)
    edges = [0.0]
    for a, b in zip(grid[:-1], grid[1:]):
        if f(a) * f(b) < 0:
            edges.append(brentq(f, a, b, xtol=1e-15))
        edges.append(b)
    tot = sum(quad(lambda t: max(f(t), 0.0), a, b, epsabs=1e-15, epsrel=1e-13)[0]
              for a, b in zip(edges[:-1], edges[1:]) if b > a)
    return float(mu @ free - N * tot)


def elastic_dual_certificate(ctx):
    """The elastic fixed-time optimum has zero duality gap with its own costate
    ``p2 = P sin(w t + theta)`` (5.76): the dual is computed by quadrature from
    ``(P, theta)`` alone, so equality certifies optimality of the closed form.

    Any multiplier gives a dual value below the optimum (weak duality), so the costate
    cannot make a wrong plan pass: a suboptimal fuel leaves a gap.  Tolerance 1e-8: the
    quadrature is split at the roots of ``|p2| = 1`` (brentq, 1e-15) and each piece
    integrated to 1e-13 relative, a sum of up to ~50 pieces whose cancellation against
    ``mu . Phi x0`` loses up to ~1e4 (measured 8e-15); a wrong switch time of
    1e-6 shows as ~1e-6."""
    from imsc_opt.minfuel.elastic import elastic_minimum_time, elastic_plan

    cases = [((0.3, -1.1), 2.0, 1.0, 1.3), ((-0.05, 0.4), 5.0, 3.0, 2.5),
             ((1.0, 0.0), 1.5, 0.5, 1.05), ((0.0, 0.586), 2.08, 54.6, 30.0),
             ((0.2, 2.0), 9.0, 4.0, 6.0)]
    worst = 0.0
    for x0, w, N, f in cases:
        T = float(elastic_minimum_time(x0[0], x0[1], w, N)) * f
        p = elastic_plan(x0, w, N, T)
        g = _dual(w, x0, N, T, p.costate["P"], p.costate["theta"])
        worst = max(worst, abs(p.fuel - g) / p.fuel)
    return check("minfuel.elastic_dual_certificate", worst, 1e-8,
                 f"|fuel - dual(costate)| / fuel over {len(cases)} plans")


def elastic_minimum_time_reachability(ctx):
    """The oscillator's minimum time is where the moment target enters the reachable set:
    ``max_psi Re(G e^{-i psi}) - int_0^S |cos(s - psi)| ds`` is <= 0 at ``S = w T_min``
    and > 0 just below (support function of the reachable set, independent of the closed
    form).  Error: the support gap at ``T_min`` (relative to ``max(|G|, 1)``) plus 1 for
    each state found reachable below ``T_min``.

    Tolerance 1e-9: the maximisation over ``psi`` (8192 points, then 4001 in a 2e-3
    window: spacing 5e-7) leaves ``|G| dpsi^2 ~ 3e-13``; a minimum time wrong by
    ``1e-4`` relative (the probe below ``T_min``) moves the gap by ~1e-4."""
    from imsc_opt.minfuel.elastic import elastic_minimum_time

    def F(x):
        k = np.floor(x / np.pi + 0.5)
        return 2.0 * k + (-1.0) ** k * np.sin(x)

    def gap(G, S):
        psi = np.linspace(-np.pi, np.pi, 8192, endpoint=False)
        v = np.real(G * np.exp(-1j * psi)) - (F(S - psi) - F(-psi))
        k = int(np.argmax(v))
        fine = np.linspace(psi[k] - 1e-3, psi[k] + 1e-3, 4001)
        return float(np.max(np.real(G * np.exp(-1j * fine)) - (F(S - fine) - F(-fine))))

    rng = np.random.default_rng(4)
    err = 0.0
    for _ in range(12):
        w, N = rng.uniform(0.5, 10), rng.uniform(0.2, 5)
        z = (N / w**2) * 10 ** rng.uniform(-1.5, 1.5) * np.exp(1j * rng.uniform(-np.pi, np.pi))
        G = 1j * z * w**2 / N
        S = float(elastic_minimum_time(z.real, z.imag * w, w, N)) * w
        err = max(err, gap(G, S) / max(abs(G), 1.0))
        if gap(G, S * (1 - 1e-4)) <= 0:
            err += 1.0
    return check("minfuel.elastic_minimum_time", max(err, 0.0), 1e-9,
                 "support-function gap at T_min over 12 random states; unreachable below")


def stroke_formula_5_93(ctx):
    """For an initial point outside the control sector the report's closed forms are right:
    fuel (5.93) ``(2 n N / w) arcsin(r0 w^2 / (2 n N))``, time (5.96) with ``eps = pi/2``
    and the costate amplitude (5.85).  Error: worst relative difference with the plans.

    The report's formulas are evaluated here, apart from the plans; tolerance 1e-12 for
    an ``arcsin`` of an argument up to ~0.9 (conditioning ``1/sqrt(1 - rho^2)`` ~ 2)
    against sums of ``n <= 15`` stroke terms."""
    from imsc_opt.minfuel.elastic import elastic_plan

    worst = 0.0
    for r0, w, N in ((1.3, 2.0, 1.0), (0.04, 3.0, 0.13), (2.0, 8.0, 40.0)):
        for n in (3, 6, 15):
            rho1 = r0 * w * w / (2 * n * N)
            if rho1 > 1:
                continue
            p = elastic_plan([r0, 0.0], w, N, strokes=n)
            ref = (2 * n * N / w * np.arcsin(rho1),
                   (np.pi / 2 + (n - 1) * np.pi + np.arcsin(rho1)) / w,
                   1 / np.sqrt(1 - rho1**2))
            got = (p.fuel, p.final_time, p.costate["P"])
            worst = max(worst, max(abs(g - r) / r for g, r in zip(got, ref)))
    return check("minfuel.stroke_formulas_5_93_5_96", worst, 1e-12,
                 "exact n-stroke plans from the x1 axis vs (5.85), (5.93), (5.96)")


#: ``minfuel.table_6_2_consistency`` was removed (issue 9): it solved each row's bound so
#: that the plan rests at the printed t_f and then measured that the plan rests at t_f,
#: which cannot fail.  Table 6.2 is reproduced, with its inconsistencies, by
#: ``imsc-opt minfuel --table-6-2`` and the report's Table 6.2 section.
CHECKS = [case_terminal_error, modal_bounds_5_23, case_sum_bound, rigid_fuel_lower_bound,
          elastic_fuel_lower_bound, elastic_dual_certificate,
          elastic_minimum_time_reachability, stroke_formula_5_93]
