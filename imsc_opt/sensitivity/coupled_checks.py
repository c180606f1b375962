"""Checks of ``imsc-opt verify`` for the coupled and perturbed-structure sensitivities.

Each compares a number ``imsc-opt sensitivity`` prints with something computed without
its formula:

* the coupled time-optimal plan
  (:func:`~imsc_opt.sensitivity.coupled_time_optimal.time_optimal_sensitivity`): its final
  time inside the certified minimum-time bracket,
  and its implicit-function derivatives against central differences of plans re-solved
  here by Newton's method at the perturbed stiffness;
* the frozen-plan residuals of the certified coupled optimum and of IMSC
  (:func:`~imsc_opt.sensitivity.coupled_residual.coupled_residual`, matrix exponentials)
  against an independent closed-form oscillator propagation of the same actuator arcs,
  and its tolerated errors as roots of that propagation;
* the perturbed lattice's modal residuals against the physical simulation
  (:func:`~imsc_opt.sensitivity.structure_check.check_structure_perturbation`).

Registered in :data:`imsc_opt.verify.CHECK_MODULES` (group ``sensitivity``).
"""

from __future__ import annotations

import numpy as np

from imsc_opt.verify.result import check, not_applicable

GROUPS = ("sensitivity",)
#: relative stiffness step of the central differences of the re-solved plans
FD_STEP = 1e-4
#: the packaged case with fewer actuators than modes (the time-optimal benchmark)
BENCHMARK = "two_mass"
#: the benchmark's stretch (the spring between the two masses)
STRETCH = ((1, 1), (2, 1))


def _time_optimal(ctx):
    """The time-optimal result checked: the case's own for a coupled-only case (what
    ``sensitivity CASE`` prints), else the packaged benchmark's (the machinery every case
    with fewer actuators than modes runs; an IMSC case prints none of its own)."""
    cache = ctx.__dict__.setdefault("_coupled_checks", {})
    if "time_optimal" not in cache:
        from imsc_opt.cases import load_case
        from imsc_opt.sensitivity.coupled_time_optimal import time_optimal_sensitivity

        case = ctx.case if ctx.case.coupled_only else load_case(BENCHMARK)
        stretch = STRETCH if case.name == BENCHMARK else None
        cache["time_optimal"] = (case, time_optimal_sensitivity(case, stretch=stretch))
    return cache["time_optimal"]


def time_optimal_bracket(ctx):
    """Newton's time-optimal final time lies in the certified bracket ``[T_lo, T_up]`` of
    the LP bisection (an infeasibility certificate below, a feasible plan above).  Error:
    how far outside, relative to ``t_f`` (0 inside; a missing lower certificate is
    infinite); tolerance 1e-12 (the bracket's own rounding)."""
    case, t = _time_optimal(ctx)
    tf = t.plan.t_f
    lo = np.inf if t.T_lo is None else max(t.T_lo - tf, 0.0)
    err = max(lo, tf - t.T_up, 0.0) / tf
    return check("sensitivity.time_optimal_bracket", err, 1e-12,
                 f"case {case.name}: t_f = {tf:.10g} s in [{t.T_lo}, {t.T_up:.10g}] s")


def time_optimal_derivatives(ctx):
    """The switch-time and final-time derivatives with respect to the stiffness scale
    (implicit-function theorem) agree with central differences of plans re-solved here
    by Newton's method at ``s = 1 +- 1e-4``.  Error: ``max |fd - d| / max(1, max |d|)``;
    tolerance 1e-6: the truncation ``h^2 |t'''| / 6`` is below 1e-8 for switch times of
    order seconds, Newton's residual 1e-13 over ``2h`` below 1e-9; a wrong derivative
    shows as its own relative error."""
    from imsc_opt.sensitivity.coupled_problem import coupled_setup, perturbed_problem
    from imsc_opt.sensitivity.coupled_switch_times import solve_switch_times

    case, t = _time_optimal(ctx)
    name = "sensitivity.time_optimal_derivatives"
    if not t.valid:
        return not_applicable(name, f"case {case.name}: no derivatives ({t.message})")
    setup = coupled_setup(case)
    bounds = setup.case.bounds(setup.case.n_actuators)
    T0 = setup.case.minfuel_horizon or 1.0
    ends = []
    for s in (1 + FD_STEP, 1 - FD_STEP):
        p = perturbed_problem(setup, bounds, T0, np.full(setup.c, np.sqrt(s)))
        q = solve_switch_times(p.A, p.B, p.x0, p.target, np.asarray(t.plan.levels),
                               t.plan.times)
        ends.append(np.append(q.switches, q.t_f))
    fd = (ends[0] - ends[1]) / (2 * FD_STEP)
    d = np.append(t.d_switches, t.d_t_f)
    err = float(np.max(np.abs(fd - d)) / max(1.0, float(np.max(np.abs(d)))))
    return check(name, err, 1e-6, f"case {case.name}: {d.size} derivatives against "
                 "central differences of re-solved plans")


