"""The optimality gap of the modal decomposition (report Ch. V.1, 5.1-5.24).

IMSC replaces the global minimum-fuel problem (5.1-5.4) — minimise
``sum_i int_0^T |F_i| dt`` with ``|F_i| <= M_i`` and every controlled mode at rest at
``T`` — by independent modal problems with bounds ``Nhat_r`` (5.23), and synthesises
``F = C^-1 N`` (2.75).  This module sets the two side by side for a case:

* ``J_modal``: the sum of the modal closed-form fuels (:mod:`imsc_opt.minfuel`);
* ``J_imsc``: the actuator fuel of the synthesised IMSC forces, and the largest
  ``|F_i| / M_i`` (whether the design even respects each actuator's bound);
* ``J_global``: the global optimum, from the LP transcription refined to the
  continuous-time optimum by switch-time optimisation (``method="lp"``) or by the dual
  path (``"dual"``, ``"auto"``: :mod:`imsc_opt.transcribe.dual`), with its weak-duality
  certificate ``[J_global_lower, J_global]`` (:mod:`imsc_opt.transcribe`);
* the norm-one bounds (5.11-5.15): ``sum_r L_r / ||C||_1 <= J_global`` with ``L_r`` the
  minimum fuel of mode ``r`` under the relaxed bound ``sum_i |C_ri| M_i`` (any admissible
  ``F`` gives such an ``N_r = (C F)_r``, and ``||C F||_1 <= ||C||_1 ||F||_1``), and
  ``J_imsc <= ||C^-1||_1 J_modal``;
* ``ratio = J_imsc / J_global``, the price of the decomposition.

This is a comparison layer: it calls both the closed forms and the transcriptions, which
never call each other.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from os import PathLike

import numpy as np

from imsc_opt.cases import Case
from imsc_opt.control_setup import ControlSetup, actuator_bounds, control_setup
from imsc_opt.errors import InputError, SolverError
from imsc_opt.results import Result

#: LP steps of the global problem before refinement (the refinement removes the grid
#: error; K only has to give the right arc structure)
DEFAULT_STEPS = 2000
#: Paths to the certified global optimum: ``"lp"`` (LP on ``steps``, switch-time
#: refinement by IPOPT), ``"dual"`` (:mod:`imsc_opt.transcribe.dual`: coarse LP, Newton
#: on the switching structure, certified within 1e-9), ``"auto"`` (dual, falling back
#: to lp when the dual path does not certify).  Default ``"lp"`` (the user guide's gap page).
METHODS = ("lp", "dual", "auto")


@dataclass(frozen=True, repr=False)
class GlobalOptimum(Result):
    """The certified global minimum-fuel solution at one horizon.

    Attributes
    ----------
    fuel : float
        Upper bound: fuel of the refined arcs after the exact correction of their terminal
        residual (:func:`~imsc_opt.transcribe.certificate.feasible_upper_bound`).
    lower : float
        Certified lower bound (weak duality at the refinement's multiplier).
    gap : float
        ``(fuel - lower) / fuel`` (not clipped).
    certified : bool
        Always True when returned (:func:`global_optimum` raises otherwise).
    lp_fuel : float
        The LP value on the grid (an upper bound, O(h^2) above the optimum).
    steps : int
        LP steps ``K``.
    terminal_error : float
        Of the upper-bound plan (corrected arcs), by exact propagation, relative to the
        initial state (:func:`~imsc_opt.transcribe.certificate.initial_scale`).
    residual : float
        Of the refined arcs before the correction, same measure.
    correction_fuel : float
        Fuel of the correction included in ``fuel``.
    solver : str
        LP solver; the refinement uses CasADi/IPOPT.
    seconds : float
        Wall time of LP and refinement.
    arcs : list
        Per actuator, the upper-bound plan's arcs ``(start, end, level)``.
    source : str
        The arc structure kept (:class:`~imsc_opt.transcribe.nlp.CertifiedOptimum`, or
        the dual path's seed).
    method : str
        The path that certified it: ``"dual"`` (:func:`~imsc_opt.transcribe.dual.
        dual_optimum`) or ``"lp"`` (LP, switch-time refinement).
    fallback : str
        With ``method="auto"``, why the dual path did not certify ("" when it did or
        was not tried).
    margin : float
        The certificate's rounding margin relative to ``fuel``
        (:func:`~imsc_opt.transcribe.certificate.rounding_margin`): ``gap`` may be
        negative down to ``-margin`` (the two bounds agree to rounding), never below.
    """

    _summary = (("fuel", "fuel", "lbf s"), ("lower", "lower", "lbf s"), ("gap", "gap", ""),
                ("method", "method", ""), ("steps", "steps", ""),
                ("seconds", "seconds", "s"))

    fuel: float
    lower: float
    gap: float
    certified: bool
    lp_fuel: float
    steps: int
    terminal_error: float
    residual: float
    correction_fuel: float
    solver: str
    seconds: float
    arcs: list = field(default_factory=list)
    source: str = ""
    method: str = "lp"
    fallback: str = ""
    margin: float = 0.0


@dataclass(frozen=True, repr=False)
class GapResult(Result):
    """Closed-form IMSC against the certified global optimum for one case and bound.

    Attributes
    ----------
    case : str
    horizon : float
        Common final time ``T`` (s).
    bounds : tuple of float
        Actuator bounds ``M_i`` (lbf).
    J_modal, J_imsc, J_global, J_global_lower : float
        See the module docstring (lbf s).
    lower_bound, upper_bound : float
        The norm-one bounds ``sum_r L_r / ||C||_1`` and ``||C^-1||_1 J_modal``.
    ratio : float or None
        ``J_imsc / J_global``; None (with ``ratio_message``) where the certified global
        optimum is 0: the initial condition leaves the controlled modes at rest.
    max_force_ratio : float
        ``max_i max_t |F_i| / M_i`` of the IMSC design.
    individual_bounds_hold : bool
        Whether every ``|F_i| <= M_i`` (5.21 guarantees only the sum).
    certificate_gap : float
        Relative width of ``[J_global_lower, J_global]``.
    certified : bool
        The global optimum is certified (always True when returned).
    J_lqr : float or None
        Actuator fuel of the case's LQR design over its horizon (for comparison).
    J_global_all_modes : float or None
        The global optimum with the residual modes also brought to rest: the LP value on
        the grid, an upper bound that is **not certified** (``all_modes_message`` says
        so; ``gap --json`` adds ``J_global_all_modes_certified: false``), or None where
        infeasible at this horizon.
    all_modes_message : str
    global_optimum : GlobalOptimum
    ratio_message : str
        Why ``ratio`` is None ("" otherwise).
    anatomy : GapAnatomy or None
        The certified ladder ``J_global <= J_box <= J_imsc``, the losses, the allocated
        bounds and the minimum times (:func:`imsc_opt.anatomy.ladder.gap_anatomy`), as
        ``imsc-opt gap`` prints them; None with ``anatomy=False``.
    basis_ranges : tuple of BasisRange
        ``J_imsc`` over the bases of each repeated controlled frequency
        (:mod:`imsc_opt.anatomy.basis_range`; empty where none is repeated or with
        ``anatomy=False``).
    """

    _summary = (("case", "case", ""), ("horizon", "horizon", "s"),
                ("J_imsc", "J_imsc", "lbf s"), ("J_global", "J_global", "lbf s"),
                ("ratio", "ratio", ""), ("certified", "certified", ""),
                ("anatomy", "anatomy", ""))

    case: str
    horizon: float
    bounds: tuple
    J_modal: float
    J_imsc: float
    J_global: float
    J_global_lower: float
    lower_bound: float
    upper_bound: float
    ratio: float
    max_force_ratio: float
    individual_bounds_hold: bool
    certificate_gap: float
    certified: bool
    J_lqr: float | None
    J_global_all_modes: float | None
    all_modes_message: str
    global_optimum: GlobalOptimum
    ratio_message: str = ""
    anatomy: object | None = None
    basis_ranges: tuple = ()


def _modal_state(setup: ControlSetup, modes) -> np.ndarray:
    st = setup.initial
    return np.ravel(np.column_stack([st.displacement[modes], st.velocity[modes]]))


def global_problem(setup: ControlSetup, bounds, horizon: float, residual: bool = False):
    """The global minimum-fuel problem (5.1-5.4) in modal coordinates.

    States ``[xi_1, xi_1', ...]`` of the controlled modes (all computed modes when
    ``residual``), inputs the actuator forces through ``U^T B`` (the rows of ``C`` for
    the controlled modes), ``|F_i| <= M_i``, terminal state at rest.
    """
    from imsc_opt.transcribe.fuel_problem import fuel_problem, modal_system

    n = setup.modal.n_modes if residual else setup.c
    modes = np.arange(n)
    Cn = setup.modal.shapes[:, :n].T @ setup.B
    A, B = modal_system(setup.modal.frequencies[:n], Cn)
    return fuel_problem(A, B, _modal_state(setup, modes), horizon, np.asarray(bounds, float))


def global_optimum(setup: ControlSetup, bounds, horizon: float,
                   steps: int = DEFAULT_STEPS, method: str = "lp",
                   progress=None) -> GlobalOptimum:
    """Certified global optimum of the case's problem (:func:`certified_optimum`)."""
    return certified_optimum(global_problem(setup, bounds, horizon), steps, method,
                             progress)


#: periods of the fastest mode over the horizon from which a solve is long (seconds to
#: minutes: the free lattice at 315 s is 637 periods) and reports its stages to
#: ``progress`` (:func:`certified_optimum`)
LONG_PERIODS = 100


def lp_path_steps(prob, steps: int = DEFAULT_STEPS) -> int:
    """LP steps of the LP path: ``steps``, or
    :data:`~imsc_opt.transcribe.dual.STEPS_PER_PERIOD` per period of the fastest mode
    when that is more.

    A grid coarser than that aliases the fastest mode: the free lattice at 630 s on
    2000 steps (1.6 per period of its 12.7 rad/s mode) has a multiplier inducing 13,650
    bang arcs (the LP control has 8), and the refinement of that structure ran for
    minutes; on 10,196 steps it induces 72 (measured)."""
    from imsc_opt.transcribe.dual import STEPS_PER_PERIOD, horizon_periods

    need = int(np.ceil(STEPS_PER_PERIOD * horizon_periods(prob)[0]))
    return max(int(steps), need)


def check_horizon(prob, steps: int = DEFAULT_STEPS) -> tuple[float, float]:
    """Refuse, before any solve, a horizon too long to certify within the work limit
    (:func:`~imsc_opt.budget.check_count`, ``"periods of the fastest mode"`` of
    :data:`~imsc_opt.budget.WORK_LIMITS`): the LP's grid and the arcs to refine grow with
    the periods of the fastest mode over the horizon.  Returns ``(periods, w)``
    (:func:`~imsc_opt.transcribe.dual.horizon_periods`).

    Raises
    ------
    InputError
        Naming the horizon, its periods and the LP size they need (exit 2).
    """
    from imsc_opt.budget import check_count
    from imsc_opt.transcribe.dual import horizon_periods

    periods, w = horizon_periods(prob)
    check_count("horizon", periods, "periods of the fastest mode",
                f"T = {prob.T:.6g} s at {w:.4g} rad/s; the LP path needs "
                f"{lp_path_steps(prob, steps):,} steps")
    return periods, w


def certified_optimum(prob, steps: int = DEFAULT_STEPS, method: str = "lp",
                      progress=None) -> GlobalOptimum:
    """Certified optimum of a :class:`~imsc_opt.transcribe.fuel_problem.FuelProblem` by
    the path ``method`` (:data:`METHODS`).

    The horizon is checked first (:func:`check_horizon`); the LP path solves the LP on
    :func:`lp_path_steps` steps (``steps``, more where the fastest mode needs them).
    On a long horizon (at least :data:`LONG_PERIODS` periods of the fastest mode) each
    stage is announced by ``progress(line)`` when given (the CLI's progress lines).

    The solvers run on the problem in the powers-of-two units of
    :func:`~imsc_opt.transcribe.scaling.transcription_scaling` (the problem itself when
    its rate and state size are O(1), e.g. Ch. VI); a scaled solution is mapped back
    exactly and its certificate recomputed on the original problem
    (:func:`~imsc_opt.transcribe.scaling.recertify`): every number returned is in the
    problem's own units and certified there.

    Raises
    ------
    SolverError
        If the optimum is not certified (no refined structure with a feasible upper bound
        and an interval within 1e-6, or with ``method="dual"`` the dual path's
        :class:`~imsc_opt.transcribe.dual.DualFailure`; one line with the reason).
    InfeasibleHorizonError
        The LP proves the horizon below the minimum time (in original time); with
        ``method="auto"`` the LP on ``steps`` steps (the dual path's coarser warm start
        being infeasible falls back to it).
    InputError
        An unknown ``method``, or a horizon beyond the work limit (:func:`check_horizon`).
    """
    import time

    from imsc_opt.transcribe.fuel_problem import InfeasibleHorizonError
    from imsc_opt.transcribe.scaling import transcription_scaling

    if method not in METHODS:
        raise InputError("method", f"one of {', '.join(METHODS)}", method)
    periods, w = check_horizon(prob, steps)
    K = lp_path_steps(prob, steps)

    def say(line: str) -> None:
        if progress is not None and periods >= LONG_PERIODS:
            progress(line)

    t0 = time.perf_counter()
    sc = transcription_scaling(prob)
    fallback = ""
    say(f"long horizon: T = {prob.T:.6g} s is {periods:,.0f} periods of the fastest mode "
        f"({w:.4g} rad/s)")
    if method in ("dual", "auto"):
        from imsc_opt.transcribe.dual import DualFailure, dual_optimum, warm_start_steps

        say(f"dual path: warm-start LP on {warm_start_steps(sc.problem):,} steps, Newton "
            "on the switching structure")
        try:
            d = dual_optimum(sc.problem, minimum_time=method == "dual")
            cert = _original_certificate(sc, d.certificate, "dual path")
        except InfeasibleHorizonError as exc:
            if method == "dual":
                raise sc.infeasible(exc) from exc
            # the warm start's coarse grid (200 steps and up) cannot reach the target in
            # T; a grid of `steps` may (its zero-order hold gets closer to the minimum
            # time): the LP path decides
            fallback = (f"the dual path's warm-start LP on {exc.solver} found no "
                        f"control on its grid at T = {prob.T:.6g} s")
        except DualFailure as exc:
            if method == "dual":
                raise
            fallback = str(exc)
        else:
            lp_fuel = float("nan") if d.lp_fuel is None else sc.fuel(d.lp_fuel)
            return _optimum(cert, lp_fuel, int(d.lp_steps), "highs+dual",
                            time.perf_counter() - t0, d.source, "dual")
    from imsc_opt.transcribe.lp import solve_fuel_lp
    from imsc_opt.transcribe.nlp import certified_switch_times

    say(("dual path not certified; " if fallback else "")
        + f"LP path: LP on {K:,} steps ({time.perf_counter() - t0:.1f} s so far)")
    try:
        lp = solve_fuel_lp(sc.problem, K)
    except InfeasibleHorizonError as exc:
        raise sc.infeasible(exc) from exc
    say(f"LP solved ({time.perf_counter() - t0:.1f} s); refining the switch times and "
        "certifying")
    c = certified_switch_times(sc.problem, lp)
    cert = _original_certificate(sc, c.certificate, "switch-time refinement")
    return _optimum(cert, sc.fuel(lp.fuel), int(K), lp.solver,
                    time.perf_counter() - t0, c.source, "lp", fallback)


def _original_certificate(sc, cert, path: str):
    """``cert`` of the scaled problem recomputed on the original one
    (:func:`~imsc_opt.transcribe.scaling.recertify`); not certified there: SolverError
    (a :class:`~imsc_opt.transcribe.dual.DualFailure` on the dual path)."""
    from imsc_opt.transcribe.scaling import recertify

    if sc.identity:
        return cert
    orig = recertify(sc, cert)
    if not orig.certified:
        msg = (f"the {path}'s optimum, certified in scaled units (time x{sc.s:g}), is not "
               f"certified in the problem's own units: {orig.reason}")
        if path == "dual path":
            from imsc_opt.transcribe.dual import DualFailure

            raise DualFailure(msg)
        raise SolverError(msg)
    return orig


def _optimum(cert, lp_fuel, steps, solver, seconds, source, method, fallback=""):
    ub = cert.upper
    lower = float(cert.lower.certified)
    return GlobalOptimum(fuel=float(ub.fuel), lower=lower, gap=float(cert.width),
                         certified=bool(cert.certified), lp_fuel=float(lp_fuel),
                         steps=int(steps), terminal_error=float(ub.terminal_error),
                         residual=float(ub.residual),
                         correction_fuel=float(ub.correction_fuel), solver=solver,
                         seconds=seconds, arcs=[list(a) for a in ub.arcs], source=source,
                         method=method, fallback=fallback, margin=float(cert.margin))


def _global_or_refuted(setup: ControlSetup, M, T: float, steps: int, synthesis,
                       method: str = "lp", progress=None):
    """:func:`global_optimum`, where an LP claim of infeasibility that the IMSC design
    refutes is a solver failure, not bad input.

    The IMSC design brings the controlled modes to rest at ``T`` (exact propagation) with
    forces ``F = C^-1 N`` (2.75); if every ``|F_i| <= M_i`` holds, it is a feasible
    control of the global problem (5.1-5.4) at ``T``, so ``T`` is not below the minimum
    time and an LP reporting infeasibility is wrong (ill-conditioned, e.g. kHz modes over
    a horizon in seconds) or too coarse (its zero-order-hold grid): exit 3 with the
    reason.  Without that proof the LP's verdict stands (bad input, exit 2).
    """
    from imsc_opt.transcribe.fuel_problem import InfeasibleHorizonError

    try:
        return global_optimum(setup, M, T, steps, method, progress)
    except InfeasibleHorizonError as exc:
        if not bool(np.all(synthesis.within_bounds)):
            raise
        raise SolverError(
            f"the LP on {steps} steps ({exc.solver}: {exc.status}) found no feasible "
            f"control at T = {T:.6g} s, but the IMSC design is one (every |F_i| <= M_i, "
            "at rest by exact propagation): the LP is ill-conditioned or its grid too "
            "coarse for this horizon") from exc


def norm_one_bounds(setup: ControlSetup, bounds, horizon: float, J_modal: float):
    """The norm-one lower and upper bounds (5.11-5.15), see the module docstring; the
    relaxed modal plans of ``L_r`` are audited
    (:func:`~imsc_opt.minfuel.audit.certified_plan`)."""
    from imsc_opt.minfuel.audit import certified_plan

    C, M = setup.C, np.asarray(bounds, float)
    X = np.column_stack([setup.initial.displacement[: setup.c],
                         setup.initial.velocity[: setup.c]])
    relaxed = np.abs(C) @ M
    L = [certified_plan(w, x, nb, horizon)[0].fuel if np.any(x != 0) else 0.0
         for w, x, nb in zip(setup.omega_controlled, X, relaxed)]
    norm1 = float(np.abs(C).sum(axis=0).max())
    inv_norm1 = float(np.abs(np.linalg.inv(C)).sum(axis=0).max())
    return float(sum(L)) / norm1, inv_norm1 * J_modal


def optimality_gap(case: Case | str | PathLike | None = None, bound=None, horizon="case",
                   steps: int = DEFAULT_STEPS, residual_modes: bool = True,
                   with_lqr: bool = True, setup: ControlSetup | None = None,
                   method: str = "lp", announce=None, progress=None,
                   anatomy: bool = True) -> GapResult:
    """Closed-form IMSC minimum fuel against the certified global optimum: everything
    ``imsc-opt gap`` prints.

    Parameters
    ----------
    case : Case, str or path-like, optional
        Any form :func:`~imsc_opt.cases.load_case` accepts (``"ch6"``, a :class:`Case`,
        the path of a case file); default the Ch. VI case.
    bound : float or array_like, optional
        Actuator bounds ``M_i``; default the case's.
    horizon : float, "case" or None
        Common final time: ``"case"`` (default) is the case's horizon or the largest modal
        minimum time if longer; None the largest modal minimum time.
    steps : int
        LP steps of the global problem (and of the anatomy's box problem).
    residual_modes : bool
        Also solve the global problem with the residual modes brought to rest.
    with_lqr : bool
        Also compute the LQR design's fuel.
    setup : ControlSetup, optional
        A precomputed setup of the case (then ``case`` is not read).
    method : {"lp", "dual", "auto"}
        Path to the certified global optimum (:data:`METHODS`, :func:`global_optimum`).
    announce : callable, optional
        Called once every input is validated (the case, its actuator set, the bounds and
        the horizon, through the IMSC design and :func:`check_horizon`), before the
        solves: the CLI's progress line.
    progress : callable, optional
        ``progress(line)``: the stages of a long solve (:func:`certified_optimum`) and
        the start of the anatomy.
    anatomy : bool
        Also the anatomy (:attr:`GapResult.anatomy`, :attr:`GapResult.basis_ranges`),
        as ``imsc-opt gap`` does by default (``--no-anatomy``: False).  It costs several
        times the gap itself (the box LP, the allocation's minimisations and the minimum
        times: about 25 s on ch6 against 4 s); pass False when only the ratio is needed.

    Examples
    --------
    >>> import imsc_opt
    >>> g = imsc_opt.optimality_gap("ch6", anatomy=False)   # doctest: +SKIP
    >>> g                                                   # doctest: +SKIP
    GapResult(case='ch6', horizon=5 s, J_imsc=2.388 lbf s, J_global=1.008 lbf s, ...)
    """
    from imsc_opt.minfuel.audit import certified_design

    setup = setup or control_setup(case)
    M = actuator_bounds(setup, bound)
    # audited as `minfuel` and the atlas do: a design that misses rest is never printed
    design, _ = certified_design(setup=setup, bound=M, horizon=horizon)
    T = float(design.horizon)
    prob = global_problem(setup, M, T)
    check_horizon(prob, steps)   # refused before any solve
    if announce is not None:  # every input is validated: the solves start
        announce()
    syn = design.synthesis
    glob = _global_or_refuted(setup, M, T, steps, syn, method, progress)
    lower, upper = norm_one_bounds(setup, M, T, design.modal_fuel)
    J_lqr = None
    if with_lqr:
        from imsc_opt.closed_loop import lqr_case

        J_lqr = lqr_case(setup.case).fuel
    J_all, msg = None, "not computed"
    if residual_modes and setup.modal.n_modes > setup.c:
        from imsc_opt.transcribe.fuel_problem import InfeasibleHorizonError
        from imsc_opt.transcribe.scaling import solve_lp

        try:
            J_all = float(solve_lp(global_problem(setup, M, T, residual=True), steps,
                                   minimum_time=False).fuel)
            msg = (f"all {setup.modal.n_modes} computed modes at rest (LP value on "
                   f"{steps} steps: an upper bound, not certified)")
        except InfeasibleHorizonError as exc:
            msg = f"infeasible at T = {T:g} s: {exc}"
    peak = np.asarray(syn.peak_ratio, float)
    ratio, why = no_ratio(float(design.fuel), glob.fuel)
    within = bool(np.all(syn.within_bounds))
    parts, ranges = None, ()
    if anatomy:
        import time

        from imsc_opt.anatomy.basis_range import basis_ranges
        from imsc_opt.anatomy.rungs import anatomy_rungs

        t0 = time.perf_counter()
        if progress is not None:
            progress("anatomy: J_box (the box LP and its certificate), the allocated "
                     "bounds and the minimum times")
        parts = anatomy_rungs(setup, M, T, prob, design.bounds.Nhat, J_imsc=float(design.fuel),
                              imsc_within_bounds=within, J_global=glob.fuel,
                              J_global_lower=glob.lower, ratio=ratio, steps=steps, t0=t0)
        ranges = tuple(basis_ranges(setup, tuple(float(m) for m in M), T, progress))
    return GapResult(
        case=setup.case.name, horizon=T, bounds=tuple(float(m) for m in M),
        J_modal=float(design.modal_fuel), J_imsc=float(design.fuel), J_global=glob.fuel,
        J_global_lower=glob.lower, lower_bound=lower, upper_bound=upper,
        ratio=ratio, ratio_message=why, max_force_ratio=float(peak.max()),
        individual_bounds_hold=within, certificate_gap=glob.gap,
        certified=glob.certified, J_lqr=J_lqr, J_global_all_modes=J_all,
        all_modes_message=msg, global_optimum=glob, anatomy=parts, basis_ranges=ranges)


def no_ratio(J_imsc: float, J_global: float) -> tuple[float | None, str]:
    """``(J_imsc / J_global, "")``, or ``(None, reason)`` where the certified global
    optimum is 0 (an initial condition the controlled modes do not feel, e.g. an impulse
    at a clamped grid or on a nodal line of each: nothing to control, 0 / 0)."""
    if J_global > 0:
        return float(J_imsc) / float(J_global), ""
    return None, (f"no ratio: the certified global optimum is {J_global:.3g} (the initial "
                  f"condition leaves the controlled modes at rest; J_imsc = {J_imsc:.3g})")


def fuel_versus_time(case: Case | str | None = None, bound=None, horizons=None,
                     steps: int = 1000, setup: ControlSetup | None = None) -> dict:
    """Fuel against the common final time, IMSC and global.

    ``J_imsc`` is the audited closed-form design's fuel
    (:func:`~imsc_opt.minfuel.audit.certified_design`); ``J_global_lp`` is the LP value
    on ``steps`` steps, an upper bound of the global optimum that is **not certified**
    (no refinement, no lower bound): each row says so with
    ``"J_global_lp_certified": False``, and the curve's ``certified_note``.  A row whose
    design fails its audit or whose LP fails has None and the reason in ``note``.
    """
    from imsc_opt.minfuel.audit import certified_design
    from imsc_opt.transcribe.scaling import solve_lp

    setup = setup or control_setup(case)
    M = np.broadcast_to(np.asarray(setup.case.bounds(setup.c) if bound is None else bound,
                                   float), (setup.c,))
    t_min = float(certified_design(setup=setup, bound=M, horizon=None)[0].horizon)
    Ts = np.asarray(horizons if horizons is not None else
                    np.linspace(t_min, max(3 * t_min, setup.case.horizon), 8), float)
    from imsc_opt.errors import SolverError

    rows = []
    for T in Ts:
        row = {"horizon": float(T), "J_imsc": None, "J_global_lp": None, "note": "",
               "J_global_lp_certified": False}
        if T >= t_min:
            try:
                row["J_imsc"] = float(certified_design(setup=setup, bound=M,
                                                       horizon=float(T))[0].fuel)
            except SolverError as exc:       # its audit failed: a reason, not a value
                row["note"] = str(exc)
                rows.append(row)
                continue
        try:
            row["J_global_lp"] = float(solve_lp(global_problem(setup, M, float(T)), steps,
                                                minimum_time=False).fuel)
        except (SolverError, InputError) as exc:  # reported per point, never as a value
            row["note"] = str(exc)
        rows.append(row)
    return {"case": setup.case.name, "bounds": [float(m) for m in M], "imsc_minimum_time":
            t_min, "steps": steps,
            "certified_note": "J_global_lp: LP values on the grid, upper bounds of the "
                              "global optimum, not certified", "rows": rows}
