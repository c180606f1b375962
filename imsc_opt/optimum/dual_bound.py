"""The weak-duality lower bound of a multiplier, and the control it induces.

**Weak duality.** For any ``nu``, minimising the Lagrangian pointwise over
``|u_i| <= M_i`` gives the dual function of the continuous problem

    L(nu) = nu^T (expm(A T) x0 - x_T) - sum_i M_i int_0^T (|g_i(t)| - w_i)_+ dt,
    g_i(t) = b_i^T expm(A^T (T - t)) nu = -sigma_i(t),

and ``L(nu) <= J*`` (:func:`fuel_lower_bound`, evaluated exactly: every crossing of
``|g_i| = w_i`` a polynomial root in its cell).  The pieces where ``|g_i| > w_i`` also
give the control the minimum principle assigns to ``nu`` (:func:`arcs_from_costate`).
Conventions (``nu``, ``g_i``, ``sigma_i``): :mod:`~imsc_opt.optimum.costate`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from imsc_opt.errors import InputError
from imsc_opt.optimum.costate import _nu
from imsc_opt.optimum.fuel_problem import FuelProblem
from imsc_opt.optimum.transition import _grid_costates, _integral_map

__all__ = ["LowerBound", "arcs_from_costate", "arcs_from_pieces", "fuel_lower_bound"]


@dataclass(frozen=True)
class LowerBound:
    """The dual function of the continuous minimum-fuel problem at one ``nu``.

    Attributes
    ----------
    value : float
        ``L(nu)`` (module docstring): a lower bound of the optimal fuel, up to
        ``error_bound``.
    linear_term : float
        ``nu^T (expm(A T) x0 - x_T)``.
    penalty : float
        ``sum_i M_i int_0^T (|g_i| - w_i)_+ dt``.
    error_bound : float
        Bound on the evaluation error of ``penalty`` (Taylor truncation in the cells
        examined in detail; see :func:`fuel_lower_bound`).  ``value - error_bound`` is the
        certified bound.
    cells : int
        Number of grid cells.
    crossings : int
        Number of roots of ``|g_i| = w_i`` located.
    nu : ndarray, shape (n,)
        The multiplier ``L`` was evaluated at (a caller reports this one, no other).
    """

    value: float
    linear_term: float
    penalty: float
    error_bound: float
    cells: int
    crossings: int
    nu: np.ndarray = None

    @property
    def certified(self) -> float:
        """``value - error_bound``."""
        return self.value - self.error_bound


@dataclass
class _Pieces:
    """Where ``|g_i| > w_i``: per input, ``(a, b, sign g_i)`` with the exact integral of
    ``(|g_i| - w_i)`` over each piece."""

    pieces: list
    integrals: list
    error_bound: float
    crossings: int
    cells: int
    #: per input, the number of grid nodes with ``| |g_i| - w_i | <= 1e-9 w_i`` (a regular
    #: crossing passes that band in ~1e-9 T, far less than a cell: several nodes in it
    #: mean ``|g_i| = w_i`` on an interval, a singular arc; read by the dual solver)
    near: tuple = ()


def _taylor_terms(A: np.ndarray, delta: float, T: float) -> int:
    """Terms of the Taylor series of ``expm(-A^T tau) q`` for ``0 <= tau <= delta``.

    The size of the terms is governed by ``r = delta |A_bal|_2`` with ``A_bal`` the
    diagonally balanced ``A`` (for an undamped mode ``[[0, 1], [-w^2, 0]]`` balancing
    gives ``[[0, w], [-w, 0]]``, so ``r = w delta``, not ``w^2 delta``): the truncation
    after ``k`` terms is below ``r^k / k!`` relative, taken below 1e-18.  The default
    grids give ``r <= 1/10``; ``r > 2`` (a grid too coarse for the fastest mode) is
    refused, since the terms would then grow before they decay.
    """
    Ab, _ = sla.matrix_balance(A, permute=False)
    r = float(delta * np.linalg.norm(Ab, 2))
    if r > 2.0:
        raise InputError("cells", "a grid fine enough for the fastest mode (at least "
                         f"{int(np.ceil(T * np.linalg.norm(Ab, 2) / 2.0))} cells)",
                         int(round(T / delta)))
    k, term = 1, r
    while term > 1e-18 and k < 60:
        k += 1
        term *= r / k
    return k + 1


def _truncation_bound(A: np.ndarray, delta: float, nterms: int):
    """A rigorous bound of the Taylor remainder of ``q^T expm(-A tau) b`` on a cell.

    With the balancing ``A = S A_bal S^-1`` (``S`` diagonal, :func:`_taylor_terms`) the
    term ``k`` is ``q^T S (-A_bal)^k S^-1 b tau^k / k!``, at most
    ``|S q| |S^-1 b| r^k / k!`` for ``0 <= tau <= delta`` (``r = delta |A_bal|_2``), so
    the remainder after ``nterms`` terms is at most ``|S q| |S^-1 b| tail`` with
    ``tail = sum_{k >= nterms} r^k / k! <= r^n / n! / (1 - r / (n + 1))``; since
    ``(|g| - w)_+`` is 1-Lipschitz, the integral over the cell moves by at most
    ``delta`` times that.  Returned: ``tail``, the vector ``diag(S)`` (applied to ``q``)
    and the matrix ``S^-1`` (applied to ``b``).  Invariant under a change of units
    (time and state scale), unlike a bound on the coefficients themselves.
    """
    Ab, (scale, _) = sla.matrix_balance(A, permute=False, separate=True)
    r = float(delta * np.linalg.norm(Ab, 2))
    n = int(nterms)
    term = 1.0
    for k in range(1, n + 1):
        term *= r / k
    tail = term / (1.0 - r / (n + 1)) if r < n + 1 else float("inf")
    return float(tail), np.asarray(scale, dtype=float), np.diag(1.0 / np.asarray(scale))


def _taylor_coefficients(A: np.ndarray, Qs: np.ndarray, b: np.ndarray, nterms: int):
    """Ascending coefficients in ``tau`` of ``b^T expm(-A^T tau) q`` for each row ``q`` of
    ``Qs``: ``a_k = (-1)^k q^T A^k b / k!``."""
    out = np.empty((Qs.shape[0], nterms))
    v = b.astype(float).copy()
    for k in range(nterms):
        out[:, k] = Qs @ v
        v = -(A @ v) / (k + 1)
    return out


def _real_roots(coef: np.ndarray, delta: float) -> list[float]:
    """Real roots in ``(0, delta)`` of a polynomial (ascending coefficients), polished by
    two Newton steps; near-real pairs (``|Im| <= 1e-6 delta``, a tangency) are kept as
    break points, which is harmless.  In the scaled variable ``s = tau / delta`` the
    coefficients ``a_k delta^k`` decay smoothly, which keeps the companion matrix well
    scaled; computed by :func:`_real_roots_batch` (one row)."""
    return _real_roots_batch(np.asarray(coef, dtype=float)[None, :], delta)[0]


def _real_roots_batch(polys: np.ndarray, delta: float) -> list[list[float]]:
    """:func:`_real_roots` of every row of ``polys`` (ascending coefficients) at once.

    The same computation, vectorised: rows are grouped by their degree after trimming
    exact trailing zeros, each group's companion matrices (numpy's ``polycompanion``,
    rotated as ``polyroots`` does) go to one batched ``eigvals``, and the real roots in
    ``(0, 1)`` of the scaled variable are polished by two vectorised Newton steps.
    """
    P = np.asarray(polys, dtype=float)
    out: list[list[float]] = [[] for _ in range(P.shape[0])]
    if P.size == 0:
        return out
    S = P * delta ** np.arange(P.shape[1])
    nz = S != 0
    eff = np.where(nz.any(axis=1), P.shape[1] - np.argmax(nz[:, ::-1], axis=1), 0)
    for L in np.unique(eff):
        if L < 2:
            continue
        rows = np.flatnonzero(eff == L)
        c = S[rows, :L]
        d = L - 1
        mat = np.zeros((rows.size, d, d))
        if d > 1:
            mat[:, np.arange(1, d), np.arange(d - 1)] = 1.0
        mat[:, :, -1] -= c[:, :-1] / c[:, -1:]
        r = np.linalg.eigvals(mat[:, ::-1, ::-1])
        keep = (np.abs(r.imag) <= 1e-6) & (r.real > 0) & (r.real < 1)
        if not keep.any():
            continue
        ri, rj = np.nonzero(keep)
        x = r.real[ri, rj]
        cc = c[ri]
        dc = cc[:, 1:] * np.arange(1, L)
        for _ in range(2):
            pv = np.zeros_like(x)
            for k in range(L - 1, -1, -1):
                pv = pv * x + cc[:, k]
            dv = np.zeros_like(x)
            for k in range(L - 2, -1, -1):
                dv = dv * x + dc[:, k]
            x = np.where(dv != 0, x - pv / np.where(dv != 0, dv, 1.0), x)
        for a, xv in zip(ri, x):
            if 0 < xv < 1:
                out[rows[a]].append(float(xv * delta))
    return out


def _horner(coef: list, x: float) -> float:
    """``sum coef[k] x^k`` by Horner's rule, as :func:`numpy.polynomial.polynomial.polyval`
    evaluates it (ascending coefficients, Python floats)."""
    v = coef[-1]
    for c in coef[-2::-1]:
        v = c + v * x
    return v


def _excess_pieces(problem: FuelProblem, v: np.ndarray, cells) -> _Pieces:
    """The pieces of ``[0, T]`` where ``|g_i(t)| > w_i`` (see :func:`fuel_lower_bound`)."""
    A, B, T = problem.A, problem.B, problem.T
    m = problem.m
    if cells is None:
        rho = float(np.abs(np.linalg.eigvals(A)).max())
        cells = int(min(max(4096, np.ceil(64 * T * rho)), 2_000_000))
    if isinstance(cells, bool) or not isinstance(cells, (int, np.integer)) or cells < 1:
        raise InputError("cells", "a positive integer", cells)
    N = int(cells)
    delta = T / N
    t = np.linspace(0.0, T, N + 1)
    Q = _grid_costates(problem, v, t, delta)
    g = Q @ B                     # (N+1, m)
    gp = -Q @ (A @ B)             # g' = -(A b)^T q
    S1 = _integral_map(A, delta)[0]
    cell_int = (Q[:-1] @ S1) @ B  # exact int over cell j of g_i: q_j^T S(delta) b_i
    # rigorous bounds within a cell: |q(t_j + tau)| <= e^(delta |A|) |q_j|, hence
    # |g_i''| <= c2_i = |A^2 b_i| max|q| e^(delta |A|) and |g_i'| <= |g_i'(t_j)| + delta c2
    qmax = float(np.linalg.norm(Q, axis=1).max()) * np.exp(delta * np.linalg.norm(A, 2))
    c2 = np.linalg.norm(A @ A @ B, axis=0) * qmax
    nterms = _taylor_terms(A, delta, T)
    tail, bal_q, bal_b = _truncation_bound(A, delta, nterms)
    bal_b = bal_b @ B
    all_pieces, all_ints = [], []
    err = 0.0
    crossings = 0
    near = []
    for i in range(m):
        w = float(problem.weights[i])
        bi = B[:, i]
        gi, gpi = g[:, i], gp[:, i]
        ag = np.abs(gi)
        near.append(int(np.count_nonzero(np.abs(ag - w) <= 1e-9 * w)))
        lo_end, hi_end = np.minimum(ag[:-1], ag[1:]), np.maximum(ag[:-1], ag[1:])
        # |g| can reach w inside cell j only if w lies in the range this bound allows
        reach = delta * (np.maximum(np.abs(gpi[:-1]), np.abs(gpi[1:])) + delta * c2[i])
        cand = (lo_end - reach <= w) & (hi_end + reach >= w)
        full = ~cand & (lo_end > w)
        sgn = np.sign(gi[:-1])
        fj = np.flatnonzero(full)
        # the same entries as a loop over the cells, built as arrays (the loop over
        # numpy scalars cost more than the rest of this function at long horizons)
        items = list(zip(t[fj].tolist(), t[fj + 1].tolist(), sgn[fj].tolist(),
                         (sgn[fj] * cell_int[fj, i] - w * delta).tolist()))
        special = np.flatnonzero(cand)
        coefs = _taylor_coefficients(A, Q[special], bi, nterms)
        # truncation of the series (:func:`_truncation_bound`), integrated over each cell
        if special.size:
            err += float(problem.bounds[i]) * delta * tail * float(
                np.linalg.norm(bal_b[:, i]) * np.linalg.norm(Q[special] * bal_q, axis=1).sum())
        # every critical point and every crossing of +-w: all real polynomial roots
        shifted = coefs.copy()
        shifted[:, 0] -= w
        r_m = _real_roots_batch(shifted, delta)
        shifted[:, 0] += 2 * w
        r_p = _real_roots_batch(shifted, delta)
        r_d = _real_roots_batch(coefs[:, 1:] * np.arange(1, nterms), delta)
        # the antiderivatives (numpy's polyint, all rows at once) and Horner's rule on
        # Python floats (numpy's polyval, the same operations, without its per-call cost)
        icoefs = np.zeros((coefs.shape[0], coefs.shape[1] + 1))
        icoefs[:, 1:] = coefs / np.arange(1, coefs.shape[1] + 1)
        for q_, (j, coef, icoef) in enumerate(zip(special, coefs.tolist(),
                                                  icoefs.tolist())):
            pts = [0.0, delta] + r_d[q_] + r_m[q_] + r_p[q_]
            crossings += len(r_m[q_]) + len(r_p[q_])
            pts.sort()
            for c0, c1 in zip(pts[:-1], pts[1:]):
                if c1 <= c0:
                    continue
                gm = _horner(coef, 0.5 * (c0 + c1))
                if abs(gm) <= w:
                    continue
                s_ = 1.0 if gm > 0 else -1.0
                integral = _horner(icoef, c1) - _horner(icoef, c0)
                items.append((t[j] + c0, t[j] + c1, s_, s_ * integral - w * (c1 - c0)))
        items.sort(key=lambda it: it[0])
        merged, ints = [], []
        for a, b, s_, val in items:
            if merged and merged[-1][2] == s_ and abs(merged[-1][1] - a) <= 1e-12 * delta:
                merged[-1][1] = b
                ints[-1] += val
            else:
                merged.append([a, b, s_])
                ints.append(val)
        all_pieces.append([(float(a), float(b), float(s_)) for a, b, s_ in merged])
        all_ints.append(ints)
    return _Pieces(all_pieces, all_ints, err, crossings, N, tuple(near))


def fuel_lower_bound(problem: FuelProblem, nu, cells: int | None = None) -> LowerBound:
    """Weak-duality lower bound of the optimal fuel from a terminal multiplier ``nu``.

    Evaluates ``L(nu) = nu^T (expm(A T) x0 - x_T) - sum_i M_i int (|g_i| - w_i)_+ dt``
    (module docstring); ``L(nu) <= J*`` for every ``nu``, with equality at an optimal
    multiplier.  Any ``nu`` is allowed (an LP dual, NLP multipliers, a closed form's
    costate), so a plan of fuel ``F`` with negligible terminal error certifies
    ``L(nu) <= J* <= F``.

    Parameters
    ----------
    problem : FuelProblem
    nu : array_like, shape (n,)
        Terminal multiplier in this package's convention.
    cells : int, optional
        Grid cells on ``[0, T]``; default ``max(4096, 64 T rho(A))`` with ``rho`` the
        spectral radius (about 10 cells per radian of the fastest mode).

    Returns
    -------
    LowerBound

    Notes
    -----
    The integral is evaluated **exactly** (to rounding), not by quadrature.  ``g_i`` is
    computed on a grid (``q(t) = expm(A^T (T - t)) nu`` at anchors every 64 cells by
    ``expm``, in between by the one-step map).  A cell is decided from its end values
    when the rigorous bound ``|g_i(t) - g_i(t_j)| <= delta (max_ends |g_i'| + delta c2)``
    (``c2 = |A^2 b_i| max|q| e^(delta |A|) >= max |g_i''|``) keeps ``|g_i|`` on one side
    of ``w_i`` throughout: then its integral is ``s q_j^T S(delta) b_i - w_i delta``
    (``s = sign g_i``, ``S(tau) = int_0^tau expm(-A r) dr``: exact ZOH integral maps) or
    zero.  Every other cell is treated exactly: ``g_i`` on it is the Taylor polynomial
    of ``b_i^T expm(-A^T tau) q_j`` (truncated below 1e-18 relative, see
    :func:`_taylor_terms`), **all** its critical points and crossings of ``+-w_i`` in the
    cell are the real roots of polynomials (companion matrix, two Newton polishes), and
    the pieces where ``|g_i| > w_i`` are integrated as polynomials.  Nothing can hide
    between grid points, so ``error_bound`` is only the series truncation (~1e-17 of the
    penalty's scale).
    """
    v = _nu(problem, nu)
    pc = _excess_pieces(problem, v, cells)
    linear = float(v @ (problem.free_response() - problem.target))
    penalty = float(sum(problem.bounds[i] * sum(pc.integrals[i])
                        for i in range(problem.m)))
    return LowerBound(value=linear - penalty, linear_term=linear, penalty=penalty,
                      error_bound=pc.error_bound, cells=pc.cells, crossings=pc.crossings,
                      nu=v.copy())


def arcs_from_costate(problem: FuelProblem, nu, cells: int | None = None,
                      min_duration: float = 0.0) -> list[list[tuple[float, float, float]]]:
    """The control the minimum principle assigns to a multiplier ``nu``.

    ``u_i = M_i sign(sigma_i)`` where ``|sigma_i| > w_i``, else 0 (``sigma_i = -g_i``),
    with the crossings located as in :func:`fuel_lower_bound`.  From an approximate
    ``nu`` (an LP dual) this gives an arc structure with continuous-time switch
    estimates, the starting point of a switch-time refinement.

    Parameters
    ----------
    problem : FuelProblem
    nu : array_like, shape (n,)
    cells : int, optional
        As in :func:`fuel_lower_bound`.
    min_duration : float
        Bang arcs shorter than this are dropped (s).

    Returns
    -------
    list of list of (float, float, float)
        Per input, contiguous ``(start, end, level)`` on ``[0, T]``, zero arcs included.
    """
    return arcs_from_pieces(problem, _excess_pieces(problem, _nu(problem, nu), cells).pieces,
                            min_duration)


def arcs_from_pieces(problem: FuelProblem, pieces,
                     min_duration: float = 0.0) -> list[list[tuple[float, float, float]]]:
    """Contiguous arcs of the control ``u_i = -M_i sign(g_i)`` on the pieces where
    ``|g_i| > w_i`` (per input ``(a, b, sign g_i)``, as located by
    :func:`fuel_lower_bound`), zero elsewhere; see :func:`arcs_from_costate`."""
    out = []
    for i in range(problem.m):
        Mi = float(problem.bounds[i])
        arcs, t = [], 0.0
        for a, b, s_ in pieces[i]:
            if b - a <= min_duration:
                continue
            if a > t:
                arcs.append((t, a, 0.0))
            arcs.append((a, b, -s_ * Mi))
            t = b
        if t < problem.T:
            arcs.append((t, problem.T, 0.0))
        out.append(arcs)
    return out
