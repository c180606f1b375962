"""Newton on the optimality system of a bang-off-bang structure: switch times and the
terminal multiplier together (:func:`switching_newton`).

The terminal conditions ``x(T) = x_T`` (exact superposition with the closed-form maps of
:mod:`~imsc_opt.optimum.transition`) and the switching conditions ``g_i(t_c) = +-w_i``
(5.33) at every switch, solved for the switch times and ``nu``; where the active inputs
do not reach part of the state the step is taken on the reached span
(:func:`_newton_step`), and the multiplier is moved within what they do not see so that
the coasting inputs stay in their band (:func:`_feasible_in_unreached`).  The dual path
(:mod:`~imsc_opt.optimum.dual`) seeds it and certifies its result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from imsc_opt.optimum.dual_ascent import GRAD_TOL, _free
from imsc_opt.optimum.fuel_problem import FuelProblem
from imsc_opt.optimum.transition import transition_maps

__all__ = ["STALL_TOL", "UNREACHED", "ZENO_STEPS", "switching_newton"]


#: Where Newton stalls (no step reduces the residual, or the iterations run out) a
#: terminal miss of at most this fraction of the initial state is still handed to the
#: certificate: its exact correction removes such a miss (accepted at 1e-9 after it) and
#: the interval width decides; measured stalls at 1e-12..1e-11 on ill-conditioned ``C``.
STALL_TOL = 1e-10


#: Full Newton steps inverting one arc, running, after which it is removed
#: (:func:`switching_newton`).
ZENO_STEPS = 5


#: Rank of the switches' reach (:func:`_newton_step`): a state component reached by no
#: switch more than this fraction of the most reached one is not reached (``B``'s
#: entries on a mode's nodal line are rounding, ~1e-12 of the others after the eigen
#: solve), and the reach of the rest (columns equilibrated) has the rank of its singular
#: values above this fraction of the largest.  Only Newton's step depends on it: what
#: the structure leaves unreached is judged by the convergence test and the certificate.
UNREACHED = 1e-9


def _terminal(problem: FuelProblem, arcs, free: np.ndarray, extra=None):
    """``x(T)`` of contiguous arcs by superposition,
    ``expm(A T) x0 + sum l expm(A (T - b)) S(b - a) b_i`` (closed-form maps).

    With ``extra`` (durations), returns ``(x(T), E(extra))``: the maps of both from one
    :func:`~imsc_opt.optimum.transition.transition_maps` call (the switching Newton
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
    from imsc_opt.optimum.transition import _grid_costates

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
