"""The LP of the ZOH transcription as arrays, and its direct HiGHS solve (the model
layer of :mod:`imsc_opt.optimum.lp`, below both it and
:mod:`imsc_opt.optimum.lp_working_set`).

The condensed columns ``Ad^(K-1-k) Bd`` are built by doubling straight into the LP's
column data (:func:`condensed_columns`); :func:`_build` assembles the standard-form LP of
the minimum-fuel problem (5.1-5.4), condensed or sparse; :func:`_solve_highspy` hands it
to HiGHS as column-wise arrays.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from imsc_opt.errors import InputError, SolverError
from imsc_opt.optimum.fuel_problem import FuelProblem
from imsc_opt.transcribe.blocked import matmul_rows


# --------------------------------------------------------------------------- building
def condensed_columns(Ad, Bd, K: int, out: np.ndarray | None = None) -> np.ndarray:
    """``G^T`` of :func:`condensed_matrix`: row ``k m + i`` is column ``i`` of
    ``Ad^(K-1-k) Bd``, shape (K m, n).

    Built by doubling straight into the result: with ``R_k = (Ad^(K-1-k) Bd)^T`` (rows
    ``k m .. k m + m - 1``), ``R_(K-1) = Bd^T`` and, for ``L = 1, 2, 4, ...``,
    ``R_(K-L-j) = R_(K-j) (Ad^L)^T`` for ``j = 1..min(L, K-L)`` -- one matrix product
    into the next block of ``out`` per doubling (``log2 K`` products, each in row blocks,
    :func:`~imsc_opt.transcribe.blocked.matmul_rows`; no ``K x n x n`` intermediates
    and no copies).

    Parameters
    ----------
    Ad, Bd : array_like, shapes (n, n), (n, m)
        One step's ZOH maps.
    K : int
        Number of steps.
    out : ndarray, shape (K m, n), C-contiguous, optional
        Written in place and returned (e.g. a block of the LP's constraint data).

    Returns
    -------
    ndarray, shape (K m, n)
    """
    Ad, Bd = np.asarray(Ad, dtype=float), np.asarray(Bd, dtype=float)
    n, m = Bd.shape
    if out is None:
        out = np.empty((K * m, n))
    if out.shape != (K * m, n) or not out.flags.c_contiguous:
        raise InputError("out", f"a C-contiguous array of shape {(K * m, n)}", out.shape)
    out[(K - 1) * m:] = Bd.T
    L, AL = 1, Ad
    while L < K:
        j = min(L, K - L)   # source rows (K-j) m.. and target rows end at (K-L) m: disjoint
        matmul_rows(out[(K - j) * m:], AL.T, out=out[(K - L - j) * m:(K - L) * m])
        L += j
        if L < K:
            AL = AL @ AL
    return out


def condensed_matrix(Ad, Bd, K: int) -> np.ndarray:
    """``G = [Ad^(K-1) Bd, ..., Ad Bd, Bd]``, shape (n, K m), column ``k m + i``.

    The transpose (a Fortran-ordered view, no copy) of :func:`condensed_columns`, which
    builds it by doubling, ``log2 K`` matrix products.
    """
    return condensed_columns(Ad, Bd, K).T


def _columns_csc(cols: np.ndarray) -> sp.csc_matrix:
    """CSC matrix whose column ``j`` is row ``j`` of the dense ``cols`` (N, n), every
    entry stored, sharing ``cols``' memory (no scan for zeros, no copy)."""
    N, n = cols.shape
    itype = np.int32 if N * n < 2**31 else np.int64
    return sp.csc_matrix((cols.reshape(-1), np.tile(np.arange(n, dtype=itype), N),
                          np.arange(0, n * N + 1, n, dtype=itype)), shape=(n, N))


@dataclass
class _LP:
    """Standard form ``min c^T z  s.t.  Aeq z = beq, lb <= z <= ub``."""

    c: np.ndarray
    Aeq: sp.csc_matrix
    beq: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    u_offset: int          # z[u_offset : u_offset + 2 K m] = [u+, u-]
    term_rows: slice       # rows of x_K = x_T
    Ad: np.ndarray
    Bd: np.ndarray
    h: float


def _build(problem: FuelProblem, K: int, formulation: str,
           d: np.ndarray | None = None) -> _LP:
    """The standard-form LP; ``d``: ``x_T - expm(A T) x0`` when already computed."""
    Ad, Bd, h = problem.discretize(K)
    n, m = problem.n, problem.m
    N = K * m
    cost = np.tile(h * problem.weights, K)
    Mv = np.tile(problem.bounds, K)
    if formulation == "condensed":
        # columns of [G, -G] (u+ then u-), written in place: the CSC data of Aeq
        cols = np.empty((2 * N, n))
        condensed_columns(Ad, Bd, K, out=cols[:N])
        np.negative(cols[:N], out=cols[N:])
        if d is None:
            d = problem.target - problem.free_response()
        return _LP(c=np.concatenate([cost, cost]), Aeq=_columns_csc(cols),
                   beq=d, lb=np.zeros(2 * N), ub=np.concatenate([Mv, Mv]), u_offset=0,
                   term_rows=slice(0, n), Ad=Ad, Bd=Bd, h=h)
    # sparse: z = [x_1..x_K, u+, u-]; rows x_k - Ad x_{k-1} - Bd u_{k-1} = (Ad x0 | 0),
    # then x_K = x_T
    X = sp.eye(K * n, format="csc") - sp.kron(sp.eye(K, k=-1), Ad, format="csc")
    Ub = sp.kron(sp.eye(K), Bd, format="csc")
    term = sp.hstack([sp.csc_matrix((n, (K - 1) * n)), sp.eye(n),
                      sp.csc_matrix((n, 2 * N))], format="csc")
    Aeq = sp.vstack([sp.hstack([X, -Ub, Ub], format="csc"), term], format="csc")
    beq = np.zeros(K * n + n)
    beq[:n] = Ad @ problem.x0
    beq[K * n:] = problem.target
    inf = np.full(K * n, np.inf)
    return _LP(c=np.concatenate([np.zeros(K * n), cost, cost]), Aeq=Aeq, beq=beq,
               lb=np.concatenate([-inf, np.zeros(2 * N)]),
               ub=np.concatenate([inf, Mv, Mv]), u_offset=K * n,
               term_rows=slice(K * n, K * n + n), Ad=Ad, Bd=Bd, h=h)


@dataclass
class _Raw:
    """A solver's answer before checks: ``status`` is the solver's own word."""

    ok: bool
    infeasible: bool
    status: str
    z: np.ndarray | None
    y: np.ndarray | None      # equality duals in the package convention (nu sign)
    objective: float
    solver_time: float | None
    iterations: int | None


_BANNER_SHOWN = False


def _new_highs():
    """A ``highspy.Highs`` object; HiGHS prints its banner to the C-level stdout on the
    first construction in a process, which library code must not do: that one
    construction runs with file descriptor 1 pointed at the null device."""
    global _BANNER_SHOWN
    import os
    import sys

    import highspy

    if _BANNER_SHOWN:
        return highspy.Highs()
    _BANNER_SHOWN = True
    try:
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, ValueError, AttributeError):
        return highspy.Highs()
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            return highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)


