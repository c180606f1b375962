"""Nastran import: SOL 103 modal results (``.op2``) and matrices (``.op4``).

A structural-dynamics model usually lives in Nastran.  A SOL 103 run with ``PARAM POST -2``
writes the eigenvalue table ``LAMA`` (eigenvalue, radians, cycles, generalised mass and
stiffness of every mode) and the eigenvectors ``OUGV1`` (six components per grid, one per
scalar point) to its ``.op2``; ``OUTPUT4`` writes matrices such as ``KAA``/``MAA`` to an
``.op4``.  Both are read with pyyeti (:mod:`pyyeti.nastran.op2`, :mod:`pyyeti.nastran.op4`),
which installs beside numpy 2 (pyNastran 1.4 pins numpy < 2).

The modes are brought to unit modal mass, the normalisation of the report (2.63): ``EIGRL``
may normalise to ``MAX`` (largest component 1) or to a point, so every eigenvector is
divided by the square root of its generalised mass ``m_r = phi_r^T M phi_r`` from ``LAMA``:
``u_r = phi_r / sqrt(m_r)`` gives ``u_r^T M u_r = 1`` without the mass matrix.

Every problem with a file (not a regular file, not a Nastran binary, truncated, a table
missing, a generalised mass that is not positive, a negative eigenvalue, modes out of
order, a DOF on two rows, an unknown grid) is one :class:`~imsc_opt.errors.InputError`
naming the file and what was expected.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from imsc_opt.budget import check_size
from imsc_opt.errors import InputError
from imsc_opt.files import check_input_file

#: Nastran's components of a grid: 1-3 translations T1-T3, 4-6 rotations R1-R3; scalar
#: points carry component 0
COMPONENT_NAMES = {0: "S", 1: "T1", 2: "T2", 3: "T3", 4: "R1", 5: "R2", 6: "R3"}


@dataclass(frozen=True)
class NastranModes:
    """Real modes of a Nastran SOL 103 run.

    Attributes
    ----------
    source : str
        The file read.
    mode_ids : ndarray of int, shape (n_modes,)
        Nastran's mode numbers.
    eigenvalues : ndarray, shape (n_modes,)
        ``w_r^2`` (rad^2/s^2), from ``LAMA``.
    generalized_mass, generalized_stiffness : ndarray, shape (n_modes,)
        ``phi_r^T M phi_r`` and ``phi_r^T K phi_r`` of the vectors as written (``LAMA``).
    grid_ids, components : ndarray of int, shape (n_dof,)
        Grid (or scalar point) ID and component (1-6; 0 for a scalar point) of each row.
    vectors : ndarray, shape (n_dof, n_modes)
        Eigenvectors as written (normalised as ``EIGRL`` asked, e.g. ``MAX``).
    """

    source: str
    mode_ids: np.ndarray
    eigenvalues: np.ndarray
    generalized_mass: np.ndarray
    generalized_stiffness: np.ndarray
    grid_ids: np.ndarray
    components: np.ndarray
    vectors: np.ndarray

    @property
    def n_modes(self) -> int:
        return int(self.mode_ids.size)

    @property
    def omega(self) -> np.ndarray:
        """Natural frequencies ``w_r = sqrt(lambda_r)`` (rad/s); 0 for rigid-body modes."""
        return np.sqrt(np.clip(self.eigenvalues, 0.0, None))

    @property
    def frequencies_hz(self) -> np.ndarray:
        """Natural frequencies ``w_r / 2 pi`` (Hz), the ``CYCLES`` column of the ``.f06``."""
        return self.omega / (2.0 * np.pi)

    @property
    def shapes(self) -> np.ndarray:
        """Mass-normalised mode shapes ``u_r = phi_r / sqrt(m_r)`` (2.63), shape
        (n_dof, n_modes)."""
        return self.vectors / np.sqrt(self.generalized_mass)

    def dof_index(self, grid: int, component: int, name: str = "DOF") -> int:
        """Row of ``(grid, component)``; InputError naming the file when absent."""
        hit = np.flatnonzero((self.grid_ids == grid) & (self.components == component))
        if hit.size == 0:
            known = np.unique(self.grid_ids)
            expected = (f"a grid ID of {self.source} ({_id_ranges(known)}) with component "
                        f"{component}" if grid not in known else
                        f"a component of grid {grid} in {self.source} (components "
                        f"{sorted(set(self.components[self.grid_ids == grid].tolist()))})")
            raise InputError(name, expected, (grid, component))
        return int(hit[0])

    def dof_indices(self, dofs, name: str = "DOF") -> np.ndarray:
        """Rows of a sequence of ``(grid, component)`` pairs."""
        return np.array([self.dof_index(int(g), int(c), name) for g, c in dofs], dtype=int)


def _id_ranges(ids: np.ndarray) -> str:
    ids = sorted(int(i) for i in ids)
    if not ids:
        return "none"
    out, start, prev = [], ids[0], ids[0]
    for i in ids[1:] + [None]:
        if i is not None and i == prev + 1:
            prev = i
            continue
        out.append(f"{start}" if start == prev else f"{start}-{prev}")
        if i is not None:
            start = prev = i
    return ", ".join(out)


#: the first word of an OP2 is the byte count of its first Fortran record, 4 (32-bit
#: words) or 8 (64-bit), in either byte order: the test of pyyeti's reader, whose layouts
#: (a label header or none, 32 or 64 bit, either endianness) are all accepted
_OP2_FIRST_WORDS = {v.to_bytes(4, order) for v in (4, 8) for order in ("little", "big")}
#: memory of the eigenvector table read into memory, per byte of OUGV1 in the file: the
#: float32 table, its float64 copy and the unit-mass shapes (4 + 8 + 8 bytes per 4 bytes
#: written), rounded up
OUG_BYTES_PER_FILE_BYTE = 6


def _open_op2(path: Path):
    from pyyeti.nastran import op2

    check_input_file(path, "Nastran .op2 file")
    with open(path, "rb") as f:  # only the first word: the file may be of any size
        head = f.read(8)
    if len(head) < 8 or head[:4] not in _OP2_FIRST_WORDS:
        raise InputError(str(path), "a Nastran .op2 binary (PARAM POST -1/-2 output)",
                         f"a file starting {head[:8]!r}" if head else "an empty file")
    try:
        return op2.OP2(str(path))
    except Exception as exc:  # pyyeti raises bare errors on a damaged file
        raise InputError(str(path), "a complete Nastran .op2 file (its data block "
                         "directory could not be read)", f"{type(exc).__name__}: {exc}") \
            from None


#: a negative eigenvalue is accepted as the round-off of a rigid-body mode when a
#: positive one of its size would be rigid: ``sqrt(-lambda) < RIGID_TOL max(w_max, 1)``,
#: the rule (and default tolerance) of :func:`imsc_opt.modal_data.modal_model`
RIGID_TOL = 1e-8


def check_modes(source: str, eigenvalues, grid_ids, components) -> None:
    """The checks every source of modal data passes (``.op2``, ``.npz``, ``.csv``).

    Parameters
    ----------
    source : str
        The file, named in the errors.
    eigenvalues : array_like, shape (n_modes,)
        ``w_r^2`` (rad^2/s^2) in file order.
    grid_ids, components : array_like of int, shape (n_dof,)
        The row labels of the mode shapes.

    Raises
    ------
    InputError
        A non-finite eigenvalue; a negative one beyond the round-off of a rigid-body mode
        (``sqrt(-lambda) >= RIGID_TOL max(w_max, 1)``: read as ``w = 0`` it would control
        a wrong structure); eigenvalues not in ascending order (the lowest modes are the
        controlled ones); a ``(grid, component)`` labelling more than one row (a DOF
        lookup would take the first, another grid's row).
    """
    lam = np.asarray(eigenvalues, dtype=float)
    if not np.all(np.isfinite(lam)):
        raise InputError(source, "finite eigenvalues")
    w = np.sqrt(np.clip(lam, 0.0, None))
    floor = RIGID_TOL * max(float(w.max(initial=0.0)), 1.0)
    neg = np.flatnonzero(np.sqrt(np.clip(-lam, 0.0, None)) >= floor)
    if neg.size:
        r = int(neg[0])
        raise InputError(source, "eigenvalues >= 0 (a negative one only as the round-off "
                         f"of a rigid-body mode, above -{floor**2:.3g} rad^2/s^2)",
                         f"mode {r + 1}: {lam[r]:.6g}")
    drop = np.flatnonzero(np.diff(w) < 0)
    if drop.size:
        r = int(drop[0])
        raise InputError(source, "modes in ascending order of frequency (the lowest modes "
                         "are the controlled ones)", f"mode {r + 2} ({w[r + 1]:.6g} rad/s) "
                         f"after mode {r + 1} ({w[r]:.6g} rad/s)")
    labels = np.c_[np.asarray(grid_ids, dtype=np.int64), np.asarray(components, np.int64)]
    uniq, first, count = np.unique(labels, axis=0, return_index=True, return_counts=True)
    if np.any(count > 1):
        k = int(np.flatnonzero(count > 1)[np.argmin(first[count > 1])])
        g, c = (int(v) for v in uniq[k])
        raise InputError(source, "each (grid, component) on one row of the mode shapes",
                         f"grid {g} component {c} on {int(count[k])} rows")


def read_op2_modes(path) -> NastranModes:
    """Read the real modes of a SOL 103 ``.op2`` (tables ``LAMA`` and ``OUGV1``).

    Parameters
    ----------
    path : str or Path
        The ``.op2`` (``PARAM POST -1`` or ``-2``) of a SOL 103 run with ``DISP = ALL``.

    Returns
    -------
    NastranModes
        Eigenvalues, generalised masses and stiffnesses, and eigenvectors by grid ID and
        component, as written; :attr:`NastranModes.shapes` gives them at unit modal mass.

    Raises
    ------
    InputError
        Not an existing regular file, not an ``.op2``, truncated, ``LAMA`` or ``OUGV1``
        missing, ``OUGV1`` too large for the memory budget
        (:func:`imsc_opt.budget.check_size`), the two tables disagreeing on the modes, a
        generalised mass that is not positive and finite (the vectors cannot be
        mass-normalised), or modes failing :func:`check_modes` (negative eigenvalues,
        modes out of order, a DOF on two rows).
    """
    path = Path(path)
    o = _open_op2(path)
    with o:
        names = set(o.dbnames)
        for table, what in (("LAMA", "the eigenvalue table LAMA (eigenvalues and "
                                     "generalised masses; a SOL 103 run)"),
                            ("OUGV1", "the eigenvector table OUGV1 (DISP = ALL in a SOL "
                                      "103 run)")):
            if table not in names:
                raise InputError(str(path), what, f"tables {', '.join(sorted(names))}"
                                 if names else "no tables")
        start, stop = o.dbdct["OUGV1"][0].start, o.dbdct["OUGV1"][0].stop
        check_size(str(path), OUG_BYTES_PER_FILE_BYTE * (stop - start),
                   f"its eigenvector table OUGV1 ({stop - start:,} bytes) in memory")
        try:
            o.set_position("LAMA")
            o.rdop2nt()
            lama = np.asarray(o._rdop2lama(), dtype=float)
            oug = o.rdop2oug("OUGV1")
        except Exception as exc:
            raise InputError(str(path), "readable LAMA and OUGV1 tables (the file may be "
                             "truncated)", f"{type(exc).__name__}: {exc}") from None
    if oug is None:
        raise InputError(str(path), "real eigenvectors in OUGV1 (a SOL 103 run)",
                         "another kind of OUGV1")
    if lama.ndim != 2 or lama.shape[1] != 7 or lama.shape[0] == 0:
        raise InputError(str(path), "a LAMA table of 7 columns, one row per mode",
                         f"shape {lama.shape}")
    vectors = np.asarray(oug.to_numpy(), dtype=float)
    if vectors.shape[1] != lama.shape[0]:
        raise InputError(str(path), f"as many eigenvectors in OUGV1 as modes in LAMA "
                         f"({lama.shape[0]})", vectors.shape[1])
    index = oug.index.to_frame().to_numpy(dtype=int)
    gm = lama[:, 5]
    bad = ~(np.isfinite(gm) & (gm > 0))
    if np.any(bad):
        r = int(np.flatnonzero(bad)[0])
        raise InputError(str(path), "positive finite generalised masses (the vectors are "
                         "divided by their square roots for unit modal mass)",
                         f"mode {int(lama[r, 0])}: {gm[r]:g}")
    if not np.all(np.isfinite(vectors)) or np.any(np.abs(vectors).max(axis=0) == 0):
        raise InputError(str(path), "finite, non-zero eigenvectors in OUGV1")
    check_modes(str(path), lama[:, 2], index[:, 0], index[:, 1])
    return NastranModes(source=str(path), mode_ids=lama[:, 0].astype(int),
                        eigenvalues=lama[:, 2], generalized_mass=gm,
                        generalized_stiffness=lama[:, 6], grid_ids=index[:, 0],
                        components=index[:, 1], vectors=vectors)


def read_op4(path, names=None) -> dict:
    """Read matrices from a Nastran ``OUTPUT4`` file (``.op4``, ASCII or binary).

    Parameters
    ----------
    path : str or Path
    names : sequence of str, optional
        Matrices required (case-insensitive, e.g. ``("KAA", "MAA")``); default all.

    Returns
    -------
    dict
        Upper-case name -> dense ``float`` ndarray.

    Raises
    ------
    InputError
        Missing file, not an ``.op4``, or a required matrix absent.
    """
    from pyyeti.nastran import op4

    path = check_input_file(path, "Nastran .op4 file")
    try:
        mats = op4.read(str(path), into="dct", justmatrix=True, sparse=False)
    except Exception as exc:
        raise InputError(str(path), "a Nastran OUTPUT4 (.op4) file",
                         f"{type(exc).__name__}: {exc}") from None
    out = {str(k).upper(): np.asarray(v, dtype=float) for k, v in mats.items()}
    if not out:
        raise InputError(str(path), "a Nastran OUTPUT4 (.op4) file with matrices",
                         "no matrix")
    for n in names or ():
        if n.upper() not in out:
            raise InputError(str(path), f"matrix {n.upper()}", f"matrices "
                             f"{', '.join(out)}")
    return out
