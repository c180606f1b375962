"""Checks of what ``imsc-opt gap`` prints beyond the LP path's certificate (report Ch. V.1):
the dual path against the LP path, the global optimum with the residual modes at rest,
and the norm-one upper bound (5.11-5.15).

:mod:`~imsc_opt.verify.gap_checks` judges the LP path's optimum; these checks recompute
the other numbers of the gap by routes of their own: the other path to the certified
optimum, another LP builder with its control stepped by :func:`scipy.linalg.expm`, and
``||C^-1||_1`` by LU solves.
"""

from __future__ import annotations

import numpy as np

from imsc_opt.verify.result import check, not_applicable


def _full_gap(ctx):
    """:func:`~imsc_opt.gap.optimality_gap` with the residual modes (the campaign's
    :attr:`~imsc_opt.verify.Context.gap` leaves them out), remembered on the context."""
    cache = ctx.__dict__.setdefault("_full_gap", {})
    if "g" not in cache:
        from imsc_opt.gap import optimality_gap

        cache["g"] = optimality_gap(setup=ctx.setup, residual_modes=True, with_lqr=False,
                                    anatomy=False)
    return cache["g"]


def dual_path_agrees(ctx):
    """The dual path and the LP path certify the same optimum.

    Both paths (:data:`~imsc_opt.optimum.entry.METHODS`: ``"dual"``, Newton on the switching
    structure; ``"lp"``, LP and switch-time refinement) bound the same number, so their
    certified intervals ``[lower, upper]`` must overlap.  Error: the distance between the
    intervals relative to ``J_global`` (0 when they overlap); tolerance: the larger of the
    two certificates' rounding margins
    (:attr:`~imsc_opt.optimum.entry.GlobalOptimum.margin`), at least 1e-12.  A path that certified a
    wrong number shows as a gap between disjoint intervals.  ``n/a`` when the dual path
    reports that it does not certify the case (:class:`~imsc_opt.optimum.dual.
    DualFailure`, the case ``--method auto`` falls back on; on ch6, where every check
    applies, that is a failure); any other solver failure fails."""
    from imsc_opt.errors import SolverError
    from imsc_opt.optimum import certified_optimum, global_problem
    from imsc_opt.optimum.dual_ascent import DualFailure

    name = "gap.dual_path_agrees"
    g = ctx.gap
    lp = g.global_optimum
    try:
        d = certified_optimum(global_problem(ctx.setup, g.bounds, g.horizon), method="dual")
    except DualFailure as exc:  # its documented outcome where Newton does not converge
        return not_applicable(name, f"the dual path does not certify this case ({exc}); "
                                    "gap --method auto falls back to the LP path")
    except SolverError as exc:
        return check(name, 1.0, 1e-12, f"the dual path failed: {exc}")
    dist = max(0.0, max(lp.lower, d.lower) - min(lp.fuel, d.fuel)) / lp.fuel
    tol = max(lp.margin, d.margin, 1e-12)
    return check(name, dist, tol,
                 f"LP path [{lp.lower:.12g}, {lp.fuel:.12g}], dual path [{d.lower:.12g}, "
                 f"{d.fuel:.12g}] lbf s (widths {lp.gap:.1e}, {d.gap:.1e})")


