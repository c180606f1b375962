"""Validation of user structural models: :func:`make_structure` checks ``M`` and ``K``
(report eq. 2.59) from any source and :func:`make_dof_map` a DOF map, returning a
:class:`~imsc_opt.structure.model.Structure` (:mod:`imsc_opt.structure.io` reads and
writes them as files).

Validation
----------
* shapes: ``M`` and ``K`` square, 2-D, non-empty, of equal shape; entries real and finite;
* symmetry: ``max |A - A^T| <= 1e-10 max |A|`` (:data:`SYMMETRY_RTOL`); a matrix within the
  tolerance is stored as its exact symmetric part ``(A + A^T)/2``;
* ``M`` positive definite and not numerically singular: ``lambda_min(M) > 1e-12 ||M||_inf``
  (:data:`MASS_RTOL`), i.e. ``M - 1e-12 ||M||_inf I`` is positive definite;
* ``K`` positive semi-definite up to round-off, rigid-body modes allowed: every generalized
  eigenvalue of ``K q = lambda M q`` is ``>= -1e-8 trace(K)/trace(M)``
  (:data:`STIFFNESS_RTOL`, the same threshold :func:`imsc_opt.modal.modal_analysis` uses
  by default to call an eigenvalue a rigid-body mode), i.e.
  ``K + 1e-8 trace(K)/trace(M) M`` is positive definite.

The definiteness tests never compute eigenvalues on success.  Up to :data:`DENSE_LIMIT`
DOF they are dense Cholesky factorizations.  Above it they are sparse ``L D L^T``
factorizations: SuperLU (:func:`scipy.sparse.linalg.splu`) in symmetric mode with diagonal
pivoting only (``diag_pivot_thresh=0``, fill-reducing ordering of ``A + A^T`` applied to
rows and columns alike), so that ``P A P^T = L U`` with ``U = D L^T``; by Sylvester's law
of inertia the matrix is positive definite exactly when every pivot ``U_kk`` is positive
(and no off-diagonal pivot was needed).  Diagonal pivoting is stable for positive definite
matrices, the only ones that pass.  A 10,000-DOF lattice validates in about 0.2 s.  Only
when a test fails is the smallest eigenvalue computed for the error message (dense
``eigh``, or bisection on the same inertia test, to 4 digits).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from imsc_opt.errors import InputError
from imsc_opt.structure.model import DOF_NAMES, DofMap, Structure

#: relative asymmetry ``max |A - A^T| / max |A|`` accepted as round-off
SYMMETRY_RTOL = 1e-10


#: ``M`` counts as singular when ``lambda_min(M) <= MASS_RTOL * ||M||_inf``
MASS_RTOL = 1e-12


#: ``K`` counts as indefinite when a generalized eigenvalue is below
#: ``-STIFFNESS_RTOL * trace(K) / trace(M)`` (modal_analysis's default ``rigid_tol``)
STIFFNESS_RTOL = 1e-8


#: largest model whose definiteness is tested with dense Cholesky factorizations
DENSE_LIMIT = 1000


_DOF_ARRAYS = ("dof_node", "dof_type", "node_ids", "coords", "grid")


# --------------------------------------------------------------------------- validation

def _as_matrix(name: str, A) -> sp.csr_matrix:
    """``A`` as a real float64 CSR matrix (copied), or an InputError naming ``name``."""
    if A is None:
        raise InputError(name, "a square matrix", None)
    if sp.issparse(A):
        if A.ndim != 2:
            raise InputError(name, "a square 2-D matrix", f"shape {A.shape}")
        if np.iscomplexobj(A.data):
            raise InputError(name, "a real matrix", f"complex entries ({A.dtype})")
        try:
            out = sp.csr_matrix(A, dtype=float, copy=True)
        except (TypeError, ValueError) as exc:
            raise InputError(name, "a numeric matrix", f"dtype {A.dtype}") from exc
    else:
        try:
            arr = np.asarray(A)
        except (TypeError, ValueError) as exc:  # ragged nested lists
            raise InputError(name, "a square numeric matrix", type(A).__name__) from exc
        if np.iscomplexobj(arr):
            raise InputError(name, "a real matrix", f"complex entries ({arr.dtype})")
        if arr.ndim != 2:
            raise InputError(name, "a square 2-D matrix", f"shape {arr.shape}")
        try:
            arr = arr.astype(float)
        except (TypeError, ValueError) as exc:
            raise InputError(name, "a numeric matrix", f"dtype {arr.dtype}") from exc
        out = sp.csr_matrix(arr)
    if out.shape[0] != out.shape[1] or out.shape[0] == 0:
        raise InputError(name, "a non-empty square matrix", f"shape {out.shape}")
    out.sum_duplicates()
    if not np.all(np.isfinite(out.data)):
        bad = int(np.count_nonzero(~np.isfinite(out.data)))
        raise InputError(name, "finite entries", f"{bad} NaN or infinite entries")
    return out


def _symmetrized(name: str, A: sp.csr_matrix) -> sp.csr_matrix:
    """Check ``A`` symmetric to :data:`SYMMETRY_RTOL`; return its exact symmetric part."""
    scale = float(abs(A).max()) if A.nnz else 0.0
    D = A - A.T
    asym = float(abs(D).max()) if D.nnz else 0.0
    if asym == 0.0:
        return A
    if asym > SYMMETRY_RTOL * scale:
        raise InputError(name, f"a symmetric matrix (max |A - A^T| <= {SYMMETRY_RTOL:g} "
                               "max |A|)",
                         f"max |{name} - {name}^T| / max |{name}| = {asym / scale:.3e}")
    out = sp.csr_matrix((A + A.T) * 0.5)
    out.sum_duplicates()
    return out


def _sparse_is_pd(A: sp.spmatrix) -> bool:
    """Positive definiteness of a symmetric sparse matrix by an ``L D L^T`` inertia count.

    SuperLU in symmetric mode with ``diag_pivot_thresh=0`` takes every pivot from the
    diagonal of the symmetrically permuted matrix, so ``U = D L^T`` and (Sylvester) the
    signs of ``diag(U)`` are the signs of the eigenvalues.  An off-diagonal pivot (a zero
    diagonal pivot) or an exactly singular factor means "not positive definite".
    """
    try:
        lu = spla.splu(sp.csc_matrix(A), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
    except RuntimeError:  # "Factor is exactly singular"
        return False
    if not np.array_equal(lu.perm_r, lu.perm_c):
        return False
    return bool(np.all(lu.U.diagonal() > 0))


def _is_pd(A: sp.spmatrix) -> bool:
    """Whether the symmetric matrix ``A`` is positive definite (dense or sparse test)."""
    if A.shape[0] <= DENSE_LIMIT:
        try:
            np.linalg.cholesky(A.toarray())
        except np.linalg.LinAlgError:
            return False
        return True
    return _sparse_is_pd(A)


def _smallest_eigenvalue(A: sp.spmatrix, B: sp.spmatrix | None, hi: float,
                         step: float) -> float:
    """Smallest eigenvalue of ``A x = lambda B x`` (``B`` SPD, identity when None).

    Only called after a definiteness test failed, to word the error message: ``hi`` is a
    shift known to satisfy ``lambda_min <= hi`` and ``step > 0`` the scale of the test.
    Dense ``eigh`` up to :data:`DENSE_LIMIT`.  Above, bisection on Sylvester inertia: a
    lower bound ``lo = hi - step 10^k`` with ``A - lo B`` positive definite is found, then
    ``[lo, hi]`` is halved (one sparse ``L D L^T`` factorization per step) until it is
    ``1e-4`` of ``|lambda|`` (or of ``step``) wide.  Unlike shift-invert Lanczos, this does
    not slow down when ``lambda_min`` sits in a cluster.  NaN when it cannot be computed.
    """
    n = A.shape[0]
    try:
        if n <= DENSE_LIMIT:
            lam = sla.eigh(A.toarray(), None if B is None else B.toarray(),
                           eigvals_only=True, subset_by_index=[0, 0])
            return float(lam[0])
    except (np.linalg.LinAlgError, ValueError):
        return math.nan
    Bm = sp.identity(n, format="csr") if B is None else B
    width = step
    for _ in range(60):
        lo = hi - width
        if _sparse_is_pd(A - lo * Bm):
            break
        width *= 10.0
    else:
        return math.nan
    for _ in range(80):
        if hi - lo <= 1e-4 * max(abs(lo), abs(hi), step):
            break
        mid = 0.5 * (lo + hi)
        if _sparse_is_pd(A - mid * Bm):
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _check_mass(M: sp.csr_matrix) -> None:
    norm = float(abs(M).sum(axis=1).max())
    shift = MASS_RTOL * norm
    if norm > 0 and _is_pd(M - shift * sp.identity(M.shape[0], format="csr")):
        return
    lam = _smallest_eigenvalue(M, None, shift, max(shift, 1e-300))
    what = (f"smallest eigenvalue {lam:.3e}" if math.isfinite(lam)
            else "a matrix that is not positive definite")
    if math.isfinite(lam) and lam >= -shift:  # zero within the tolerance
        what += f" <= {MASS_RTOL:g} ||M||_inf = {shift:.3e}: singular"
    raise InputError("M", "a symmetric positive definite mass matrix", what)


def _check_stiffness(K: sp.csr_matrix, M: sp.csr_matrix) -> None:
    if K.nnz == 0 or float(abs(K).max()) == 0.0:
        return  # K = 0: every mode rigid, trivially semi-definite
    trK = float(K.diagonal().sum())
    scale = max(trK, float(abs(K).max())) / float(M.diagonal().sum())
    shift = STIFFNESS_RTOL * scale
    if trK > 0 and _is_pd(K + shift * M):
        return
    lam = _smallest_eigenvalue(K, M, -shift, shift)
    what = (f"smallest eigenvalue of K q = lambda M q {lam:.3e} < -{shift:.3e}"
            if math.isfinite(lam) else "a matrix with a negative eigenvalue")
    raise InputError("K", f"a positive semi-definite stiffness matrix (rigid-body modes "
                          f"allowed; eigenvalues >= -{STIFFNESS_RTOL:g} trace(K)/trace(M))",
                     what)


def _int_vector(name: str, v, n: int | None = None) -> np.ndarray:
    arr = np.asarray(v)
    if arr.ndim == 2 and 1 in arr.shape:  # MATLAB row/column vectors
        arr = arr.ravel()
    if arr.ndim != 1 or (n is not None and arr.size != n):
        want = "a vector" + (f" of length {n}" if n is not None else "")
        raise InputError(name, want, f"shape {arr.shape}")
    if arr.dtype.kind not in "iuf" and arr.size:
        raise InputError(name, "whole numbers", f"dtype {arr.dtype}")
    if arr.dtype.kind == "f":
        if not np.all(np.isfinite(arr)) or not np.all(arr == np.round(arr)):
            raise InputError(name, "whole numbers", "non-integer values")
    return arr.astype(np.int64)


def _float_pairs(name: str, v, n: int) -> np.ndarray:
    arr = np.asarray(v)
    if arr.dtype.kind not in "iuf":
        raise InputError(name, "numbers", f"dtype {arr.dtype}")
    arr = arr.astype(float)
    if arr.shape != (n, 2):
        raise InputError(name, f"an array of shape (n_nodes, 2) = ({n}, 2)",
                         f"shape {arr.shape}")
    return arr


def make_dof_map(dof_node, dof_type, node_ids=None, coords=None, grid=None,
                 n_dof: int | None = None) -> DofMap:
    """Validated :class:`~imsc_opt.structure.model.DofMap` from plain arrays.

    Parameters
    ----------
    dof_node : array_like of int, shape (n_dof,)
        0-based index into ``node_ids`` of the node of each DOF.
    dof_type : array_like of int, shape (n_dof,)
        1 = ``w``, 2 = ``theta_x``, 3 = ``theta_y`` (Ch. IV).  Each (node, type) pair may
        occur once.
    node_ids : array_like of int, shape (n_nodes,), optional
        Distinct node numbers; default ``1..max(dof_node)+1``.
    coords : array_like, shape (n_nodes, 2), optional
        In-plane node coordinates ``(x, y)``; default NaN (no mirror symmetry detected).
    grid : array_like, shape (n_nodes, 2), optional
        Triple-index grid positions ``(i, j)``, NaN off the grid; default NaN.
    n_dof : int, optional
        Required number of DOF (the size of ``M``).

    Returns
    -------
    DofMap

    Raises
    ------
    InputError
        Naming ``dof_map.<array>`` and what was expected.
    """
    dn = _int_vector("dof_map.dof_node", dof_node, n_dof)
    dt = _int_vector("dof_map.dof_type", dof_type, dn.size)
    bad = ~np.isin(dt, list(DOF_NAMES))
    if np.any(bad):
        raise InputError("dof_map.dof_type", "DOF types 1 (w), 2 (theta_x) or 3 (theta_y)",
                         f"{dt[bad][0]} at DOF {int(np.flatnonzero(bad)[0])}")
    if node_ids is None:
        n_nodes = int(dn.max()) + 1 if dn.size else 0
        ids = np.arange(1, n_nodes + 1, dtype=np.int64)
    else:
        ids = _int_vector("dof_map.node_ids", node_ids)
        n_nodes = ids.size
        if np.unique(ids).size != n_nodes:
            raise InputError("dof_map.node_ids", "distinct node numbers", "repeated numbers")
    out = (dn < 0) | (dn >= n_nodes)
    if np.any(out):
        raise InputError("dof_map.dof_node", f"0-based node indexes from 0 to n_nodes - 1 = "
                                             f"{n_nodes - 1}",
                         f"{dn[out][0]} at DOF {int(np.flatnonzero(out)[0])}")
    pairs = dn * 4 + dt
    if np.unique(pairs).size != pairs.size:
        _, first = np.unique(pairs, return_index=True)
        dup = int(np.setdiff1d(np.arange(pairs.size), first)[0])
        raise InputError("dof_map", "each (node, DOF type) pair at most once",
                         f"node index {dn[dup]} type {dt[dup]} repeated at DOF {dup}")
    nan = np.full((n_nodes, 2), np.nan)
    xy = nan if coords is None else _float_pairs("dof_map.coords", coords, n_nodes)
    ij = nan.copy() if grid is None else _float_pairs("dof_map.grid", grid, n_nodes)
    return DofMap(node_ids=ids, coords=xy, grid=ij, dof_node=dn, dof_type=dt)


def make_structure(M, K, dof_map=None, name: str = "user model",
                   info: dict | None = None) -> Structure:
    """Validate a user's mass and stiffness matrices and wrap them in a Structure.

    Parameters
    ----------
    M, K : array_like or scipy.sparse matrix, shape (n_dof, n_dof)
        Mass (symmetric positive definite) and stiffness (symmetric positive
        semi-definite; rigid-body modes allowed) matrices of ``M q'' + K q = Q`` (2.59).
        Any units, as long as they are consistent (the lattice uses in, lbf, s).
    dof_map : DofMap or mapping, optional
        A :class:`~imsc_opt.structure.model.DofMap`, or a mapping with arrays
        ``dof_node``, ``dof_type`` and optionally ``node_ids``, ``coords``, ``grid`` (see
        :func:`make_dof_map`).
    name : str
        Short label.
    info : dict, optional
        Provenance, stored as given.

    Returns
    -------
    Structure
        With copied float64 CSR matrices; a matrix asymmetric only by round-off is stored
        as its exact symmetric part.

    Raises
    ------
    InputError
        Naming ``M``, ``K`` or ``dof_map...``: wrong shape, non-finite or complex entries,
        asymmetry beyond :data:`SYMMETRY_RTOL`, ``M`` not positive definite or singular,
        ``K`` indefinite, or a DOF map that does not fit (see the module docstring for the
        tolerances and the factorization-based tests).
    """
    Ms = _as_matrix("M", M)
    Ks = _as_matrix("K", K)
    if Ms.shape != Ks.shape:
        raise InputError("K", f"the shape of M {Ms.shape}", f"shape {Ks.shape}")
    Ms = _symmetrized("M", Ms)
    Ks = _symmetrized("K", Ks)
    _check_mass(Ms)
    _check_stiffness(Ks, Ms)
    n = Ms.shape[0]
    if dof_map is None:
        dm = None
    elif isinstance(dof_map, DofMap):
        dm = make_dof_map(dof_map.dof_node, dof_map.dof_type, dof_map.node_ids,
                          dof_map.coords, dof_map.grid, n_dof=n)
    elif isinstance(dof_map, Mapping):
        if "dof_node" not in dof_map or "dof_type" not in dof_map:
            raise InputError("dof_map", "arrays 'dof_node' and 'dof_type'",
                             f"keys {sorted(dof_map)}")
        dm = make_dof_map(**{k: dof_map.get(k) for k in _DOF_ARRAYS}, n_dof=n)
    else:
        raise InputError("dof_map", "a DofMap, a mapping of DOF-map arrays, or None",
                         type(dof_map).__name__)
    if not isinstance(name, str):
        raise InputError("name", "a string", name)
    return Structure(M=Ms, K=Ks, dof_map=dm, name=name, info=dict(info or {}))
