"""The entry point of the certified coupled optimum: choose the path, fall back, certify
in the problem's own units.

:func:`certified_optimum` is what every user of the optimum calls (the optimality gap,
its anatomy, the atlas, actuator placement, the solver comparison).  It checks the
horizon against the work limit (:func:`check_horizon`), solves in the powers-of-two
units of :func:`~imsc_opt.optimum.scaling.transcription_scaling`, takes the dual path
(:func:`~imsc_opt.optimum.dual.dual_optimum`) or the LP path (LP on
:func:`lp_path_steps` steps, switch-time refinement by
:func:`~imsc_opt.optimum.nlp.certified_switch_times`), falls back from the first to the
second with ``method="auto"``, and returns a :class:`GlobalOptimum` whose certificate is
recomputed in original units (:func:`~imsc_opt.optimum.original_units.recertify`).
:func:`global_problem` states the report's global problem (5.1-5.4) for a case.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from imsc_opt.control_setup import ControlSetup
from imsc_opt.errors import InputError, SolverError
from imsc_opt.results import Result

#: LP steps of the global problem before refinement (the refinement removes the grid
#: error; K only has to give the right arc structure)
DEFAULT_STEPS = 2000
#: Paths to the certified global optimum: ``"lp"`` (LP on ``steps``, switch-time
#: refinement by IPOPT), ``"dual"`` (:mod:`imsc_opt.optimum.dual`: coarse LP, Newton
#: on the switching structure, certified within 1e-9), ``"auto"`` (dual, falling back
#: to lp when the dual path does not certify).  Default ``"lp"`` (see README).
METHODS = ("lp", "dual", "auto")



@dataclass(frozen=True, repr=False)
class GlobalOptimum(Result):
    """The certified global minimum-fuel solution at one horizon.

    Attributes
    ----------
    fuel : float
        Upper bound: fuel of the refined arcs after the exact correction of their terminal
        residual (:func:`~imsc_opt.optimum.certificate.feasible_upper_bound`).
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
        initial state (:func:`~imsc_opt.optimum.certificate.initial_scale`).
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
        The arc structure kept (:class:`~imsc_opt.optimum.nlp.CertifiedOptimum`, or
        the dual path's seed).
    method : str
        The path that certified it: ``"dual"`` (:func:`~imsc_opt.optimum.dual.
        dual_optimum`) or ``"lp"`` (LP, switch-time refinement).
    fallback : str
        With ``method="auto"``, why the dual path did not certify ("" when it did or
        was not tried).
    margin : float
        The certificate's rounding margin relative to ``fuel``
        (:func:`~imsc_opt.optimum.certificate.rounding_margin`): ``gap`` may be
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




def _modal_state(setup: ControlSetup, modes) -> np.ndarray:
    st = setup.initial
    return np.ravel(np.column_stack([st.displacement[modes], st.velocity[modes]]))


def global_problem(setup: ControlSetup, bounds, horizon: float, residual: bool = False):
    """The global minimum-fuel problem (5.1-5.4) in modal coordinates.

    States ``[xi_1, xi_1', ...]`` of the controlled modes (all computed modes when
    ``residual``), inputs the actuator forces through ``U^T B`` (the rows of ``C`` for
    the controlled modes), ``|F_i| <= M_i``, terminal state at rest.
    """
    from imsc_opt.optimum.fuel_problem import fuel_problem, modal_system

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
    :data:`~imsc_opt.optimum.dual.STEPS_PER_PERIOD` per period of the fastest mode
    when that is more.

    A grid coarser than that aliases the fastest mode: the free lattice at 630 s on
    2000 steps (1.6 per period of its 12.7 rad/s mode) has a multiplier inducing 13,650
    bang arcs (the LP control has 8), and the refinement of that structure ran for
    minutes; on 10,196 steps it induces 72 (measured)."""
    from imsc_opt.optimum.dual import STEPS_PER_PERIOD, horizon_periods

    need = int(np.ceil(STEPS_PER_PERIOD * horizon_periods(prob)[0]))
    return max(int(steps), need)


def check_horizon(prob, steps: int = DEFAULT_STEPS) -> tuple[float, float]:
    """Refuse, before any solve, a horizon too long to certify within the work limit
    (:func:`~imsc_opt.budget.check_count`, ``"periods of the fastest mode"`` of
    :data:`~imsc_opt.budget.WORK_LIMITS`): the LP's grid and the arcs to refine grow with
    the periods of the fastest mode over the horizon.  Returns ``(periods, w)``
    (:func:`~imsc_opt.optimum.dual.horizon_periods`).

    Raises
    ------
    InputError
        Naming the horizon, its periods and the LP size they need (exit 2).
    """
    from imsc_opt.budget import check_count
    from imsc_opt.optimum.dual import horizon_periods

    periods, w = horizon_periods(prob)
    check_count("horizon", periods, "periods of the fastest mode",
                f"T = {prob.T:.6g} s at {w:.4g} rad/s; the LP path needs "
                f"{lp_path_steps(prob, steps):,} steps")
    return periods, w


#: the largest state dimension whose certified optimum runs its BLAS on one thread
#: (:func:`blas_threads_for`).  The engine's dense matrices are small (``n x n`` maps, the
#: ``n`` rows of the condensed LP, Newton systems of a few hundred unknowns): extra BLAS
#: threads only contend with each other and with the rest of the machine.  Measured by
#: ``benchmarks/bench_threads.py`` (docs/performance.rst) on a 2-core machine under load:
#: Ch. VI (12 states) by the dual path 0.55-0.86 times the default's time on one thread,
#: the 30-mode lattice problem (60 states) 0.43 times; above 128 states nothing was
#: measured and the BLAS keeps its default.
ONE_THREAD_STATES = 128


def blas_threads_for(prob) -> int | None:
    """BLAS threads for the certified optimum of ``prob``: 1 for at most
    :data:`ONE_THREAD_STATES` states, ``None`` (the BLAS default, nothing limited) for a
    larger problem."""
    return 1 if int(prob.n) <= ONE_THREAD_STATES else None


def certified_optimum(prob, steps: int = DEFAULT_STEPS, method: str = "lp",
                      progress=None, *, blas_threads="auto") -> GlobalOptimum:
    """Certified optimum of a :class:`~imsc_opt.optimum.fuel_problem.FuelProblem` by
    the path ``method`` (:data:`METHODS`): the entry point of the optimum.

    The whole solve runs with the BLAS threads of ``blas_threads``: ``"auto"`` (default)
    :func:`blas_threads_for` the problem's size (one thread for the modal problems of
    the toolkit), ``None`` the BLAS as the process has it, or a thread count.  Under
    ``"auto"`` a problem of at most :data:`ONE_THREAD_STATES` states is solved on one
    thread whatever the machine's BLAS default, so its answer does not depend on the
    machine's core count; another thread count can move the last digits (measured: the
    30-mode lattice problem's upper bound in its 15th digit), never the certification.

    The horizon is checked first (:func:`check_horizon`); the LP path solves the LP on
    :func:`lp_path_steps` steps (``steps``, more where the fastest mode needs them).
    On a long horizon (at least :data:`LONG_PERIODS` periods of the fastest mode) each
    stage is announced by ``progress(line)`` when given (the CLI's progress lines).

    The solvers run on the problem in the powers-of-two units of
    :func:`~imsc_opt.optimum.scaling.transcription_scaling` (the problem itself when
    its rate and state size are O(1), e.g. Ch. VI); a scaled solution is mapped back
    exactly and its certificate recomputed on the original problem
    (:func:`~imsc_opt.optimum.original_units.recertify`): every number returned is in the
    problem's own units and certified there.

    Raises
    ------
    SolverError
        If the optimum is not certified (no refined structure with a feasible upper bound
        and an interval within 1e-6, or with ``method="dual"`` the dual path's
        :class:`~imsc_opt.optimum.dual_ascent.DualFailure`; one line with the reason).
    InfeasibleHorizonError
        The LP proves the horizon below the minimum time (in original time); with
        ``method="auto"`` the LP on ``steps`` steps (the dual path's coarser warm start
        being infeasible falls back to it).
    InputError
        An unknown ``method`` or ``blas_threads``, or a horizon beyond the work limit
        (:func:`check_horizon`).
    """
    from imsc_opt.threads import blas_limited

    if blas_threads == "auto":
        threads = blas_threads_for(prob)
    elif blas_threads is None or (isinstance(blas_threads, int)
                                  and not isinstance(blas_threads, bool)
                                  and blas_threads >= 1):
        threads = blas_threads
    else:
        raise InputError("blas_threads", "'auto', None or a thread count >= 1",
                         blas_threads)
    with blas_limited(threads):
        return _certified_optimum(prob, steps, method, progress)


def _certified_optimum(prob, steps: int, method: str, progress) -> GlobalOptimum:
    """:func:`certified_optimum` inside its BLAS limit."""
    import time

    from imsc_opt.optimum.fuel_problem import InfeasibleHorizonError
    from imsc_opt.optimum.scaling import transcription_scaling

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
        from imsc_opt.optimum.dual import dual_optimum, warm_start_steps
        from imsc_opt.optimum.dual_ascent import DualFailure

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
    from imsc_opt.optimum.lp import solve_fuel_lp
    from imsc_opt.optimum.nlp import certified_switch_times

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
    (:func:`~imsc_opt.optimum.original_units.recertify`); not certified there: SolverError
    (a :class:`~imsc_opt.optimum.dual_ascent.DualFailure` on the dual path)."""
    from imsc_opt.optimum.original_units import recertify

    if sc.identity:
        return cert
    orig = recertify(sc, cert)
    if not orig.certified:
        msg = (f"the {path}'s optimum, certified in scaled units (time x{sc.s:g}), is not "
               f"certified in the problem's own units: {orig.reason}")
        if path == "dual path":
            from imsc_opt.optimum.dual_ascent import DualFailure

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