#: HiGHS' ``small_matrix_value`` default: entries of at most this magnitude are dropped
#: from the model it is passed (:func:`dropped_mass`)
HIGHS_SMALL_VALUE = 1e-9
#: columns per block of the in-place passes over the matrix data (bounded temporaries)
_BLOCK = 1 << 16


def _blocks(A: sp.csc_matrix):
    """``(columns, data slice)`` blocks of :data:`_BLOCK` columns of a CSC matrix."""
    N = A.shape[1]
    for j0 in range(0, N, _BLOCK):
        j1 = min(N, j0 + _BLOCK)
        yield j0, j1, slice(int(A.indptr[j0]), int(A.indptr[j1]))


def _column_of(A: sp.csc_matrix, j0: int, j1: int) -> np.ndarray:
    """Column index of every stored entry of columns ``j0..j1-1``."""
    return np.repeat(np.arange(j0, j1), np.diff(A.indptr[j0:j1 + 1]))


def dropped_mass(lp: _LP, small: float = HIGHS_SMALL_VALUE) -> float:
    """Largest, over the rows, of ``sum_j |a_ij| ub_j`` over the non-zero entries with
    ``|a_ij| <= small``: how far the entries HiGHS drops (its ``small_matrix_value``)
    can move a row's activity within the bounds (inf for such an entry of an unbounded
    column; 0 when none).

    Near the minimum time of the Ch. VI case (T = 13.5 ms, 100 lbf) the condensed
    columns' displacement rows near ``t = T`` are ``~h^2 b / 2``, 1e-11..1e-13 at
    ``K = 200..2000``: thousands of entries dropped, a mass of 2e-6..2e-4 against the
    row tolerance 1e-9, and HiGHS solves another LP (reported "Optimal", its value off by
    1e-4..1e-2, the terminal miss 3e-6..5e-4 of the state)."""
    A = lp.Aeq
    ub = _magnitude(lp)
    mass = np.zeros(A.shape[0])
    for j0, j1, sl in _blocks(A):
        a = np.abs(A.data[sl])
        mask = (a > 0) & (a <= small)
        if mask.any():
            w = a[mask] * ub[_column_of(A, j0, j1)[mask]]
            mass += np.bincount(A.indices[sl][mask], weights=w, minlength=A.shape[0])
    return float(mass.max(initial=0.0))


