"""Continuous algebraic Riccati equation: a double-precision solver and an mpmath reference.

The equation (the steady state of the LQR of report Ch. III, eq. 3.11 for one mode) is

    A^T K + K A - K B R^-1 B^T K + Q = 0,

with ``K`` the stabilising solution (``A - B R^-1 B^T K`` Hurwitz), so that
``J* = x0^T K x0`` for ``J = int_0^inf x^T Q x + u^T R u dt``.  Everything here is generic
in the state dimension ``n`` and the input dimension ``m``, and never uses the closed form
it is meant to check.

Accuracy is judged by the relative residual

    res(K) = ||A^T K + K A - K G K + Q||_F / (||A^T K||_F + ||K A||_F + ||K G K||_F + ||Q||_F),
    G = B R^-1 B^T,

(the size of the residual against the size of the terms that cancel in it) and by a
high-precision reference (:func:`care_mpmath`), never by agreement with one solver: a
residual at rounding level does not imply a forward error at rounding level when the
equation is ill conditioned (ARCHITECTURE.md, "Pitfalls").
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import mpmath
import numpy as np
import scipy.linalg as sla

from imsc_opt.errors import InputError, SolverError
from imsc_opt.transcribe.discretize import check_system, check_weights

__all__ = ["CareResult", "care_scipy", "care_mpmath", "riccati_residual"]


@dataclass(frozen=True)
class CareResult:
    """Solution of a continuous algebraic Riccati equation.

    Attributes
    ----------
    K : ndarray, shape (n, n)
        The stabilising solution in double precision.  For :func:`care_mpmath` it is the
        entrywise nearest double of ``K_mp`` (an explicit rounding, ``float(mpf)``).
    residual : float
        Relative residual ``res(K)`` (module docstring) of the double matrix ``K``.  For
        :func:`care_scipy` it is evaluated in double unless ``residual_dps`` was given;
        for :func:`care_mpmath` it is evaluated at ``dps`` digits, so it is the true
        residual of the rounded matrix, not the rounding noise of its evaluation.
    method : str
        ``"scipy"`` or ``"newton-kleinman-mpmath"``.
    solve_time : float
        Wall-clock time of the solve (s).
    iterations : int or None
        Newton-Kleinman iterations (double-precision stage plus mpmath stage), or None.
    dps : int or None
        Decimal digits of the mpmath computation (None for scipy).
    K_mp : mpmath.matrix or None
        The solution at ``dps`` digits (mpmath only).
    residual_mp : float or None
        Relative residual of ``K_mp`` evaluated at ``dps`` digits (mpmath only).
    closed_loop_abscissa : float
        Largest real part of the eigenvalues of ``A - B R^-1 B^T K`` (negative for the
        stabilising solution).
    """

    K: np.ndarray
    residual: float
    method: str
    solve_time: float
    iterations: int | None = None
    dps: int | None = None
    K_mp: object | None = None
    residual_mp: float | None = None
    closed_loop_abscissa: float = float("nan")


def _check(A, B, Q, R):
    A, B = check_system(A, B)
    Q, R = check_weights(Q, R, *B.shape)
    return A, B, Q, R


def _abscissa(A, B, R, K) -> float:
    F = A - B @ np.linalg.solve(R, B.T @ K)
    return float(np.linalg.eigvals(F).real.max())


# --------------------------------------------------------------------------- residual
def _residual_double(A, B, Q, R, K) -> tuple[float, float]:
    AK = A.T @ K
    KA = K @ A
    KGK = (K @ B) @ np.linalg.solve(R, B.T @ K)
    res = np.linalg.norm(AK + KA - KGK + Q)
    scale = np.linalg.norm(AK) + np.linalg.norm(KA) + np.linalg.norm(KGK) + np.linalg.norm(Q)
    return float(res), float(scale)


def _is_mp_matrix(M) -> bool:
    """Whether ``M`` is an mpmath matrix of any context (each context has its own class)."""
    return not isinstance(M, np.ndarray) and all(
        hasattr(M, a) for a in ("rows", "cols", "tolist", "apply"))


def _mp_matrix(ctx, M) -> object:
    """Exact conversion of a double array (or re-rounding of an mpmath matrix) to ``ctx``."""
    if isinstance(M, np.ndarray):
        return ctx.matrix([[ctx.mpf(float(v)) for v in row] for row in M])
    return ctx.matrix(M)


def _residual_mp(ctx, A, B, Q, R, K) -> tuple[object, object]:
    KB = K * B
    KGK = KB * ctx.inverse(R) * KB.T
    AK = A.T * K
    KA = K * A
    res = ctx.mnorm(AK + KA - KGK + Q, "F")
    scale = (ctx.mnorm(AK, "F") + ctx.mnorm(KA, "F") + ctx.mnorm(KGK, "F")
             + ctx.mnorm(Q, "F"))
    return res, scale


def riccati_residual(A, B, Q, R, K, dps: int | None = None) -> float:
    """Relative residual of a candidate solution of the CARE.

    Parameters
    ----------
    A, B, Q, R : array_like
        The equation ``A^T K + K A - K B R^-1 B^T K + Q = 0`` (shapes (n, n), (n, m),
        (n, n), (m, m)).
    K : array_like or mpmath.matrix, shape (n, n)
        The candidate.
    dps : int, optional
        Evaluate in mpmath at this many decimal digits; None (default) evaluates in double.

    Returns
    -------
    float
        ``||A^T K + K A - K G K + Q||_F / (||A^T K||_F + ||K A||_F + ||K G K||_F + ||Q||_F)``.

    Notes
    -----
    Why evaluate in mpmath.  The double data (``A, B, Q, R`` and a double ``K``) are
    converted to mpmath exactly, so at ``dps`` digits the number returned is the residual
    of exactly the candidate matrix for exactly the problem as stored, with an evaluation
    error near ``10^-dps``.  In double, every product and the final cancellation commit
    rounding errors of order ``n eps`` times the size of the terms, i.e. a relative
    residual of ``~1e-16`` whatever ``K`` is.  The best possible double ``K`` (the exact
    solution rounded entrywise) has a residual of the same order (``~eps ||A_cl|| /
    ||A||``), so a double evaluation cannot tell a rounding-accurate candidate from one a
    few ulps off, and its value is partly noise; the mpmath evaluation can.  Use
    ``dps`` >= 30 when the residual is to be compared at the ``1e-16`` level.
    """
    A, B, Q, R = _check(A, B, Q, R)
    n = A.shape[0]
    if dps is None:
        Kd = np.array(K.tolist(), dtype=float) if _is_mp_matrix(K) else np.asarray(
            K, dtype=float)
        if Kd.shape != (n, n):
            raise InputError("K", f"shape ({n}, {n})", f"shape {Kd.shape}")
        res, scale = _residual_double(A, B, Q, R, Kd)
        return res / scale if scale > 0 else res
    if not isinstance(dps, int) or dps < 15:
        raise InputError("dps", "an integer >= 15 (or None for double)", dps)
    ctx = mpmath.MPContext()
    ctx.dps = dps
    if _is_mp_matrix(K):
        Km = ctx.matrix(K)
        if (Km.rows, Km.cols) != (n, n):
            raise InputError("K", f"shape ({n}, {n})", f"shape ({Km.rows}, {Km.cols})")
    else:
        Kd = np.asarray(K, dtype=float)
        if Kd.shape != (n, n):
            raise InputError("K", f"shape ({n}, {n})", f"shape {Kd.shape}")
        Km = _mp_matrix(ctx, Kd)
    res, scale = _residual_mp(ctx, *(_mp_matrix(ctx, M) for M in (A, B, Q, R)), Km)
    return float(res / scale) if scale > 0 else float(res)


# --------------------------------------------------------------------------- scipy
def care_scipy(A, B, Q, R, residual_dps: int | None = None) -> CareResult:
    """Stabilising CARE solution by ``scipy.linalg.solve_continuous_are``.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m) or (n,)
    Q : array_like, shape (n, n), symmetric PSD
    R : array_like, shape (m, m) or scalar, symmetric PD
    residual_dps : int, optional
        Evaluate the residual in mpmath at this many digits (see
        :func:`riccati_residual`); None (default) evaluates it in double.

    Returns
    -------
    CareResult
        ``method="scipy"``; ``iterations``, ``dps``, ``K_mp`` and ``residual_mp`` are None.

    Raises
    ------
    SolverError
        If scipy fails (e.g. no stabilising solution) or returns a non-finite matrix.
    """
    A, B, Q, R = _check(A, B, Q, R)
    t0 = time.perf_counter()
    try:
        K = sla.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f"scipy.linalg.solve_continuous_are failed: {exc}") from exc
    elapsed = time.perf_counter() - t0
    if not np.all(np.isfinite(K)):
        raise SolverError("scipy.linalg.solve_continuous_are returned non-finite entries")
    K = 0.5 * (K + K.T)
    residual = riccati_residual(A, B, Q, R, K, dps=residual_dps)
    return CareResult(K=K, residual=residual, method="scipy", solve_time=elapsed,
                      closed_loop_abscissa=_abscissa(A, B, R, K))


# --------------------------------------------------------------------------- mpmath
def _bass_gain(A, B) -> np.ndarray:
    """A stabilising state-feedback gain ``L`` (``A - B L`` Hurwitz) by Bass's method.

    With ``beta`` larger than ``-min Re eig(A)``, ``-(A + beta I)`` is Hurwitz, so
    ``(A + beta I) Z + Z (A + beta I)^T = 2 B B^T`` has ``Z > 0`` for a controllable pair;
    then ``(A - B B^T Z^-1) Z + Z (A - B B^T Z^-1)^T = -2 beta Z`` shows that
    ``L = B^T Z^-1`` places every closed-loop eigenvalue left of ``-beta``.  Works for
    eigenvalues on the imaginary axis (undamped oscillators, rigid-body modes), where the
    usual start ``K0 = 0`` is not stabilising.
    """
    eig = np.linalg.eigvals(A)
    beta = max(0.0, -float(eig.real.min())) + max(1.0, float(np.abs(eig).max()))
    Ab = A + beta * np.eye(A.shape[0])
    Z = sla.solve_continuous_lyapunov(Ab, 2.0 * B @ B.T)
    Z = 0.5 * (Z + Z.T)
    try:
        c = sla.cho_factor(Z)
    except np.linalg.LinAlgError as exc:
        raise SolverError("could not build a stabilising initial gain (Bass's method needs "
                          "(A, B) controllable); pass K0 with A - B R^-1 B^T K0 Hurwitz") from exc
    return sla.cho_solve(c, B).T


def _lyap_mp(ctx, F, C):
    """Solve ``F^T X + X F + C = 0`` at ``ctx`` precision (Bartels-Stewart, complex Schur).

    ``F = U T U^H`` with ``T`` upper triangular; ``Y = U^H X U`` solves
    ``T^H Y + Y T = -U^H C U``, entry by entry in row-major order.  Returns ``X`` (real,
    symmetrised) and the largest real part of the eigenvalues of ``F``.
    """
    n = F.rows
    U, T = ctx.schur(F)
    UH = U.transpose_conj()
    D = -(UH * C * U)
    Y = ctx.matrix(n, n)
    for i in range(n):
        ti = ctx.conj(T[i, i])
        for j in range(n):
            s = D[i, j]
            for k in range(i):
                s -= ctx.conj(T[k, i]) * Y[k, j]
            for k in range(j):
                s -= Y[i, k] * T[k, j]
            Y[i, j] = s / (ti + T[j, j])
    X = U * Y * UH
    Xr = ctx.matrix(n, n)
    for i in range(n):
        for j in range(n):
            Xr[i, j] = (ctx.re(X[i, j]) + ctx.re(X[j, i])) / 2
    abscissa = max(ctx.re(T[i, i]) for i in range(n))
    return Xr, abscissa


def care_mpmath(A, B, Q, R, dps: int = 50, K0=None, max_iter: int = 200) -> CareResult:
    """High-precision stabilising CARE solution by Newton-Kleinman iteration in mpmath.

    Parameters
    ----------
    A : array_like, shape (n, n)
    B : array_like, shape (n, m) or (n,)
    Q : array_like, shape (n, n), symmetric PSD
    R : array_like, shape (m, m) or scalar, symmetric PD
        The equation; the double data are converted to mpmath exactly, so the reference
        solves exactly the problem as stored in double.
    dps : int, default 50
        Decimal digits of the mpmath stage.
    K0 : array_like, shape (n, n), optional
        A matrix with ``A - B R^-1 B^T K0`` Hurwitz to start from.  By default a
        stabilising gain is built by Bass's method (needs ``(A, B)`` controllable), which
        keeps the reference independent of any other Riccati solver.
    max_iter : int, default 200
        Iteration limit of each stage.

    Returns
    -------
    CareResult
        ``K`` is ``K_mp`` rounded to the nearest doubles, ``residual`` the residual of that
        double matrix and ``residual_mp`` that of ``K_mp``, both evaluated at ``dps``
        digits; ``iterations`` counts both stages.

    Raises
    ------
    SolverError
        If an iterate's closed loop is not Hurwitz, no stabilising start can be built, or
        the iteration does not converge.

    Notes
    -----
    Newton-Kleinman (D. L. Kleinman, IEEE TAC 13(1), 1968): given ``L_k`` with
    ``F_k = A - B L_k`` Hurwitz, solve the Lyapunov equation
    ``F_k^T K_{k+1} + K_{k+1} F_k + Q + L_k^T R L_k = 0`` and set
    ``L_{k+1} = R^-1 B^T K_{k+1}``.  The iterates stay stabilising, decrease monotonically
    to the stabilising solution and converge quadratically near it.  The long first phase
    (from a far start the error roughly halves per step) runs in double with
    ``scipy.linalg.solve_continuous_lyapunov``; the quadratic phase runs at ``dps`` digits
    with a complex-Schur Bartels-Stewart Lyapunov solver (``mpmath.schur``), so the cost is
    ``O(n^3)`` mpmath operations per step.  It stops once the relative change of ``K``
    falls below ``10^-(dps-5)`` or stops decreasing at the rounding floor.
    """
    A, B, Q, R = _check(A, B, Q, R)
    n, m = B.shape
    if not isinstance(dps, int) or isinstance(dps, bool) or dps < 20:
        raise InputError("dps", "an integer >= 20", dps)
    t0 = time.perf_counter()
    # ---- stage 1: double precision
    if K0 is None:
        L = _bass_gain(A, B)
    else:
        K0 = np.asarray(K0, dtype=float)
        if K0.shape != (n, n) or not np.all(np.isfinite(K0)):
            raise InputError("K0", f"a finite ({n}, {n}) matrix", K0)
        L = np.linalg.solve(R, B.T @ K0)
    iterations = 0
    K = None
    prev = np.inf
    L_start = L
    L_prev = K_prev = None
    for _ in range(max_iter):
        F = A - B @ L
        if np.linalg.eigvals(F).real.max() >= 0:
            if K is None:
                raise SolverError("Newton-Kleinman (double stage): closed loop not Hurwitz; "
                                  "the start is not stabilising")
            # rounding in double broke the iteration (a lightly damped, ill-scaled mode):
            # continue in mpmath from the last stabilising iterate
            L = L_prev
            K = K_prev
            break
        Knew = sla.solve_continuous_lyapunov(F.T, -(Q + L.T @ R @ L))
        Knew = 0.5 * (Knew + Knew.T)
        iterations += 1
        change = np.inf if K is None else np.linalg.norm(Knew - K) / np.linalg.norm(Knew)
        L_prev, K_prev = L, K
        K = Knew
        L = np.linalg.solve(R, B.T @ K)
        if change < 1e-12 or (change < 1e-8 and change >= prev):
            break
        prev = change
    # ---- stage 2: mpmath
    ctx = mpmath.MPContext()
    ctx.dps = dps
    Am, Bm, Qm, Rm = (_mp_matrix(ctx, M) for M in (A, B, Q, R))
    Rinv = ctx.inverse(Rm)
    Lm = Rinv * Bm.T * _mp_matrix(ctx, K) if K is not None else _mp_matrix(ctx, L_start)
    Km = None
    tol = ctx.mpf(10) ** (-(dps - 5))
    prev = ctx.inf
    converged = False
    for _ in range(max_iter):
        F = Am - Bm * Lm
        Knew, abscissa = _lyap_mp(ctx, F, Qm + Lm.T * Rm * Lm)
        if abscissa >= 0:
            raise SolverError("Newton-Kleinman (mpmath stage): closed loop not Hurwitz")
        iterations += 1
        if Km is not None:
            change = ctx.mnorm(Knew - Km, "F") / ctx.mnorm(Knew, "F")
        else:
            change = ctx.inf
        Km = Knew
        Lm = Rinv * Bm.T * Km
        if change < tol or (change < ctx.mpf(10) ** (-(dps // 2)) and change >= prev / 4):
            converged = True
            break
        prev = change
    if not converged:
        raise SolverError(f"Newton-Kleinman (mpmath) did not converge in {max_iter} "
                          f"iterations (last relative change {float(change):.3e})")
    res, scale = _residual_mp(ctx, Am, Bm, Qm, Rm, Km)
    residual_mp = float(res / scale)
    Kd = np.array([[float(Km[i, j]) for j in range(n)] for i in range(n)])
    res_d, scale_d = _residual_mp(ctx, Am, Bm, Qm, Rm, _mp_matrix(ctx, Kd))
    elapsed = time.perf_counter() - t0
    return CareResult(K=Kd, residual=float(res_d / scale_d), method="newton-kleinman-mpmath",
                      solve_time=elapsed, iterations=iterations, dps=dps, K_mp=Km,
                      residual_mp=residual_mp, closed_loop_abscissa=_abscissa(A, B, R, Kd))
