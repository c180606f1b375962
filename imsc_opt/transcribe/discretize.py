"""Exact zero-order-hold discretisation and exact step costs (Van Loan's method).

For ``x' = A x + B u`` with ``u`` held constant over a step of length ``h``,

    x(t_k + h) = Ad x_k + Bd u_k,    [[Ad, Bd], [0, I]] = expm([[A, B], [0, 0]] h),

with no truncation error (the matrix exponential is evaluated to double precision by
scipy's scaling-and-squaring Pade method).  The running cost of an LQ problem over the
same step is a quadratic form in ``z_k = [x_k; u_k]``:

    int_0^h x(t)^T Q x(t) + u_k^T R u_k dt = z_k^T W z_k,
    W = int_0^h expm(F^T t) blkdiag(Q, R) expm(F t) dt,    F = [[A, B], [0, 0]],

computed by Van Loan's block exponential (C. F. Van Loan, "Computing integrals involving
the matrix exponential", IEEE TAC 23(3), 1978): with
``E = expm([[-F^T, Qbar], [0, F]] tau)``, ``W(tau) = E22^T E12``.  Where ``||F h||`` is
large the blocks ``expm(-F^T tau)`` and ``expm(F tau)`` differ in size by many orders of
magnitude and their product loses digits, so the step is split into ``2^s`` substeps of
norm at most 1/2 and put back together by the doubling identity

    W(2 tau) = W(tau) + Phi(tau)^T W(tau) Phi(tau),    Phi(2 tau) = Phi(tau)^2,

in which every term is positive semidefinite (no cancellation).

The functions here are cached per ``(A, B, h)`` (and ``Q, R``), return fresh copies, and
accept a 1-D array of steps (non-uniform grids) as well as a scalar ``h``.
"""

from __future__ import annotations

from functools import lru_cache
from numbers import Integral, Real

import numpy as np
import scipy.linalg as sla

from imsc_opt.errors import InputError

__all__ = ["zoh", "zoh_cost", "zoh_states"]

#: substep norm target of the Van Loan evaluation (see module docstring)
_VAN_LOAN_NORM = 0.5


