"""The dual (indirect) solver of the coupled minimum-fuel problem.

The continuous problem (the global problem (5.1-5.4) of NASA CR-3760, or any
:class:`~imsc_opt.optimum.fuel_problem.FuelProblem`) has a dual with only ``n``
unknowns, the terminal multiplier ``nu`` (package convention, Lagrangian
``J + nu^T (x(T) - x_T)``, :mod:`~imsc_opt.optimum.costate`):

    phi(nu) = nu . d - sum_i M_i int_0^T (|g_i(t)| - w_i)_+ dt,
    d = expm(A T) x0 - x_T,    g_i(t) = b_i^T expm(A^T (T - t)) nu = -sigma_i(t)

(the minimum principle's switching function, (5.33) with unit weight).  ``phi`` is
concave and piecewise smooth, and ``phi(nu) <= J*`` for every ``nu`` (weak duality).

* **Gradient** (exact): with ``e_i(t) = expm(A (T - t)) b_i`` and the pieces
  ``[a, b]`` where ``|g_i| > w_i`` (sign ``s``),

      grad phi = d - sum_i M_i sum_pieces s int_a^b e_i(t) dt = x(T) - x_T

  of the control ``u_i = -M_i s`` the multiplier induces (the terminal miss), with
  ``int_a^b e_i = expm(A (T - b)) S(b - a) b_i`` (closed-form or ZOH maps,
  :func:`~imsc_opt.optimum.costate.transition_maps`).
* **Generalised Hessian**: a crossing ``t_c`` of ``|g_i| = w_i`` moves with ``nu`` by
  ``dt_c/dnu = -e_i(t_c) / g_i'(t_c)``, so

      H = -sum_crossings M_i e_i(t_c) e_i(t_c)^T / |g_i'(t_c)|     (negative semidefinite).

The pieces and crossings are those of
:func:`~imsc_opt.optimum.costate.fuel_lower_bound` (the same exact machinery: every
crossing a polynomial root in its cell), so ``phi`` here *is* the certified lower bound.

**Solver** (:func:`dual_optimum`).  The stationarity ``grad phi(nu*) = 0`` together with
the switching structure is solved by Newton on the switch times and ``nu`` together
(:func:`switching_newton`: terminal conditions ``x(T) = x_T`` with exact closed-form
propagation, and ``g_i(t_c) = +-w_i`` at every switch), started from the structure the
coarse LP's multiplier induces (:data:`LP_STEPS` steps, HiGHS; seeds in turn: that
structure sampled at 8192 nodes (:func:`_sampled_arcs`, cheap), the same located exactly
(:func:`~imsc_opt.optimum.costate.arcs_from_costate`), the LP's own control), rows
scaled by the initial state and by ``w_i`` so that every unknown and
residual is O(1).  A pure ascent of ``phi`` (:func:`maximise_dual`, trust-region Newton
with the generalised Hessian) is also provided, but on near-impulsive optima (the Ch. VI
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
:class:`DualFailure` with the reason; :func:`imsc_opt.optimum.entry.global_optimum` then falls back
to the LP and switch-time refinement path
(:func:`~imsc_opt.optimum.nlp.certified_switch_times`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from imsc_opt.errors import InputError, SolverError
from imsc_opt.optimum.costate import (
    LowerBound,
    _excess_pieces,
    _nu,
    arcs_from_pieces,
    transition_maps,
)
from imsc_opt.optimum.fuel_problem import FuelProblem, arcs_fuel

__all__ = ["DUAL_WIDTH", "GRAD_TOL", "LP_STEPS", "MAX_ITER", "DualFailure",
           "DualEvaluation", "DualOptimum", "dual_function", "maximise_dual",
           "switching_newton", "warm_start_steps", "horizon_periods", "dual_optimum"]

#: Certified relative width the dual path must reach (else it falls back): the issue's
#: agreement with the LP path, 1e-9.  At the maximiser the width is ``|nu . r|`` plus
#: rounding, with ``r`` the terminal miss after :data:`GRAD_TOL` (measured 1e-15..1e-12),
#: so a genuine optimum passes with three orders to spare.
DUAL_WIDTH = 1e-9
#: Newton stops when the terminal miss (the gradient) is at most this fraction of
#: :func:`~imsc_opt.optimum.certificate.initial_scale`: the rounding floor of the
#: exact evaluation is ~1e-16 per piece times the growth of the state (~1e2), so 1e-13
#: is reachable and leaves the certificate's correction (accepted at 1e-9) nothing to do.
GRAD_TOL = 1e-13
#: Where Newton stalls (no step reduces the residual, or the iterations run out) a
#: terminal miss of at most this fraction of the initial state is still handed to the
#: certificate: its exact correction removes such a miss (accepted at 1e-9 after it) and
#: the interval width decides; measured stalls at 1e-12..1e-11 on ill-conditioned ``C``.
STALL_TOL = 1e-10
#: Full Newton steps inverting one arc, running, after which it is removed
#: (:func:`switching_newton`).
ZENO_STEPS = 5
#: Newton iterations before giving up (measured 3..12 from a coarse LP on the tests and
#: the robustness run; 40 means a structure Newton cannot resolve).
MAX_ITER = 40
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
#: Rank of the switches' reach (:func:`_newton_step`): a state component reached by no
#: switch more than this fraction of the most reached one is not reached (``B``'s
#: entries on a mode's nodal line are rounding, ~1e-12 of the others after the eigen
#: solve), and the reach of the rest (columns equilibrated) has the rank of its singular
#: values above this fraction of the largest.  Only Newton's step depends on it: what
#: the structure leaves unreached is judged by the convergence test and the certificate.
UNREACHED = 1e-9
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


def _free(problem: FuelProblem) -> np.ndarray:
    """``expm(A T) x0`` by :func:`~imsc_opt.optimum.costate.transition_maps` (closed
    form for modal blocks: no scaling and squaring of ``A T``)."""
    return transition_maps(problem, [problem.T])[0][0] @ problem.x0


class DualFailure(SolverError):
    """The dual path could not certify this problem (the reason says why); the caller
    falls back to the LP and refinement path."""


@dataclass(frozen=True)
class DualEvaluation:
    """``phi``, its gradient and generalised Hessian at one ``nu`` (module docstring).

    Attributes
    ----------
    nu : ndarray, shape (n,)
    value : float
        ``phi(nu)`` (before the truncation allowance; :attr:`lower` has it).
    gradient : ndarray, shape (n,)
        ``x(T) - x_T`` of the induced control.
    hessian : ndarray, shape (n, n)
        Generalised Hessian (negative semidefinite).
    pieces : list
        Per input, ``(a, b, sign g_i)`` where ``|g_i| > w_i``.
    min_slope : float
        Smallest ``|g_i'(t_c)| T / w_i`` over the crossings (inf without crossings).
    singular : int
        Largest number, over the inputs, of grid nodes where ``|g_i|`` is within 1e-9
        of ``w_i`` (:data:`SINGULAR_NODES` or more: a singular arc).
    lower : LowerBound
        The same evaluation as :func:`~imsc_opt.optimum.costate.fuel_lower_bound`.
    """

    nu: np.ndarray
    value: float
    gradient: np.ndarray
    hessian: np.ndarray
    pieces: list
    min_slope: float
    singular: int
    lower: LowerBound


def dual_function(problem: FuelProblem, nu, cells: int | None = None) -> DualEvaluation:
    """Evaluate ``phi``, its gradient and its generalised Hessian exactly at ``nu``.

    Parameters
    ----------
    problem : FuelProblem
    nu : array_like, shape (n,)
        Terminal multiplier (package convention).
    cells : int, optional
        Grid of the crossing search (:func:`~imsc_opt.optimum.costate.fuel_lower_bound`).

    Returns
    -------
    DualEvaluation
    """
    v = _nu(problem, nu)
    pc = _excess_pieces(problem, v, cells)
    T, B = problem.T, problem.B
    d = _free(problem) - problem.target
    linear = float(v @ d)
    penalty = float(sum(problem.bounds[i] * sum(pc.integrals[i]) for i in range(problem.m)))
    lower = LowerBound(value=linear - penalty, linear_term=linear, penalty=penalty,
                       error_bound=pc.error_bound, cells=pc.cells, crossings=pc.crossings,
                       nu=v.copy())
    grad = d.astype(float).copy()
    H = np.zeros((problem.n, problem.n))
    items = [(i, a, b, s) for i in range(problem.m) for a, b, s in pc.pieces[i]]
    min_slope = np.inf
    if items:
        idx = np.array([it[0] for it in items])
        a = np.array([it[1] for it in items])
        b = np.array([it[2] for it in items])
        s = np.array([it[3] for it in items])
        Eb, _ = transition_maps(problem, T - b)
        _, Sab = transition_maps(problem, b - a)
        cols = B[:, idx].T                                          # (P, n)
        integ = np.einsum("pij,pj->pi", Eb, np.einsum("pij,pj->pi", Sab, cols))
        grad -= ((problem.bounds[idx] * s)[:, None] * integ).sum(axis=0)
        # crossings: the interior ends of the pieces
        tc = np.concatenate([a[a > 0], b[b < T]])
        ic = np.concatenate([idx[a > 0], idx[b < T]])
        if tc.size:
            Ec, _ = transition_maps(problem, T - tc)
            e = np.einsum("pij,pj->pi", Ec, B[:, ic].T)              # e_i(t_c)
            eA = np.einsum("pij,pj->pi", Ec, (problem.A @ B)[:, ic].T)
            slope = np.abs(eA @ v)                                    # |g_i'(t_c)|
            rel = slope * T / problem.weights[ic]
            min_slope = float(rel.min())
            wgt = problem.bounds[ic] / np.maximum(slope, np.finfo(float).tiny)
            H = -(e * wgt[:, None]).T @ e
    return DualEvaluation(nu=v.copy(), value=lower.value, gradient=grad, hessian=H,
                          pieces=pc.pieces, min_slope=min_slope,
                          singular=max(pc.near, default=0), lower=lower)


@dataclass(frozen=True)
class _Ascent:
    ev: DualEvaluation
    iterations: int
    evaluations: int
    miss: float
    converged: bool
    reason: str


def _tr_step(Hs: np.ndarray, gs: np.ndarray, radius: float) -> np.ndarray:
    """Maximiser of ``gs.dy - dy^T Hs dy / 2`` (``Hs`` PSD) with ``|dy| <= radius``:
    ``dy = (Hs + lam I)^-1 gs`` with the least ``lam >= 0`` that keeps it inside
    (eigendecomposition, bisection on ``log lam``)."""
    lam_, Q = np.linalg.eigh(Hs)
    lam_ = np.maximum(lam_, 0.0)
    c = Q.T @ gs

    def dy(mu):
        return Q @ (c / (lam_ + mu))

    top = float(lam_.max()) if lam_.size else 0.0
    floor = 1e-12 * max(top, 1.0)
    d = dy(floor)
    if np.linalg.norm(d) <= radius:
        return d
    lo, hi = np.log(floor), np.log(max(top, 1.0) + np.linalg.norm(gs) / radius)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.linalg.norm(dy(np.exp(mid))) > radius:
            lo = mid
        else:
            hi = mid
    return dy(np.exp(hi))


def maximise_dual(problem: FuelProblem, nu0, *, cells: int | None = None,
                  max_iter: int = MAX_ITER, grad_tol: float = GRAD_TOL) -> _Ascent:
    """Trust-region Newton ascent of ``phi`` from ``nu0`` (module docstring).

    Variables ``y = nu / s`` with ``s_j = |H_jj|^(-1/2)`` from the Hessian at ``nu0``
    (unit diagonal: ``y`` is dimensionless; a state no crossing sees takes the mean).
    Each step maximises the quadratic model ``g.dy - dy^T (-H) dy / 2`` within the
    radius (:func:`_tr_step`; ``phi`` is only piecewise quadratic: a full Newton step
    can leave every crossing behind, where ``H = 0``).  It is accepted when the
    increase of ``phi`` is at least 1/10 of the model's, or, where ``phi`` is flat to
    rounding near the maximiser, when ``phi`` does not decrease beyond rounding (1e-14
    relative) and the terminal miss shrinks; the radius doubles after a good step
    (ratio > 3/4) at the boundary and shrinks by 4 after a poor one (< 1/4).  Stops at a
    terminal miss of ``grad_tol`` of the initial state, or fails (``converged`` False)
    after ``max_iter`` iterations or when the radius collapses (1e-12 of ``|y|``).
    """
    from imsc_opt.optimum.certificate import initial_scale

    scale = initial_scale(problem)
    ev = dual_function(problem, nu0, cells)
    nev = 1

    def miss(e):
        return float(np.abs(e.gradient).max()) / scale

    dg = np.diag(-ev.hessian).copy()
    pos = dg > 0
    sc = 1.0 / np.sqrt(np.where(pos, dg, float(dg[pos].mean()) if pos.any() else 1.0))
    radius = max(0.1 * float(np.linalg.norm(ev.nu / sc)), 1.0)
    it = 0
    while True:
        m0 = miss(ev)
        if m0 <= grad_tol:
            return _Ascent(ev, it, nev, m0, True, "")
        if it >= max_iter:
            break
        it += 1
        Hs = -ev.hessian * sc[:, None] * sc[None, :]
        gs = ev.gradient * sc
        dy = _tr_step(Hs, gs, radius)
        pred = float(gs @ dy - 0.5 * dy @ Hs @ dy)
        new = dual_function(problem, ev.nu + sc * dy, cells)
        nev += 1
        gain = new.value - ev.value
        rho = gain / pred if pred > 0 else -np.inf
        tolv = 1e-14 * max(abs(ev.value), abs(ev.lower.linear_term), 1e-300)
        ndy = float(np.linalg.norm(dy))
        if rho >= 0.1 or (gain >= -tolv and miss(new) < m0):
            ev = new
            if rho > 0.75 and ndy >= 0.99 * radius:
                radius *= 2
        if rho < 0.25:
            radius = 0.25 * min(radius, ndy)
        if radius <= 1e-12 * max(float(np.linalg.norm(ev.nu / sc)), 1e-300):
            return _Ascent(ev, it, nev, m0, False,
                           f"trust region collapsed at iteration {it} (terminal miss "
                           f"{m0:.2e} of the initial state)")
    return _Ascent(ev, max_iter, nev, miss(ev), False,
                   f"Newton did not converge in {max_iter} iterations (terminal miss "
                   f"{miss(ev):.2e} of the initial state, accepted <= {grad_tol:.0e})")


def _sampled_arcs(problem: FuelProblem, nu, nodes: int = 8192) -> list:
    """A cheap *seed* structure: the control ``nu`` induces, from the signs of
    ``|g_i| - w_i`` at ``nodes`` equally spaced times (closed-form costates), switch
    times by linear interpolation.  Only a starting point for :func:`switching_newton`
    (an excursion between two nodes is missed; the exact structure,
    :func:`~imsc_opt.optimum.costate.arcs_from_costate`, is the next seed and the
    certificate judges the result)."""
    from imsc_opt.optimum.costate import _grid_costates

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


def _terminal(problem: FuelProblem, arcs, free: np.ndarray, extra=None):
    """``x(T)`` of contiguous arcs by superposition,
    ``expm(A T) x0 + sum l expm(A (T - b)) S(b - a) b_i`` (closed-form maps).

    With ``extra`` (durations), returns ``(x(T), E(extra))``: the maps of both from one
    :func:`~imsc_opt.optimum.costate.transition_maps` call (the switching Newton
    needs ``E(T - t_c)`` at every residual)."""
    T = problem.T
    x = free.astype(float).copy()
    items = [(i, a, b, lv) for i, seq in enumerate(arcs) for a, b, lv in seq if lv != 0.0]
    ex = np.zeros(0) if extra is None else np.asarray(extra, dtype=float)
    if not items:
        if extra is None:
            return x
        return x, transition_maps(problem, ex)[0]
    idx = np.array([it[0] for it in items])
    a = np.array([it[1] for it in items])
    b = np.array([it[2] for it in items])
    lv = np.array([it[3] for it in items])
    nb = b.size
    E, S = transition_maps(problem, np.concatenate([T - b, b - a, ex]))
    Eb, Sab = E[:nb], S[nb:2 * nb]
    cols = problem.B[:, idx].T
    x += (lv[:, None] * np.einsum("pij,pj->pi", Eb,
                                   np.einsum("pij,pj->pi", Sab, cols))).sum(axis=0)
    return x if extra is None else (x, E[2 * nb:])


def _normalise(problem: FuelProblem, arcs) -> list | None:
    """Contiguous arcs with levels in ``{-M_i, 0, M_i}``, equal neighbours merged and a
    short coast inserted between opposite bang arcs (``g_i`` must pass through the
    coast band); None when a level is partial (not a bang-off-bang structure)."""
    out = []
    for i, seq in enumerate(arcs):
        Mi = float(problem.bounds[i])
        cur = []
        for a, b, lv in seq:
            if b <= a:
                continue
            if lv != 0.0 and abs(abs(lv) - Mi) > 1e-12 * Mi:
                return None
            lv = 0.0 if lv == 0.0 else float(np.sign(lv)) * Mi
            if cur and cur[-1][2] == lv:
                cur[-1][1] = b
                continue
            if cur and cur[-1][2] == -lv and lv != 0.0:
                d = 1e-3 * min(b - a, cur[-1][1] - cur[-1][0])
                cur[-1][1] -= d
                cur.append([a - d, a + d, 0.0])
                a += d
            cur.append([a, b, lv])
        if not cur:
            cur = [[0.0, problem.T, 0.0]]
        cur[0][0], cur[-1][1] = 0.0, problem.T
        out.append(cur)
    return out


def _reach(e: np.ndarray, n: int):
    """The span of the rows of ``e`` (responses ``x(T)`` to unit changes, ``p x n``):
    ``(k, live, d, Vt)`` with ``d`` the column norms, ``live`` the columns above
    :data:`UNREACHED` of the largest, ``Vt`` the right singular vectors of the live
    columns equilibrated by ``d``, ``k`` the rank at :data:`UNREACHED`."""
    d = np.sqrt(np.einsum("pj,pj->j", e, e)) if e.size else np.zeros(n)
    live = d > UNREACHED * max(float(d.max(initial=0.0)), np.finfo(float).tiny)
    k, Vt = 0, np.zeros((0, int(live.sum())))
    if live.any():
        es = e[:, live] / d[live]
        if es.shape[0] < es.shape[1]:
            # fewer rows than live columns: zero rows make Vt complete (its null rows)
            es = np.vstack([es, np.zeros((es.shape[1] - es.shape[0], es.shape[1]))])
        _, sv, Vt = np.linalg.svd(es, full_matrices=False)
        k = int(np.sum(sv > UNREACHED * sv[0]))
    return k, live, d, Vt


def _switching_samples(problem: FuelProblem, V: np.ndarray, inputs, nodes: int):
    """``g_i(t_k) = B_i^T expm(A^T (T - t_k)) v`` of every input ``i`` in ``inputs``, for
    every column ``v`` of ``V`` (``n x p``), at ``nodes + 1`` equally spaced times:
    shape ``(nodes + 1, len(inputs), p)`` (closed-form costates)."""
    from imsc_opt.optimum.costate import _grid_costates

    T = problem.T
    t = np.linspace(0.0, T, nodes + 1)
    Bi = problem.B[:, list(inputs)]
    return np.stack([_grid_costates(problem, V[:, j], t, T / nodes) @ Bi
                     for j in range(V.shape[1])], axis=-1)


def _unreached(problem: FuelProblem, inputs) -> np.ndarray:
    """An orthonormal basis (``n x d``) of the multipliers the switching functions of
    ``inputs`` do not see: ``B_i^T expm(A^T (T - t)) nu = 0`` for every ``t`` and every
    input ``i`` in ``inputs`` (sampled at ``4 n`` times; rank at :data:`UNREACHED`).
    Empty (``d = 0``) when they see every direction."""
    n = problem.n
    S = _switching_samples(problem, np.eye(n), inputs, max(4 * n, 64))
    k, live, d, Vt = _reach(S.reshape(-1, n), n)
    basis = [np.eye(n)[:, j] for j in np.flatnonzero(~live)]
    if k < int(live.sum()):
        N = np.zeros((n, Vt.shape[0] - k))
        N[live] = Vt[k:].T / d[live][:, None]
        basis += list(N.T)
    if not basis:
        return np.zeros((n, 0))
    q, _ = np.linalg.qr(np.column_stack(basis))
    return q


def _feasible_in_unreached(problem: FuelProblem, arcs, nu, nodes: int = 512):
    """``nu`` moved within the multipliers the active inputs do not see
    (:func:`_unreached`), so that the coasting inputs' switching functions keep inside
    their band ``|g_j| <= w_j`` as far as possible.

    When the active inputs do not reach part of the state (a mode on their nodal lines,
    two rigid modes behind one actuator), the structure fixes ``nu`` only on what they
    reach; the rest, inherited from the warm start, can push another input's ``|g_j|``
    over ``w_j``, so that ``phi(nu)`` (the lower bound) falls far below the fuel though
    the structure is optimal.  The move changes neither the structure's switching
    conditions nor, by construction, any active input's ``g_i``; it is a Chebyshev LP on
    ``nodes`` sampled times (minimise the largest ``|g_j| / w_j`` of the coasting
    inputs).  The certificate judges the result on the exact ``g``; returns ``nu``
    unchanged when nothing is unreached, no input coasts, or the LP does not improve.
    """
    from scipy.optimize import linprog

    active = [i for i, seq in enumerate(arcs) if any(a[2] != 0.0 for a in seq)]
    idle = [i for i in range(problem.m) if i not in active]
    nu = np.asarray(nu, float)
    if not active or not idle:
        return nu
    N = _unreached(problem, active)
    d = N.shape[1]
    if d == 0:
        return nu
    S = _switching_samples(problem, np.column_stack([nu, N]), idle, nodes)
    S = S / problem.weights[idle][None, :, None]                        # g_j / w_j
    g0, G = S[:, :, 0].ravel(), S[:, :, 1:].reshape(-1, d)
    before = float(np.abs(g0).max())
    # variables [z (d), s]: minimise s subject to |g0 + G z| <= s
    A = np.block([[G, -np.ones((G.shape[0], 1))], [-G, -np.ones((G.shape[0], 1))]])
    b = np.concatenate([-g0, g0])
    zmax = 10.0 * (1.0 + float(np.abs(nu).max()))
    res = linprog(np.r_[np.zeros(d), 1.0], A_ub=A, b_ub=b,
                  bounds=[(-zmax, zmax)] * d + [(0.0, None)], method="highs")
    if res.status != 0 or not res.x[-1] < before:
        return nu
    return nu + N @ res.x[:d]


def _newton_step(J: np.ndarray, r: np.ndarray, e: np.ndarray, n: int, nc: int,
                 deficient: bool = True):
    """The Newton step ``-J^-1 r`` of :func:`switching_newton`, rows ``[x(T) (n),
    switching (nc)]``, unknowns ``[t_c (nc), nu (n)]``; ``e`` holds ``e_i(t_c)`` of
    every switch (``nc x n``).

    The switch times move ``x(T)`` only within the span of the ``e_i(t_c)``, and ``nu``
    enters the switching conditions only through its projection on it.  When that span
    is not the whole state space, ``J`` is singular and LU's rounding-level pivots give
    a step of ~1e16 that the line search can only shrink.  It happens when the active
    inputs do not reach part of the state: a mode on their nodal lines (a zero row of
    ``B``), or two rigid modes driven by one actuator (one double integrator), where the
    initial state lies in the reachable part (an actuator at the impulse's node).  Then
    the system is solved on the span: ``nu = nu_0 + D^-1 V_k z`` with ``e D^-1 = U S
    V^T`` (columns equilibrated by their norms ``D``, rank ``k`` at
    :data:`UNREACHED`), the terminal rows projected by ``V_k^T D^-1`` (a left inverse of
    ``D V_k``).  The part of the terminal residual outside the span is what the
    structure cannot change: the convergence test and the certificate judge it.
    ``deficient`` (the span's rank below ``n``, :func:`_reach`) is decided by the caller
    once per structure: the rank is the structure's, not the iterate's.  Otherwise ``J``
    is solved by LU as it is (an SVD of ``J`` costs 10x more at hundreds of switches),
    least squares where LU fails.
    """
    if not deficient:
        return _solve(J, r)
    k, live, d, Vt = _reach(e, n)
    if k < n:
        # basis of nu's effective subspace: columns of P (n x k), nu = nu_0 + P z
        P = np.zeros((n, k))
        if k:
            P[live] = Vt[:k].T / d[live][:, None]
        L = np.zeros((k, n))
        if k:
            L[:, live] = Vt[:k] / d[live][None, :]
        Jr = np.zeros((k + nc, nc + k))
        Jr[:k, :nc] = L @ J[:n, :nc]
        Jr[k:, :nc] = J[n:, :nc]
        Jr[k:, nc:] = J[n:, nc:] @ P
        rr = np.concatenate([L @ r[:n], r[n:]])
        sr = _solve(Jr, rr)
        return np.concatenate([sr[:nc], P @ sr[nc:]])
    return _solve(J, r)


def _solve(J: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``-J^-1 r`` by LU, least squares where LU fails or is not finite."""
    try:
        step = -np.linalg.solve(J, r)
        if not np.all(np.isfinite(step)):
            raise np.linalg.LinAlgError
    except np.linalg.LinAlgError:
        step = -np.linalg.lstsq(J, r, rcond=None)[0]
    return step


def _remove_arc(seq: list, k: int, T: float) -> bool:
    """Remove arc ``k`` of one input's contiguous arcs ``seq`` (in place), the arc a
    Newton step of :func:`switching_newton` inverts; False (``seq`` unchanged) when it
    lies between different levels (no structure without it is contiguous)."""
    if 0 < k < len(seq) - 1 and seq[k - 1][2] == seq[k + 1][2]:
        seq[k - 1][1] = seq[k + 1][1]
        del seq[k:k + 2]
    elif k == 0 and len(seq) > 1:
        seq[1][0] = 0.0
        del seq[0]
    elif k == len(seq) - 1 and len(seq) > 1:
        seq[-2][1] = T
        del seq[-1]
    elif 0 < k < len(seq) - 1 and seq[k][2] == 0.0:
        # the coast between opposite bang arcs: g_i cannot cross the band that fast,
        # so one of the two bangs is spurious: drop the shorter (its impulse is the
        # smaller error), merging it and the coast into the coasts around it
        left, right = seq[k - 1], seq[k + 1]
        j = k - 1 if (left[1] - left[0]) <= (right[1] - right[0]) else k + 1
        lo = j - 1 if j > 0 and seq[j - 1][2] == 0.0 else j
        hi = j + 1 if j < len(seq) - 1 and seq[j + 1][2] == 0.0 else j
        seq[lo:hi + 1] = [[seq[lo][0], seq[hi][1], 0.0]]
        if not any(a[2] != 0.0 for a in seq):
            seq[:] = [[0.0, T, 0.0]]
    else:
        return False
    return True


@dataclass(frozen=True)
class _Shooting:
    arcs: list
    nu: np.ndarray
    iterations: int
    converged: bool
    reason: str


def switching_newton(problem: FuelProblem, arcs, nu, *, max_iter: int = 30,
                     tol: float = GRAD_TOL) -> _Shooting:
    """Newton on the optimality system of a bang-off-bang structure: switch times and
    ``nu`` together.

    Unknowns: the interior arc boundaries ``t_c`` and ``nu``.  Equations (as many):
    the terminal conditions ``x(T) = x_T`` (exact superposition with the closed-form
    maps) and, at each boundary of input ``i`` next to a bang arc at level ``l``, the
    switching condition ``g_i(t_c) = -sign(l) w_i`` (5.33).  Jacobian, exactly:
    ``dx(T)/dt_c = (l_before - l_after) e_i(t_c)``, ``dg_i(t_c)/dt_c = g_i'(t_c)``,
    ``dg_i(t_c)/dnu = e_i(t_c)``.  Rows are scaled by the initial state and by ``w_i``.
    A step is halved (up to 10 times) until every arc keeps a positive duration and
    the residual norm decreases; when even that fails, or when the full step has
    inverted the same arc :data:`ZENO_STEPS` + 1 times running (each shortened step
    only halves that arc: linear convergence to a zero-length arc, which cost 40
    iterations from every seed and warm start on 10 % of the free lattice's sets at
    10 s), the arc the full step inverts is removed if its neighbours share a level (a
    pulse or a coast the optimum does not have) and Newton resumes on the reduced
    structure.  Converged when the
    terminal miss is at most ``tol`` of the initial state and every switching condition
    holds to ``tol`` of ``w_i`` (10x rounding allowance).
    """
    from imsc_opt.optimum.certificate import initial_scale

    T, n = problem.T, problem.n
    scale = initial_scale(problem)
    cur = _normalise(problem, arcs)
    if cur is None:
        return _Shooting(arcs, np.asarray(nu, float), 0, False, "partial levels")
    v = np.asarray(nu, dtype=float).copy()
    AB = problem.A @ problem.B
    free = _free(problem)

    def residual(cur, v):
        sw = [(i, k) for i, seq in enumerate(cur) for k in range(len(seq) - 1)]
        tc = np.array([cur[i][k][1] for i, k in sw])
        xT, Ec = _terminal(problem, cur, free, T - tc)
        rt = (xT - problem.target) / scale
        if not sw:
            return rt, np.zeros(0), sw, tc, None
        idx = np.array([i for i, _ in sw])
        e = np.einsum("pij,pj->pi", Ec, problem.B[:, idx].T)
        lvl = np.array([cur[i][k][2] if cur[i][k][2] != 0.0 else cur[i][k + 1][2]
                        for i, k in sw])
        w = problem.weights[idx]
        rs = (e @ v + np.sign(lvl) * w) / w
        return rt, rs, sw, tc, (e, Ec, idx, w)

    it = 0
    deficient = None
    inverted, runs = None, 0    # the arc the last full steps inverted, how many running

    def small(rt, rs, tol_):
        return np.abs(rt).max() <= tol_ and (rs.size == 0 or np.abs(rs).max() <= 10 * tol_)

    for it in range(max_iter + 1):
        rt, rs, sw, tc, aux = residual(cur, v)
        r = np.concatenate([rt, rs])
        if small(rt, rs, tol):
            return _Shooting([[tuple(a) for a in seq] for seq in cur], v, it, True, "")
        if it == max_iter or aux is None:
            break
        e, Ec, idx, w = aux
        nc = len(sw)
        J = np.zeros((n + nc, nc + n))
        dl = np.array([cur[i][k][2] - cur[i][k + 1][2] for i, k in sw])
        J[:n, :nc] = (e * dl[:, None]).T / scale
        slope = np.einsum("pij,pj->pi", Ec, AB[:, idx].T) @ v     # -g'(t_c)
        J[n + np.arange(nc), np.arange(nc)] = -slope / w
        J[n:, nc:] = e / w[:, None]
        if deficient is None:       # once per structure (first iterate, arc removed)
            deficient = _reach(e, n)[0] < n
        step = _newton_step(J, r, e, n, nc, deficient)
        norm0 = float(np.linalg.norm(r))
        # the arc the full step inverts first (None: the full step keeps every arc)
        full = [[list(a) for a in seq] for seq in cur]
        for c, (i, k) in enumerate(sw):
            full[i][k][1] = full[i][k + 1][0] = float(tc[c] + step[c])
        worst = min(((a[1] - a[0], i, k) for i, seq in enumerate(full)
                     for k, a in enumerate(seq)), default=None)
        worst = None if worst is None or worst[0] > 0 else worst[1:]
        runs = runs + 1 if worst is not None and worst == inverted else 0
        ok = False
        if worst is None or runs < ZENO_STEPS:
            frac = 1.0
            for _h in range(11):
                trial = [[list(a) for a in seq] for seq in cur]
                for c, (i, k) in enumerate(sw):
                    trial[i][k][1] = trial[i][k + 1][0] = float(tc[c] + frac * step[c])
                if all(a[1] > a[0] for seq in trial for a in seq):
                    vt = v + frac * step[nc:]
                    rt2, rs2, *_ = residual(trial, vt)
                    if float(np.linalg.norm(np.concatenate([rt2, rs2]))) < norm0:
                        cur, v, ok = trial, vt, True
                        break
                frac *= 0.5
        # else: the full step has inverted the same arc ZENO_STEPS + 1 times running:
        # the shortened steps only halve it each time (Newton converging linearly to a
        # zero-length arc, the optimum without it), so it goes
        if ok:
            inverted = worst
            continue
        inverted, runs = None, 0
        if worst is None:
            if small(rt, rs, STALL_TOL):
                # at the rounding floor of this structure: the certificate judges it
                return _Shooting([[tuple(a) for a in seq] for seq in cur], v, it, True, "")
            return _Shooting(cur, v, it, False, f"no Newton step reduces the residual "
                             f"{norm0:.2e} at iteration {it}")
        # remove the arc the full step inverts, if its neighbours share a level
        i, k = worst
        deficient = None            # the structure changes
        if not _remove_arc(cur[i], k, T):
            return _Shooting(cur, v, it, False, f"arc {k} of input {i} vanishes between "
                             "different levels")
    if small(rt, rs, STALL_TOL):
        return _Shooting([[tuple(a) for a in seq] for seq in cur], v, it, True, "")
    return _Shooting([[tuple(a) for a in seq] for seq in cur], v, it, False,
                     f"switching Newton did not converge in {max_iter} iterations "
                     f"(terminal miss {np.abs(rt).max():.2e} of the initial state)")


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
        See :class:`DualEvaluation`.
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
        Grid of the exact evaluation (:func:`~imsc_opt.optimum.costate.fuel_lower_bound`).
    width_tol : float
        Largest certified relative width (:data:`DUAL_WIDTH`).
    max_iter : int
        Newton iterations (:data:`MAX_ITER`).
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
