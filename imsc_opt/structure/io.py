"""User structural models: validation, and loading/saving ``M``, ``K`` and a DOF map.

A model is the pair of matrices of ``M q'' + K q = Q`` (report eq. 2.59) plus, optionally, a
DOF map saying which node and which DOF type (1 = ``w``, 2 = ``theta_x``, 3 = ``theta_y``,
Ch. IV) each row belongs to.  :func:`make_structure` validates matrices from any source and
returns a :class:`~imsc_opt.structure.model.Structure`; :func:`load_model` reads one from a
file, :func:`save_model` writes one.

File formats
------------
``.npz`` (NumPy archive)
    Read with ``np.load(path, allow_pickle=False)``: a pickled archive can run code on
    load, so object arrays are refused.  ``M``, ``K``: each either a dense 2-D array
    under that name, or CSR components
    ``M_data``, ``M_indices``, ``M_indptr``, ``M_shape`` (likewise ``K_*``), as written by
    :func:`save_model`.  Optional DOF map arrays ``dof_node``, ``dof_type`` (both or
    neither; length ``n_dof``), ``node_ids``, ``coords`` (``n_nodes x 2``), ``grid``
    (``n_nodes x 2``); optional ``name`` (a 0-d string array) and ``info_json`` (a 0-d
    string array holding a JSON object).  Other arrays are ignored.
``.mat`` (MATLAB v4/v5/v7, read with :func:`scipy.io.loadmat`; v7.3/HDF5 is not read)
    Variables ``M``, ``K`` (dense or MATLAB sparse) and optionally the same DOF-map
    variables and ``name`` as the ``.npz`` layout.  Row or column vectors are accepted.
``.mtx`` (MatrixMarket, :func:`scipy.io.mmread`; one matrix per file)
    A pair ``<stem>_M.mtx`` and ``<stem>_K.mtx`` side by side; either file of the pair may be
    given.  The optional DOF map is ``<stem>_dofs.csv``: a header row, then one row per DOF
    in DOF order with columns ``node`` (the node's number) and ``type`` (1, 2 or 3), and
    optionally ``x``, ``y`` (node coordinates, repeated on every row of the node) and
    ``i``, ``j`` (triple-index grid position, empty when off the grid).  ``node_ids`` are
    the distinct node numbers, ascending; nodes without DOFs are not represented.

In every format ``dof_node`` is a **0-based index into** ``node_ids`` (as in
:class:`~imsc_opt.structure.model.DofMap`), not a node number; the CSV of the ``.mtx``
layout uses node numbers.  When only ``dof_node`` and ``dof_type`` are given, ``node_ids``
become ``1..n_nodes`` with ``n_nodes = max(dof_node) + 1`` and ``coords`` and ``grid`` are
NaN (so no mirror symmetry is detected, and modes are classified "?").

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

import csv
import json
import math
import zipfile
from collections.abc import Mapping
from dataclasses import asdict, is_dataclass
from pathlib import Path
from struct import error as struct_error
from zlib import error as zlib_error

import numpy as np
import scipy.io as sio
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

FORMATS = (".npz", ".mat", ".mtx")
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


# --------------------------------------------------------------------------- loading

def _reraise_in(source: str, exc: InputError) -> InputError:
    """The same error with the file (or file: variable) prefixed to its name."""
    return InputError(f"{source}: {exc.name}", exc.expected, exc.got)


def _info_from_json(text: str) -> dict:
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        return {}
    return data if isinstance(data, dict) else {}


#: what a third-party reader of a corrupt file may raise (MemoryError is not caught: the
#: sizes are checked against the resource budget before reading, :func:`_check_budget`)
_READ_ERRORS = (OSError, EOFError, ValueError, TypeError, IndexError, KeyError,
                AttributeError, OverflowError, AssertionError, RuntimeError,
                NotImplementedError, struct_error, zlib_error, zipfile.BadZipFile,
                zipfile.LargeZipFile)


def _check_budget(path: Path, n_bytes: float, what: str) -> None:
    from imsc_opt.budget import check_size

    check_size(str(path), n_bytes, what)


def _npz_member_bytes(npz) -> float:
    """Bytes of the arrays of an open archive, from their ``.npy`` headers (not loaded)."""
    total = 0.0
    for info in npz.zip.infolist():
        with npz.zip.open(info) as fh:
            version = np.lib.format.read_magic(fh)
            read = (np.lib.format.read_array_header_1_0 if version == (1, 0)
                    else np.lib.format.read_array_header_2_0)
            shape, _fortran, dtype = read(fh)
        total += float(math.prod(shape)) * dtype.itemsize
    return total


def _npz_arrays(path: Path) -> dict:
    try:
        with open(path, "rb") as fh:
            magic = fh.read(6)
    except OSError as exc:
        raise InputError(str(path), "a readable model file", exc.strerror or str(exc)) \
            from exc
    if magic.startswith(b"\x80"):
        raise InputError(str(path), "a .npz archive of numeric arrays (pickled data is "
                                    "refused: unpickling can run code)", "a pickle")
    if not magic.startswith((b"PK", b"\x93NUMPY")):
        raise InputError(str(path), "a .npz archive (np.savez)", f"file starting {magic!r}")
    try:
        npz = np.load(path, allow_pickle=False)
    except ValueError as exc:
        raise InputError(str(path), "a .npz archive of numeric arrays (pickled data is "
                                    "refused: unpickling can run code)", "pickled data") from exc
    except _READ_ERRORS as exc:
        raise InputError(str(path), "a readable .npz archive (np.savez)", str(exc)) from exc
    if not isinstance(npz, np.lib.npyio.NpzFile):
        raise InputError(str(path), "a .npz archive (np.savez), not a single .npy array",
                         "a .npy array")
    out = {}
    with npz:
        try:
            n_bytes = _npz_member_bytes(npz)
        except _READ_ERRORS as exc:
            raise InputError(str(path), "a readable .npz archive (np.savez)", str(exc)) \
                from exc
        _check_budget(path, n_bytes, "its arrays")
        for key in npz.files:
            try:
                out[key] = npz[key]
            except ValueError as exc:  # object arrays need pickle
                if "allow_pickle" not in str(exc):
                    raise InputError(f"{path}: array {key!r}", "a readable array",
                                     str(exc)) from exc
                raise InputError(f"{path}: array {key!r}", "a numeric array (object arrays "
                                 "are refused: unpickling can run code)",
                                 "an object array") from exc
            except _READ_ERRORS as exc:
                raise InputError(f"{path}: array {key!r}", "a readable array",
                                 str(exc)) from exc
    return out


def _csr_from_parts(data, indices, indptr, shape) -> sp.csr_matrix:
    """A CSR matrix from its components, validated **before** scipy sees them.

    scipy trusts ``indices`` and ``indptr`` (out-of-range column indices read and write
    out of bounds: a crash or garbage), so the structure is checked first: a shape of
    two non-negative integers, integer ``indices`` in ``[0, n_cols)``, an integer
    ``indptr`` of length ``n_rows + 1`` from 0, non-decreasing, ending at ``len(data)``.
    Raises ValueError naming the first violation.
    """
    shp = np.asarray(shape).ravel()
    if shp.size != 2 or not np.issubdtype(shp.dtype, np.integer) or np.any(shp < 0):
        raise ValueError(f"shape must be two non-negative integers, got {shp.tolist()}")
    n_rows, n_cols = int(shp[0]), int(shp[1])
    data = np.asarray(data)
    ind = np.asarray(indices)
    ptr = np.asarray(indptr)
    if data.ndim != 1 or ind.ndim != 1 or ptr.ndim != 1:
        raise ValueError("data, indices and indptr must be one-dimensional")
    if not (np.issubdtype(ind.dtype, np.integer) and np.issubdtype(ptr.dtype, np.integer)):
        raise ValueError("indices and indptr must be integer arrays")
    if ind.size != data.size:
        raise ValueError(f"{ind.size} indices for {data.size} values")
    if ptr.size != n_rows + 1 or ptr[0] != 0 or ptr[-1] != data.size \
            or np.any(np.diff(ptr) < 0):
        raise ValueError(f"indptr must run from 0 to {data.size} without decreasing, with "
                         f"{n_rows + 1} entries")
    if ind.size and (ind.min() < 0 or ind.max() >= n_cols):
        raise ValueError(f"column indices must lie in [0, {n_cols}), got "
                         f"[{int(ind.min())}, {int(ind.max())}]")
    return sp.csr_matrix((data, ind, ptr), shape=(n_rows, n_cols))


def _matrix_from_arrays(path: Path, arrays: dict, key: str, what: str):
    if key in arrays:
        return arrays[key]
    parts = [f"{key}_{p}" for p in ("data", "indices", "indptr", "shape")]
    if parts[0] in arrays:
        missing = [p for p in parts if p not in arrays]
        if missing:
            raise InputError(f"{path}: array {missing[0]!r}",
                             f"all CSR arrays {', '.join(parts)} for {key}", "missing")
        try:
            return _csr_from_parts(arrays[parts[0]], arrays[parts[1]], arrays[parts[2]],
                                   arrays[parts[3]])
        except (ValueError, TypeError, OverflowError) as exc:
            raise InputError(f"{path}: arrays {key}_*", "consistent CSR components "
                             "(data, indices, indptr, shape)", str(exc)) from exc
    hint = ""
    if {"data", "indices", "indptr", "format", "shape"} <= set(arrays):
        hint = " (this file holds one matrix written by scipy.sparse.save_npz)"
    raise InputError(f"{path}: array {key!r}",
                     f"the {what} matrix as a dense array {key!r} or CSR arrays "
                     f"{', '.join(parts)}{hint}", f"arrays {sorted(arrays)}")


def _dof_map_from_arrays(source: str, arrays: dict, label: str) -> dict | None:
    given = [k for k in _DOF_ARRAYS if k in arrays]
    if not given:
        return None
    for k in ("dof_node", "dof_type"):
        if k not in arrays:
            raise InputError(f"{source}: {label} {k!r}",
                             "both 'dof_node' and 'dof_type' for a DOF map",
                             f"only {', '.join(given)}")
    return {k: arrays.get(k) for k in _DOF_ARRAYS}


def _text(value) -> str | None:
    arr = np.asarray(value)
    if arr.dtype.kind in "US" and arr.size == 1:
        v = arr.ravel()[0]
        return v.decode() if isinstance(v, bytes) else str(v)
    return None


def _load_npz(path: Path) -> tuple:
    arrays = _npz_arrays(path)
    M = _matrix_from_arrays(path, arrays, "M", "mass")
    K = _matrix_from_arrays(path, arrays, "K", "stiffness")
    dm = _dof_map_from_arrays(str(path), arrays, "array")
    info = _info_from_json(_text(arrays["info_json"]) or "") if "info_json" in arrays else {}
    name = _text(arrays["name"]) if "name" in arrays else None
    return M, K, dm, name, info


def _load_mat(path: Path) -> tuple:
    try:
        listing = sio.whosmat(path)
        _check_budget(path, sum(8.0 * math.prod(shape) for _n, shape, cls in listing
                                if cls != "sparse"), "its dense variables")
        data = sio.loadmat(path, squeeze_me=False, struct_as_record=True)
    except InputError:
        raise
    except NotImplementedError as exc:  # v7.3 = HDF5
        raise InputError(str(path), "a MATLAB v4/v5/v7 .mat file (v7.3/HDF5 files are not "
                                    "read: save with -v7)", "a v7.3 file") from exc
    except (sio.matlab.MatReadError, *_READ_ERRORS) as exc:
        raise InputError(str(path), "a readable MATLAB .mat file",
                         str(exc) or type(exc).__name__) from exc
    variables = sorted(k for k in data if not k.startswith("__"))
    mats = []
    for key, what in (("M", "mass"), ("K", "stiffness")):
        if key not in data:
            raise InputError(f"{path}: variable {key!r}", f"a MATLAB variable {key!r} with "
                             f"the {what} matrix (dense or sparse)", f"variables {variables}")
        mats.append(data[key])
    dm = _dof_map_from_arrays(str(path), data, "variable")
    name = _text(data["name"]) if "name" in data else None
    return mats[0], mats[1], dm, name, {}


def _mtx_pair(path: Path) -> tuple[Path, Path, str]:
    stem = path.name[: -len(path.suffix)]
    tag = stem[-2:]
    if tag not in ("_M", "_K", "_m", "_k"):
        raise InputError(str(path), "a MatrixMarket file named <stem>_M.mtx or <stem>_K.mtx "
                                    "(one matrix per file; the pair is found by name)",
                         path.name)
    base = stem[:-2]
    m_tag, k_tag = ("_M", "_K") if tag.isupper() else ("_m", "_k")
    m_path = path.with_name(base + m_tag + path.suffix)
    k_path = path.with_name(base + k_tag + path.suffix)
    return m_path, k_path, base


def _read_mtx(path: Path, what: str):
    if not path.exists():
        raise InputError(str(path), f"the {what} matrix file of the MatrixMarket pair "
                                    "<stem>_M.mtx, <stem>_K.mtx", "no such file")
    try:
        rows, cols, entries, fmt, _field, symmetry = sio.mminfo(path)
        n = float(entries) * (24 if fmt == "coordinate" else 8)
        _check_budget(path, n * (2 if symmetry != "general" else 1),
                      f"a {rows} x {cols} matrix with {entries} entries")
        return sio.mmread(path)
    except InputError:
        raise
    except _READ_ERRORS as exc:
        raise InputError(str(path), "a readable MatrixMarket matrix",
                         str(exc) or type(exc).__name__) from exc


def _parse_float(text: str) -> float:
    text = (text or "").strip()
    return float(text) if text else math.nan


def read_dofs_csv(path: str | Path) -> DofMap:
    """Read the DOF-map CSV of the ``.mtx`` layout (see the module docstring).

    Parameters
    ----------
    path : str or Path
        CSV with header ``node,type[,x,y][,i,j]`` and one row per DOF, in DOF order.

    Returns
    -------
    DofMap
        ``node_ids`` = distinct node numbers ascending; ``coords``/``grid`` NaN when the
        columns are absent or empty.
    """
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            fields = [f.strip() for f in (reader.fieldnames or [])]
            rows = [{(k or "").strip(): v for k, v in row.items()} for row in reader]
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise InputError(str(path), "a readable CSV DOF map", str(exc)) from exc
    for col in ("node", "type"):
        if col not in fields:
            raise InputError(f"{path}: column {col!r}", "a header row with columns node, type "
                             "(optionally x, y, i, j)", f"columns {fields}")
    if not rows:
        raise InputError(str(path), "one row per DOF", "no rows")
    nodes, types = [], []
    xy, ij = {}, {}
    for r, row in enumerate(rows, start=2):
        try:
            node = int(row["node"])
            typ = int(row["type"])
            p = (_parse_float(row.get("x")), _parse_float(row.get("y")))
            q = (_parse_float(row.get("i")), _parse_float(row.get("j")))
        except (TypeError, ValueError) as exc:
            raise InputError(f"{path}: line {r}", "an integer node and type and numeric "
                             "x, y, i, j", {k: row.get(k) for k in fields}) from exc
        for store, val, label in ((xy, p, "x, y"), (ij, q, "i, j")):
            old = store.setdefault(node, val)
            if not np.allclose(old, val, equal_nan=True, rtol=0, atol=0):
                raise InputError(f"{path}: line {r}", f"the same {label} on every row of "
                                 f"node {node}", f"{val} after {old}")
        nodes.append(node)
        types.append(typ)
    ids = np.unique(np.asarray(nodes, dtype=np.int64))
    index = np.searchsorted(ids, nodes)
    coords = np.array([xy[i] for i in ids], dtype=float)
    grid = np.array([ij[i] for i in ids], dtype=float)
    try:
        return make_dof_map(index, types, ids, coords, grid)
    except InputError as exc:
        raise _reraise_in(str(path), exc) from exc


def _load_mtx(path: Path) -> tuple:
    m_path, k_path, base = _mtx_pair(path)
    M = _read_mtx(m_path, "mass")
    K = _read_mtx(k_path, "stiffness")
    csv_path = path.with_name(base + "_dofs.csv")
    dm = read_dofs_csv(csv_path) if csv_path.exists() else None
    info = {"files": [str(m_path), str(k_path)] + ([str(csv_path)] if dm else [])}
    return M, K, dm, base, info


_LOADERS = {".npz": _load_npz, ".mat": _load_mat, ".mtx": _load_mtx}


def _suffix(path: Path, role: str) -> str:
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise InputError(str(path), f"a {role} ending in .npz, .mat or .mtx",
                         path.suffix or "no extension")
    return suffix


def load_model(path, name: str | None = None) -> Structure:
    """Load and validate a user's ``M``, ``K`` (and DOF map) from a file.

    Parameters
    ----------
    path : str or Path
        ``.npz``, ``.mat``, or either file of a ``<stem>_M.mtx`` / ``<stem>_K.mtx``
        MatrixMarket pair; layouts in the module docstring.
    name : str, optional
        Label; default the ``name`` stored in the file, else the file stem.

    Returns
    -------
    Structure
        Validated as by :func:`make_structure`; ``info`` records ``source`` and ``format``
        (plus the ``info_json`` of a ``.npz`` written by :func:`save_model`).

    Raises
    ------
    InputError
        Naming the file (and variable): wrong extension, missing file or variable, a
        pickled ``.npz``, unreadable content, or any validation failure.
    """
    path = Path(path)
    suffix = _suffix(path, "model file")
    if not path.is_file():
        raise InputError(str(path), "an existing model file", "no such file")
    M, K, dm, stored_name, info = _LOADERS[suffix](path)
    from imsc_opt.budget import check_count

    n = getattr(M, "shape", (0,))[0] if getattr(M, "ndim", 0) == 2 else 0
    check_count(str(path), n, "DOF", "the size of M")
    label = name or stored_name or path.stem
    info = {**info, "source": str(path), "format": suffix[1:]}
    try:
        return make_structure(M, K, dm, name=label, info=info)
    except InputError as exc:
        raise _reraise_in(str(path), exc) from exc


# --------------------------------------------------------------------------- saving

def _jsonable(obj):
    if is_dataclass(obj) and not isinstance(obj, type):
        return _jsonable(asdict(obj))
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    return repr(obj)


def _dof_arrays(dm: DofMap | None) -> dict:
    if dm is None:
        return {}
    return {"dof_node": np.asarray(dm.dof_node, dtype=np.int64),
            "dof_type": np.asarray(dm.dof_type, dtype=np.int64),
            "node_ids": np.asarray(dm.node_ids, dtype=np.int64),
            "coords": np.asarray(dm.coords, dtype=float),
            "grid": np.asarray(dm.grid, dtype=float)}


def _csv_number(v: float) -> str:
    return "" if not math.isfinite(v) else repr(float(v))


def write_dofs_csv(path: str | Path, dof_map: DofMap) -> Path:
    """Write a DOF map as the CSV of the ``.mtx`` layout (columns node, type, x, y, i, j)."""
    path = Path(path)
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["node", "type", "x", "y", "i", "j"])
        for nd, t in zip(dof_map.dof_node, dof_map.dof_type, strict=True):
            x, y = dof_map.coords[nd]
            i, j = dof_map.grid[nd]
            w.writerow([int(dof_map.node_ids[nd]), int(t)] +
                       [_csv_number(v) for v in (x, y, i, j)])
    return path


def save_model(path, structure: Structure) -> list[Path]:
    """Write a structure in the layout :func:`load_model` reads.

    Parameters
    ----------
    path : str or Path
        ``model.npz`` (CSR components ``M_data, M_indices, M_indptr, M_shape`` and ``K_*``,
        DOF-map arrays, ``name``, ``info_json``; compressed), ``model.mat`` (sparse ``M``,
        ``K``, DOF-map variables, ``name``), or ``model.mtx`` / ``model_M.mtx`` /
        ``model_K.mtx`` (writes ``model_M.mtx``, ``model_K.mtx`` and, with a DOF map,
        ``model_dofs.csv``).
    structure : Structure

    Returns
    -------
    list of Path
        The files written.
    """
    if not isinstance(structure, Structure):
        raise InputError("structure", "a Structure", type(structure).__name__)
    path = Path(path)
    suffix = _suffix(path, "file name")
    M = sp.csr_matrix(structure.M, dtype=float)
    K = sp.csr_matrix(structure.K, dtype=float)
    dm = structure.dof_map
    if suffix == ".npz":
        arrays = {}
        for key, A in (("M", M), ("K", K)):
            arrays[f"{key}_data"] = A.data
            arrays[f"{key}_indices"] = A.indices
            arrays[f"{key}_indptr"] = A.indptr
            arrays[f"{key}_shape"] = np.asarray(A.shape, dtype=np.int64)
        arrays.update(_dof_arrays(dm))
        arrays["name"] = np.array(str(structure.name))
        arrays["info_json"] = np.array(json.dumps(_jsonable(structure.info)))
        with open(path, "wb") as fh:  # keep the exact name (np.savez would add .npz)
            np.savez_compressed(fh, **arrays)
        return [path]
    if suffix == ".mat":
        data = {"M": M.tocsc(), "K": K.tocsc(), "name": str(structure.name)}
        data.update(_dof_arrays(dm))
        sio.savemat(path, data, do_compression=True, oned_as="column")
        return [path]
    stem = path.name[: -len(path.suffix)]
    if stem[-2:] in ("_M", "_K", "_m", "_k"):
        m_path, k_path, base = _mtx_pair(path)
    else:
        base = stem
        m_path = path.with_name(base + "_M" + path.suffix)
        k_path = path.with_name(base + "_K" + path.suffix)
    comment = f" imsc_opt model {structure.name!r}: "
    sio.mmwrite(m_path, M, comment=comment + "mass matrix M")
    sio.mmwrite(k_path, K, comment=comment + "stiffness matrix K")
    written = [m_path, k_path]
    if dm is not None:
        written.append(write_dofs_csv(path.with_name(base + "_dofs.csv"), dm))
    return written