# --------------------------------------------------------------------------- validation
def _matrix(name: str, value, shape: tuple | None = None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError(name, "a real numeric array", value) from exc
    if shape is not None and arr.ndim == 0 and shape[0] == shape[1]:
        arr = float(arr) * np.eye(shape[0])
    if arr.ndim != 2:
        raise InputError(name, "a 2-D array", f"array of shape {arr.shape}")
    if shape is not None and arr.shape != shape:
        raise InputError(name, f"shape {shape}", f"shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError(name, "finite entries", "an array with nan or inf")
    return arr


def check_system(A, B) -> tuple[np.ndarray, np.ndarray]:
    """Validate a state-space pair and return it as float arrays.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m) or (n,)
        Input matrix; a 1-D array is one input column.

    Returns
    -------
    A, B : ndarray
        ``A`` of shape (n, n) and ``B`` of shape (n, m), float64.

    Raises
    ------
    InputError
        If a shape is wrong or an entry is not finite.
    """
    A = _matrix("A", A)
    if A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise InputError("A", "a non-empty square matrix", f"shape {A.shape}")
    n = A.shape[0]
    try:
        Barr = np.asarray(B, dtype=float)
    except (TypeError, ValueError) as exc:
        raise InputError("B", "a real numeric array", B) from exc
    B = _matrix("B", Barr.reshape(-1, 1) if Barr.ndim == 1 else Barr)
    if B.shape[0] != n or B.shape[1] == 0:
        raise InputError("B", f"shape ({n}, m) with m >= 1 to match A", f"shape {B.shape}")
    return A, B


def check_weights(Q, R, n: int, m: int, *, name_q: str = "Q",
                  name_r: str = "R") -> tuple[np.ndarray, np.ndarray]:
    """Validate LQ weights: ``Q`` symmetric PSD (n x n), ``R`` symmetric PD (m x m).

    A scalar ``R`` (or ``Q``) means that multiple of the identity.  Asymmetry up to
    ``1e-12`` relative is accepted and removed by symmetrising.

    Returns
    -------
    Q, R : ndarray
        Symmetrised float64 weights.

    Raises
    ------
    InputError
        On a wrong shape, asymmetry, an indefinite ``Q`` or a ``R`` that is not positive
        definite.
    """
    Q = _matrix(name_q, Q, (n, n))
    R = _matrix(name_r, R, (m, m))
    for name, W in ((name_q, Q), (name_r, R)):
        scale = max(np.abs(W).max(), np.finfo(float).tiny)
        if np.abs(W - W.T).max() > 1e-12 * scale:
            raise InputError(name, "a symmetric matrix", W)
    Q = 0.5 * (Q + Q.T)
    R = 0.5 * (R + R.T)
    q_eig = np.linalg.eigvalsh(Q)
    if q_eig.min() < -1e-12 * max(np.abs(q_eig).max(), 1e-300):
        raise InputError(name_q, "a positive semidefinite matrix",
                         f"smallest eigenvalue {q_eig.min():.3e}")
    r_eig = np.linalg.eigvalsh(R)
    if r_eig.min() <= 1e-14 * max(np.abs(r_eig).max(), 1e-300):
        raise InputError(name_r, "a positive definite matrix",
                         f"smallest eigenvalue {r_eig.min():.3e}")
    return Q, R


def _steps(h) -> tuple[np.ndarray, bool]:
    """Return the step(s) as a 1-D float array and whether a scalar was given."""
    if isinstance(h, (Real, Integral)) and not isinstance(h, bool):
        arr, scalar = np.array([float(h)]), True
    else:
        arr = np.asarray(h, dtype=float)
        scalar = arr.ndim == 0
        arr = arr.reshape(-1)
    if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise InputError("h", "a positive finite step (or a 1-D array of them)", h)
    return arr, scalar


def _key(*arrays: np.ndarray) -> tuple:
    return tuple((a.shape, np.ascontiguousarray(a).tobytes()) for a in arrays)


def _unkey(item: tuple) -> np.ndarray:
    shape, raw = item
    return np.frombuffer(raw, dtype=float).reshape(shape)


# --------------------------------------------------------------------------- ZOH maps
def _decoupled(A: np.ndarray) -> list[np.ndarray] | None:
    """The state indices of the uncoupled diagonal blocks of ``A`` (connected components
    of its sparsity pattern), or None when ``A`` has fewer than 2 or a block of more
    than half the state (no gain)."""
    from scipy.sparse.csgraph import connected_components

    n = A.shape[0]
    if n < 4:
        return None
    k, label = connected_components((A != 0) | (A.T != 0), directed=False)
    if k < 2:
        return None
    blocks = [np.flatnonzero(label == c) for c in range(k)]
    return blocks if max(b.size for b in blocks) <= n // 2 else None


#: Pade (13, 13) coefficients and the scaling threshold theta_13 of Higham's
#: scaling-and-squaring method (N. J. Higham, SIAM J. Matrix Anal. Appl. 26(4), 2005),
#: the one scipy.linalg.expm uses for larger norms.
_PADE13 = (64764752532480000., 32382376266240000., 7771770303897600., 1187353796428800.,
           129060195264000., 10559470521600., 670442572800., 33522128640., 1323241920.,
           40840800., 960960., 16380., 182., 1.)
_THETA13 = 5.371920351148152


def _expm_batch(X: np.ndarray) -> np.ndarray:
    """``expm`` of a stack of small matrices at once (Pade 13 with scaling and squaring,
    vectorised over the stack; scipy's expm loops over a stack in Python, which for
    thousands of 4x4 blocks costs more than one exponential of the full system)."""
    shape = X.shape
    k = shape[-1]
    X = X.reshape(-1, k, k).copy()
    # Osborne balancing, vectorised: X' = D^-1 X D lowers the norm of an oscillator block
    # from w^2 h to w h (fewer squarings, each of which amplifies rounding)
    d = np.ones((X.shape[0], k))
    off = 1.0 - np.eye(k)
    for _sweep in range(4):
        for i in range(k):
            c = np.abs(X[:, :, i] * off[i]).sum(axis=1)
            r = np.abs(X[:, i, :] * off[i]).sum(axis=1)
            ok = (c > 0) & (r > 0)
            f = np.where(ok, np.sqrt(np.where(ok, r, 1.0) / np.where(ok, c, 1.0)), 1.0)
            f = 2.0 ** np.round(np.log2(f))                    # exact scalings
            X[:, :, i] *= f[:, None]
            X[:, i, :] /= f[:, None]
            d[:, i] *= f
    norm = np.abs(X).sum(axis=1).max(axis=1)                  # 1-norm per matrix
    s = np.maximum(0, np.ceil(np.log2(np.maximum(norm, 1e-300) / _THETA13))).astype(int)
    Xs = X / (2.0 ** s)[:, None, None]
    b = _PADE13
    eye = np.broadcast_to(np.eye(k), Xs.shape)
    X2 = Xs @ Xs
    X4 = X2 @ X2
    X6 = X4 @ X2
    U = Xs @ (X6 @ (b[13] * X6 + b[11] * X4 + b[9] * X2)
              + b[7] * X6 + b[5] * X4 + b[3] * X2 + b[1] * eye)
    V = X6 @ (b[12] * X6 + b[10] * X4 + b[8] * X2) + b[6] * X6 + b[4] * X4 + b[2] * X2 \
        + b[0] * eye
    R = np.linalg.solve(V - U, V + U)
    for j in range(int(s.max(initial=0))):
        sq = s > j
        R[sq] = R[sq] @ R[sq]
    R = d[:, :, None] * R / d[:, None, :]                     # expm(X) = D expm(X') D^-1
    return R.reshape(shape)


def _zoh_blocks(A, B, h, blocks) -> tuple[np.ndarray, np.ndarray]:
    """:func:`zoh` block by block of a block-diagonal ``A`` (modal models: 2x2 blocks):
    per block ``expm([[A_bb, I], [0, 0]] h) = [[expm(A_bb h), S_bb(h)], [0, I]]`` (the same
    Van Loan exponential on ``2 k x 2 k`` matrices instead of ``(n + m)^2``), then
    ``Bd = blkdiag(S_bb) B``."""
    n, m = B.shape
    N = h.size
    Ad = np.zeros((N, n, n))
    S = np.zeros((N, n, n))
    for size in sorted({b.size for b in blocks}):
        group = [b for b in blocks if b.size == size]
        F = np.zeros((len(group), 2 * size, 2 * size))
        for g, b in enumerate(group):
            F[g, :size, :size] = A[np.ix_(b, b)]
            F[g, :size, size:] = np.eye(size)
        E = _expm_batch(h[:, None, None, None] * F[None])       # (N, groups, 2k, 2k)
        for g, b in enumerate(group):
            Ad[np.ix_(np.arange(N), b, b)] = E[:, g, :size, :size]
            S[np.ix_(np.arange(N), b, b)] = E[:, g, :size, size:]
    Bd = S @ B
    Ad.setflags(write=False)
    Bd.setflags(write=False)
    return Ad, Bd


@lru_cache(maxsize=256)
def _zoh_cached(kA: tuple, kB: tuple, kh: tuple) -> tuple[np.ndarray, np.ndarray]:
    A, B, h = _unkey(kA), _unkey(kB), _unkey(kh)
    n, m = B.shape
    blocks = _decoupled(A)
    if blocks is not None:
        return _zoh_blocks(A, B, h, blocks)
    F = np.zeros((n + m, n + m))
    F[:n, :n] = A
    F[:n, n:] = B
    E = sla.expm(h[:, None, None] * F[None, :, :])
    Ad, Bd = E[:, :n, :n].copy(), E[:, :n, n:].copy()
    Ad.setflags(write=False)
    Bd.setflags(write=False)
    return Ad, Bd


def zoh(A, B, h) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of ``x' = A x + B u``.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m) or (n,)
        Input matrix.
    h : float or array_like of float, shape (N,)
        Step length(s) (s), positive.  An array gives one map per step (non-uniform grid).

    Returns
    -------
    Ad : ndarray, shape (n, n), or (N, n, n) for an array ``h``
        ``expm(A h)``.
    Bd : ndarray, shape (n, m), or (N, n, m) for an array ``h``
        ``int_0^h expm(A s) ds B``, so that ``x_{k+1} = Ad x_k + Bd u_k`` exactly when
        ``u`` is constant over the step.

    Notes
    -----
    Both maps come from one exponential of the augmented matrix ``[[A, B], [0, 0]] h``
    (no inversion of ``A``, so singular ``A``, e.g. rigid-body modes, is fine).  Results
    are cached per ``(A, B, h)``; the returned arrays are fresh copies.
    """
    A, B = check_system(A, B)
    hs, scalar = _steps(h)
    Ad, Bd = _zoh_cached(*_key(A, B, hs))
    if scalar:
        return Ad[0].copy(), Bd[0].copy()
    return Ad.copy(), Bd.copy()


# --------------------------------------------------------------------------- step cost
def _van_loan(F: np.ndarray, Qbar: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(Phi(tau), W(tau))`` by one Van Loan exponential (``||F tau||`` small)."""
    p = F.shape[0]
    C = np.zeros((2 * p, 2 * p))
    C[:p, :p] = -F.T
    C[:p, p:] = Qbar
    C[p:, p:] = F
    E = sla.expm(C * tau)
    Phi = E[p:, p:]
    W = Phi.T @ E[:p, p:]
    return Phi, 0.5 * (W + W.T)


@lru_cache(maxsize=256)
def _zoh_cost_cached(kA: tuple, kB: tuple, kQ: tuple, kR: tuple, kh: tuple) -> np.ndarray:
    A, B, Q, R, hs = (_unkey(k) for k in (kA, kB, kQ, kR, kh))
    n, m = B.shape
    p = n + m
    F = np.zeros((p, p))
    F[:n, :n] = A
    F[:n, n:] = B
    Qbar = np.zeros((p, p))
    Qbar[:n, :n] = Q
    Qbar[n:, n:] = R
    norm_f = np.linalg.norm(F, 1)
    out = np.empty((hs.size, p, p))
    for i, h in enumerate(hs):
        s = 0
        if norm_f * h > _VAN_LOAN_NORM:
            s = int(np.ceil(np.log2(norm_f * h / _VAN_LOAN_NORM)))
        Phi, W = _van_loan(F, Qbar, h / 2.0**s)
        for _ in range(s):
            W = W + Phi.T @ W @ Phi
            Phi = Phi @ Phi
        out[i] = 0.5 * (W + W.T)
    out.setflags(write=False)
    return out


def zoh_cost(A, B, Q, R, h) -> np.ndarray:
    """Exact weight of the LQ running cost over one zero-order-hold step.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, m) or (n,)
        Input matrix.
    Q : array_like, shape (n, n)
        State weight, symmetric positive semidefinite.
    R : array_like, shape (m, m) or scalar
        Input weight, symmetric positive definite (a scalar means ``R I``).
    h : float or array_like of float, shape (N,)
        Step length(s) (s), positive.

    Returns
    -------
    W : ndarray, shape (n + m, n + m), or (N, n + m, n + m) for an array ``h``
        Symmetric positive semidefinite matrix with
        ``int_0^h x(t)^T Q x(t) + u^T R u dt = [x_k; u_k]^T W [x_k; u_k]`` for
        ``x(0) = x_k`` and ``u = u_k`` held constant.  ``W[n:, n:] = h R + (...)``, so
        the input block is positive definite.

    Notes
    -----
    Van Loan's block exponential on substeps of norm at most 1/2, recombined by the
    doubling identity (module docstring), so a stiff or long step keeps its accuracy.
    Cached per ``(A, B, Q, R, h)``; the returned array is a fresh copy.
    """
    A, B = check_system(A, B)
    n, m = B.shape
    Q, R = check_weights(Q, R, n, m)
    hs, scalar = _steps(h)
    W = _zoh_cost_cached(*_key(A, B, Q, R, hs))
    return W[0].copy() if scalar else W.copy()


# --------------------------------------------------------------------------- trajectories
def zoh_states(Ad, Bd, x0, u) -> np.ndarray:
    """States of the exact ZOH recursion ``x_{k+1} = Ad x_k + Bd u_k`` at the grid points.

    Evaluated as a prefix scan (Hillis-Steele): with ``v_0 = x0``, ``v_{k+1} = Bd u_k``,
    ``x_k = sum_{j <= k} Ad^(k-j) v_j`` is accumulated by ``x[k] += Ad^s x[k-s]`` for
    ``s = 1, 2, 4, ...`` -- ``log2 K`` vectorised passes (in row blocks,
    :mod:`~imsc_opt.transcribe.blocked`) instead of ``K`` Python steps, each term a
    product of powers of ``Ad`` (round-off of the recursion's order).

    Parameters
    ----------
    Ad, Bd : array_like, shapes (n, n), (n, m)
        One step's maps (:func:`zoh`).
    x0 : array_like, shape (n,)
    u : array_like, shape (K, m)
        Control on each step.

    Returns
    -------
    ndarray, shape (K+1, n)
    """
    Ad, Bd = np.asarray(Ad, dtype=float), np.asarray(Bd, dtype=float)
    u = np.asarray(u, dtype=float).reshape(-1, Bd.shape[1])
    from imsc_opt.transcribe.blocked import BLOCK_ROWS, matmul_rows

    x = np.empty((u.shape[0] + 1, Ad.shape[0]))
    x[0] = np.asarray(x0, dtype=float)
    matmul_rows(u, Bd.T, out=x[1:])
    P, s = Ad.copy(), 1
    tmp = np.empty((BLOCK_ROWS, Ad.shape[0]))
    while s < x.shape[0]:
        # x[k] += P x[k-s] for k >= s, in row blocks from the end, so every block reads
        # rows not yet updated in this pass
        for b in range(x.shape[0], s, -BLOCK_ROWS):
            a = max(s, b - BLOCK_ROWS)
            t = np.matmul(x[a - s:b - s], P.T, out=tmp[:b - a])
            x[a:b] += t
        P, s = P @ P, 2 * s
    return x