def all_modes_optimum(ctx):
    """``J_global_all_modes`` is the LP optimum with every computed mode at rest.

    Recomputed by the box LP builder (:func:`~imsc_opt.optimum.box_lp.solve_box_lp`
    with no box rows, on the same steps; not the fuel LP that produced it) on the global
    problem with all computed modes; its control is stepped by
    :func:`~imsc_opt.verify.anatomy_checks.zoh_step` to the terminal state of every mode.
    Errors: the relative difference of the two LP values (tolerance 1e-6: two LP solvers'
    optimality tolerances, 1e-7 each), the terminal error relative to the initial state
    (the LP's feasibility tolerance), and ``J_global_lower - J_global_all_modes``
    relative (positive part: more modes at rest cannot cost less than the proven optimum
    of the controlled ones).  ``n/a`` when every computed mode is controlled or the
    horizon is infeasible for all modes (the gap's message says which)."""
    from imsc_opt.optimum import DEFAULT_STEPS, global_problem
    from imsc_opt.optimum.box_lp import solve_box_lp
    from imsc_opt.verify.anatomy_checks import zoh_final_state

    name = "gap.all_modes_optimum"
    full = _full_gap(ctx)
    if full.J_global_all_modes is None:
        return not_applicable(name, f"J_global_all_modes not computed "
                                    f"({full.all_modes_message})")
    prob = global_problem(ctx.setup, full.bounds, full.horizon, residual=True)
    lp = solve_box_lp(prob, DEFAULT_STEPS, np.zeros((0, prob.m)), np.zeros(0))
    u = np.asarray(lp.u, float)
    x = zoh_final_state(prob.A, prob.B, prob.x0, u, prob.T / u.shape[0])
    term = float(np.abs(x - prob.target).max()) / float(np.abs(prob.x0).max())
    J = full.J_global_all_modes
    errs = {"value": abs(lp.fuel / J - 1.0), "terminal": term,
            "above J_global_lower": max(0.0, full.J_global_lower - J) / full.J_global_lower}
    worst = max(errs, key=errs.get)
    return check(name, errs[worst], 1e-6,
                 f"J_global_all_modes {J:.10g}, box LP {lp.fuel:.10g} lbf s "
                 f"({prob.n // 2} modes, {u.shape[0]} steps, terminal {term:.1e} by expm); "
                 f"worst: {worst}")


def norm_one_upper_side(ctx):
    """The norm-one upper bound is ``||C^-1||_1 J_modal`` (5.15) and bounds ``J_imsc``.

    ``||C^-1||_1`` (largest column sum) from LU solves of ``C X = I``
    (:func:`~imsc_opt.verify.minfuel_checks._inverse_columns`, not the ``inv`` of the gap)
    and ``J_modal`` as the sum of the case design's modal plan fuels.  Errors: the relative
    mismatch with the gap's ``upper_bound`` and the violation ``J_imsc - upper_bound``
    relative (positive part); tolerance ``max(1e-12, 10 c cond_1(C) eps)``, the LU
    solve's forward error (a bound built with ``||C||_1`` is off by
    ``||C||_1 / ||C^-1||_1 - 1``, 81 % on Ch. VI)."""
    from imsc_opt.minfuel.synthesis import design_case
    from imsc_opt.verify.minfuel_checks import _inverse_columns

    name = "gap.norm_one_upper_side"
    g = ctx.gap
    C = np.asarray(ctx.setup.C, float)
    _, X, _ = _inverse_columns(C)
    inv1 = float(np.abs(X).sum(axis=0).max())
    d = design_case(setup=ctx.setup, bound=np.asarray(g.bounds), horizon=g.horizon)
    J_modal = float(sum(p.fuel for p in d.plans))
    want = inv1 * J_modal
    cond = float(np.abs(C).sum(axis=0).max()) * inv1
    tol = max(1e-12, 10.0 * C.shape[0] * cond * np.finfo(float).eps)
    errs = {"value": abs(g.upper_bound / want - 1.0),
            "J_imsc <= upper": max(0.0, g.J_imsc - want) / g.J_imsc}
    worst = max(errs, key=errs.get)
    return check(name, errs[worst], tol,
                 f"||C^-1||_1 {inv1:.10g} x J_modal {J_modal:.10g} = {want:.10g} vs "
                 f"{g.upper_bound:.10g}; J_imsc {g.J_imsc:.8g}; worst: {worst}")


#: the name groups of these checks (``[checks] run`` of a case file selects by group)
GROUPS = ("gap",)
CHECKS = [dual_path_agrees, all_modes_optimum, norm_one_upper_side]
