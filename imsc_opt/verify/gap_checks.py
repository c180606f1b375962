"""Checks of the optimality-gap layer (report Ch. V.1) on the case at its first bound.

The global optimum comes from the LP transcription refined by switch-time optimisation,
the IMSC numbers from the closed forms; these checks test the relations that must hold
between them whatever the case, and the certificate's width.
"""

from __future__ import annotations

from imsc_opt.verify.result import check, not_applicable


def _gap(ctx):
    return ctx.gap


def certificate(ctx):
    """The certified interval ``[J_global_lower, J_global]`` is below 1e-6 relative.

    Upper: fuel of the refined arcs after the exact correction of their terminal residual
    (terminal error by exact propagation); lower: weak duality at the refinement's
    multiplier, with its own error bound subtracted.  Error: ``|width|`` (a negative
    width is possible only within the rounding margin, far below 1e-6; beyond it the
    optimum is not certified), infinite if not certified.  The terminal error of the
    upper-bound plan is relative to the initial state, tolerance 1e-9
    (:data:`~imsc_opt.optimum.certificate.TERMINAL_TOL`, argued there)."""
    from imsc_opt.optimum.certificate import CERT_TOL, TERMINAL_TOL

    g = _gap(ctx)
    glob = g.global_optimum
    return [check("gap.certificate", abs(g.certificate_gap) if g.certified else float("inf"),
                  CERT_TOL, f"J_global in [{g.J_global_lower:.10g}, {g.J_global:.10g}] lbf s"
                            f" ({glob.source} structure)"),
            check("gap.global_terminal_error", glob.terminal_error, TERMINAL_TOL,
                  f"terminal state of the upper-bound plan, exact propagation, relative to "
                  f"the initial state (before the correction: {glob.residual:.1e}; "
                  f"correction fuel {glob.correction_fuel:.1e} lbf s)")]


def norm_one_bounds(ctx):
    """``sum L_r / ||C||_1 <= J_global_lower`` and ``J_imsc <= ||C^-1||_1 J_modal``
    (5.11-5.15): errors are the violations relative to the bounded quantity (0 when the
    relation holds; 1e-9 allows the rounding of the fuels)."""
    g = _gap(ctx)
    return [check("gap.norm_one_lower_bound",
                  max(0.0, g.lower_bound - g.J_global_lower) / g.J_global, 1e-9,
                  f"{g.lower_bound:.6g} <= {g.J_global_lower:.6g}"),
            check("gap.norm_one_upper_bound", max(0.0, g.J_imsc - g.upper_bound) / g.J_imsc,
                  1e-9, f"{g.J_imsc:.6g} <= {g.upper_bound:.6g}")]


def global_not_above_imsc(ctx):
    """Where the IMSC forces respect every ``|F_i| <= M_i`` they are admissible for the
    global problem, so ``J_global <= J_imsc``; the error is the violation relative to
    ``J_imsc`` (tolerance: the certificate's width)."""
    g = _gap(ctx)
    if not g.individual_bounds_hold:
        # IMSC forces break an actuator bound: not a feasible global control
        return not_applicable("gap.global_not_above_imsc",
                              f"the IMSC forces break an actuator bound (max |F_i|/M_i = "
                              f"{g.max_force_ratio:.4g}), so they are not admissible")
    return check("gap.global_not_above_imsc", max(0.0, g.J_global - g.J_imsc) / g.J_imsc,
                 1e-6, f"J_global {g.J_global:.6g} vs J_imsc {g.J_imsc:.6g} "
                       f"(ratio {g.ratio:.4g})")


CHECKS = [certificate, norm_one_bounds, global_not_above_imsc]