def _magnitude(lp: _LP) -> np.ndarray:
    """``max(|lb_j|, |ub_j|)`` per column (inf for an unbounded one)."""
    with np.errstate(invalid="ignore"):
        return np.maximum(np.abs(lp.lb), np.abs(lp.ub))


def _power_of_two(x: np.ndarray) -> np.ndarray:
    return np.exp2(np.round(np.log2(x)))


def equilibration(lp: _LP) -> tuple[np.ndarray, np.ndarray]:
    """Powers-of-two column and row scales ``(p, r)`` of the LP (``z = p z'``, row ``i``
    times ``r_i``): ``p_j`` the column's bound where above 1 (else 1), ``r_i`` the
    inverse of the row's mean ``|a_ij| p_j`` over its non-zeros where below 1 (else 1).
    Powers of two: the scaled data are the exact images of the original ones and the
    mapping back is exact.  Both only magnify, so HiGHS' absolute tolerances on the
    scaled rows and reduced costs are, in the original units, never looser.  The scaled
    LP's small entries are O(1) per row (those of one condensed row span ``~2 K``: far
    from HiGHS' ``small_matrix_value``)."""
    A = lp.Aeq
    ub = _magnitude(lp)
    p = _power_of_two(np.where(np.isfinite(ub) & (ub > 1), ub, 1.0))
    total, count = np.zeros(A.shape[0]), np.zeros(A.shape[0])
    for j0, j1, sl in _blocks(A):
        a = np.abs(A.data[sl]) * p[_column_of(A, j0, j1)]
        nz = a > 0
        rows = A.indices[sl][nz]
        total += np.bincount(rows, weights=a[nz], minlength=A.shape[0])
        count += np.bincount(rows, minlength=A.shape[0])
    mean = np.where(count > 0, total / np.maximum(count, 1), 1.0)
    return p, 1.0 / _power_of_two(np.minimum(mean, 1.0))


def _scale_data(A: sp.csc_matrix, p: np.ndarray, r: np.ndarray) -> None:
    """``A <- diag(r) A diag(p)`` in place (exact for powers of two)."""
    for j0, j1, sl in _blocks(A):
        A.data[sl] *= p[_column_of(A, j0, j1)] * r[A.indices[sl]]


