"""Checks of the gap's anatomy (report Ch. V.1, 5.1-5.24): ``J_box`` and its lower bound,
the losses, the allocated bounds and the minimum times with their Farkas proof.

The anatomy (:func:`~imsc_opt.anatomy.ladder.gap_anatomy`) is computed once per case at
the case's bound and horizon, as ``imsc-opt gap`` prints it.  Each check recomputes what
it judges by a route of its own, never through the function that produced it:

* states and costates come from :func:`scipy.linalg.expm` (Van Loan's augmented matrix
  for a zero-order-hold step), not the package's closed-form transition maps;
* integrals of switching functions are composite trapezoid sums on a fine grid, not the
  rigorous chord-and-curvature bounds of :mod:`~imsc_opt.optimum.integrals`;
* ``C^-1`` comes from LU solves (:func:`~imsc_opt.verify.minfuel_checks._inverse_columns`).

A trapezoid sum is an estimate, not a bound; the tolerances below allow its error and are
argued per check.  The anatomy's own consistency guards (:mod:`~imsc_opt.anatomy.ladder`
raises :class:`~imsc_opt.errors.CertificationError`) make a failed anatomy a failed check
here too (the campaign reports a raising check as failed).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from imsc_opt.verify.result import check, not_applicable

#: Trapezoid sub-points per LP step of the dual-function estimate (``J_box``'s lower
#: bound), coarse and fine: the fine sum is the estimate, and a third of its distance to
#: the coarse one bounds its error for any convergence order >= 1 (``e_fine = e_coarse /
#: 4^p``, so ``e_fine <= (fine - coarse) / 3``).  Measured: on Ch. VI at 5 s the two
#: differ by 2.9e-8 relative; on the beam's kHz modes by 1.1e-6, and the fine sum is then
#: still 1.7e-7 from the one on 256 points, inside the allowance 3.5e-7.
SUB_POINTS = (16, 64)
#: Trapezoid intervals of a Farkas vector's ``phi_0`` (one horizon near the minimum time),
#: coarse and fine, with the same error allowance (on Ch. VI 2.9e-13 of ``nu . d``).
FARKAS_POINTS = (20_000, 80_000)


def richardson(f, points) -> tuple[float, float]:
    """``(f(fine), |f(fine) - f(coarse)| / 3)``: a trapezoid estimate on the finer grid and
    a bound of its error valid for any convergence order >= 1 (module constants)."""
    coarse, fine = (f(n) for n in points)
    return fine, abs(fine - coarse) / 3.0


def _anatomy(ctx):
    """``gap_anatomy`` at the case's bound and horizon, with the campaign's global optimum
    (:attr:`~imsc_opt.verify.Context.gap`), remembered on the context."""
    cache = ctx.__dict__.setdefault("_anatomy", {})
    if "a" not in cache:
        from imsc_opt.anatomy.ladder import gap_anatomy

        g = ctx.gap
        cache["a"] = gap_anatomy(ctx.setup, g.bounds, g.horizon, J_imsc=g.J_imsc,
                                 imsc_within_bounds=g.individual_bounds_hold,
                                 J_global=g.J_global, J_global_lower=g.J_global_lower)
    return cache["a"]


def _problem(ctx, horizon=None):
    from imsc_opt.optimum import global_problem

    g = ctx.gap
    return global_problem(ctx.setup, g.bounds, g.horizon if horizon is None else horizon)


def zoh_step(A, B, h: float):
    """``(expm(A h), int_0^h expm(A s) ds B)`` by the exponential of Van Loan's augmented
    matrix ``[[A, B], [0, 0]] h`` (independent of the package's closed-form maps)."""
    n, m = B.shape
    Z = np.zeros((n + m, n + m))
    Z[:n, :n], Z[:n, n:] = A, B
    E = sla.expm(Z * h)
    return E[:n, :n], E[:n, n:]


def zoh_final_state(A, B, x0, u, h: float) -> np.ndarray:
    """``x(K h)`` of the ZOH control ``u`` (``K x m``) by stepping the exact step map."""
    Ad, Bd = zoh_step(A, B, h)
    x = np.asarray(x0, float).copy()
    for uk in np.asarray(u, float):
        x = Ad @ x + Bd @ uk
    return x


def switching_grid(A, B, nu, T: float, N: int) -> np.ndarray:
    """``g(t_j) = B^T expm(A^T (T - t_j)) nu`` on ``t_j = j T / N`` (``(N + 1) x m``),
    stepped backwards from ``g(T) = B^T nu`` with ``expm(A^T T / N)``."""
    E = sla.expm(np.asarray(A, float).T * (T / N))
    lam = np.empty((N + 1, A.shape[0]))
    lam[N] = np.asarray(nu, float)
    for j in range(N - 1, -1, -1):
        lam[j] = E @ lam[j + 1]
    return lam @ B


def _offset(prob) -> np.ndarray:
    """``d = expm(A T) x0 - x_T`` by :func:`scipy.linalg.expm`."""
    return sla.expm(prob.A * prob.T) @ prob.x0 - prob.target


def box_upper_feasible(ctx):
    """``J_box``'s upper bound is the fuel of a control feasible for the box problem.

    The kept control (ZOH, the box LP's steps) is judged afresh: its fuel ``h sum |u|``
    must equal ``J_box``, every ``|u_i| <= M_i`` and ``|(C u)_r| <= Nhat_r`` must hold
    (exact for a piecewise-constant control), and its terminal state, by stepping
    :func:`zoh_step`, must be at rest.  Error: the largest of the relative fuel mismatch,
    the bound and box excesses (positive parts of ``ratio - 1``) and the terminal error
    relative to the initial state; tolerance 1e-9, the package's terminal tolerance
    (:data:`~imsc_opt.optimum.certificate.TERMINAL_TOL`): stepping 2000 exact maps
    adds ~1e-13.  ``n/a`` when the box problem gave no certified ``J_box``."""
    name = "anatomy.box_upper_feasible"
    a = _anatomy(ctx)
    b = a.box
    if a.J_box is None or b is None or b.u is None:
        return not_applicable(name, f"no certified J_box ({a.box_message})")
    prob = _problem(ctx)
    u = np.asarray(b.u, float)
    K = u.shape[0]
    h = prob.T / K
    C = np.asarray(ctx.setup.C, float)
    Nhat = np.asarray(a.Nhat, float)
    fuel = h * float(np.abs(u).sum())
    x = zoh_final_state(prob.A, prob.B, prob.x0, u, h)
    term = float(np.abs(x - prob.target).max()) / float(np.abs(prob.x0).max())
    force = float((np.abs(u) / prob.bounds).max()) - 1.0
    box = float((np.abs(u @ C.T) / Nhat).max()) - 1.0
    errs = {"fuel": abs(fuel / a.J_box - 1.0), "force": max(0.0, force),
            "box": max(0.0, box), "terminal": term}
    worst = max(errs, key=errs.get)
    return check(name, errs[worst], 1e-9,
                 f"J_box {a.J_box:.10g}: fuel {fuel:.10g}, max |F|/M - 1 = {force:.1e}, "
                 f"max |CF|/Nhat - 1 = {box:.1e}, terminal {term:.1e} ({K} steps, "
                 f"expm); worst: {worst}")


def box_dual_value(prob, C, Nhat, nu, y, n: int) -> float:
    """The box problem's Lagrangian dual function at ``(nu, y)``
    (:mod:`~imsc_opt.anatomy.box`): ``nu @ d - int [Nhat @ |y| + sum_i M_i (|g_i + (C^T
    y)_i| - 1)_+] dt``,
    the integral by the trapezoid rule on ``n`` sub-points per step of ``y`` (the
    switching function by :func:`switching_grid`)."""
    y = np.asarray(y, float)
    K = y.shape[0]
    h = prob.T / K
    g = switching_grid(prob.A, prob.B, nu, prob.T, K * n)
    shift = (y @ np.asarray(C, float))[:, None, :]            # (K, 1, m)
    left = g[:-1].reshape(K, n, -1) + shift
    right = g[1:].reshape(K, n, -1) + shift
    M = prob.bounds

    def f(v):
        return np.maximum(np.abs(v) - 1.0, 0.0) @ M

    excess = float((0.5 * (f(left) + f(right))).sum() * (h / n))
    boxterm = float(h * (np.abs(y) @ np.asarray(Nhat, float)).sum())
    return float(np.asarray(nu, float) @ _offset(prob)) - boxterm - excess


def box_lower_bound(ctx):
    """``J_box``'s lower bound is below the dual function at its own multipliers, and that
    dual value is below ``J_box`` (weak duality).

    The dual function is re-evaluated at the kept ``(nu, y)`` by :func:`box_dual_value`
    (fresh costate, trapezoid sums on :data:`SUB_POINTS`, :func:`richardson`), not by the
    rigorous evaluation that produced the bound.  Errors, relative to ``J_box``:
    ``J_box_lower - D`` (positive part: the proven bound subtracts its interpolation
    allowance and rounding, so it lies below the true ``D``) and ``D - J_box`` (positive
    part).  Tolerance: 1e-7 plus the estimate's error allowance (relative); on Ch. VI the
    proven bound is 4.8e-7 below the estimate.  A bound that forgot a term of the penalty
    is off by that term's size (the box term alone is 4.9e-6 of ``J_box`` on Ch. VI)."""
    names = ("anatomy.box_lower_bound", "anatomy.box_weak_duality")
    a = _anatomy(ctx)
    b = a.box
    if a.J_box is None or b is None or b.nu is None:
        return [not_applicable(n, f"no certified J_box ({a.box_message})") for n in names]
    prob = _problem(ctx)
    D, allow = richardson(lambda n: box_dual_value(prob, ctx.setup.C, a.Nhat, b.nu, b.y, n),
                          SUB_POINTS)
    tol = 1e-7 + allow / a.J_box
    how = (f"expm costate, trapezoid on {SUB_POINTS[1]} points per step, allowance "
           f"{allow / a.J_box:.1e}")
    return [check(names[0], max(0.0, a.J_box_lower - D) / a.J_box, tol,
                  f"J_box_lower {a.J_box_lower:.10g} vs dual value {D:.10g} at its (nu, y) "
                  f"({how})"),
            check(names[1], max(0.0, D - a.J_box) / a.J_box, tol,
                  f"dual value {D:.10g} vs J_box {a.J_box:.10g}")]


def ladder_and_losses(ctx):
    """The ladder's order and the losses' arithmetic.

    Theorems: ``J_global_lower <= J_box`` (the box problem adds constraints), and when
    the IMSC forces respect every ``|F_i| <= M_i`` they are feasible for the box problem,
    so ``J_box_lower <= J_imsc``.  Identities: ``loss_objective = J_imsc / J_box``,
    ``loss_box = J_box / J_global``, their product ``= ratio``, and each proven interval
    ``[J_imsc / J_box, J_imsc / J_box_lower]``, ``[max(J_box_lower / J_global, 1),
    J_box / J_global_lower]`` contains its loss.  Error: the largest violation, relative;
    tolerance 1e-12 (a few roundings of a quotient).  ``n/a`` without a certified
    ``J_box``."""
    name = "anatomy.ladder_and_losses"
    a = _anatomy(ctx)
    if a.J_box is None:
        return not_applicable(name, f"no certified J_box ({a.box_message})")
    Jb, Jbl, Ji, Jg, Jgl = a.J_box, a.J_box_lower, a.J_imsc, a.J_global, a.J_global_lower
    errs = {"J_global_lower <= J_box": max(0.0, Jgl - Jb) / Jb,
            "loss_objective": abs(a.loss_objective - Ji / Jb) / (Ji / Jb),
            "loss_box": abs(a.loss_box - Jb / Jg) / (Jb / Jg),
            "product = ratio": abs(a.loss_objective * a.loss_box / (Ji / Jg) - 1.0)}
    if a.imsc_within_bounds:
        errs["J_box_lower <= J_imsc"] = max(0.0, Jbl - Ji) / Ji
    lo, lb = a.loss_objective_interval, a.loss_box_interval
    want_lo = (Ji / Jb, Ji / Jbl)
    want_lb = (max(Jbl / Jg, 1.0), Jb / Jgl)
    errs["loss intervals"] = max(
        max(abs(x / w - 1.0) for x, w in zip(lo, want_lo)),
        max(abs(x / w - 1.0) for x, w in zip(lb, want_lb)),
        max(0.0, lo[0] - a.loss_objective, a.loss_objective - lo[1]),
        max(0.0, lb[0] - a.loss_box, a.loss_box - lb[1]))
    worst = max(errs, key=errs.get)
    return check(name, errs[worst], 1e-12,
                 f"J_global {Jg:.8g} <= J_box {Jb:.8g} <= J_imsc {Ji:.8g}; losses "
                 f"{a.loss_objective:.6g} x {a.loss_box:.6g}; worst: {worst}")


def allocated_bounds(ctx):
    """The allocated modal bounds lie in ``|C^-1| Nhat <= M`` and their design is a
    feasible control of the coupled problem.

    ``C^-1`` by LU solves (not the allocation's ``inv``); errors: the polytope excess
    ``max_i ((|C^-1| Nhat)_i / M_i - 1)`` (positive part), a negative bound, and
    ``J_global_lower - J_imsc_allocated`` relative (positive part: a design whose every
    force respects its bound cannot beat the proven optimum), and the mismatch of the
    allocation's ``J_imsc_5_23`` with the campaign's ``J_imsc`` (the same design).
    Tolerance ``max(1e-9, 10 c cond_1(C) eps)``: the allocation's own test allows its
    optimiser's constraint tolerance (SLSQP, ~1e-10 relative) and the LU solve's forward
    error.  ``n/a`` when no allocation was found (its message says why)."""
    from imsc_opt.verify.minfuel_checks import _inverse_columns

    name = "anatomy.allocated_bounds"
    a = _anatomy(ctx)
    if a.bounds_allocated is None or a.J_imsc_allocated is None:
        return not_applicable(name, f"no allocation ({a.allocation_message})")
    C = np.asarray(ctx.setup.C, float)
    _, X, _ = _inverse_columns(C)
    nb = np.asarray(a.bounds_allocated, float)
    M = np.asarray(a.bounds, float)
    use = np.abs(X) @ nb / M
    errs = {"polytope": max(0.0, float(use.max()) - 1.0),
            "non-negative": max(0.0, float(-nb.min()) / float(M.max())),
            "J_global_lower <= J_imsc_allocated":
                max(0.0, a.J_global_lower - a.J_imsc_allocated) / a.J_global_lower,
            "J_imsc_5_23": abs(a.allocation.fuel_5_23 / a.J_imsc - 1.0)}
    cond = float(np.abs(C).sum(axis=0).max() * np.abs(X).sum(axis=0).max())
    tol = max(1e-9, 10.0 * C.shape[0] * cond * np.finfo(float).eps)
    worst = max(errs, key=errs.get)
    return check(name, errs[worst], tol,
                 f"max (|C^-1| Nhat)_i / M_i = {use.max():.10g}; J_imsc_allocated "
                 f"{a.J_imsc_allocated:.8g} >= J_global_lower {a.J_global_lower:.8g}; "
                 f"worst: {worst}")


def farkas_phi0(prob, nu, N: int) -> tuple[float, float]:
    """``(phi_0(nu), nu @ d)`` with ``phi_0(nu) = nu @ d - sum_i M_i int_0^T |g_i| dt``
    (:mod:`~imsc_opt.anatomy.min_time`), the integral by the trapezoid rule on ``N``
    intervals of a fresh costate (:func:`switching_grid`)."""
    g = np.abs(switching_grid(prob.A, prob.B, nu, prob.T, N))
    integral = (0.5 * (g[:-1] + g[1:])).sum(axis=0) * (prob.T / N)
    lin = float(np.asarray(nu, float) @ _offset(prob))
    return lin - float(prob.bounds @ integral), lin


def minimum_time_farkas(ctx):
    """The horizon the anatomy proves infeasible is infeasible, and below the feasible one.

    The kept Farkas vector ``nu`` at ``T_lo`` is re-evaluated (:func:`farkas_phi0`: fresh
    costate by ``expm``, trapezoid sums on :data:`FARKAS_POINTS`, :func:`richardson`):
    ``phi_0(nu) > 0`` proves that no control with ``|F_i| <= M_i`` reaches rest by
    ``T_lo``.  Errors, relative to ``nu . d``: ``claimed phi_0 lower bound - phi_0``
    (positive part: the claim is a proven lower bound), and ``1`` unless ``phi_0`` exceeds
    its estimate's error allowance.  Tolerance: 1e-9 plus the allowance (relative); a
    penalty dropped from the proof is an O(1) error.  Also the order ``T_lo < T_global
    <= T_imsc_allocated (1 + 1e-6)`` (the allocated design is a feasible control; 1e-6 is
    the bisections' width): 1 if violated.  ``n/a`` when no Farkas vector was found."""
    name = "anatomy.minimum_time_farkas"
    a = _anatomy(ctx)
    mt = a.minimum_time
    if mt is None or mt.farkas is None:
        return not_applicable(name, "no Farkas certificate of a shorter horizon")
    f = mt.farkas
    prob = _problem(ctx, f.T)
    lin = farkas_phi0(prob, f.nu, 1)[1]
    phi0, allow = richardson(lambda n: farkas_phi0(prob, f.nu, n)[0], FARKAS_POINTS)
    errs = {"claimed lower bound": max(0.0, f.phi0_lower - phi0) / abs(lin),
            "phi_0 > 0": 0.0 if phi0 > allow else 1.0,
            "T_lo < T_global": 0.0 if f.T < mt.global_ and mt.global_lower == f.T else 1.0,
            "T_global <= T_imsc_allocated":
                0.0 if mt.global_ <= mt.imsc_allocated * (1 + 1e-6) else 1.0}
    worst = max(errs, key=errs.get)
    return check(name, errs[worst], 1e-9 + allow / abs(lin),
                 f"phi_0 = {phi0:.6e} +- {allow:.1e} (claimed >= {f.phi0_lower:.6e}, nu . d "
                 f"= {lin:.6e}) at T_lo = {f.T:.9g} s < T_global = {mt.global_:.9g} s <= "
                 f"{mt.imsc_allocated:.9g} s; worst: {worst}")


def minimum_time_reachable(ctx):
    """At the coupled minimum time ``T_global`` a control within the bounds reaches rest.

    A fresh LP (the fuel LP of :func:`~imsc_opt.optimum.lp.solve_fuel_lp`, not the
    anatomy's feasibility and box LPs) on :data:`~imsc_opt.anatomy.min_time.TIME_STEPS`
    steps at ``T_global``; its control, stepped by :func:`zoh_step`, must end at rest.
    Error: the terminal error relative to the initial state plus the bound excess
    (positive part of ``max |u_i| / M_i - 1``), 1 if the LP finds no control; tolerance
    1e-6, the LP's feasibility tolerance on the terminal rows (HiGHS 1e-7, the rows scaled
    by the initial state).  An LP control is not a proof (the anatomy's exact correction
    is); this is the independent view that ``T_global`` is not below the minimum time."""
    from imsc_opt.anatomy.min_time import TIME_STEPS
    from imsc_opt.optimum.fuel_problem import InfeasibleHorizonError
    from imsc_opt.optimum.lp import solve_fuel_lp

    name = "anatomy.minimum_time_reachable"
    mt = _anatomy(ctx).minimum_time
    if mt is None or not mt.global_:
        return not_applicable(name, "no coupled minimum time (nothing to bring to rest)")
    prob = _problem(ctx, mt.global_)
    try:
        lp = solve_fuel_lp(prob, TIME_STEPS)
    except InfeasibleHorizonError as exc:
        return check(name, 1.0, 1e-6, f"the fuel LP finds no control at T_global = "
                                      f"{mt.global_:.9g} s ({exc.status})")
    u = np.asarray(lp.u, float)
    x = zoh_final_state(prob.A, prob.B, prob.x0, u, prob.T / u.shape[0])
    term = float(np.abs(x - prob.target).max()) / float(np.abs(prob.x0).max())
    over = max(0.0, float((np.abs(u) / prob.bounds).max()) - 1.0)
    return check(name, term + over, 1e-6,
                 f"fuel LP at T_global = {mt.global_:.9g} s ({u.shape[0]} steps): terminal "
                 f"{term:.1e} by expm, bound excess {over:.1e}")


#: the name groups of these checks (``[checks] run`` of a case file selects by group)
GROUPS = ("anatomy",)
CHECKS = [box_upper_feasible, box_lower_bound, ladder_and_losses, allocated_bounds,
          minimum_time_farkas, minimum_time_reachable]
