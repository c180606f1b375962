"""Certified switch times (:func:`certified_switch_times`): refinements started from the LP
and re-derived from each refinement's own multiplier until the certified interval closes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import InputError, SolverError
from imsc_opt.optimum.fuel_problem import (
    FuelProblem,
)
from imsc_opt.optimum.nlp.switch_times import SwitchTimeResult, arcs_from_lp, refine_switch_times

# --------------------------------------------------------------------------- certificate
#: relative fuel difference under which two refined structures tie (IPOPT at 1e-13 on a
#: scaled problem: refined fuels of one optimum agree to ~1e-13..1e-12); within it the
#: structure with fewer switches wins (a spurious arc of ~1e-9 s survives the polishing)
FUEL_TIE = 1e-10


#: IPOPT options of the second attempt at a structure: the monotone barrier update can
#: stall at 'acceptable' on a degenerate structure (a face of optima, App. B.2); the
#: adaptive one does not
ADAPTIVE_MU = {"mu_strategy": "adaptive"}


#: relative width under which the search for a better structure stops (optimal structures
#: measure 1e-15..1e-10: the lower bound's own rounding); a wider certified interval
#: (<= 1e-6) may still hide a wrong structure whose fuel is off by more than 1e-8
SEARCH_WIDTH = 1e-9


#: rounds of re-derivation (:func:`certified_switch_times`)
ROUNDS = 3


def enrich(arcs, T: float, h: float) -> list:
    """An arc structure with the coasts a grid of step ``h`` cannot show, per input:
    before a bang arc starting at 0, after one ending at ``T``, and between adjacent bang
    arcs of opposite sign (each of duration ``<= h/2``, taken from the neighbouring bang
    arc).  The refinement keeps a coast the optimum has and drops one it has not."""
    return [_enrich_one(seq, T, h) for seq in arcs]


def _enrich_one(arcs, T: float, h: float) -> list:
    out = [list(a) for a in arcs if a[1] > a[0]]
    if not out:
        return list(arcs)
    res = []
    for k, (a, b, lv) in enumerate(out):
        if lv != 0.0 and k == 0 and a == 0.0:
            d = min(h / 2, (b - a) / 3)
            res.append([a, a + d, 0.0])
            a += d
        if lv != 0.0 and res and res[-1][2] == -lv:
            d = min(h / 2, (b - a) / 3)
            res.append([a, a + d, 0.0])
            a += d
        res.append([a, b, lv])
    if res[-1][2] != 0.0 and res[-1][1] >= T * (1 - 1e-14):
        a, b, lv = res.pop()
        d = min(h / 2, (b - a) / 3)
        res.extend([[a, b - d, lv], [b - d, b, 0.0]])
    return [tuple(r) for r in res]


#: source name of the candidate from :func:`~imsc_opt.optimum.refined_lp.refined_certificate`
REFINED = "refined-lp"


def _refined_candidate(problem: FuelProblem, lp_result, cells, wtol: float,
                       attempts: dict):
    """:func:`~imsc_opt.optimum.refined_lp.refined_certificate` of the grid solution
    as a :class:`Candidate` (its ``solution`` carries the corrected plan and the
    certificate's multiplier), or None (the reason in ``attempts``)."""
    from imsc_opt.optimum.refined_lp import refined_certificate

    if not hasattr(lp_result, "u") or np.asarray(lp_result.u).ndim != 2:
        attempts[REFINED] = "skipped: no grid control"
        return None
    try:
        ref = refined_certificate(problem, lp_result, cells=cells, width_tol=wtol)
    except (SolverError, InputError) as exc:
        attempts[REFINED] = f"failed: {exc}"
        return None
    cert = ref.certificate
    ub = cert.upper
    arcs = [list(seq) for seq in ub.arcs]
    sol = SwitchTimeResult(
        fuel=float(ub.fuel), objective=float(ub.fuel), T=problem.T, arcs=arcs,
        switch_times=[np.array([a[0] for a in seq[1:]]) for seq in arcs],
        durations=[np.array([a[1] - a[0] for a in seq]) for seq in arcs],
        levels=[np.array([a[2] for a in seq]) for seq in arcs], nu=cert.nu.copy(),
        terminal_error=float(ub.terminal_error), free_time=False, time_weight=0.0,
        status=f"refined LP: {ref.rounds} rounds, {ref.pieces} pieces", solver="highs",
        solve_time=float(ref.seconds), solver_time=None, iterations=None)
    attempts[REFINED] = {"fuel": ub.fuel, "lower": cert.lower.certified,
                         "width": cert.width, "certified": cert.certified,
                         "reason": cert.reason}
    return Candidate(REFINED, sol, cert)


def _switch_count(arcs) -> int:
    """Level changes between consecutive arcs, summed over the inputs."""
    return int(sum(sum(1 for a, b in zip(seq, seq[1:]) if a[2] != b[2]) for seq in arcs))


@dataclass(frozen=True)
class Candidate:
    """One refined arc structure and its certificate."""

    source: str
    solution: SwitchTimeResult
    certificate: object


@dataclass(frozen=True)
class CertifiedOptimum:
    """A refined minimum-fuel solution with its weak-duality certificate.

    Attributes
    ----------
    solution : SwitchTimeResult
        The refined arcs kept.
    certificate : Certificate
        :func:`~imsc_opt.optimum.certificate.certify` of :attr:`solution` at its own
        multiplier: upper bound the fuel of the arcs after the exact correction of their
        terminal residual, lower bound ``L(solution.nu)``.
    lower : LowerBound
        ``certificate.lower`` (evaluated at ``certificate.nu == solution.nu``).
    upper : float
        ``certificate.upper.fuel``.
    gap : float
        ``certificate.width``: ``(upper - lower.certified) / upper``, not clipped.
    certified : bool
        The kept certificate is certified and no other candidate's lower bound lies above
        its upper bound beyond rounding.
    reason : str
        Why not certified ("" when certified).
    source : str
        Which arc structure won: ``"costate"`` (the minimum principle applied to the LP
        dual), ``"primal"`` (the LP control, :func:`lp_arcs`), then ``">costate"`` (the
        minimum principle applied to a refinement's own multiplier) and ``"+enriched"``
        (:func:`enrich`) appended to the structure they came from, or
        :data:`REFINED` (the LP on refined partitions: ``solution`` then holds its
        corrected plan, with ``status`` naming the rounds and pieces).
    attempts : dict
        ``source ->`` ``{"fuel", "lower", "width", "certified", "reason"}`` for every
        structure refined, or the failure's message.
    candidates : list of Candidate
    """

    solution: SwitchTimeResult
    certificate: object
    lower: object
    upper: float
    gap: float
    certified: bool
    reason: str
    source: str
    attempts: dict
    candidates: list


def certified_switch_times(problem: FuelProblem, lp_result, *,
                           solver_options: dict | None = None,
                           cells: int | None = None, width_tol: float | None = None,
                           rounds: int = ROUNDS, require: bool = True) -> CertifiedOptimum:
    """Refine an LP solution to the continuous optimum and certify it by weak duality.

    Candidate arc structures: the minimum principle applied to the LP's dual
    (:func:`~imsc_opt.optimum.dual_bound.arcs_from_costate`: continuous-time switch
    estimates) and the LP's own control (:func:`arcs_from_lp`, when its levels differ).
    Each is refined by :func:`refine_switch_times` (again with adaptive ``mu`` if IPOPT
    fails) and certified at its own multiplier
    (:func:`~imsc_opt.optimum.certificate.certify`).  The refinement is a non-convex
    NLP and can lock onto a wrong structure (a pulse driven to zero duration and dropped:
    a KKT point of the reduced structure, not the optimum; its interval shows it).  While
    no candidate's interval is below :data:`SEARCH_WIDTH`, the most promising new
    candidate (valid, least upper bound) spawns two more, up to ``rounds`` times: the
    minimum principle applied to its own refined multiplier (the structure that
    multiplier proves optimal) and its :func:`enrich`-ed structure (coasts shorter than a
    step).  Before those rounds, when no seed's interval is below :data:`SEARCH_WIDTH`,
    the LP on locally refined partitions
    (:func:`~imsc_opt.optimum.refined_lp.refined_certificate`, source
    :data:`REFINED`) certifies without any arc structure: a degenerate optimum
    (symmetric actuators trading fuel, singular arcs, near-impulsive pulses) has no
    isolated switch times to refine.  When it is certified, the structure the minimum
    principle gives at its (accurate) multiplier is refined once more (source
    ``"refined-lp>costate"``: where the optimum has isolated switches this closes the
    interval to rounding) and neither the enriched seeds nor the rounds are tried.

    The kept candidate is, among the certified ones (else the valid ones), the one of least
    upper bound (within :data:`FUEL_TIE`: fewer switches).  Every lower bound is a lower
    bound, so one above any feasible candidate's upper bound beyond rounding is an error:
    then nothing is certified.

    Parameters
    ----------
    problem : FuelProblem
    lp_result : FuelLPResult or FuelNLPResult
        A grid solution of the same problem (``u``, ``h``, ``nu``).
    solver_options : dict, optional
        IPOPT options for :func:`refine_switch_times`.
    cells : int, optional
        Grid of the lower bound and of the costate arcs (:func:`fuel_lower_bound`).
    width_tol : float, optional
        Largest certified relative width (default
        :data:`~imsc_opt.optimum.certificate.CERT_TOL`, 1e-6).
    rounds : int
        Rounds of re-derivation (above).
    require : bool
        Raise :class:`SolverError` unless certified (default); else return the best
        candidate with ``certified = False`` and the reason.

    Returns
    -------
    CertifiedOptimum

    Raises
    ------
    SolverError
        If no structure could be refined, or (``require``) none is certified: one line
        with the reason.
    """
    from imsc_opt.optimum.certificate import CERT_TOL, certify, rounding_margin
    from imsc_opt.optimum.dual_bound import arcs_from_costate

    wtol = CERT_TOL if width_tol is None else float(width_tol)
    T = problem.T
    h = float(getattr(lp_result, "h", T / 100))
    nu_lp = np.asarray(lp_result.nu, float)
    if nu_lp.shape != (problem.n,) or not np.all(np.isfinite(nu_lp)) \
            or not np.all(np.isfinite(np.asarray(lp_result.u, float))):
        # a solver's output, not the user's input: a fault of the solver (exit 3)
        raise SolverError("the grid solution handed to the switch-time refinement is not "
                          "finite (its multiplier nu or its control u): the LP/NLP solver "
                          "returned garbage")
    dual = arcs_from_costate(problem, nu_lp, cells)
    primal = arcs_from_lp(lp_result, problem)
    seeds = [("costate", dual)]
    if [[a[2] for a in seq] for seq in primal] != [[a[2] for a in seq] for seq in dual]:
        seeds.append(("primal", primal))
    cands, attempts = [], {}

    def attempt(name, arcs):
        nd = sum(len(seq) for seq in arcs)
        if nd < problem.n + problem.m or not any(a[2] != 0.0 for seq in arcs for a in seq):
            # fewer durations than equations (terminal state and their sums): generically
            # infeasible (e.g. the App. B.2 dual, |sigma| = 1 throughout, gives one arc)
            attempts[name] = f"skipped: {nd} arcs"
            return None
        try:
            r = refine_switch_times(problem, arcs, solver_options=solver_options)
        except (SolverError, InputError) as exc:
            try:
                r = refine_switch_times(problem, arcs,
                                        solver_options={**ADAPTIVE_MU,
                                                        **(solver_options or {})})
            except (SolverError, InputError) as exc2:
                attempts[name] = f"failed: {exc}; with adaptive mu: {exc2}"
                return None
        cert = certify(problem, r.arcs, r.nu, cells=cells, width_tol=wtol)
        attempts[name] = {"fuel": cert.upper.fuel, "lower": cert.lower.certified,
                          "width": cert.width, "certified": cert.certified,
                          "reason": cert.reason}
        c = Candidate(name, r, cert)
        cands.append(c)
        return c

    new = [c for c in (attempt(n_, a) for n_, a in seeds) if c is not None]
    refined = None
    if not any(c.certificate.valid and c.certificate.width <= SEARCH_WIDTH for c in cands):
        # no structure certified tightly: a degenerate optimum (symmetric actuators
        # trading fuel, singular arcs, pulses the grid cannot split) has none to find;
        # the LP on refined partitions needs no structure
        refined = _refined_candidate(problem, lp_result, cells, wtol, attempts)
        if refined is not None:
            cands.append(refined)
    done = refined is not None and refined.certificate.certified
    if done:
        # the structure the minimum principle gives at the refined LP's multiplier (an
        # accurate one: the interval is certified); where the optimum has isolated
        # switches it is that structure, and its refinement closes the interval to
        # rounding, else it fails or stays wider and the refined LP is kept
        n_ = REFINED + ">costate"
        attempt(n_, arcs_from_costate(problem, refined.solution.nu, cells))
    if not new and not done:
        # IPOPT can end short of its tolerance on a nearly degenerate structure (App. B.2
        # close to gamma); the enriched structure starts it elsewhere
        new = [c for c in (attempt(n_ + "+enriched", enrich(a, T, h)) for n_, a in seeds)
               if c is not None]
    # a refined LP certified without a structure leaves no structure to search for
    for _ in range(0 if done else max(int(rounds), 0)):
        if any(c.certificate.valid and c.certificate.width <= SEARCH_WIDTH for c in cands):
            break
        nxt = []
        # the most promising new candidate only (valid first, then least upper bound):
        # at most 2 + 2 rounds refinements (8) when nothing certifies
        for c in sorted(new, key=lambda c: (not c.certificate.valid,
                                            c.certificate.upper.fuel))[:1]:
            for n_, a in ((c.source + ">costate",
                           arcs_from_costate(problem, c.solution.nu, cells)),
                          (c.source + "+enriched", enrich(c.solution.arcs, T, h))):
                if n_ not in attempts:
                    d = attempt(n_, a)
                    if d is not None:
                        nxt.append(d)
        if not nxt:
            break
        new = nxt
    if not cands:
        raise SolverError("switch-time refinement failed for every arc structure: "
                          + "; ".join(f"{k}: {v}" for k, v in attempts.items()))

    def key(c):
        return c.certificate.upper.fuel

    pool = ([c for c in cands if c.certificate.certified]
            or [c for c in cands if c.certificate.valid] or cands)
    best = min(pool, key=key)
    for c in pool:   # ties: fewer switches
        if (abs(key(c) - key(best)) <= FUEL_TIE * abs(key(best))
                and _switch_count(c.solution.arcs) < _switch_count(best.solution.arcs)):
            best = c
    cert = best.certificate
    reason = cert.reason
    if cert.valid:
        top = max(cands, key=lambda c: c.certificate.lower.certified)
        excess = top.certificate.lower.certified - cert.upper.fuel
        allow = max(rounding_margin(top.certificate.lower, cert.upper.fuel),
                    rounding_margin(cert.lower, cert.upper.fuel))
        if excess > allow:
            lo = top.certificate.lower.certified
            reason = (f"negative interval: the lower bound {lo:.17g} of structure "
                      f"{top.source!r} is above the upper bound {cert.upper.fuel:.17g} "
                      f"of {best.source!r}")
    certified = not reason
    if require and not certified:
        raise SolverError(f"minimum fuel not certified ({best.source} structure): {reason}")
    return CertifiedOptimum(solution=best.solution, certificate=cert, lower=cert.lower,
                            upper=float(cert.upper.fuel), gap=float(cert.width),
                            certified=certified, reason=reason, source=best.source,
                            attempts=attempts, candidates=cands)
