"""Minimum fuel on locally refined grids: a certificate that needs no arc structure.

The switch-time refinement (:func:`~imsc_opt.optimum.nlp.certified_switch_times`)
and the dual path (:mod:`~imsc_opt.optimum.dual`) both need the optimum's arc
structure: a finite list of bang and coast arcs whose switch times are isolated.
Degenerate problems have none: a non-unique optimum (actuators placed symmetrically
trade fuel between them), a singular arc (``|sigma_i| = w_i`` on an interval, where the
level is not decided by the minimum principle), or near-impulsive pulses at a maximum
of ``|sigma_i|`` whose number and split the grid cannot tell.  This module certifies the
global problem (5.1-5.4) of NASA CR-3760 without a structure.

**The LP on a partition.**  Per input ``i`` a partition of ``[0, T]`` into pieces
``[a, b]`` with a free level ``u`` in ``[-M_i, M_i]`` on each (a singular interval is
simply a run of pieces at intermediate levels).  With the impulse ``v = u (b - a)`` as
the variable, the column of a piece is the exact average
``c = expm(A (T - b)) S(b - a) b_i / (b - a)`` (``S(tau) = int_0^tau expm(A s) ds``,
closed form per modal block, :func:`~imsc_opt.optimum.transition.transition_maps`), so

    minimise  sum w_i |v|   s.t.   sum c v = x_T - expm(A T) x0,  |v| <= M_i (b - a)

is well scaled whatever the pieces' lengths (reduced costs ``w_i -+ c^T nu`` relative to
``w_i``), and HiGHS solves it as the uniform-grid LP (:mod:`~imsc_opt.optimum.lp`).
Its value is the fuel of a piecewise-constant control: an **upper bound** (the plan is
handed to :func:`~imsc_opt.optimum.certificate.certify`, whose exact correction
removes the solver's residual and whose exact propagation checks it).

**Where the interval comes from.**  By LP duality the LP value is the discrete dual
``nu . d - sum_pieces M_i (b - a) (|gbar| - w_i)_+`` at its multiplier ``nu``, with
``gbar = c^T nu`` the piece average of ``g_i = -sigma_i``; the exact dual function
(:func:`~imsc_opt.optimum.dual_bound.fuel_lower_bound`, the certified **lower bound**)
integrates ``(|g_i| - w_i)_+`` pointwise instead.  So the width is exactly

    J_LP - phi(nu) = sum_pieces M_i [int_piece (|g_i| - w_i)_+ dt - (b - a) (|gbar| - w_i)_+]

(Jensen: every term is ``>= 0``), and a term vanishes unless ``|g_i| = w_i`` somewhere
inside the piece (where ``|g_i| - w_i`` keeps its sign the two integrals agree).  The
pieces holding a crossing of ``|g_i| = w_i`` (the roots located exactly by the lower
bound's machinery) are therefore split, those of largest term first, and the LP solved
again (:func:`refined_certificate`): the term of a regular crossing shrinks with the
square of the piece, and a singular interval, where ``|g_i| - w_i`` stays at rounding,
adds nothing and is not refined.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from imsc_opt.errors import SolverError
from imsc_opt.optimum.dual_bound import _excess_pieces
from imsc_opt.optimum.fuel_problem import FuelProblem
from imsc_opt.optimum.transition import transition_maps

__all__ = ["REFINE_ROUNDS", "SPLIT", "REFINE_WIDTH", "MAX_PIECES", "RefinedLP",
           "piece_columns", "solve_partition_lp", "piece_gaps", "refined_certificate"]

#: LP solves on refined partitions before giving up (measured: 2-4 reach 1e-9 from a
#: 2000-step grid on the degenerate Ch. VI cases)
REFINE_ROUNDS = 8
#: a refined piece is split into this many equal pieces (the term of a regular
#: crossing shrinks ~SPLIT^2 per round)
SPLIT = 16
#: relative width at which the refinement stops early (a certified interval is <= 1e-6,
#: :data:`~imsc_opt.optimum.certificate.CERT_TOL`; going further costs one more round)
REFINE_WIDTH = 1e-9
#: pieces over all inputs beyond which no more are split (LP columns ``2 MAX_PIECES``)
MAX_PIECES = 60_000
#: levels within this fraction of ``M_i`` of 0 or of ``+-M_i`` are snapped there (HiGHS'
#: bound values divided by the piece length; the certificate's exact correction removes
#: the change, ~1e-12 M_i per piece)
SNAP = 1e-12
#: HiGHS options of these LPs (columns are state averages, costs the weights, rows in
#: units of the initial state: every entry O(1), so 1e-10 is reachable; the uniform
#: LP's 1e-9 leaves a residual the correction pays for at ~100 times its size)
REFINED_HIGHS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}
#: shortest piece split, relative to ``T`` (a column of a shorter one is rounding)
MIN_PIECE = 1e-12


@dataclass(frozen=True)
class RefinedLP:
    """The certificate of the LP on a locally refined partition.

    Attributes
    ----------
    certificate : Certificate
        :func:`~imsc_opt.optimum.certificate.certify` of the kept plan (the least
        fuel that admits a correction, normally the last round's) at the kept
        multiplier (the largest lower bound met over the rounds).
    lp_fuel : float
        The LP value of the kept plan (its fuel before the correction).
    nu : ndarray, shape (n,)
        The kept multiplier (``certificate.nu``).
    arcs : list
        The kept plan: per input contiguous ``(start, end, level)``.
    pieces : int
        Pieces of the kept plan's partition, summed over the inputs.
    rounds : int
        LP solves on refined partitions (0: nothing to refine, the uniform grid's own
        plan).
    widths : tuple of float
        Per round, ``(J_LP - L) / J_LP`` with the best lower bound so far (before the
        correction: an estimate of the certified width).
    seconds : float
        Wall time.
    """

    certificate: object
    lp_fuel: float
    nu: np.ndarray
    arcs: list
    pieces: int
    rounds: int
    widths: tuple
    seconds: float

    @property
    def certified(self) -> bool:
        return bool(self.certificate.certified)


def piece_columns(problem: FuelProblem, edges: np.ndarray, i: int) -> np.ndarray:
    """Average columns ``expm(A (T - b)) S(b - a) b_i / (b - a)`` of the pieces of a
    partition ``edges`` (increasing from 0 to ``T``) of input ``i``, shape (P, n)."""
    a, b = edges[:-1], edges[1:]
    E, _ = transition_maps(problem, problem.T - b)
    _, S = transition_maps(problem, b - a)
    return np.einsum("pij,pj->pi", E, S @ problem.B[:, i]) / (b - a)[:, None]


def solve_partition_lp(problem: FuelProblem, edges: list, options: dict | None = None,
                       nu0=None):
    """The LP on per-input partitions ``edges`` (module docstring) by HiGHS.

    With a multiplier ``nu0`` (the previous round's) the LP is solved on its working set
    (:func:`~imsc_opt.optimum.lp_working_set.solve_on_working_set`: the pieces
    ``nu0`` does not decide, optimality then checked on every column); where that route
    fails, or without ``nu0``, on all pieces.

    Returns
    -------
    levels : list of ndarray
        Per input, the level of each piece (clipped to the bounds: HiGHS' round-off).
    nu : ndarray, shape (n,)
        Terminal multiplier (package convention).
    value : float
        HiGHS' optimal value.
    columns : list of ndarray
        Per input the average columns (:func:`piece_columns`).

    Raises
    ------
    SolverError
        HiGHS did not end optimal (its status in the message).
    """
    from imsc_opt.optimum.certificate import initial_scale
    from imsc_opt.optimum.lp import _LP, _columns_csc, _highs_options, _solve_highspy
    from imsc_opt.optimum.lp_working_set import solve_on_working_set

    n, m = problem.n, problem.m
    opts = {**_highs_options(None), **REFINED_HIGHS, **(options or {})}
    cols = [piece_columns(problem, e, i) for i, e in enumerate(edges)]
    dur = [np.diff(e) for e in edges]
    # rows in units of the initial state (the feasibility tolerance is absolute): the
    # row duals are then nu times that scale
    sc = initial_scale(problem)
    G = np.ascontiguousarray(np.vstack(cols)) / sc
    cost = np.concatenate([problem.weights[i] * np.ones(len(d)) for i, d in enumerate(dur)])
    cap = np.concatenate([problem.bounds[i] * d for i, d in enumerate(dur)])
    d = (problem.target - problem.free_response()) / sc
    ws = None if nu0 is None else solve_on_working_set(G, cost, cap, d,
                                                       np.asarray(nu0, float) * sc, opts)
    if ws is not None:
        raw = ws[0]
    else:
        data = np.ascontiguousarray(np.vstack([G, -G]))
        lp = _LP(c=np.concatenate([cost, cost]), Aeq=_columns_csc(data), beq=d,
                 lb=np.zeros(2 * cap.size), ub=np.concatenate([cap, cap]), u_offset=0,
                 term_rows=slice(0, n), Ad=None, Bd=None, h=float("nan"))
        raw = _solve_highspy(lp, opts)
    if not raw.ok:
        raise SolverError(f"HiGHS ended with status {raw.status!r} on the LP of a refined "
                          f"partition ({cap.size} pieces); no solution returned")
    v = raw.z[:cap.size] - raw.z[cap.size:]
    levels, off = [], 0
    for i in range(m):
        P = dur[i].size
        levels.append(_snap(v[off:off + P] / dur[i], float(problem.bounds[i])))
        off += P
    return levels, raw.y[:n] / sc, float(raw.objective), cols


def _snap(lv: np.ndarray, Mi: float) -> np.ndarray:
    """Levels clipped to ``[-M_i, M_i]`` (HiGHS' round-off), those within :data:`SNAP`
    of 0 or ``+-M_i`` set there: a variable HiGHS left at a bound is exactly that level
    (``M_i d / d`` is not always ``M_i`` in floating point, and equal levels must merge
    into one arc)."""
    lv = np.clip(np.asarray(lv, float), -Mi, Mi)
    lv[np.abs(lv) <= SNAP * Mi] = 0.0
    top = np.abs(lv) >= (1 - SNAP) * Mi
    lv[top] = np.sign(lv[top]) * Mi
    return lv


def _plan(edges: list, levels: list) -> list:
    """Per input contiguous ``(start, end, level)``, equal neighbours merged."""
    out = []
    for e, lv in zip(edges, levels):
        seq = []
        for a, b, x in zip(e[:-1], e[1:], lv):
            x = float(x)
            if seq and seq[-1][2] == x:
                seq[-1][1] = float(b)
            else:
                seq.append([float(a), float(b), x])
        out.append([tuple(s) for s in seq])
    return out


def piece_gaps(problem: FuelProblem, edges: list, columns: list, nu,
               cells: int | None = None) -> list:
    """Per input, ``(piece index, term)`` of every piece holding a crossing of
    ``|g_i| = w_i`` under ``nu``, with its term of ``J_LP - phi(nu)`` (module
    docstring; the other pieces' terms are zero)."""
    v = np.asarray(nu, float)
    pc = _excess_pieces(problem, v, cells)
    out = []
    for i, e in enumerate(edges):
        w, Mi = float(problem.weights[i]), float(problem.bounds[i])
        ex = pc.pieces[i]
        ends = np.array([t for a, b, _ in ex for t in (a, b) if 0.0 < t < problem.T])
        if ends.size == 0:
            out.append([])
            continue
        js = np.unique(np.clip(np.searchsorted(e, ends, side="right") - 1, 0, e.size - 2))
        # strictly inside a piece (a crossing on an edge adds no term)
        js = np.array([j for j in js if np.any((ends > e[j]) & (ends < e[j + 1]))], int)
        if js.size == 0:
            out.append([])
            continue
        # pieces of the excess set inside each such grid piece
        sub, owner = [], []
        for q, j in enumerate(js):
            lo, hi = e[j], e[j + 1]
            for a, b, s in ex:
                aa, bb = max(a, lo), min(b, hi)
                if bb > aa:
                    sub.append((aa, bb, s))
                    owner.append(q)
        cont = np.zeros(js.size)
        if sub:
            sa = np.array([x[0] for x in sub])
            sb = np.array([x[1] for x in sub])
            ss = np.array([x[2] for x in sub])
            Eb, _ = transition_maps(problem, problem.T - sb)
            _, Sab = transition_maps(problem, sb - sa)
            ints = np.einsum("pij,pj->pi", Eb, Sab @ problem.B[:, i]) @ v
            np.add.at(cont, np.array(owner), ss * ints - w * (sb - sa))
        h = e[js + 1] - e[js]
        gbar = columns[i][js] @ v
        disc = h * np.maximum(np.abs(gbar) - w, 0.0)
        out.append(list(zip(js.tolist(), (Mi * (cont - disc)).tolist())))
    return out


def _split(edges: list, chosen: list, q: int) -> list:
    new = []
    for e, js in zip(edges, chosen):
        if not js:
            new.append(e)
            continue
        parts = [e[:1]]
        js = set(js)
        for j in range(e.size - 1):
            if j in js:
                parts.append(np.linspace(e[j], e[j + 1], q + 1)[1:])
            else:
                parts.append(e[j + 1:j + 2])
        new.append(np.concatenate(parts))
    return new


def refined_certificate(problem: FuelProblem, lp_result, *, cells: int | None = None,
                        width_tol: float | None = None, rounds: int = REFINE_ROUNDS,
                        goal: float = REFINE_WIDTH, split: int = SPLIT,
                        options: dict | None = None) -> RefinedLP:
    """Certify a problem by LPs on partitions refined where the interval comes from.

    Starts from the uniform grid of ``lp_result`` (its multiplier chooses the first
    pieces to split: no new solve on that grid), then per round: split the pieces whose
    terms (:func:`piece_gaps`) make up ``J_LP - phi(nu)``, largest first, until the rest
    is below a quarter of ``goal``; solve the LP (:func:`solve_partition_lp`, warm from
    the last ``nu``) and evaluate the exact lower bound at its multiplier.  The
    partitions are nested, so the LP values decrease; the lower bound kept is the
    largest over the rounds (each is one: weak duality holds at every ``nu``).  Stops
    when ``J_LP - L`` is below ``goal`` relative or after ``rounds`` solves, then
    certifies the last plan with the kept multiplier
    (:func:`~imsc_opt.optimum.certificate.certify`: exact correction and propagation
    of the plan, the exact dual value); where that plan admits no correction the
    earlier plans are tried, least fuel first (a negative interval is never passed
    over that way: it raises).

    Parameters
    ----------
    problem : FuelProblem
    lp_result : FuelLPResult
        A uniform-grid LP solution of the same problem (``u``, ``h``, ``nu``).
    cells : int, optional
        Grid of the lower bound (:func:`~imsc_opt.optimum.dual_bound.fuel_lower_bound`).
    width_tol : float, optional
        Certified width (default :data:`~imsc_opt.optimum.certificate.CERT_TOL`).
    rounds, goal, split : see :data:`REFINE_ROUNDS`, :data:`REFINE_WIDTH`, :data:`SPLIT`.
    options : dict, optional
        HiGHS options updating :data:`~imsc_opt.optimum.lp.HIGHS_DEFAULTS`.

    Returns
    -------
    RefinedLP
        ``certified`` False, with the certificate's reason, when the interval is wider
        than ``width_tol``.

    Raises
    ------
    SolverError
        No plan gave a valid certificate (HiGHS failed on the first refined partition,
        or no plan admits a correction), or the kept lower bound lies above a feasible
        plan's fuel beyond rounding (a negative interval: an error, reported as such).
    """
    from imsc_opt.optimum.certificate import CERT_TOL, certify
    from imsc_opt.optimum.dual_bound import fuel_lower_bound

    t0 = time.perf_counter()
    wtol = CERT_TOL if width_tol is None else float(width_tol)
    T = problem.T
    K = int(round(T / float(lp_result.h)))
    base = np.linspace(0.0, T, K + 1)
    edges = [base.copy() for _ in range(problem.m)]
    nu = np.asarray(lp_result.nu, float)
    cols = [piece_columns(problem, e, i) for i, e in enumerate(edges)]
    value = float(np.sum(np.abs(lp_result.u) * problem.weights) * lp_result.h)
    best = fuel_lower_bound(problem, nu, cells)
    # the uniform grid's own plan is the first (a problem it already certifies, e.g. a
    # singular optimum with |g_i| = w_i throughout, has no crossing to refine)
    u = np.asarray(lp_result.u, float).reshape(K, problem.m)
    plans = [(value, _plan(edges, [_snap(u[:, i], float(problem.bounds[i]))
                                   for i in range(problem.m)]), K * problem.m)]
    widths, failure, last = [], "", None
    for _ in range(max(int(rounds), 1)):
        if (value - best.certified) <= goal * abs(value):
            break
        gaps = piece_gaps(problem, edges, cols, nu, cells)
        flat = sorted(((g, i, j) for i, gi in enumerate(gaps) for j, g in gi),
                      reverse=True)
        rest = sum(max(g, 0.0) for g, _, _ in flat)
        chosen = [[] for _ in range(problem.m)]
        room = MAX_PIECES - sum(e.size - 1 for e in edges)
        for g, i, j in flat:
            if rest <= 0.25 * goal * abs(value) or room < split:
                break
            if edges[i][j + 1] - edges[i][j] > MIN_PIECE * T * split:
                chosen[i].append(j)
                room -= split - 1
            rest -= max(g, 0.0)
        if not any(chosen):
            break
        edges = _split(edges, chosen, split)
        try:
            levels, nu, value, cols = solve_partition_lp(problem, edges, options, nu)
        except SolverError as exc:
            failure = str(exc)
            break
        # the LP's multiplier is a vertex of a (nearly) flat dual face on a degenerate
        # problem, touching w_i at pieces the optimum does not use; the midpoint of two
        # successive vertices leaves those touches below w_i (phi is concave, so it is
        # at least their mean)
        trial = [nu] + ([0.5 * (nu + last)] if last is not None else [])
        for v in trial:
            lb = fuel_lower_bound(problem, v, cells)
            if lb.certified > best.certified:
                best = lb
        last = nu
        plans.append((value, _plan(edges, levels), sum(e.size - 1 for e in edges)))
        width = float((value - best.certified) / value) if value > 0 else 0.0
        widths.append(width)
        # a certified estimate that did not halve in two rounds: the rest is rounding or
        # pieces at MIN_PIECE (measured: stalls at 1e-10..2e-9)
        if width <= wtol and len(widths) >= 3 and all(
                widths[-k] > 0.5 * widths[-k - 1] for k in (1, 2)):
            break
    reasons = [failure] if failure else []
    for value, arcs, P in sorted(plans, key=lambda p: p[0]):
        cert = certify(problem, arcs, best.nu, cells=cells, width_tol=wtol, lower=best)
        if cert.upper.feasible and not cert.valid:
            # a lower bound above a feasible plan's fuel: an error in one of the bounds,
            # never hidden behind a plan of more fuel
            raise SolverError(f"LP on refined partitions: {cert.reason}")
        if cert.valid:
            return RefinedLP(certificate=cert, lp_fuel=float(value), nu=cert.nu.copy(),
                             arcs=arcs, pieces=int(P), rounds=len(plans) - 1,
                             widths=tuple(widths), seconds=time.perf_counter() - t0)
        reasons.append(cert.reason)
    raise SolverError("no plan of the LPs on refined partitions gave a valid "
                      f"certificate: {'; '.join(reasons)}")
