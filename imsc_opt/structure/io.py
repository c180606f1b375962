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

Validation is :mod:`imsc_opt.structure.validation` (re-exported here).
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
import scipy.sparse as sp

from imsc_opt.errors import InputError
from imsc_opt.files import check_input_file
from imsc_opt.structure.model import DofMap, Structure
from imsc_opt.structure.validation import (
    _DOF_ARRAYS,
    DENSE_LIMIT,
    MASS_RTOL,
    STIFFNESS_RTOL,
    SYMMETRY_RTOL,
    make_dof_map,
    make_structure,
)

FORMATS = (".npz", ".mat", ".mtx")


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
    check_input_file(path, "model file")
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


__all__ = ["DENSE_LIMIT", "FORMATS", "MASS_RTOL", "STIFFNESS_RTOL", "SYMMETRY_RTOL",
           "load_model", "make_dof_map", "make_structure", "read_dofs_csv", "save_model",
           "write_dofs_csv"]