def oscillator_state(w, participation, x0, arcs, T):
    """Modal state at ``T`` of modes ``w`` (0: rigid) driven by actuator ``arcs`` (per
    actuator ``(start, end, level)``, zero force elsewhere) from ``x0`` (interleaved
    ``[xi_1, xi_1', ...]``), by the oscillator's closed form piece by piece (no matrix
    exponential): ``xi'' + w^2 xi = n``."""
    w = np.asarray(w, float)
    P = np.asarray(participation, float)
    cuts = sorted({0.0, float(T), *(float(v) for a in arcs for s, e, _ in a
                                    for v in (s, e) if 0 <= v <= T)})
    x, v = np.array(x0, float)[0::2].copy(), np.array(x0, float)[1::2].copy()
    for a, b in zip(cuts[:-1], cuts[1:]):
        mid = 0.5 * (a + b)
        F = np.array([sum(lev for s, e, lev in act if s <= mid < e) for act in arcs])
        n = P @ F
        h = b - a
        el = w > 0
        ww = np.where(el, w, 1.0)
        c, s = np.cos(ww * h), np.sin(ww * h)
        d = x - n / ww**2                     # about the static deflection n / w^2
        xe, ve = d * c + v * s / ww + n / ww**2, -d * ww * s + v * c
        xr, vr = x + v * h + 0.5 * n * h * h, v + n * h
        x, v = np.where(el, xe, xr), np.where(el, ve, vr)
    out = np.empty(2 * w.size)
    out[0::2], out[1::2] = x, v
    return out


def case_residual(ctx):
    """The :func:`~imsc_opt.sensitivity.coupled_residual.coupled_residual` of the
    context's case, computed once per context (checked here, shown by the report)."""
    cache = ctx.__dict__.setdefault("_coupled_checks", {})
    if "residual" not in cache:
        from imsc_opt.sensitivity.coupled_residual import coupled_residual

        cache["residual"] = coupled_residual(ctx.case)
    return cache["residual"]


def structure_runs(ctx) -> dict:
    """Per lattice parameter the case's draws perturb (stiffness, mass and, with cables,
    tension), :func:`~imsc_opt.sensitivity.structure_check.checked_steps`: the nominal
    plans on the lattice perturbed by each of
    :data:`~imsc_opt.sensitivity.structure_check.STEPS`, with their physical checks;
    computed once per context (checked here, shown by the report)."""
    cache = ctx.__dict__.setdefault("_coupled_checks", {})
    if "structure" not in cache:
        from imsc_opt.sensitivity.monte_carlo import drawn_parameters
        from imsc_opt.sensitivity.structure_check import checked_steps
        from imsc_opt.sensitivity.structure_perturb import nominal_forces

        nominal = nominal_forces(ctx.case)
        cache["structure"] = {p: checked_steps(ctx.case, p, nominal=nominal)
                              for p in drawn_parameters(ctx.case)}
    return cache["structure"]


