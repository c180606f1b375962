"""The Proposition (4.12) and its sharper form: a set's disposition (mirrored pairs
``p``, unpaired ``u``, on-axis ``h`` and ``v``), the symmetry verdict, and the full
analysis of one set (:func:`analyse_actuators`).  The derivation is in
:mod:`imsc_opt.actuators`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from imsc_opt.actuators.parsing import _key
from imsc_opt.actuators.participation import (
    RANK_RTOL,
    _check_c,
    _relative_singular_values,
    _singular_values,
    numerical_rank,
    participation_matrix,
)
from imsc_opt.actuators.placement import actuator_grid, placement_matrix, validate_actuators
from imsc_opt.errors import InputError
from imsc_opt.modal import ModalModel
from imsc_opt.structure.model import DofMap


def controlled_symmetry(modal: ModalModel, c: int) -> tuple[tuple, int | None]:
    """Symmetry classes of the ``c`` controlled modes and ``s``, the number of "S" (4.12).

    ``s`` is ``None`` when some controlled mode is "?" (neither symmetric nor
    antisymmetric): the Proposition then does not apply.
    """
    c = _check_c(modal, c)
    sym = tuple(modal.symmetry[:c])
    s = None if any(x not in ("S", "A") for x in sym) else sum(x == "S" for x in sym)
    return sym, s


@dataclass(frozen=True)
class Disposition:
    """How a set sits relative to the axis of symmetry ``x = 0`` (Ch. IV, 4.11-4.14).

    Attributes
    ----------
    symmetric : bool
        ``(i, j, k)`` in E implies ``(-i, j, k)`` in E (4.11).
    pairs : int
        Mirrored off-axis pairs ``{(i, j, k), (-i, j, k)}`` in the set (``p`` of a
        symmetric set).
    unpaired : int
        Off-axis actuators without their mirror (0 for a symmetric set).
    h : int
        On-axis (``i = 0``) actuators of type 1 or 2.
    v : int
        On-axis actuators of type 3.
    """

    symmetric: bool
    pairs: int
    unpaired: int
    h: int
    v: int


def disposition(actuators) -> Disposition:
    """Count pairs, unpaired off-axis, ``h`` and ``v`` actuators of a set (4.11, 4.14)."""
    keys = {_key(t) for t in actuators}
    pairs2 = unpaired = h = v = 0
    for t in actuators:
        ki = _key(t)
        if ki[0] == 0:
            h, v = (h + 1, v) if ki[2] in (1, 2) else (h, v + 1)
        elif (-ki[0], ki[1], ki[2]) in keys:
            pairs2 += 1
        else:
            unpaired += 1
    return Disposition(symmetric=unpaired == 0, pairs=pairs2 // 2, unpaired=unpaired, h=h, v=v)


def symmetry_forces_singular(d: Disposition, s: int | None) -> bool | None:
    """True when mirror symmetry alone makes ``C`` singular (module doc; generalises 4.12).

    ``p + h + u < s`` (the Proposition when ``u = 0``) or ``p + h > s``.  ``None`` when
    ``s`` is unknown.  False does not prove regularity, only that symmetry does not
    force singularity.
    """
    if s is None:
        return None
    ph = d.pairs + d.h
    return bool(ph + d.unpaired < s or ph > s)


@dataclass(frozen=True)
class ActuatorAnalysis:
    """Regularity of the mode participation matrix of one actuator set (4.9-4.12).

    Attributes
    ----------
    actuators : tuple of (i, j, k)
        The set E (4.6), validated.
    dofs : ndarray of int
        Global DOF index of each actuator (the columns of ``B``, 4.8).
    nodes : tuple of int
        Node number of each actuator.
    c : int
        Number of controlled modes (= number of actuators).
    C : ndarray, shape (c, c)
        ``U_C^T B`` (4.9).
    symmetry : tuple of str
        Symmetry class "S"/"A"/"?" of each controlled mode (4.3, 4.4).
    frequencies : ndarray, shape (c,)
        Natural frequencies of the controlled modes (rad/s).
    determinant : float
        ``det C`` (units: product of the mode entries; compare ``relative_singular_values``).
    singular_values : ndarray, shape (c,)
        Singular values of ``C``, descending.
    relative_singular_values : ndarray, shape (c,)
        Singular values of the column-equilibrated ``C`` over the largest: the quantity the
        rank decision uses (unit-free).
    rank_tolerance : float
        The threshold on ``relative_singular_values`` (:data:`RANK_RTOL` by default).
    rank : int
        Numerical rank.
    singular : bool
        ``rank < c``.
    norm_1, inverse_norm_1 : float
        ``||C||_1`` and ``||C^-1||_1`` (``inf`` when singular).
    condition_number_1, condition_number_2 : float
        ``||C||_1 ||C^-1||_1`` and ``sigma_max / sigma_min`` (``inf`` when singular).
    symmetric_set : bool
        E is a symmetric configuration (4.11).
    p, h, v : int or None
        Disposition of a symmetric set (4.14); ``None`` for an asymmetric set, for which
        the report leaves them undefined (Table 4.1).
    pairs, unpaired, on_axis_h, on_axis_v : int
        The same counts defined for every set (``pairs = p``, ``unpaired = 0`` when
        symmetric).
    s : int or None
        Symmetric modes among the controlled ones; ``None`` if any is "?".
    proposition_predicts_singular : bool or None
        ``p + h < s`` (4.12) for a symmetric set; ``None`` when the Proposition does not
        apply (asymmetric set, or ``s`` unknown).
    symmetry_forces_singular : bool or None
        The generalised test of the module doc (``p + h + u < s`` or ``p + h > s``);
        ``None`` when ``s`` is unknown.
    notes : tuple of str
        Caveats, e.g. a frequency cluster split by the controlled/residual boundary.
    """

    actuators: tuple
    dofs: np.ndarray
    nodes: tuple
    c: int
    C: np.ndarray
    symmetry: tuple
    frequencies: np.ndarray
    determinant: float
    singular_values: np.ndarray
    relative_singular_values: np.ndarray
    rank_tolerance: float
    rank: int
    singular: bool
    norm_1: float
    inverse_norm_1: float
    condition_number_1: float
    condition_number_2: float
    symmetric_set: bool
    p: int | None
    h: int | None
    v: int | None
    pairs: int
    unpaired: int
    on_axis_h: int
    on_axis_v: int
    s: int | None
    proposition_predicts_singular: bool | None
    symmetry_forces_singular: bool | None
    notes: tuple = ()


def analyse_actuators(modal: ModalModel, dof_map: DofMap | None, actuators, c: int | None = None,
                      rtol: float = RANK_RTOL, name: str = "actuators") -> ActuatorAnalysis:
    """Build ``C = U_C^T B`` (4.8, 4.9) for a set and decide whether it is regular.

    Parameters
    ----------
    modal : ModalModel
        Modes of the structure, with their symmetry classes.
    dof_map : DofMap
        The structure's DOF map (defaults to ``modal.dof_map`` when None).
    actuators : str or sequence of (i, j, k)
        The actuator set E (4.6).
    c : int, optional
        Controlled modes; default the number of actuators.  IMSC needs ``C`` square (2.75),
        so ``c`` must equal the number of actuators.
    rtol : float
        Rank threshold on the column-equilibrated singular values (module doc).
    name : str
        Name of the actuator input in error messages.

    Returns
    -------
    ActuatorAnalysis
    """
    dof_map = dof_map if dof_map is not None else modal.dof_map
    acts = validate_actuators(dof_map, actuators, name)
    m = len(acts)
    c = m if c is None else c
    c = _check_c(modal, c, "c")
    if c != m:
        raise InputError("c", f"as many controlled modes as actuators ({m}): IMSC inverts "
                              "the square matrix C = U_C^T B (2.75)", c)
    if not (np.isfinite(rtol) and 0 < rtol < 1):
        raise InputError("rtol", "a relative tolerance in (0, 1)", rtol)
    grid = actuator_grid(dof_map, name)
    idx = [grid.index(t) for t in acts]
    dofs = grid.dofs[idx]
    B = placement_matrix(dof_map, acts, name)
    C = participation_matrix(modal, B, c)
    sv = _singular_values(C)
    rel = _relative_singular_values(C)
    rank = numerical_rank(C, rtol)
    singular = rank < c
    norm1 = float(np.linalg.norm(C, 1))
    if singular:
        inv1 = cond1 = cond2 = math.inf
    else:
        inv1 = float(np.linalg.norm(np.linalg.inv(C), 1))
        cond1 = norm1 * inv1
        cond2 = float(sv[0] / sv[-1])
    sym, s = controlled_symmetry(modal, c)
    d = disposition(acts)
    prop = None
    if d.symmetric and s is not None:
        prop = bool(d.pairs + d.h < s)
    notes = []
    if s is None:
        notes.append("a controlled mode is neither symmetric nor antisymmetric: the "
                     "Proposition (4.12) does not apply")
    w = modal.frequencies
    if c < modal.n_modes and abs(w[c] - w[c - 1]) <= 1e-7 * max(abs(w[c]), 1e-3):
        notes.append(f"modes {c} and {c + 1} have equal frequencies: the controlled set "
                     "splits a repeated eigenvalue, so C depends on the basis chosen in it")
    return ActuatorAnalysis(
        actuators=acts, dofs=dofs, nodes=tuple(int(n) for n in grid.nodes[idx]), c=c, C=C,
        symmetry=sym, frequencies=w[:c].copy(), determinant=float(np.linalg.det(C)),
        singular_values=sv, relative_singular_values=rel, rank_tolerance=float(rtol),
        rank=rank, singular=bool(singular), norm_1=norm1, inverse_norm_1=inv1,
        condition_number_1=cond1, condition_number_2=cond2, symmetric_set=d.symmetric,
        p=d.pairs if d.symmetric else None, h=d.h if d.symmetric else None,
        v=d.v if d.symmetric else None, pairs=d.pairs, unpaired=d.unpaired, on_axis_h=d.h,
        on_axis_v=d.v, s=s, proposition_predicts_singular=prop,
        symmetry_forces_singular=symmetry_forces_singular(d, s), notes=tuple(notes))
