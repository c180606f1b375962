"""Modal data: frequencies and unit-mass mode shapes at the DOFs that matter (Ch. II.2).

A modal case needs no ``M`` and ``K``: the control laws use only the frequencies ``w_r``
and the mass-normalised mode shapes ``u_r`` (2.63) at the actuator, disturbance and
output DOFs, so a model of 10^5 DOF is brought in by its modes.  Three sources:

``.op2``
    A Nastran SOL 103 result (:func:`imsc_opt.nastran.read_op2_modes`), renormalised to
    unit modal mass by the generalised masses of its ``LAMA`` table.
``.npz``
    Arrays ``frequencies`` (rad/s, shape ``(n_modes,)``), ``shapes`` (unit modal mass,
    shape ``(n_dof, n_modes)``) and ``dofs`` (integer ``(grid, component)`` rows, shape
    ``(n_dof, 2)``).
``.csv``
    Header ``grid,component,mode_1,...,mode_n``; a first row ``omega,,w_1,...,w_n`` (rad/s);
    then one row per DOF ``grid,component,u_1,...,u_n`` (unit modal mass).

The shapes of ``.npz`` and CSV files are taken as mass-normalised (without ``M`` this
cannot be checked); the ``.op2``'s are normalised here.  Every source passes the same
checks (:func:`imsc_opt.nastran.check_modes`: eigenvalues not negative beyond round-off,
ascending, each DOF on one row).  Every source gives a
:class:`~imsc_opt.nastran.NastranModes` (generalised masses 1 for the first two).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from imsc_opt.errors import InputError
from imsc_opt.files import check_input_file
from imsc_opt.modal import ModalModel, canonical_basis, kind_scales
from imsc_opt.nastran import NastranModes, check_modes, read_op2_modes

SUFFIXES = (".op2", ".npz", ".csv")


def _modes_from_arrays(path: str, w, shapes, dofs) -> NastranModes:
    w = np.asarray(w, dtype=float)
    U = np.asarray(shapes, dtype=float)
    D = np.asarray(dofs)
    if w.ndim != 1 or w.size == 0 or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise InputError(path, "frequencies: a non-empty vector of finite rad/s >= 0",
                         f"shape {w.shape}")
    if U.ndim != 2 or U.shape[1] != w.size or U.shape[0] == 0:
        raise InputError(path, f"shapes of shape (n_dof, {w.size})", f"shape {U.shape}")
    if not np.all(np.isfinite(U)) or np.any(np.abs(U).max(axis=0) == 0):
        raise InputError(path, "finite, non-zero mode shapes")
    if D.shape != (U.shape[0], 2) or not np.issubdtype(D.dtype, np.integer):
        raise InputError(path, f"dofs: integer (grid, component) rows of shape "
                         f"({U.shape[0]}, 2)", f"shape {D.shape}, dtype {D.dtype}")
    if np.any((D[:, 1] < 0) | (D[:, 1] > 6)):
        raise InputError(path, "components 0 (scalar point) or 1-6")
    check_modes(path, w**2, D[:, 0], D[:, 1])
    ones = np.ones(w.size)
    return NastranModes(source=path, mode_ids=np.arange(1, w.size + 1), eigenvalues=w**2,
                        generalized_mass=ones, generalized_stiffness=w**2,
                        grid_ids=D[:, 0].astype(int), components=D[:, 1].astype(int),
                        vectors=U)


def _load_npz(path: Path) -> NastranModes:
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in ("frequencies", "shapes", "dofs") if k not in z]
            if missing:
                raise InputError(str(path), "arrays frequencies, shapes and dofs",
                                 f"missing {', '.join(missing)}")
            return _modes_from_arrays(str(path), z["frequencies"], z["shapes"], z["dofs"])
    except InputError:
        raise
    except Exception as exc:
        raise InputError(str(path), "a NumPy .npz archive", f"{type(exc).__name__}: {exc}") \
            from None


def _load_csv(path: Path) -> NastranModes:
    try:
        rows = list(csv.reader(path.read_text(encoding="utf-8").splitlines()))
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(str(path), "a readable UTF-8 CSV file", str(exc)) from None
    rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
    if len(rows) < 3 or [c.strip() for c in rows[0][:2]] != ["grid", "component"] \
            or rows[1][0].strip() != "omega":
        raise InputError(str(path), "a modal CSV: header 'grid,component,mode_1,...', a row "
                         "'omega,,w_1,...' (rad/s), then one row per DOF")
    n = len(rows[0]) - 2
    try:
        w = [float(v) for v in rows[1][2:]]
        dofs = [(int(r[0]), int(r[1])) for r in rows[2:]]
        U = [[float(v) for v in r[2:]] for r in rows[2:]]
    except ValueError as exc:
        raise InputError(str(path), "numbers in every row (integer grid and component)",
                         str(exc)) from None
    if len(w) != n or any(len(u) != n for u in U):
        raise InputError(str(path), f"{n} mode columns in every row")
    return _modes_from_arrays(str(path), w, np.array(U).reshape(len(U), n),
                              np.array(dofs, dtype=int))


def load_modal_data(path) -> NastranModes:
    """Read modal data (``.op2``, ``.npz`` or ``.csv``, see the module docstring)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise InputError(str(path), "a modal file (.op2, .npz or .csv)", suffix or "no suffix")
    if suffix == ".op2":
        return read_op2_modes(path)
    check_input_file(path, "modal file")
    return _load_npz(path) if suffix == ".npz" else _load_csv(path)