def coupled_residual_propagation(ctx):
    """Every printed residual energy fraction of the certified coupled optimum and of
    IMSC, and every tolerated error, against the independent oscillator propagation
    (:func:`oscillator_state`) of the same arcs on the perturbed frequencies.  Error: the
    largest ``|E/E_ref - E~/E_ref|`` over the table and ``|E~(d_tol)/E_ref - tol|`` at the
    tolerated errors; tolerance 1e-9 (both propagations are exact up to rounding of
    ``w T`` of order 1e3 radians)."""
    from imsc_opt.sensitivity.coupled_problem import coupled_setup, perturbed_problem

    r = case_residual(ctx)
    setup = coupled_setup(ctx.case)
    c = setup.c
    w = setup.modal.frequencies[:c]
    P = setup.modal.shapes[:, :c].T @ setup.B
    x0 = perturbed_problem(setup, np.asarray(r.bounds), r.horizon).x0
    el = w > 0
    w_ref = float(w[el].min())

    def fraction(arcs, mask, d):
        wp = w * (1.0 + d * mask)
        x = oscillator_state(wp, P, x0, arcs, r.horizon)
        wr = np.where(el, wp, w_ref)
        return 0.5 * float(np.sum(x[1::2] ** 2 + (wr * x[0::2]) ** 2)) / r.reference_energy

    masks = {f"mode {k + 1}": np.eye(c)[k] for k in range(c)}
    masks["all"] = el.astype(float)
    worst, n = 0.0, 0
    for row in r.rows:
        arcs, mask = r.arcs[row.plan], masks[row.scenario]
        for e, f in zip(row.errors, row.energy_fraction):
            worst = max(worst, abs(fraction(arcs, mask, e) - f))
            n += 1
        for d in (row.tolerated_below, row.tolerated_above):
            if d is not None:
                worst = max(worst, abs(fraction(arcs, mask, d) - r.tolerance))
                n += 1
    return check("sensitivity.coupled_residual_propagation", worst, 1e-9,
                 f"{n} residual fractions and tolerated errors of {len(r.rows)} rows "
                 "against an independent oscillator propagation")


def step_name(parameter: str, d: float) -> str:
    """The result name of the structure check at one perturbation:
    ``sensitivity.structure_physical.stiffness_plus_5pct`` and so on."""
    return (f"sensitivity.structure_physical.{parameter}_{'plus' if d > 0 else 'minus'}_"
            f"{abs(100 * d):g}pct")


def structure_physical(ctx):
    """The perturbed lattice's printed modal residual energies (controlled, uncontrolled,
    spillover) of both nominal plans against the physical simulation of the perturbed
    structure (:func:`~imsc_opt.sensitivity.structure_check.physical_state`), one result
    per lattice parameter and perturbation of
    :data:`~imsc_opt.sensitivity.structure_check.STEPS` (stiffness, mass and, on a
    lattice hung by cables, tension, each at -5 % and +5 %: ``<name>.stiffness_minus_5pct``
    ...).  Error: the largest difference between a number of the
    :class:`~imsc_opt.sensitivity.structure_perturb.PerturbationResult` (what ``imsc-opt
    sensitivity --parameter`` prints) and the simulation's, tolerance
    :data:`~imsc_opt.sensitivity.structure_check.PHYSICAL_RTOL` (argued there)."""
    from imsc_opt.sensitivity.structure_check import PHYSICAL_RTOL, STEPS

    name = "sensitivity.structure_physical"
    if ctx.case.is_modal or ctx.case.lattice is None or ctx.case.coupled_only:
        return not_applicable(name, "not a lattice case with an IMSC design (no "
                              "structure parameters to perturb)")
    out = []
    for parameter, runs in structure_runs(ctx).items():
        for d, (r, checks) in zip(STEPS, runs):
            err = 0.0
            for res, c in zip((r.imsc, r.global_optimum), checks):
                printed = {"controlled": res.controlled, "uncontrolled": res.uncontrolled,
                           "spillover": res.spillover}
                err = max(err, *(abs(printed[k] - c.physical[k]) for k in printed))
            out.append(check(step_name(parameter, d), err, PHYSICAL_RTOL,
                             f"{parameter} {100 * d:+g} %: controlled, uncontrolled and "
                             "spillover energy of both plans against the physical "
                             "simulation"))
    return out


CHECKS = [time_optimal_bracket, time_optimal_derivatives, coupled_residual_propagation,
          structure_physical]