def _solve_highspy(lp: _LP, options: dict) -> _Raw:
    """HiGHS on the standard-form LP, its column-wise arrays passed as they are (no
    modelling layer, no per-entry conversion).

    Where the entries HiGHS would drop as below its ``small_matrix_value`` could move a
    row by more than its ``primal_feasibility_tolerance`` (:func:`dropped_mass`), HiGHS
    gets the LP equilibrated by powers of two instead (:func:`equilibration`: every
    column magnified to its bound, every row to O(1) entries; the matrix scaled in place
    while HiGHS copies it, then restored exactly) and its answer is mapped back
    (``z = p z'``, row duals ``r y'``, the same objective): the same LP, without the
    entries lost.  Elsewhere (Ch. VI at 5 s: none below 5e-9) the LP is passed as it is.
    """
    small = float(options.get("small_matrix_value", HIGHS_SMALL_VALUE))
    tol = float(options.get("primal_feasibility_tolerance", 1e-7))
    if dropped_mass(lp, small) <= tol:
        return _solve_highspy_as_is(lp, options)
    p, r = equilibration(lp)
    scaled = _LP(c=lp.c * p, Aeq=lp.Aeq, beq=lp.beq * r, lb=lp.lb / p, ub=lp.ub / p,
                 u_offset=lp.u_offset, term_rows=lp.term_rows, Ad=lp.Ad, Bd=lp.Bd, h=lp.h)
    _scale_data(lp.Aeq, p, r)
    raw = _solve_highspy_as_is(scaled, options,
                               restore=lambda: _scale_data(lp.Aeq, 1.0 / p, 1.0 / r))
    if raw.ok:
        raw.z = raw.z * p
        raw.y = raw.y * r
    return raw


def _solve_highspy_as_is(lp: _LP, options: dict, restore=None) -> _Raw:
    """HiGHS on ``lp`` as given; ``restore()`` is called once HiGHS holds its own copy
    of the matrix (or on a failure before that)."""
    import highspy

    inf = highspy.kHighsInf
    A = lp.Aeq
    itype = np.int32 if A.nnz < 2**31 else np.int64
    try:
        hs = _new_highs()
        hs.setOptionValue("output_flag", False)
        for k, v in options.items():
            if hs.setOptionValue(k, v) == highspy.HighsStatus.kError:
                raise InputError("solver_options",
                                 f"valid HiGHS options (rejected {k}={v!r})")
        status = hs.passModel(
            lp.c.size, lp.beq.size, A.nnz, int(highspy.MatrixFormat.kColwise),
            int(highspy.ObjSense.kMinimize), 0.0, lp.c,
            np.where(np.isfinite(lp.lb), lp.lb, -inf),
            np.where(np.isfinite(lp.ub), lp.ub, inf), lp.beq, lp.beq,
            A.indptr.astype(itype, copy=False), A.indices.astype(itype, copy=False),
            A.data, np.zeros(lp.c.size, np.int32))
    finally:
        if restore is not None:
            restore()
    if status == highspy.HighsStatus.kError:
        raise SolverError("HiGHS refused the LP model (passModel returned an error)")
    hs.run()
    status = hs.getModelStatus()
    name = hs.modelStatusToString(status)
    info = hs.getInfo()
    iters = int(info.simplex_iteration_count + info.ipm_iteration_count
                + info.crossover_iteration_count)
    if status == highspy.HighsModelStatus.kOptimal:
        sol = hs.getSolution()
        return _Raw(True, False, name, np.asarray(sol.col_value),
                    -np.asarray(sol.row_dual), float(info.objective_function_value),
                    float(hs.getRunTime()), iters)
    infeasible = status == highspy.HighsModelStatus.kInfeasible
    return _Raw(False, infeasible, name, None, None, float("nan"), float(hs.getRunTime()),
                iters)
