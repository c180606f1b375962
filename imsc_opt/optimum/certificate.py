"""Rigorous minimum-fuel certificates: a feasible upper bound and weak duality at one ``nu``.

A certificate of a :class:`~imsc_opt.optimum.fuel_problem.FuelProblem` (the global
problem (5.1-5.4) of NASA CR-3760 or one modal problem (5.24)) is an interval ``[L, U]``
with ``L <= J* <= U``:

* **Upper bound** ``U``: the fuel of a control whose terminal state is known by exact
  propagation (:func:`~imsc_opt.optimum.fuel_problem.arcs_terminal_state`: matrix
  exponentials, no integrator).  A plan rarely lands exactly on ``x_T`` (IPOPT's
  tolerance, the rounding of a closed form), so its residual ``r = x(T) - x_T`` is
  removed by a **correction** ``du``, piecewise constant on sub-pieces of the plan's own
  arcs, that solves ``G c = -r`` with ``G`` the exact controllability map of the pieces
  (column of piece ``[a, b]`` of input ``i``: ``expm(A (T - b)) int_0^(b-a) expm(A s) ds
  b_i``) and keeps every ``|u_i + du_i| <= M_i`` (:func:`feasible_upper_bound`).  ``U``
  is the fuel of ``u + du`` (at most ``fuel(u) + fuel(du)``).  The corrected plan is
  propagated again; what is left is the rounding of that propagation, and it must be at
  most :data:`TERMINAL_TOL` of :func:`initial_scale`.  A first-order estimate such as
  ``J + |nu . r|`` is **not** an upper bound (the value is convex in the target, so that
  estimate is low by a second-order term) and is not used anywhere.
* **Lower bound** ``L``: the dual function at the multiplier ``nu`` that is reported with
  it, ``L(nu) - error bound``
  (:func:`~imsc_opt.optimum.dual_bound.fuel_lower_bound`: exact to rounding).
* **Valid**: ``U`` feasible as above and ``U - L >= -margin`` with ``margin`` the rounding
  of the two evaluations (:func:`rounding_margin`).  An interval more negative than that
  proves an error in one of the bounds: it is never clipped to zero.
* **Certified**: valid and the relative width ``(U - L) / U`` at most ``width_tol``
  (default :data:`CERT_TOL`, 1e-6: issue 5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.optimum.fuel_problem import (
    FuelProblem,
    arcs_fuel,
    arcs_terminal_state,
    check_arcs,
)
from imsc_opt.transcribe.discretize import zoh

__all__ = ["TERMINAL_TOL", "CERT_TOL", "initial_scale", "UpperBound", "Certificate",
           "feasible_upper_bound", "rounding_margin", "certify"]

#: Largest accepted terminal error of the (corrected) upper-bound plan, relative to
#: :func:`initial_scale`.  After the correction only the rounding of the exact
#: propagation is left: each of the at most a few hundred pieces adds ~1e-16 of the
#: largest state along the way, which stays within ~1e2 of the initial state for the
#: horizons and bounds the toolkit accepts, so ~1e-13 is expected (measured: 1e-17..1e-14);
#: 1e-9 leaves four orders of margin and is the switch-time refinement's own
#: acceptance (:data:`imsc_opt.optimum.nlp.RESIDUAL_TOL`).  A plan whose state grows
#: so much that rounding exceeds it is not certified (it is not computed accurately).
TERMINAL_TOL = 1e-9
#: Relative width of a certified interval (issue 5).
CERT_TOL = 1e-6
#: Safety factor of :func:`rounding_margin` over the worst-case rounding of a sum of
#: ``n`` double-precision terms, ``n eps sum |terms|``: each term is itself a product of a
#: few matrix-vector products (a handful of roundings), 16 covers them.
MARGIN_FACTOR = 16.0


def initial_scale(problem: FuelProblem) -> float:
    """The size the terminal error is judged against: ``max(|x0|_inf, |x_T|_inf)``.

    Only the initial and target states: neither the free response (which grows like
    ``x2(0) T`` for a rigid mode) nor the bound's reach (``M T^2``) may make a miss look
    small.  Zero (a problem already at its target) is replaced by the smallest positive
    double, so that only an exactly zero error passes.
    """
    s = max(float(np.abs(problem.x0).max()), float(np.abs(problem.target).max()))
    return s if s > 0 else float(np.finfo(float).tiny)


@dataclass(frozen=True)
class UpperBound:
    """The fuel of a feasible control: a plan plus the correction of its residual.

    Attributes
    ----------
    fuel : float
        ``U``: fuel of the corrected plan (of the plan itself where ``r = 0``).
    plan_fuel : float
        Fuel of the plan as given.
    correction_fuel : float
        ``fuel - plan_fuel``.
    residual : float
        The plan's own terminal error ``|x(T) - x_T|_inf`` by exact propagation, relative
        to :func:`initial_scale`.
    terminal_error : float
        The same for the corrected plan (rounding of the exact propagation).
    arcs : list
        Per input, the corrected plan's contiguous ``(start, end, level)`` on ``[0, T]``.
    feasible : bool
        Every level within its bound and ``terminal_error <= tol``.
    reason : str
        Why not feasible ("" when feasible).
    """

    fuel: float
    plan_fuel: float
    correction_fuel: float
    residual: float
    terminal_error: float
    arcs: list
    feasible: bool
    reason: str


def _cover(problem: FuelProblem, arcs, T: float) -> list[list[list[float]]]:
    """Per input, contiguous ``[start, end, level]`` covering ``[0, T]`` (gaps -> 0)."""
    out = []
    for a in check_arcs(problem, arcs):
        seq, t = [], 0.0
        for s, e, lv in a:
            s, e = min(max(s, 0.0), T), min(max(e, 0.0), T)
            if s > t:
                seq.append([t, s, 0.0])
            if e > max(s, t):
                seq.append([max(s, t), e, float(lv)])
            t = max(t, e)
        if t < T:
            seq.append([t, T, 0.0])
        out.append(seq)
    return out


def _correction(problem: FuelProblem, cover, T: float, r: np.ndarray):
    """Levels ``c`` on sub-pieces with ``G c = -r`` and ``|level + c| <= M``, or None.

    Every arc with room on both sides is split into ``q >= 2`` equal pieces (``q`` gives
    at least ``2 n`` such columns): whole arcs can act in one direction only, as the
    coasts of a bang-coast plan whose strokes come every half period do (each coast's
    effect at ``T`` is the same vector up to sign, and a residual across it is not
    reproduced); the halves of an arc sit at different phases.
    ``G`` is built from the exact one-step maps by products (rounding ~``P eps`` relative,
    immaterial: the corrected plan's terminal state is propagated again).
    First the minimum-norm solution on the pieces with room on both sides
    (``|level| < M``: coasts and partial levels); if it breaks a bound, a bounded least
    squares on every piece (``-M - level <= c <= M - level``, BVLS).  The solution is
    accepted when it reproduces ``-r`` to 1e-6 of ``|r|`` (the terminal error of the
    corrected plan is measured afterwards anyway).
    """
    from scipy.optimize import lsq_linear

    n, m = problem.n, problem.m

    def two_sided(i, lv):
        return abs(lv) < problem.bounds[i]

    # arcs with room on both sides, of at least 1e-6 T (a sliver of 1e-16 s has a column
    # of that size: useless), are split in two at least, and so that there are >= 2 n
    # such pieces
    n_two = sum(1 for i, seq in enumerate(cover) for a, b, lv in seq
                if two_sided(i, lv) and b - a >= 1e-6 * T)
    q = max(2, int(np.ceil(2 * n / max(n_two, 1))))
    pieces = []                      # (input, start, end, level)
    for i, seq in enumerate(cover):
        for a, b, lv in seq:
            edges = np.linspace(a, b, (q if two_sided(i, lv) else 1) + 1)
            pieces.extend((i, float(s), float(e), lv) for s, e in zip(edges[:-1], edges[1:])
                          if e > s)
    if not pieces:
        return None
    P = len(pieces)
    # columns on the union grid of the pieces' edges: step maps (Ad_k, Bd_k), the map
    # from the end of step k to T by backward products, and per input the running sum
    # of the steps' effects at T (a column is a difference of two running sums)
    grid = np.unique(np.array([0.0, T] + [p_[1] for p_ in pieces] + [p_[2] for p_ in pieces]))
    Ad, Bd = zoh(problem.A, problem.B, np.diff(grid))
    nk = Ad.shape[0]
    after = np.empty((nk, n, n))
    after[-1] = np.eye(n)
    for k in range(nk - 2, -1, -1):
        after[k] = after[k + 1] @ Ad[k + 1]
    effect = np.einsum("kab,kbi->kai", after, Bd)                # (nk, n, m)
    run = np.concatenate([np.zeros((1, n, m)), np.cumsum(effect, axis=0)])
    ka = np.searchsorted(grid, [p_[1] for p_ in pieces])
    kb = np.searchsorted(grid, [p_[2] for p_ in pieces])
    G = np.empty((n, P))
    for j, (i, _, _, _) in enumerate(pieces):
        G[:, j] = run[kb[j], :, i] - run[ka[j], :, i]
    M = np.array([problem.bounds[i] for i, *_ in pieces])
    lv = np.array([p[3] for p in pieces])
    lo, hi = -M - lv, M - lv
    rn = float(np.abs(r).max())

    def ok(c):
        return (c is not None and np.all(c >= lo) and np.all(c <= hi)
                and float(np.abs(G @ c + r).max()) <= 1e-6 * rn)

    two = np.flatnonzero((lo < 0) & (hi > 0))
    c = None
    if two.size:
        c = np.zeros(P)
        c[two] = np.linalg.lstsq(G[:, two], -r, rcond=None)[0]
    if not ok(c):
        c = None
        if np.all(hi >= lo):
            sol = lsq_linear(G, -r, bounds=(np.minimum(lo, 0.0), np.maximum(hi, 0.0)),
                             method="bvls", tol=1e-15)
            c = np.clip(sol.x, lo, hi)
        if not ok(c):
            return None
    out = [[] for _ in range(problem.m)]
    for (i, s, e, level), cj in zip(pieces, c):
        Mi = float(problem.bounds[i])
        new = float(np.clip(level + cj, -Mi, Mi))
        if out[i] and out[i][-1][2] == new:
            out[i][-1] = (out[i][-1][0], e, new)
        else:
            out[i].append((s, e, new))
    return out


def feasible_upper_bound(problem: FuelProblem, arcs, T: float | None = None,
                         tol: float = TERMINAL_TOL) -> UpperBound:
    """Upper bound of the optimal fuel from a plan: its fuel after an exact correction.

    Parameters
    ----------
    problem : FuelProblem
    arcs : sequence of length m
        Per input ``(start, end, level)`` (gaps and times after the last arc: level 0),
        as in :func:`~imsc_opt.optimum.fuel_problem.check_arcs`.
    T : float, optional
        Final time (default ``problem.T``).
    tol : float
        Largest accepted terminal error of the corrected plan, relative to
        :func:`initial_scale` (default :data:`TERMINAL_TOL`, argued there).

    Returns
    -------
    UpperBound
        ``feasible`` is False (with the reason) when a level exceeds its bound, no
        correction within the bounds exists (e.g. every arc at the bound with the wrong
        sign), or the corrected plan still misses by more than ``tol``.
    """
    T = problem.T if T is None else float(T)
    p = problem if T == problem.T else problem.with_horizon(T)
    scale = initial_scale(p)
    cover = _cover(p, arcs, T)
    plan_fuel = arcs_fuel(p, cover)
    for i, seq in enumerate(cover):
        over = [lv for _, _, lv in seq if abs(lv) > p.bounds[i]]
        if over:
            return UpperBound(plan_fuel, plan_fuel, 0.0, float("nan"), float("nan"),
                              cover, False, f"input {i}: level {over[0]:.17g} exceeds its "
                              f"bound {p.bounds[i]:.17g}")
    r = arcs_terminal_state(p, cover, T) - p.target
    residual = float(np.abs(r).max()) / scale
    fixed, reason = [[tuple(a) for a in seq] for seq in cover], ""
    if np.any(r != 0):
        corr = _correction(p, cover, T, r)
        if corr is None:
            reason = ("no correction of the terminal residual within the bounds "
                      f"(residual {residual:.2e} of the initial state)")
        else:
            fixed = corr
    fuel = arcs_fuel(p, fixed)
    err = float(np.abs(arcs_terminal_state(p, fixed, T) - p.target).max()) / scale
    if not reason and not err <= tol:
        reason = (f"terminal error {err:.2e} of the initial state after the correction "
                  f"(accepted <= {tol:.0e})")
    return UpperBound(fuel=float(fuel), plan_fuel=float(plan_fuel),
                      correction_fuel=float(fuel - plan_fuel), residual=residual,
                      terminal_error=err, arcs=fixed, feasible=not reason, reason=reason)


def rounding_margin(lower, upper: float) -> float:
    """Absolute rounding allowance of ``U - L`` (a negative interval beyond it is an error).

    ``L = linear - penalty`` sums ``cells`` non-negative cell integrals (worst-case
    rounding ``cells eps penalty``) and one inner product (``eps |linear|`` times a few);
    ``U`` sums a few hundred arc fuels (``eps U`` times their number, below ``cells``).
    Hence ``MARGIN_FACTOR eps (|linear| + cells penalty + cells U)``: for the Ch. VI
    case about 1e-12 relative, far below the certified width 1e-6.
    """
    eps = float(np.finfo(float).eps)
    n = float(max(lower.cells, 1))
    return MARGIN_FACTOR * eps * (abs(lower.linear_term) + n * abs(lower.penalty)
                                  + n * abs(upper))


@dataclass(frozen=True)
class Certificate:
    """``[L, U]`` with ``L <= J* <= U`` (module docstring).

    Attributes
    ----------
    upper : UpperBound
    lower : LowerBound
        ``L(nu)`` at :attr:`nu` (its ``certified`` value is ``L``).
    nu : ndarray
        The multiplier the lower bound was evaluated at.
    width : float
        ``(U - L) / U`` (``U - L`` where ``U = 0``), not clipped: negative is possible.
    margin : float
        :func:`rounding_margin` relative to ``U`` (same normalisation as ``width``).
    valid : bool
        ``upper.feasible`` and ``width >= -margin``.
    certified : bool
        ``valid`` and ``width <= width_tol``.
    reason : str
        Why not certified ("" when certified).
    """

    upper: UpperBound
    lower: object
    nu: np.ndarray
    width: float
    margin: float
    valid: bool
    certified: bool
    reason: str

    @property
    def interval(self) -> tuple[float, float]:
        """``(L, U)``."""
        return float(self.lower.certified), float(self.upper.fuel)


def certify(problem: FuelProblem, arcs, nu, *, T: float | None = None,
            cells: int | None = None, width_tol: float = CERT_TOL,
            tol: float = TERMINAL_TOL, lower=None) -> Certificate:
    """Certificate of a plan (``arcs``) with the lower bound at the multiplier ``nu``.

    Parameters
    ----------
    problem : FuelProblem
    arcs : sequence of length m
        The plan (upper bound, :func:`feasible_upper_bound`).
    nu : array_like, shape (n,)
        Terminal multiplier of the lower bound (package convention ``p(T)``).
    T : float, optional
        Final time (default ``problem.T``; a free-time solution's own ``T``).
    cells : int, optional
        Grid of :func:`~imsc_opt.optimum.dual_bound.fuel_lower_bound`.
    width_tol : float
        Largest certified relative width (default :data:`CERT_TOL`, issue 5).
    tol : float
        Terminal tolerance of :func:`feasible_upper_bound`.
    lower : LowerBound, optional
        :func:`~imsc_opt.optimum.dual_bound.fuel_lower_bound` already evaluated at
        exactly this ``nu`` and ``cells`` (the dual solver's last evaluation); refused
        unless its ``nu`` equals ``nu`` bit for bit and the horizon is the problem's.

    Returns
    -------
    Certificate
    """
    from imsc_opt.optimum.dual_bound import fuel_lower_bound

    T = problem.T if T is None else float(T)
    p = problem if T == problem.T else problem.with_horizon(T)
    ub = feasible_upper_bound(p, arcs, T, tol)
    if lower is None:
        lb = fuel_lower_bound(p, nu, cells)
    else:
        if p is not problem or not np.array_equal(np.asarray(lower.nu),
                                                  np.asarray(nu, dtype=float).reshape(-1)):
            raise ValueError("certify: 'lower' was not evaluated at this nu and horizon")
        lb = lower
    U, L = ub.fuel, lb.certified
    denom = U if U > 0 else 1.0
    width = (U - L) / denom
    margin = rounding_margin(lb, U) / denom
    reason = ""
    if not ub.feasible:
        reason = f"upper bound not feasible: {ub.reason}"
    elif not width >= -margin:
        reason = (f"negative interval: lower bound {L:.17g} above the upper bound "
                  f"{U:.17g} by {-width:.2e} relative (rounding allows {margin:.1e})")
    valid = not reason
    if valid and not width <= width_tol:
        reason = f"interval {width:.2e} wider than {width_tol:.0e} relative"
    return Certificate(upper=ub, lower=lb, nu=np.asarray(lb.nu, dtype=float).copy(),
                       width=float(width), margin=float(margin), valid=valid,
                       certified=not reason, reason=reason)
