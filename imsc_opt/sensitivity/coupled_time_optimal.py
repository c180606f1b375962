"""The coupled time-optimal plan of a case and its switch-time sensitivity to stiffness.

The plan is the minimum-time bang-bang control of the coupled problem (5.1-5.4) with every
controlled mode brought to the case's target.  Its switch structure and first switch times
come from the toolkit's certified minimum time: the LP bisection of
:func:`imsc_opt.anatomy.min_time.global_minimum_time` gives the proven bracket
``[T_lo, T_up]`` (``T_lo`` infeasible by a Farkas certificate, ``T_up`` feasible by an
exactly corrected control) and the certified optimum at ``T_up``
(:func:`imsc_opt.optimum.entry.certified_optimum`) its arcs; Newton's method on the terminal
conditions (:func:`~imsc_opt.sensitivity.coupled_switch_times.solve_switch_times`) then
gives the continuous-time switch times, whose final time must fall inside the proven
bracket (checked; a :class:`~imsc_opt.errors.CertificationError` otherwise).

The parameter is a uniform stiffness scale ``s`` (``K -> s K``, nominal ``s = 1``; for
the two-mass case, the spring ``k`` in units of its nominal value): the mass-normalised
shapes stay, ``w_r^2 -> s w_r^2``, so ``dA/ds`` is the frequency part of ``A``.  The
derivatives ``d t_j / d s`` and ``d t_f / d s`` are the implicit-function theorem's
(:func:`~imsc_opt.sensitivity.coupled_switch_times.switch_time_sensitivity`) and are
checked here against central differences of plans re-solved by Newton at ``s +- h``
(which never call the derivative formula).  With the switch times frozen, the plan applied
at ``s = 1 + ds`` leaves a residual oscillation; its amplitude, exactly propagated
(:func:`~imsc_opt.optimum.fuel_problem.arcs_terminal_state`, not the code that
differentiates), is reported beside the first-order prediction ``|dF/ds| |ds|``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from imsc_opt.errors import CertificationError, InputError, SolverError
from imsc_opt.sensitivity.coupled_problem import coupled_setup, perturbed_problem
from imsc_opt.sensitivity.coupled_switch_times import (
    BangBangPlan,
    solve_switch_times,
    switch_time_sensitivity,
)

__all__ = ["TimeOptimalSensitivity", "time_optimal_sensitivity", "plan_arcs",
           "seed_structure", "residual_amplitude", "FD_STEP", "RESIDUAL_STEPS"]

#: Relative stiffness step of the central differences of re-solved plans: their
#: truncation error is O(h^2) (~1e-8 of the derivatives here) and their rounding error
#: ~1e-13 / h (Newton meets the terminal conditions to 1e-13).
FD_STEP = 1e-4
#: Stiffness errors ``ds`` at which the frozen plan's residual is propagated exactly.
RESIDUAL_STEPS = (-0.02, -0.01, -0.001, 0.001, 0.01, 0.02)


@dataclass(frozen=True)
class TimeOptimalSensitivity:
    """The coupled time-optimal plan of a case and its sensitivity to a stiffness scale.

    Attributes
    ----------
    case : str
    plan : BangBangPlan
        Newton's continuous-time plan (switch times, ``t_f``, its exact terminal error).
    T_lo, T_up : float
        The certified minimum-time bracket of the LP bisection (``T_lo`` None when no
        infeasibility certificate was found); ``T_lo <= plan.t_f <= T_up`` is checked.
    seed_switches : tuple of float
        The switch times read off the certified optimum's arcs at ``T_up`` (Newton's
        start).
    d_switches : tuple of float
        ``d t_j / d s`` per switch (s per unit relative stiffness).
    d_t_f : float
    fd_switches, fd_t_f
        The same by central differences of plans re-solved at ``s = 1 +- fd_step``.
    fd_step : float
    fd_error : float
        Largest ``|IFT - FD|`` over the switches and ``t_f`` (s per unit stiffness).
    condition, shortest_arc : float
        Of the terminal Jacobian and the plan (distance to two switches coalescing).
    valid : bool
        The derivatives exist (no coalescing switches, regular Jacobian); when False
        ``message`` says why and the derivative fields are NaN.
    message : str
    residual_slope : float
        First-order residual amplitude per unit ``|ds|`` with the switch times frozen
        (:func:`residual_amplitude` of ``dF/ds``), in units of the move.
    residual_points : tuple of (ds, exact, first_order)
        The exactly propagated residual amplitude at each ``ds`` beside
        ``residual_slope |ds|``.
    residual_measure : str
        What the amplitude measures (the stretch between two DOFs, or the elastic modal
        amplitudes), and its unit.
    """

    case: str
    plan: BangBangPlan
    T_lo: float | None
    T_up: float
    seed_switches: tuple
    d_switches: tuple
    d_t_f: float
    fd_switches: tuple
    fd_t_f: float
    fd_step: float
    fd_error: float
    condition: float
    shortest_arc: float
    valid: bool
    message: str
    residual_slope: float
    residual_points: tuple
    residual_measure: str

    def to_dict(self) -> dict:
        return asdict(self)


def plan_arcs(plan: BangBangPlan) -> list:
    """Per input, the plan's arcs ``(start, end, level)`` (the arcs of
    :func:`~imsc_opt.optimum.fuel_problem.check_arcs`)."""
    t = plan.times
    m = len(plan.levels[0])
    return [[(float(t[j]), float(t[j + 1]), float(u[i]))
             for j, u in enumerate(plan.levels)] for i in range(m)]


def seed_structure(arcs, bounds, T: float) -> tuple[np.ndarray, np.ndarray]:
    """``(levels, times)`` of a bang-bang structure read off a transcription's arcs.

    Every piece between arc boundaries gets the level vector ``sign(u) M`` where
    ``|u| >= M / 2`` and 0 elsewhere; all-zero pieces (the short coast arcs that a
    minimum-fuel solution just above the minimum time keeps) are dropped, their midpoint
    becoming the switch, and equal neighbours are merged."""
    M = np.asarray(bounds, dtype=float)
    pts = {0.0, float(T)}
    for seq in arcs:
        for s, e, _ in seq:
            pts.update((float(s), float(e)))
    grid = np.array(sorted(p for p in pts if 0.0 <= p <= T))
    pieces = []
    for a, b in zip(grid[:-1], grid[1:], strict=True):
        if b <= a:
            continue
        mid = 0.5 * (a + b)
        u = np.zeros(M.size)
        for i, seq in enumerate(arcs):
            for s, e, lv in seq:
                if s <= mid < e and abs(lv) >= 0.5 * M[i]:
                    u[i] = np.sign(lv) * M[i]
        pieces.append([a, b, u])
    bang = [p for p in pieces if np.any(p[2] != 0)]
    if not bang:
        raise SolverError("time-optimal seed: the certified optimum's arcs have no bang arc")
    levels, times = [bang[0][2]], [0.0]
    ends = [bang[0][1]]
    for a, b, u in bang[1:]:
        if np.array_equal(u, levels[-1]):
            ends[-1] = b
            continue
        times.append(0.5 * (ends[-1] + a))
        levels.append(u)
        ends.append(b)
    times.append(float(T))
    return np.array(levels), np.array(times)


def _stretch_rows(setup, stretch):
    if stretch is None:
        return None
    if len(stretch) != 2:
        raise InputError("stretch", "two DOFs (grid, component) whose relative "
                         "displacement is measured", stretch)
    return [setup.dof_row(g, k, "stretch") for g, k in stretch]


def residual_amplitude(setup, x, factors, rows, move: float) -> float:
    """Amplitude of the free oscillation a terminal modal state ``x`` (interleaved
    ``[xi_1, xi_1', ...]``) leaves, in units of ``move``.

    With ``rows`` (two DOF rows), the stretch ``q = u_a . xi - u_b . xi`` between them:
    ``sum_r |d_r| sqrt(xi_r^2 + (xi_r' / w_r)^2)`` over the elastic modes (``d_r`` the
    shapes' difference), which is ``sqrt(q^2 + (q' / w)^2)`` with one elastic mode and a
    bound of the stretch's peak with several; without, the root sum of squares of the
    elastic modal amplitudes.  ``w_r`` are the (perturbed) frequencies ``factors * w``."""
    c = setup.c
    w = setup.modal.frequencies[:c] * np.asarray(factors, dtype=float)
    xi, xid = np.asarray(x)[0::2], np.asarray(x)[1::2]
    el = w > 0
    amp = np.hypot(xi[el], xid[el] / w[el])
    if rows is None:
        return float(np.linalg.norm(amp) / move)
    d = setup.modal.shapes[rows[0], :c] - setup.modal.shapes[rows[1], :c]
    return float(np.sum(np.abs(d[el]) * amp) / move)


def _move(setup) -> float:
    case = setup.case
    if case.target is not None:
        return float(max(abs(v) for v in case.target[1]))
    return 1.0


def time_optimal_sensitivity(case="two_mass", stretch=None, fd_step: float = FD_STEP,
                             residual_steps=RESIDUAL_STEPS,
                             steps: int | None = None) -> TimeOptimalSensitivity:
    """The coupled time-optimal plan of ``case`` and its stiffness sensitivity (module
    docstring).

    Parameters
    ----------
    case : str or Case
        A case with ``M`` and ``K`` (packaged ``two_mass`` by default).
    stretch : ((grid, component), (grid, component)), optional
        Two DOFs whose relative displacement measures the residual (``((1, 1), (2, 1))``:
        the two-mass spring); default the elastic modal amplitudes.
    fd_step : float
        Relative stiffness step of the central-difference check.
    residual_steps : sequence of float
        Stiffness errors ``ds`` of the exactly propagated residual.
    steps : int, optional
        LP steps of the minimum-time bisection (default its own).

    Returns
    -------
    TimeOptimalSensitivity

    Raises
    ------
    InputError
        A modal case (no stiffness to scale), bad ``stretch`` or steps.
    CertificationError
        Newton's final time outside the certified bracket, or its plan missing the
        target.
    """
    from imsc_opt.anatomy.min_time import TIME_STEPS, global_minimum_time
    from imsc_opt.optimum import certified_optimum
    from imsc_opt.optimum.fuel_problem import arcs_terminal_state

    setup = coupled_setup(case)
    if setup.structure is None:
        raise InputError("parameter", "a case with a stiffness matrix (case "
                         f"'{setup.case.name}' is modal: scale its frequencies instead)",
                         "stiffness")
    if not 0 < fd_step < 0.1:
        raise InputError("fd_step", "a relative step in (0, 0.1)", fd_step)
    ds = np.asarray(residual_steps, dtype=float)
    if ds.ndim != 1 or not np.all(np.isfinite(ds)) or np.any(ds <= -1):
        raise InputError("residual_steps", "finite stiffness errors above -100 %",
                         residual_steps)
    rows = _stretch_rows(setup, stretch)
    bounds = setup.case.bounds(setup.case.n_actuators)
    T0 = setup.case.minfuel_horizon or 1.0
    prob = perturbed_problem(setup, bounds, T0)
    T_up, _, T_lo, _ = global_minimum_time(prob, steps or TIME_STEPS)
    seed = certified_optimum(prob.with_horizon(T_up))
    levels, guess = seed_structure(seed.arcs, bounds, T_up)

    def problem_at(s):
        return perturbed_problem(setup, bounds, T0, np.full(setup.c, np.sqrt(s)))

    def solve(p, start):
        return solve_switch_times(p.A, p.B, p.x0, p.target, levels, start)

    plan = solve(prob, guess)
    lo_ok = T_lo is None or T_lo <= plan.t_f * (1 + 1e-12)
    if not (lo_ok and plan.t_f <= T_up * (1 + 1e-12)):
        raise CertificationError(f"time-optimal plan: Newton's t_f = {plan.t_f:.10g} s lies "
                                 f"outside the certified bracket [{T_lo}, {T_up:.10g}] s")
    A0 = perturbed_problem(setup, bounds, T0, np.zeros(setup.c)).A
    dA = prob.A - A0                    # A(s) = A0 + s (A - A0): the w^2 entries
    sens = switch_time_sensitivity(prob.A, prob.B, prob.x0, prob.target, plan, dA)
    hi = solve(problem_at(1 + fd_step), plan.times)
    lo = solve(problem_at(1 - fd_step), plan.times)
    fd = (np.append(hi.switches, hi.t_f) - np.append(lo.switches, lo.t_f)) / (2 * fd_step)
    ift = np.append(sens.d_switches, sens.d_t_f)
    move = _move(setup)
    ones = np.ones(setup.c)
    slope = residual_amplitude(setup, np.asarray(sens.d_terminal), ones, rows, move)
    arcs = plan_arcs(plan)
    points = []
    for d in ds:
        f = np.full(setup.c, np.sqrt(1 + d))
        x = arcs_terminal_state(problem_at(1 + d), arcs, plan.t_f)
        points.append((float(d), residual_amplitude(setup, x - prob.target, f, rows, move),
                       float(slope * abs(d))))
    measure = ("stretch between DOFs " + " and ".join(f"({g}, {k})" for g, k in stretch)
               if stretch is not None else "elastic modal amplitude (root sum of squares)")
    measure += (f", in units of the move ({move:g})" if setup.case.target is not None
                else "")
    return TimeOptimalSensitivity(
        case=setup.case.name, plan=plan, T_lo=None if T_lo is None else float(T_lo),
        T_up=float(T_up), seed_switches=tuple(float(v) for v in guess[1:-1]),
        d_switches=sens.d_switches, d_t_f=sens.d_t_f,
        fd_switches=tuple(float(v) for v in fd[:-1]), fd_t_f=float(fd[-1]),
        fd_step=float(fd_step), fd_error=float(np.max(np.abs(ift - fd))),
        condition=sens.condition, shortest_arc=sens.shortest_arc, valid=sens.valid,
        message=sens.message, residual_slope=slope, residual_points=tuple(points),
        residual_measure=measure)
