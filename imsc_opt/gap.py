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
  path (``"dual"``, ``"auto"``: :mod:`imsc_opt.optimum.dual`), with its weak-duality
  certificate ``[J_global_lower, J_global]`` (:mod:`imsc_opt.optimum`, whose entry
  point :func:`~imsc_opt.optimum.entry.certified_optimum` this module calls);
* the norm-one bounds (5.11-5.15): ``sum_r L_r / ||C||_1 <= J_global`` with ``L_r`` the
  minimum fuel of mode ``r`` under the relaxed bound ``sum_i |C_ri| M_i`` (any admissible
  ``F`` gives such an ``N_r = (C F)_r``, and ``||C F||_1 <= ||C||_1 ||F||_1``), and
  ``J_imsc <= ||C^-1||_1 J_modal``;
* ``ratio = J_imsc / J_global``, the price of the decomposition.

This is a comparison layer: it calls both the closed forms and the transcriptions, which
never call each other.
"""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike

import numpy as np

from imsc_opt import optimum as _optimum
from imsc_opt.cases import Case
from imsc_opt.control_setup import ControlSetup, actuator_bounds, control_setup
from imsc_opt.deprecation import moved_names
from imsc_opt.errors import InputError, SolverError
from imsc_opt.results import Result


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
    global_optimum : imsc_opt.optimum.entry.GlobalOptimum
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
    global_optimum: _optimum.GlobalOptimum
    ratio_message: str = ""
    anatomy: object | None = None
    basis_ranges: tuple = ()




def _global_or_refuted(setup: ControlSetup, M, T: float, steps: int, synthesis,
                       method: str = "lp", progress=None):
    """:func:`~imsc_opt.optimum.entry.global_optimum`, where an LP claim of infeasibility
    that the IMSC design refutes is a solver failure, not bad input.

    The IMSC design brings the controlled modes to rest at ``T`` (exact propagation) with
    forces ``F = C^-1 N`` (2.75); if every ``|F_i| <= M_i`` holds, it is a feasible
    control of the global problem (5.1-5.4) at ``T``, so ``T`` is not below the minimum
    time and an LP reporting infeasibility is wrong (ill-conditioned, e.g. kHz modes over
    a horizon in seconds) or too coarse (its zero-order-hold grid): exit 3 with the
    reason.  Without that proof the LP's verdict stands (bad input, exit 2).
    """

    try:
        return _optimum.global_optimum(setup, M, T, steps, method, progress)
    except _optimum.InfeasibleHorizonError as exc:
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
                   steps: int = _optimum.DEFAULT_STEPS, residual_modes: bool = True,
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
        Path to the certified global optimum (:data:`~imsc_opt.optimum.entry.METHODS`,
        :func:`~imsc_opt.optimum.entry.global_optimum`).
    announce : callable, optional
        Called once every input is validated (the case, its actuator set, the bounds and
        the horizon, through the IMSC design and
        :func:`~imsc_opt.optimum.entry.check_horizon`), before the solves: the CLI's
        progress line.
    progress : callable, optional
        ``progress(line)``: the stages of a long solve
        (:func:`~imsc_opt.optimum.entry.certified_optimum`) and the start of the anatomy.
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
    prob = _optimum.global_problem(setup, M, T)
    _optimum.check_horizon(prob, steps)   # refused before any solve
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
        try:
            all_modes = _optimum.global_problem(setup, M, T, residual=True)
            J_all = float(_optimum.solve_lp(all_modes, steps, minimum_time=False).fuel)
            msg = (f"all {setup.modal.n_modes} computed modes at rest (LP value on "
                   f"{steps} steps: an upper bound, not certified)")
        except _optimum.InfeasibleHorizonError as exc:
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
            prob = _optimum.global_problem(setup, M, float(T))
            row["J_global_lp"] = float(_optimum.solve_lp(prob, steps, minimum_time=False).fuel)
        except (SolverError, InputError) as exc:  # reported per point, never as a value
            row["note"] = str(exc)
        rows.append(row)
    return {"case": setup.case.name, "bounds": [float(m) for m in M], "imsc_minimum_time":
            t_min, "steps": steps,
            "certified_note": "J_global_lp: LP values on the grid, upper bounds of the "
                              "global optimum, not certified", "rows": rows}


#: the optimum's names once defined here, served from :mod:`imsc_opt.optimum.entry` with a
#: DeprecationWarning until the next release
__getattr__ = moved_names(__name__, ("imsc_opt.optimum.entry",), frozenset({
    "DEFAULT_STEPS", "METHODS", "LONG_PERIODS", "GlobalOptimum", "global_problem",
    "global_optimum", "lp_path_steps", "check_horizon", "certified_optimum"}))
