"""The dual (indirect) solver of the coupled minimum-fuel problem.

The continuous problem (the global problem (5.1-5.4) of NASA CR-3760, or any
:class:`~imsc_opt.optimum.fuel_problem.FuelProblem`) has a dual with only ``n``
unknowns, the terminal multiplier ``nu`` (package convention, Lagrangian
``J + nu^T (x(T) - x_T)``, :mod:`~imsc_opt.optimum.costate`):

    phi(nu) = nu . d - sum_i M_i int_0^T (|g_i(t)| - w_i)_+ dt,
    d = expm(A T) x0 - x_T,    g_i(t) = b_i^T expm(A^T (T - t)) nu = -sigma_i(t)

(the minimum principle's switching function, (5.33) with unit weight).  The dual path
is three modules: the dual function with its derivatives and an ascent
(:mod:`~imsc_opt.optimum.dual_ascent`), Newton on a switching structure
(:mod:`~imsc_opt.optimum.dual_newton`), and this one, the path from a warm-start LP to a
certified optimum (:func:`dual_optimum`).  ``phi`` is
concave and piecewise smooth, and ``phi(nu) <= J*`` for every ``nu`` (weak duality).

* **Gradient** (exact): with ``e_i(t) = expm(A (T - t)) b_i`` and the pieces
  ``[a, b]`` where ``|g_i| > w_i`` (sign ``s``),

      grad phi = d - sum_i M_i sum_pieces s int_a^b e_i(t) dt = x(T) - x_T

  of the control ``u_i = -M_i s`` the multiplier induces (the terminal miss), with
  ``int_a^b e_i = expm(A (T - b)) S(b - a) b_i`` (closed-form or ZOH maps,
  :func:`~imsc_opt.optimum.transition.transition_maps`).
* **Generalised Hessian**: a crossing ``t_c`` of ``|g_i| = w_i`` moves with ``nu`` by
  ``dt_c/dnu = -e_i(t_c) / g_i'(t_c)``, so

      H = -sum_crossings M_i e_i(t_c) e_i(t_c)^T / |g_i'(t_c)|     (negative semidefinite).

The pieces and crossings are those of
:func:`~imsc_opt.optimum.dual_bound.fuel_lower_bound` (the same exact machinery: every
crossing a polynomial root in its cell), so ``phi`` here *is* the certified lower bound.

**Solver** (:func:`dual_optimum`).  The stationarity ``grad phi(nu*) = 0`` together with
the switching structure is solved by Newton on the switch times and ``nu`` together
(:func:`~imsc_opt.optimum.dual_newton.switching_newton`: terminal conditions
``x(T) = x_T`` with exact closed-form propagation, and ``g_i(t_c) = +-w_i`` at every
switch), started from the structure the coarse LP's multiplier induces
(:data:`LP_STEPS` steps, HiGHS; seeds in turn: that
structure sampled at 8192 nodes (:func:`_sampled_arcs`, cheap), the same located exactly
(:func:`~imsc_opt.optimum.dual_bound.arcs_from_costate`), the LP's own control), rows
scaled by the initial state and by ``w_i`` so that every unknown and
residual is O(1).  A pure ascent of ``phi``
(:func:`~imsc_opt.optimum.dual_ascent.maximise_dual`, trust-region Newton with the
generalised Hessian) is also provided, but on near-impulsive optima (the Ch. VI
case: pulses of 0.3 ms at 100 lbf, Hessian condition ~1e8) its quadratic model is valid
only in a tiny region and it converges slowly; the switching Newton converges in ~5-10
iterations there.  The result is certified by
:func:`~imsc_opt.optimum.certificate.certify` (feasible corrected plan by independent
ZOH propagation, exact dual value ``phi(nu)`` at the reported ``nu``: a structure that
misses a pulse shows as a wide interval, and the structure ``nu`` itself induces is then
tried) with the tight width :data:`DUAL_WIDTH`.

**Warm start and seeds** (issue 11 at 30 modes).  The LP has :data:`LP_STEPS` steps or
:data:`WARM_STEPS_PER_PERIOD` per period of the fastest mode (:func:`warm_start_steps`): on
a horizon of ~100 periods a 200-step multiplier is O(1) off and induces bang-bang chatter
over the whole horizon, so a seed with more than :data:`SEED_ARCS_FACTOR` times the LP
control's bang arcs is skipped by name.  A coast that Newton would shrink to nothing
between opposite bangs of one input drops the shorter bang (``g_i`` cannot cross the
band in no time: one of them is spurious).  Where ``fuel(arcs) - phi(nu)`` already
exceeds the width the certificate is not run and the structure ``nu`` induces is tried
next; where no seed certifies, the LP is solved again on :data:`RETRY_FACTOR` times
the steps, up to :data:`RETRY_STEPS_MAX`.

**Degenerate problems** are not resolved here: a singular arc (``|g_i| = w_i`` on an
interval: the induced control is not determined by ``nu``, the gradient jumps and Newton
cannot zero it), a tangency (``g_i'(t_c) = 0``, an unbounded Hessian entry), the face of
optima of App. B.2, or any structure for which Newton stalls end in
:class:`~imsc_opt.optimum.dual_ascent.DualFailure` with the reason;
:func:`imsc_opt.optimum.entry.global_optimum` then falls back to the LP and switch-time
refinement path (:func:`~imsc_opt.optimum.nlp.certified_switch_times`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.optimum.costate import _nu
from imsc_opt.optimum.dual_ascent import MAX_ITER, DualFailure, dual_function
from imsc_opt.optimum.dual_bound import arcs_from_pieces
from imsc_opt.optimum.dual_newton import _feasible_in_unreached, switching_newton
from imsc_opt.optimum.fuel_problem import FuelProblem, arcs_fuel

__all__ = ["DUAL_WIDTH", "DualOptimum", "LP_STEPS", "LP_STEPS_MAX", "RETRY_FACTOR",
           "RETRY_STEPS_MAX", "SEED_ARCS_FACTOR", "SINGULAR_NODES", "STEPS_PER_PERIOD", "TANGENCY",
           "WARM_COLUMNS_FINE_MAX", "WARM_LP_OPTIONS", "WARM_PRIMAL_ROWS", "WARM_STEPS_PER_PERIOD",
           "dual_optimum", "horizon_periods", "warm_start_steps"]


#: Certified relative width the dual path must reach (else it falls back): the issue's
#: agreement with the LP path, 1e-9.  At the maximiser the width is ``|nu . r|`` plus
#: rounding, with ``r`` the terminal miss after
#: :data:`~imsc_opt.optimum.dual_ascent.GRAD_TOL` (measured 1e-15..1e-12), so a genuine
#: optimum passes with three orders to spare.
DUAL_WIDTH = 1e-9


#: Steps of the warm-start LP: only the arc structure and a multiplier within the
#: Newton basin are needed (the grid error of ``nu`` is O(h)), not its accuracy.
LP_STEPS = 200


#: ... but at least this many steps per period of the fastest mode (the warm start is
#: only in Newton's basin when its grid resolves every oscillation: on a horizon of ~100
#: periods at 200 steps the LP multiplier is O(1) off and induces bang-bang chatter),
#: and at most :data:`LP_STEPS_MAX`.
STEPS_PER_PERIOD = 8


LP_STEPS_MAX = 4000


#: Steps per period of the warm start where the grid stays small: a finer multiplier
#: puts Newton's first seed in its basin far more often, and a failed warm start costs
#: every seed's Newton and a retry on 2x the steps.  Measured on the atlas' 6-mode
#: lattices at 10-24 periods (40 placements each, ``certified_optimum(method="auto")``,
#: seconds against 8 per period): Ch. VI at 10 s 7.5 against 18.5, at 5 s 2.7 against
#: 7.1, the free lattice at 10 s 16.2 against 29.0, at 5 s 8.3 against ~10; 128 and 256
#: per period were slower again (the LP's cost).
WARM_STEPS_PER_PERIOD = 64


#: ... up to this many LP columns ``K m`` (1,600 steps at 6 inputs), or
#: :data:`STEPS_PER_PERIOD` per period where that is more: beyond, the LP's cost grows
#: faster than the seeds improve (30 inputs at 1.5 s: 320 steps; 40-60 modes over
#: 37-63 periods keep their aliasing-free 8 per period).  The 20-mode lattice problem
#: certified from 480 steps in 3.6 s, against 11.5 s from 200 (retries up to 12,800).
WARM_COLUMNS_FINE_MAX = 9600


#: HiGHS options of a warm-start LP with at most :data:`WARM_PRIMAL_ROWS` rows and
#: :data:`WARM_COLUMNS_FINE_MAX` columns: its primal simplex (HiGHS' default there is the
#: dual simplex).  With 12 rows (6 modes) and 1,200-9,600 bounded columns it took 36 ms
#: against 48 on 30 sampled atlas placements, 2.7 s against 4.5 s on 90 grid,
#: disturbance and modes points (one free-lattice LP 0.004 s against 1.4 s; the slowest
#: 1.5 times the dual's, at 0.01-0.09 s), the same optima.
WARM_LP_OPTIONS = {"simplex_strategy": 4}


#: ... but not with more rows: even at 14-16 rows (7, 8 modes on Ch. VI), 35-160 times
#: slower from 20 (the lattice problem at 10 modes 260 ms against 35, at 30 modes 22 s
#: against 2.3 s)
WARM_PRIMAL_ROWS = 12


#: Where no seed of the warm start certifies, the LP is solved again on this many times
#: the steps, and again, while the steps stay within :data:`RETRY_STEPS_MAX` (a
#: multiplier closer to the optimum; a large LP costs little on its working set,
#: :mod:`~imsc_opt.optimum.lp_working_set`).  Measured on the robustness draws that
#: neither path certified with one retry: 5 of 7 certify at K = 4000 or 16000 (seeds 1,
#: 56, 62, 68, 71, 75 of ``verification/dual_robustness.py``).
RETRY_FACTOR = 2


RETRY_STEPS_MAX = 16000


#: A crossing with ``|g_i'(t_c)|`` below this fraction of ``w_i / T`` is a tangency (the
#: Hessian entry ``M e e^T / |g'|`` is unbounded): the structure is degenerate.
TANGENCY = 1e-9


#: Grid nodes with ``|g_i|`` within 1e-9 of ``w_i`` that make a singular arc: a regular
#: crossing crosses that band in ~1e-9 T (<< one cell of T/4096), so even two nodes in it
#: are no accident; 3 leaves one for a crossing that lands on a node.
SINGULAR_NODES = 3


#: A seed structure induced by a multiplier with more bang arcs than this factor times
#: those of the LP's own control (plus 4 per input) is skipped: a multiplier off by the
#: LP's O(h) error on a long horizon induces bang-bang chatter over the whole horizon
#: (measured: 300+ arcs where the LP control has 16), where Newton is slow (one dense
#: solve of the size of the arc count per step) and does not converge.  (Its fuel is no
#: test: on near-impulsive optima, Ch. VI, the induced pulses are a grid cell wide, 15
#: times the optimal fuel, and Newton still converges from them.)
SEED_ARCS_FACTOR = 3


def _sampled_arcs(problem: FuelProblem, nu, nodes: int = 8192) -> list:
    """A cheap *seed* structure: the control ``nu`` induces, from the signs of
    ``|g_i| - w_i`` at ``nodes`` equally spaced times (closed-form costates), switch
    times by linear interpolation.  Only a starting point for
    :func:`~imsc_opt.optimum.dual_newton.switching_newton` (an excursion between two
    nodes is missed; the exact structure,
    :func:`~imsc_opt.optimum.dual_bound.arcs_from_costate`, is the next seed and the
    certificate judges the result)."""
    from imsc_opt.optimum.transition import _grid_costates

    T = problem.T
    t = np.linspace(0.0, T, nodes + 1)
    g = _grid_costates(problem, np.asarray(nu, float), t, T / nodes) @ problem.B
    out = []
    for i in range(problem.m):
        Mi, w = float(problem.bounds[i]), float(problem.weights[i])
        ex = np.abs(g[:, i]) - w
        lvl = np.where(ex > 0, -np.sign(g[:, i]) * Mi, 0.0)
        arcs, start = [], 0.0
        for k in np.flatnonzero(lvl[1:] != lvl[:-1]):
            # the node pair brackets a crossing of |g| = w (or a jump between bands)
            f0, f1 = ex[k], ex[k + 1]
            frac = f0 / (f0 - f1) if f0 != f1 and (f0 > 0) != (f1 > 0) else 0.5
            tc = t[k] + frac * (t[k + 1] - t[k])
            arcs.append((start, tc, float(lvl[k])))
            start = tc
        arcs.append((start, T, float(lvl[-1])))
        out.append(arcs)
    return out


def _bangs(arcs) -> int:
    """Number of arcs at a nonzero level."""
    return sum(1 for seq in arcs for a in seq if a[2] != 0.0)


@dataclass(frozen=True)
class DualOptimum:
    """A minimum-fuel optimum certified by the dual path.

    Attributes
    ----------
    arcs : list
        The converged bang-off-bang plan (before the certificate's correction).
    nu : ndarray
        The multiplier of the lower bound (the dual maximiser).
    certificate : Certificate
        :func:`~imsc_opt.optimum.certificate.certify` of :attr:`arcs` at :attr:`nu`.
    lower : LowerBound
    upper : float
        ``certificate.upper.fuel``.
    gap : float
        ``certificate.width``.
    certified : bool
        Always True when returned (:func:`dual_optimum` raises otherwise).
    iterations, evaluations : int
        Newton iterations and ``phi`` evaluations.
    miss : float
        Terminal miss of the induced control at :attr:`nu` (gradient), relative to the
        initial state.
    lp_fuel : float or None
        The warm-start LP's value (None when ``nu0`` was given).
    lp_steps : int
        Its steps (0 when ``nu0`` was given).
    min_slope : float
        See :class:`~imsc_opt.optimum.dual_ascent.DualEvaluation`.
    seconds : float
    method : str
        ``"dual"``.
    source : str
        ``"dual"`` (the arc structure is the one the maximiser induces).
    """

    arcs: list
    nu: np.ndarray
    certificate: object
    lower: object
    upper: float
    gap: float
    certified: bool
    iterations: int
    evaluations: int
    miss: float
    lp_fuel: float | None
    lp_steps: int
    min_slope: float
    seconds: float
    method: str = "dual"
    source: str = "dual"


def horizon_periods(problem: FuelProblem) -> tuple[float, float]:
    """``(periods, w)``: the periods ``T w / (2 pi)`` of the fastest mode over the
    horizon, ``w`` its frequency (rad per unit time; the largest ``|Im|`` of the
    eigenvalues of ``A``, 0 without oscillating modes)."""
    wmax = float(np.abs(np.linalg.eigvals(problem.A).imag).max(initial=0.0))
    return problem.T * wmax / (2 * np.pi), wmax


def warm_start_steps(problem: FuelProblem) -> int:
    """Steps of the warm-start LP: :data:`WARM_STEPS_PER_PERIOD` per period of the
    fastest mode over the horizon, at least :data:`LP_STEPS`, at most
    :data:`WARM_COLUMNS_FINE_MAX` / ``m`` or :data:`STEPS_PER_PERIOD` per period,
    whichever is more, and never more than :data:`LP_STEPS_MAX`."""
    periods = horizon_periods(problem)[0]
    fine = np.ceil(WARM_STEPS_PER_PERIOD * periods)
    cap = max(WARM_COLUMNS_FINE_MAX // max(problem.m, 1),
              np.ceil(STEPS_PER_PERIOD * periods))
    return int(min(max(LP_STEPS, min(fine, cap)), LP_STEPS_MAX))


def dual_optimum(problem: FuelProblem, nu0=None, *, lp_steps: int | None = None,
                 cells: int | None = None, width_tol: float = DUAL_WIDTH,
                 max_iter: int = MAX_ITER, retry: bool = True,
                 minimum_time: bool = True) -> DualOptimum:
    """Certified continuous-time minimum fuel by the dual path (module docstring).

    Parameters
    ----------
    problem : FuelProblem
    nu0 : array_like, shape (n,), optional
        Starting multiplier; default the dual of the LP on ``lp_steps`` steps.
    lp_steps : int, optional
        Steps of the warm-start LP (default :func:`warm_start_steps`).
    cells : int, optional
        Grid of the exact evaluation (:func:`~imsc_opt.optimum.dual_bound.fuel_lower_bound`).
    width_tol : float
        Largest certified relative width (:data:`DUAL_WIDTH`).
    max_iter : int
        Newton iterations (:data:`~imsc_opt.optimum.dual_ascent.MAX_ITER`).
    retry : bool
        When no seed certifies, try again from the LP on :data:`RETRY_FACTOR` times
        the steps, repeatedly while at most :data:`RETRY_STEPS_MAX` (not with ``nu0``,
        nor after a singular arc or a tangency: degenerate, for the LP path).
    minimum_time : bool
        On an infeasible warm-start LP, estimate the minimum time for the exception
        (:func:`~imsc_opt.optimum.lp.solve_fuel_lp`); False where the caller falls
        back to a finer LP that decides (``method="auto"``).

    Returns
    -------
    DualOptimum

    Raises
    ------
    DualFailure
        Newton did not converge, a crossing is a tangency, or the certificate is not
        within ``width_tol`` (the reason says which): a degenerate problem for the LP
        path.
    InputError
        Bad input, or a horizon below the minimum time (from the warm-start LP).
    """
    from imsc_opt.optimum.certificate import certify
    from imsc_opt.optimum.lp import solve_fuel_lp

    t0 = time.perf_counter()
    if not isinstance(problem, FuelProblem):
        raise InputError("problem", "a FuelProblem (see fuel_problem())", type(problem))
    lp_fuel, seeds = None, []
    if nu0 is None:
        from imsc_opt.optimum.lp import lp_arcs

        if lp_steps is None:
            lp_steps = warm_start_steps(problem)
        small = (problem.n <= WARM_PRIMAL_ROWS
                 and lp_steps * problem.m <= WARM_COLUMNS_FINE_MAX)
        lp = solve_fuel_lp(problem, lp_steps, minimum_time=minimum_time,
                           solver_options=WARM_LP_OPTIONS if small else None)
        nu0, lp_fuel = lp.nu, float(lp.fuel)
        primal = lp_arcs(lp.u, lp.h, problem.bounds)
    else:
        primal = None
    v0 = _nu(problem, nu0)
    seeds = [("sampled", None, v0), ("costate", None, v0)]
    if primal is not None:
        seeds.append(("primal", primal, v0))
    reasons, iters, nev = [], 0, 0
    degenerate = False      # a singular arc or a tangency: no finer warm start helps
    ref_bangs = None if primal is None else _bangs(primal)
    while seeds:
        name, arcs0, v0 = seeds.pop(0)
        if name == "sampled":
            arcs0 = _sampled_arcs(problem, v0)
        elif arcs0 is None:
            arcs0 = arcs_from_pieces(problem, dual_function(problem, v0, cells).pieces)
            nev += 1
        if ref_bangs is not None and not name.endswith("primal"):
            nb = _bangs(arcs0)
            if nb > SEED_ARCS_FACTOR * ref_bangs + 4 * problem.m:
                reasons.append(f"{name}: the multiplier induces {nb} bang arcs, the LP "
                               f"control has {ref_bangs} (chatter: not in Newton's basin)")
                continue
        sh = switching_newton(problem, arcs0, v0, max_iter=max_iter)
        iters += sh.iterations
        if not sh.converged:
            reasons.append(f"{name}: {sh.reason}")
            continue
        arcs = sh.arcs
        ev = dual_function(problem, sh.nu, cells)
        nev += 1
        # the interval is about fuel(arcs) - phi(nu) (the correction of a miss of
        # GRAD_TOL is negligible): where that is far too wide, the certificate (an
        # independent ZOH propagation, the costliest step at 30 modes) is not run
        fuel = arcs_fuel(problem, arcs)
        est = (fuel - ev.value) / max(abs(fuel), np.finfo(float).tiny)
        if est > 10 * width_tol:
            # the structure may be right and nu wrong where its inputs do not reach
            nu2 = _feasible_in_unreached(problem, arcs, sh.nu)
            if not np.array_equal(nu2, sh.nu):
                ev2 = dual_function(problem, nu2, cells)
                nev += 1
                est2 = (fuel - ev2.value) / max(abs(fuel), np.finfo(float).tiny)
                if est2 < est:
                    ev, est = ev2, est2
        if ev.singular >= SINGULAR_NODES:
            degenerate = True
            reasons.append(f"{name}: singular arc (|g_i| = w_i at {ev.singular} grid nodes"
                           "): the multiplier does not determine the control")
            continue
        if ev.min_slope < TANGENCY:
            degenerate = True
            reasons.append(f"{name}: a crossing is a tangency (|g'| T / w = "
                           f"{ev.min_slope:.1e}): degenerate structure")
            continue
        if ref_bangs is None:
            ref_bangs = _bangs(arcs)
        if est > 10 * width_tol:
            cert = None
            reasons.append(f"{name}: interval about {est:.2e} (fuel of the structure "
                           "against phi at its multiplier: a pulse missed or spurious)")
        else:
            cert = certify(problem, arcs, ev.nu, cells=cells, width_tol=width_tol,
                           lower=ev.lower)
        if cert is not None and cert.certified:
            from imsc_opt.optimum.certificate import initial_scale

            return DualOptimum(arcs=arcs, nu=ev.nu, certificate=cert, lower=cert.lower,
                               upper=float(cert.upper.fuel), gap=float(cert.width),
                               certified=True, iterations=iters, evaluations=nev,
                               miss=float(np.abs(ev.gradient).max()) / initial_scale(problem),
                               lp_fuel=lp_fuel, lp_steps=lp_steps if lp_fuel is not None
                               else 0, min_slope=ev.min_slope,
                               seconds=time.perf_counter() - t0, source=name)
        if cert is not None:
            reasons.append(f"{name}: {cert.reason}")
        if name.count(">") < 2:
            # the structure the converged multiplier itself induces (a pulse it has that
            # the seed lacked shows as a wide interval), next: it is the closest seed
            seeds.insert(0, (name + ">costate", arcs_from_pieces(problem, ev.pieces),
                             ev.nu))
    if (retry and not degenerate and lp_fuel is not None
            and RETRY_FACTOR * lp_steps <= RETRY_STEPS_MAX):
        # a multiplier closer to the optimum: the warm-start LP on a 4x finer grid
        try:
            r = dual_optimum(problem, lp_steps=RETRY_FACTOR * lp_steps, cells=cells,
                             width_tol=width_tol, max_iter=max_iter, retry=True,
                             minimum_time=minimum_time)
            return replace(r, iterations=iters + r.iterations, evaluations=nev +
                           r.evaluations, seconds=time.perf_counter() - t0)
        except (DualFailure, InputError) as exc:
            # InputError: the finer LP is over the resource budget (imsc_opt.budget)
            reasons.append(f"then at K = {RETRY_FACTOR * lp_steps}: {exc}")
    raise DualFailure("dual path not certified: " + "; ".join(reasons))