#: Relative gap below which two eigenvalues of a modal file are one repeated frequency
#: (:func:`modal_model`): an ``.op2`` stores its eigenvalues in float32 (~6e-8 relative),
#: so a pair repeated by symmetry can differ by ~1e-7 there; 1e-6 is above that.
FILE_CLUSTER_RTOL = 1e-6


def modal_model(data: NastranModes, n_modes: int, rigid_tol: float = 1e-8) -> ModalModel:
    """The lowest ``n_modes`` modes of modal data as a :class:`ModalModel`.

    Frequencies below ``rigid_tol`` times the highest frequency of the file are rigid-body
    modes (set to 0, as :func:`imsc_opt.modal.modal_analysis` does; relative to the
    model's own scale, so the same structure in other units has the same rigid modes).
    Each repeated frequency (eigenvalues within :data:`FILE_CLUSTER_RTOL`) gets the
    canonical basis of :func:`imsc_opt.modal.canonical_basis`, ranked by (grid,
    component) with translations (components 1-3) before rotations (4-6) and scalar
    points, and every mode the canonical sign: two runs whose repeated pairs come out in
    different bases give the same modes.  Without ``M`` and ``K`` the orthonormality and
    stiffness errors cannot be measured: they are NaN, and the symmetry classes are "?".
    """
    if not (isinstance(n_modes, (int, np.integer)) and 1 <= n_modes <= data.n_modes):
        raise InputError("modes.computed", f"a whole number from 1 to the {data.n_modes} "
                         f"modes of {data.source}", n_modes)
    lam = np.array(data.eigenvalues, dtype=float)
    w = data.omega.copy()
    rigid = w < rigid_tol * float(w.max())
    w[rigid] = 0.0
    U = np.array(data.shapes, dtype=float)
    order = np.empty(U.shape[0], dtype=int)
    order[np.lexsort((data.components, data.grid_ids))] = np.arange(U.shape[0])
    kind = np.select([(data.components >= 1) & (data.components <= 3), data.components >= 4],
                     [0, 1], 2)
    scales = kind_scales(U, kind)
    start = 0
    for k in range(1, w.size + 1):  # clusters over the whole file: n_modes may split one
        if k < w.size and (rigid[k] and rigid[k - 1] or not rigid[k] and
                           lam[k] - lam[k - 1] <= FILE_CLUSTER_RTOL * lam[k]):
            continue
        U[:, start:k] = canonical_basis(U[:, start:k], order, kind, scales)
        if k - start > 1:
            w[start:k] = w[start:k].mean()
        start = k
    nan = np.full(n_modes, np.nan)
    return ModalModel(frequencies=w[:n_modes], shapes=U[:, :n_modes],
                      symmetry=("?",) * n_modes, symmetry_score=nan,
                      orthonormality_error=float("nan"), stiffness_error=float("nan"),
                      n_rigid=int(rigid[:n_modes].sum()), n_dof=int(data.grid_ids.size),
                      method="modal file", dof_map=None)


def read_field_csv(path) -> tuple[list, np.ndarray, np.ndarray]:
    """Nodal initial fields: a CSV ``grid,component,displacement,velocity`` (header first),
    one row per DOF with a non-zero value (the others are zero).

    Returns
    -------
    dofs : list of (grid, component)
    displacement, velocity : ndarray
    """
    path = Path(path)
    expected = "a CSV of nodal fields: header 'grid,component,displacement,velocity', then " \
               "one row per DOF"
    try:
        rows = list(csv.reader(path.read_text(encoding="utf-8").splitlines()))
    except FileNotFoundError:
        raise InputError(str(path), "an existing field file", "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(str(path), expected, str(exc)) from None
    rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
    if not rows or [c.strip() for c in rows[0]] != ["grid", "component", "displacement",
                                                    "velocity"] or len(rows) < 2:
        raise InputError(str(path), expected)
    try:
        dofs = [(int(r[0]), int(r[1])) for r in rows[1:]]
        vals = np.array([[float(r[2]), float(r[3])] for r in rows[1:]])
    except (ValueError, IndexError) as exc:
        raise InputError(str(path), expected, str(exc)) from None
    if not np.all(np.isfinite(vals)):
        raise InputError(str(path), "finite displacements and velocities")
    if len(set(dofs)) != len(dofs):
        raise InputError(str(path), "each (grid, component) once")
    return dofs, vals[:, 0], vals[:, 1]
