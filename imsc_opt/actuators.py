"""Actuator placement and the mode participation matrix (report Ch. IV and eqs. 2.75-2.76).

An actuator set ``E`` (4.6) is a tuple of triples ``(i, j, k)``: grid position ``(i, j)``
of a lattice node (Fig. 4.1: ``i`` from ``-n_a/2`` to ``n_a/2`` along ``x``, ``j`` from
``-n_b/2`` to ``n_b/2`` along ``y``) and actuator type ``k`` (1 force along ``z`` on DOF
``w``, 2 torque about ``x`` on ``theta_x``, 3 torque about ``y`` on ``theta_y``).  The set
gives the placement matrix ``B`` (4.8), whose columns are unit vectors of the actuated
DOFs, and the mode participation matrix ``C = U_C^T B`` (4.9), which IMSC must invert to
turn modal controls into actuator forces (2.75).

Symmetry (Ch. IV).  With the modes purely symmetric (4.3) or antisymmetric (4.4) about
``x = 0``, a set that is symmetric (4.11) has ``2p`` off-axis actuators (``p`` mirrored
pairs), ``h`` on-axis actuators of type 1 or 2 and ``v`` on-axis actuators of type 3;
``c = 2p + h + v``.  The Proposition (4.12) states that ``p + h < s`` (``s`` symmetric
modes among the ``c`` controlled ones) makes ``C`` singular.

A sharper statement, derived here (not in the report), covers every set.  Let a set have
``p`` mirrored pairs, ``u`` unpaired off-axis actuators, ``h`` and ``v`` on-axis actuators
as above (``c = 2p + u + h + v``).  Replace each pair's two columns by their sum and
difference: by (4.3, 4.4) the sum column vanishes in the antisymmetric rows and the
difference column in the symmetric rows (for ``k = 3`` the roles swap, which changes
nothing in the count); on-axis columns of type 1, 2 vanish in the antisymmetric rows
(4.4d), of type 3 in the symmetric rows (4.3d).  So ``p + h`` columns live in the
``s``-dimensional space of the symmetric rows and ``p + v`` columns in the
``(c - s)``-dimensional space of the antisymmetric rows, and only the ``u`` unpaired columns
touch both.  Hence ``C`` is singular whenever

* ``p + h + u < s``: too few columns reach the symmetric rows (the Proposition, ``u = 0``), or
* ``p + h > s``: the ``p + h`` symmetric-only columns are linearly dependent
  (equivalently ``p + v + u < c - s``: the antisymmetric modes are short of actuators).

For a symmetric set (``u = 0``) this reads: *singular unless* ``p + h = s``.  By König's
theorem on the bipartite row/column pattern, ``p + h <= s <= p + h + u`` is also sufficient
for regularity when the mode entries are otherwise generic; an actual structure can still
be singular by another symmetry (the free lattice is also symmetric about ``y = 0``), by
rigid-body kinematics (a set that cannot produce every resultant force and moment on a
free structure) or by accident.  The report's conjecture (``p + h >= s`` implies
regular) is therefore false for every symmetric set with ``p + h > s``;
``verification/conjecture.py`` measures it.

Numerical rank.  Singularity does not depend on the units of each actuator (a column
scale) nor on the normalisation of each mode (a row scale), but the singular values of
``C`` do, and force and torque columns differ by an order of magnitude on the Ch. VI
lattice.  The rank is therefore judged on the column-equilibrated matrix
``C D^-1`` (``D`` the column 2-norms): a singular value counts when it exceeds
``RANK_RTOL`` times the largest one.  ``RANK_RTOL = 1e-9`` is argued from measurement
(``verification/conjecture.py``, every set of six actuators on the packaged lattices,
``reports/conjecture.md``):

* a ``C`` that is singular in exact arithmetic measures ~1e-16 when the x-mirror forces
  it (:func:`imsc_opt.modal.modal_analysis` projects each mode onto its exact x-class) and
  at most 1e-11 when structure the modes are not projected onto forces it (the free
  lattice's second mirror line, its rigid-body kinematics): the solver leaves ~1e-11 of
  the wrong class in a mode.  The threshold leaves a factor 100 above that;
* on the Ch. VI lattice every regular set measures at least 1.4e-9 (8.1 million sets);
  on the free lattice 24 regular sets measure between 3e-11 and 1e-9 and are reported
  singular: with an equilibrated condition number above 1e9, ``F = C^-1 N`` (2.75) would
  amplify any error in ``N`` as much, so the verdict "numerically singular" is the useful
  one for them.
"""

from __future__ import annotations

import itertools
import math
import re
import time
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field

import numpy as np

from imsc_opt.errors import InputError, SolverError
from imsc_opt.modal import ModalModel
from imsc_opt.structure.model import DOF_NAMES, DofMap

#: relative threshold on the singular values of the column-equilibrated ``C`` (module doc)
RANK_RTOL = 1e-9

#: the syntax accepted by :func:`parse_actuators`
ACTUATOR_SYNTAX = ("triples 'i,j,k' separated by ';' (e.g. '-2,0,2;2,0,2'), i and j grid "
                   "indices, k = 1 (force z), 2 (torque x) or 3 (torque y)")

_NUMBER = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)$")


def _as_index(x: float):
    """An integer-valued grid index as ``int`` (half-integers stay ``float``)."""
    return int(round(x)) if abs(x - round(x)) < 1e-9 else float(x)


def parse_actuators(text: str, name: str = "actuators") -> tuple:
    """Parse an actuator set written as ``"i,j,k;i,j,k;..."`` (the triples of 4.6).

    Whitespace and parentheses around a triple are ignored, so ``"(-2,0,2); (2,0,2)"`` is
    accepted.  ``i`` and ``j`` may be half-integers (lattices with an odd number of
    members), ``k`` must be 1, 2 or 3.

    Parameters
    ----------
    text : str
        The set.
    name : str
        Name of the input in error messages (the CLI passes ``"--actuators"``).

    Returns
    -------
    tuple of (i, j, k)
        ``i, j`` as ``int`` where integer-valued, ``k`` as ``int``.  Not yet checked
        against a lattice: see :func:`validate_actuators`.

    Raises
    ------
    InputError
        Naming the malformed triple.
    """
    if not isinstance(text, str) or not text.strip():
        raise InputError(name, ACTUATOR_SYNTAX, text)
    pieces = text.split(";")
    if len(pieces) > 1 and not pieces[-1].strip():  # tolerate one trailing ';'
        pieces = pieces[:-1]
    out = []
    for piece in pieces:
        item = piece.strip()
        if not item:
            raise InputError(name, ACTUATOR_SYNTAX + "; found an empty triple", text)
        inner = item[1:-1] if item.startswith("(") and item.endswith(")") else item
        fields = [f.strip() for f in inner.split(",")]
        if len(fields) != 3 or not all(_NUMBER.match(f) for f in fields):
            raise InputError(name, ACTUATOR_SYNTAX, item)
        i, j, k = (float(f) for f in fields)
        if k not in (1.0, 2.0, 3.0):
            raise InputError(name, "actuator type k = 1 (force z), 2 (torque x) or 3 "
                                   "(torque y) in every triple", item)
        out.append((_as_index(i), _as_index(j), int(k)))
    _check_distinct(out, name)
    return tuple(out)


def _check_distinct(triples, name: str) -> None:
    """Refuse a set in which a triple repeats (``B`` would lose rank, 4.8)."""
    seen = set()
    for t in triples:
        if _key(t) in seen:
            raise InputError(name, "distinct actuators (B has full rank only if no triple "
                                   "repeats, 4.8); this triple appears twice", tuple(t))
        seen.add(_key(t))


def format_actuators(actuators) -> str:
    """The inverse of :func:`parse_actuators`: ``"i,j,k;i,j,k;..."``."""
    return ";".join(",".join(f"{x:g}" for x in t) for t in actuators)


@dataclass(frozen=True)
class ActuatorGrid:
    """Every position an actuator can take on a lattice: the DOFs of its grid nodes.

    Attributes
    ----------
    triples : tuple of (i, j, k)
        Candidate actuators, in DOF order (node by node as numbered in 2.61, then ``k``).
    dofs : ndarray of int, shape (n_candidates,)
        Global DOF index of each candidate.
    nodes : ndarray of int, shape (n_candidates,)
        Node number of each candidate.
    i, j, k : ndarray, shape (n_candidates,)
        The triple indices as arrays.
    mirror : ndarray of int, shape (n_candidates,)
        Index of the mirror candidate ``(-i, j, k)`` (itself for an on-axis candidate,
        -1 where the grid has no mirror node).
    lookup : dict
        Candidate index by triple key (internal; use :meth:`index`).
    """

    triples: tuple
    dofs: np.ndarray
    nodes: np.ndarray
    i: np.ndarray
    j: np.ndarray
    k: np.ndarray
    mirror: np.ndarray
    lookup: dict = field(repr=False, compare=False, default_factory=dict)

    @property
    def size(self) -> int:
        return len(self.triples)

    def index(self, triple) -> int:
        """Candidate index of a triple (KeyError when it is not on the grid)."""
        return self.lookup[_key(triple)]

    def __contains__(self, triple) -> bool:
        return _key(triple) in self.lookup


def _key(t) -> tuple:
    return (round(float(t[0]) * 2), round(float(t[1]) * 2), int(t[2]))


def actuator_grid(dof_map: DofMap | None, name: str = "actuators") -> ActuatorGrid:
    """The candidate actuators of a lattice (every ``w, theta_x, theta_y`` of a grid node).

    Nodes inside members or on cables have no triple index (Fig. 4.1) and carry no
    candidate.  Raises :class:`InputError` for a model without a DOF map.
    """
    if dof_map is None:
        raise InputError(name, "a structure with a DOF map (triple indices (i, j, k) need "
                               "the lattice grid; this model has none)")
    triples, dofs, nodes = [], [], []
    for n, (gi, gj) in enumerate(dof_map.grid):
        if not (np.isfinite(gi) and np.isfinite(gj)):
            continue
        for d in np.flatnonzero(dof_map.dof_node == n):
            t = int(dof_map.dof_type[d])
            if t in DOF_NAMES:
                triples.append((_as_index(gi), _as_index(gj), t))
                dofs.append(int(d))
                nodes.append(int(dof_map.node_ids[n]))
    if not triples:
        raise InputError(name, "a structure with grid nodes (i, j) in its DOF map")
    arr = np.array([[float(a), float(b), c] for a, b, c in triples])
    lookup = {_key(t): n for n, t in enumerate(triples)}
    mirror = np.array([lookup.get(_key((-a, b, c)), -1) for a, b, c in triples])
    return ActuatorGrid(triples=tuple(triples), dofs=np.array(dofs), nodes=np.array(nodes),
                        i=arr[:, 0], j=arr[:, 1], k=arr[:, 2].astype(int), mirror=mirror,
                        lookup=lookup)


def validate_actuators(dof_map: DofMap | None, actuators, name: str = "actuators") -> tuple:
    """Check an actuator set against a lattice and return it normalised.

    Parameters
    ----------
    dof_map : DofMap
        The structure's DOF map.
    actuators : str or sequence of (i, j, k)
        A set as text (see :func:`parse_actuators`) or as triples.
    name : str
        Name of the input in error messages.

    Returns
    -------
    tuple of (i, j, k)

    Raises
    ------
    InputError
        Naming the offending triple: not three numbers, ``k`` not in {1, 2, 3}, ``(i, j)``
        off the lattice, or an actuator repeated (``B`` would lose rank, 4.8).
    """
    if isinstance(actuators, str):
        actuators = parse_actuators(actuators, name)
    grid = actuator_grid(dof_map, name)
    try:
        items = list(actuators)
    except TypeError as exc:
        raise InputError(name, "a sequence of triples (i, j, k)", actuators) from exc
    if not items:
        raise InputError(name, "at least one actuator (i, j, k)", actuators)
    lo_i, hi_i = grid.i.min(), grid.i.max()
    lo_j, hi_j = grid.j.min(), grid.j.max()
    out = []
    for t in items:
        try:
            ok = len(t) == 3 and all(math.isfinite(float(x)) for x in t)
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise InputError(name, "triples (i, j, k) of three finite numbers", t)
        i, j, k = float(t[0]), float(t[1]), float(t[2])
        if k not in (1.0, 2.0, 3.0):
            raise InputError(name, "actuator type k = 1 (force z), 2 (torque x) or 3 "
                                   "(torque y) in every triple", tuple(t))
        triple = (_as_index(i), _as_index(j), int(k))
        if triple not in grid:
            raise InputError(name, f"grid positions (i, j) of the lattice, i in "
                                   f"[{lo_i:g}, {hi_i:g}] and j in [{lo_j:g}, {hi_j:g}] in "
                                   "steps of 1; this triple is off the grid", triple)
        out.append(triple)
    _check_distinct(out, name)
    return tuple(out)


def actuator_dofs(dof_map: DofMap, actuators, name: str = "actuators") -> np.ndarray:
    """Global DOF indices of the actuators (validated), in the order of the set."""
    acts = validate_actuators(dof_map, actuators, name)
    grid = actuator_grid(dof_map, name)
    return np.array([grid.dofs[grid.index(t)] for t in acts], dtype=int)


def placement_matrix(dof_map: DofMap, actuators, name: str = "actuators") -> np.ndarray:
    """Actuator placement matrix ``B = [e(i1,j1,k1), ..., e(ic,jc,kc)]`` (4.7, 4.8).

    Parameters
    ----------
    dof_map : DofMap
    actuators : str or sequence of (i, j, k)

    Returns
    -------
    ndarray, shape (n_dof, m)
        Column ``l`` is the unit vector of the DOF actuated by the ``l``-th actuator, so
        ``Q = B F`` maps actuator forces (lbf) and torques (lbf in) to generalised forces.
    """
    dofs = actuator_dofs(dof_map, actuators, name)
    B = np.zeros((dof_map.n_dof, dofs.size))
    B[dofs, np.arange(dofs.size)] = 1.0
    return B


def _check_c(modal: ModalModel, c, name: str = "c") -> int:
    if not (isinstance(c, (int, np.integer)) and not isinstance(c, bool)
            and 1 <= c <= modal.n_modes):
        raise InputError(name, f"a number of controlled modes from 1 to the {modal.n_modes} "
                               "modes computed", c)
    return int(c)


def participation_matrix(modal: ModalModel, B: np.ndarray, c: int) -> np.ndarray:
    """Mode participation matrix ``C = U_C^T B`` (4.9).

    Parameters
    ----------
    modal : ModalModel
        Mass-normalised modes ``U`` (2.63).
    B : ndarray, shape (n_dof, m)
        Placement matrix (4.8).
    c : int
        Number of controlled modes (the lowest ``c``).

    Returns
    -------
    ndarray, shape (c, m)
        Row ``r`` is mode ``r`` sampled at the actuated DOFs.
    """
    c = _check_c(modal, c)
    B = np.asarray(B, dtype=float)
    if B.ndim != 2 or B.shape[0] != modal.n_dof:
        raise InputError("B", f"a placement matrix with {modal.n_dof} rows (n_dof)",
                         f"shape {B.shape}")
    return modal.shapes[:, :c].T @ B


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


def _singular_values(C: np.ndarray) -> np.ndarray:
    """Singular values (batched); LAPACK's non-convergence is a :class:`SolverError`."""
    try:
        sv = np.linalg.svd(C, compute_uv=False)
    except np.linalg.LinAlgError as exc:
        raise SolverError(f"singular values of C = U_C^T B: {exc}") from exc
    if not np.all(np.isfinite(sv)):
        raise SolverError("singular values of C = U_C^T B are not finite")
    return sv


def _relative_singular_values(C: np.ndarray) -> np.ndarray:
    """Singular values of the column-equilibrated ``C``, over the largest (batched)."""
    norms = np.linalg.norm(C, axis=-2, keepdims=True)
    Cn = C / np.where(norms > 0, norms, 1.0)
    sv = _singular_values(Cn)
    top = sv[..., :1]
    return sv / np.where(top > 0, top, 1.0)


def numerical_rank(C: np.ndarray, rtol: float = RANK_RTOL) -> int:
    """Numerical rank of ``C`` judged on its column-equilibrated form (module doc)."""
    C = np.asarray(C, dtype=float)
    if C.size == 0:
        return 0
    if not np.any(C):
        return 0
    return int(np.sum(_relative_singular_values(C) > rtol))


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


def actuator_forces(C: np.ndarray, N: np.ndarray, actuators=None,
                    rtol: float = RANK_RTOL) -> np.ndarray:
    """Actuator forces from modal controls, ``F = C^-1 N_C`` (2.75).

    Parameters
    ----------
    C : ndarray, shape (c, c)
        Mode participation matrix ``U_C^T B`` (4.9).
    N : ndarray, shape (c,) or (c, n_t)
        Modal controls of the controlled modes, one column per time sample.
    actuators : sequence of (i, j, k), optional
        The set behind ``C``, named in the error when ``C`` is singular.
    rtol : float
        Rank threshold (module doc).

    Returns
    -------
    ndarray, shape of ``N``
        Forces (lbf) or torques (lbf in) of the actuators; computed by one LU solve for
        all samples.

    Raises
    ------
    InputError
        If ``C`` is singular (the set cannot realise independent modal controls) or the
        shapes do not match.
    """
    C = np.asarray(C, dtype=float)
    N = np.asarray(N, dtype=float)
    if C.ndim != 2 or C.shape[0] != C.shape[1]:
        raise InputError("C", "a square mode participation matrix (c x c)", f"shape {C.shape}")
    c = C.shape[0]
    if N.ndim not in (1, 2) or N.shape[0] != c:
        raise InputError("N", f"modal controls of shape ({c},) or ({c}, n_t)", f"shape {N.shape}")
    if numerical_rank(C, rtol) < c:
        what = format_actuators(actuators) if actuators is not None else "the actuator set"
        raise InputError("actuators", "a set whose mode participation matrix C = U_C^T B "
                                      "(4.9) is regular, so that F = C^-1 N (2.75) exists; "
                                      "C is singular for", what)
    return np.linalg.solve(C, N)


def residual_shapes(modal: ModalModel, c: int) -> np.ndarray:
    """``U_R``: the computed modes beyond the ``c`` controlled ones (2.70-2.72)."""
    c = _check_c(modal, c)
    return modal.shapes[:, c:]


def spillover(U_R: np.ndarray, B: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Control spillover into the residual modes, ``N_R = U_R^T B F`` (2.76).

    Parameters
    ----------
    U_R : ndarray, shape (n_dof, n_r)
        Residual (uncontrolled) mode shapes, e.g. :func:`residual_shapes`.
    B : ndarray, shape (n_dof, m)
        Placement matrix (4.8).
    F : ndarray, shape (m,) or (m, n_t)
        Actuator forces, e.g. from :func:`actuator_forces`.

    Returns
    -------
    ndarray, shape (n_r,) or (n_r, n_t)
        Modal forces the actuators exert on the residual modes.
    """
    U_R, B, F = (np.asarray(a, dtype=float) for a in (U_R, B, F))
    if U_R.ndim != 2 or B.ndim != 2 or U_R.shape[0] != B.shape[0]:
        raise InputError("U_R", f"residual shapes with {B.shape[0] if B.ndim == 2 else '?'} "
                                "rows (n_dof, as B)", f"shape {U_R.shape}")
    if F.ndim not in (1, 2) or F.shape[0] != B.shape[1]:
        raise InputError("F", f"actuator forces of shape ({B.shape[1]},) or "
                              f"({B.shape[1]}, n_t)", f"shape {F.shape}")
    return (U_R.T @ B) @ F


# ---------------------------------------------------------------------------- surveys


def _symmetric_index_sets(grid: ActuatorGrid, c: int) -> Iterator[tuple]:
    """Candidate-index tuples of every symmetric set of size ``c`` (4.11)."""
    off = [n for n in range(grid.size) if grid.i[n] > 0 and grid.mirror[n] >= 0]
    on = [n for n in range(grid.size) if grid.i[n] == 0]
    for p in range(c // 2 + 1):
        rest = c - 2 * p
        if rest > len(on):
            continue
        for P in itertools.combinations(off, p):
            paired = tuple(x for n in P for x in (n, int(grid.mirror[n])))
            for axis_set in itertools.combinations(on, rest):
                yield paired + axis_set


def enumerate_symmetric_sets(dof_map: DofMap, c: int) -> Iterator[tuple]:
    """Every symmetric actuator set (4.11) of size ``c`` on a lattice, lazily.

    A symmetric set is ``p`` mirrored off-axis pairs plus ``c - 2p`` on-axis actuators; the
    generator runs over ``p = 0, 1, ...`` and, for each, over every choice of pairs and
    on-axis actuators (each set once; pair members adjacent, ``(i, j, k)`` with ``i > 0``
    first).  On the Ch. VI lattice there are 8,676 sets of size 6.

    Yields
    ------
    tuple of (i, j, k)
    """
    if not (isinstance(c, (int, np.integer)) and c >= 1):
        raise InputError("c", "a set size >= 1", c)
    grid = actuator_grid(dof_map)
    for idx in _symmetric_index_sets(grid, int(c)):
        yield tuple(grid.triples[n] for n in idx)


def symmetric_index_sets(dof_map: DofMap, c: int) -> np.ndarray:
    """:func:`enumerate_symmetric_sets` as an int array of candidate indices (n_sets, c)."""
    grid = actuator_grid(dof_map)
    flat = np.fromiter(itertools.chain.from_iterable(_symmetric_index_sets(grid, int(c))),
                       dtype=np.int64)
    return flat.reshape(-1, int(c))


def batch_relative_sigma_min(modal: ModalModel, dof_map: DofMap | None, S: np.ndarray,
                             chunk: int = 200_000) -> np.ndarray:
    """Relative smallest singular value of the equilibrated ``C`` of many sets at once.

    Parameters
    ----------
    modal : ModalModel
    dof_map : DofMap, optional
        Default ``modal.dof_map``.
    S : int array, shape (n_sets, c)
        Sets as indices into ``actuator_grid(dof_map).triples``; ``c`` controlled modes.

    Returns
    -------
    ndarray, shape (n_sets,)
        ``sigma_min / sigma_max`` of ``U_C^T B D^-1`` for each set (the quantity
        :func:`numerical_rank` thresholds; ``<= RANK_RTOL`` means singular).
    """
    grid = actuator_grid(dof_map if dof_map is not None else modal.dof_map)
    S = _check_index_array(grid, S)
    c = _check_c(modal, int(S.shape[1]))
    Uc = modal.shapes[:, :c]
    out = np.empty(S.shape[0])
    for lo in range(0, S.shape[0], chunk):
        part = S[lo:lo + chunk]
        out[lo:lo + chunk] = _relative_singular_values(
            np.transpose(Uc[grid.dofs[part], :], (0, 2, 1)))[:, -1]
    return out


def index_dispositions(dof_map: DofMap | ActuatorGrid, S: np.ndarray) -> tuple[np.ndarray, ...]:
    """Vectorised :func:`disposition`: ``(pairs, unpaired, h, v)`` arrays for index sets ``S``."""
    grid = dof_map if isinstance(dof_map, ActuatorGrid) else actuator_grid(dof_map)
    return _index_dispositions(grid, _check_index_array(grid, S))


def _index_dispositions(grid: ActuatorGrid, S: np.ndarray) -> tuple[np.ndarray, ...]:
    """Vectorised :func:`disposition` over candidate-index sets ``S`` (n_sets, c)."""
    n_sets = S.shape[0]
    member = np.zeros((n_sets, grid.size), dtype=bool)
    member[np.arange(n_sets)[:, None], S] = True
    on = grid.i[S] == 0
    mirror = grid.mirror[S]
    has_mirror = (mirror >= 0) & member[np.arange(n_sets)[:, None], np.maximum(mirror, 0)]
    paired = ~on & has_mirror
    h = np.sum(on & (grid.k[S] != 3), axis=1)
    v = np.sum(on & (grid.k[S] == 3), axis=1)
    pairs = np.sum(paired, axis=1) // 2
    unpaired = np.sum(~on & ~has_mirror, axis=1)
    return pairs, unpaired, h, v


@dataclass(frozen=True)
class SetSurvey:
    """The Proposition (4.12), the report's conjecture and the generalised test over sets.

    Attributes
    ----------
    c : int
        Set size = controlled modes.
    s : int or None
        Symmetric modes among the controlled ones.
    symmetry : tuple of str
        Classes of the controlled modes.
    n_sets, n_symmetric, n_asymmetric : int
        Sets examined, split by (4.11).
    n_singular_symmetric, n_singular_asymmetric : int
        Of those, singular by the numerical rank.
    by_relation : dict
        For the symmetric sets, ``{"p+h<s": (sets, singular), "p+h=s": ..., "p+h>s": ...}``.
    n_proposition_violations : int
        Symmetric sets with ``p + h < s`` found regular (the Proposition says none).
    n_conjecture_counterexamples : int
        Sets the conjecture calls regular (asymmetric, or symmetric with ``p + h >= s``)
        that are singular; split in ``n_counter_gt`` (symmetric, ``p + h > s``),
        ``n_counter_eq`` (symmetric, ``p + h = s``) and ``n_counter_asymmetric``.
    n_forced, n_forced_regular : int
        Sets for which :func:`symmetry_forces_singular` holds, and those of them found
        regular (should be 0).
    n_accidental : int
        Singular sets that symmetry does not force (singular by another cause).
    examples : dict
        Up to ``max_examples`` sets (tuples of triples) for each of the keys
        ``"proposition_violation"``, ``"counter_gt"``, ``"counter_eq"``,
        ``"counter_asymmetric"``, ``"forced_regular"``, ``"accidental"``; each entry is
        ``(triples, relative sigma_min)``.
    by_disposition : tuple of tuple
        Rows ``(pairs, unpaired, h, v, n_sets, n_singular)``.
    max_singular_ratio, min_regular_ratio : float
        Largest relative ``sigma_min`` judged singular and smallest judged regular: the gap
        the rank threshold sits in (NaN when there is no such set).
    rank_tolerance : float
    seconds : float
        Wall time of the survey.
    """

    c: int
    s: int | None
    symmetry: tuple
    n_sets: int
    n_symmetric: int
    n_asymmetric: int
    n_singular_symmetric: int
    n_singular_asymmetric: int
    by_relation: dict
    n_proposition_violations: int
    n_conjecture_counterexamples: int
    n_counter_gt: int
    n_counter_eq: int
    n_counter_asymmetric: int
    n_forced: int
    n_forced_regular: int
    n_accidental: int
    examples: dict
    by_disposition: tuple
    max_singular_ratio: float
    min_regular_ratio: float
    rank_tolerance: float
    seconds: float


_EXAMPLE_KEYS = ("proposition_violation", "counter_gt", "counter_eq", "counter_asymmetric",
                 "forced_regular", "accidental")


def survey_sets(modal: ModalModel, dof_map: DofMap | None, sets, c: int | None = None,
                rtol: float = RANK_RTOL, max_examples: int = 10,
                chunk: int = 200_000) -> SetSurvey:
    """Test the Proposition (4.12), the conjecture and the generalised test over many sets.

    The participation matrices of all sets are formed by gathering rows of ``U_C`` and
    their ranks decided by one batched SVD per chunk (about 5 microseconds a 6 x 6 set).

    Parameters
    ----------
    modal : ModalModel
    dof_map : DofMap, optional
        Default ``modal.dof_map``.
    sets : array of int (n_sets, c), iterable of such arrays, or iterable of triple sets
        Sets as indices into ``actuator_grid(dof_map).triples`` (chunks allowed, for
        exhaustive surveys that do not fit in memory), or as sequences of triples.
    c : int, optional
        Set size; inferred from the sets when omitted.
    rtol : float
        Rank threshold (module doc).
    max_examples : int
        Examples kept per category.
    chunk : int
        Sets per batched SVD.

    Returns
    -------
    SetSurvey
    """
    t0 = time.perf_counter()
    dof_map = dof_map if dof_map is not None else modal.dof_map
    grid = actuator_grid(dof_map)
    chunks = _as_chunks(grid, sets, chunk)
    acc = None
    for S in chunks:
        if S.size == 0:
            continue
        if c is None:
            c = S.shape[1]
        if S.shape[1] != c:
            raise InputError("sets", f"sets of {c} actuators", f"a set of {S.shape[1]}")
        if acc is None:
            c = _check_c(modal, int(c))
            sym, s = controlled_symmetry(modal, c)
            Uc = modal.shapes[:, :c]
            acc = _Accumulator(c, s, sym, max_examples, grid)
        if np.any(np.diff(np.sort(S, axis=1), axis=1) == 0):
            raise InputError("sets", "sets of distinct actuators", "a set with a repeat")
        for lo in range(0, S.shape[0], chunk):
            part = S[lo:lo + chunk]
            C = np.transpose(Uc[grid.dofs[part], :], (0, 2, 1))
            rel = _relative_singular_values(C)[:, -1]
            acc.add(part, rel, rtol)
    if acc is None:
        raise InputError("sets", "at least one actuator set", sets)
    return acc.result(rtol, time.perf_counter() - t0)


def _as_chunks(grid: ActuatorGrid, sets, chunk: int) -> Iterator[np.ndarray]:
    if isinstance(sets, np.ndarray):
        yield _check_index_array(grid, sets)
        return
    buf = []
    for item in sets:
        if isinstance(item, np.ndarray) and item.ndim == 2:
            yield _check_index_array(grid, item)
            continue
        try:
            buf.append([grid.index(t) for t in item])
        except (KeyError, TypeError, IndexError) as exc:
            raise InputError("sets", "sets of triples (i, j, k) on the lattice", item) from exc
        if len(buf) >= chunk:
            yield np.array(buf, dtype=np.int64)
            buf = []
    if buf:
        if len({len(b) for b in buf}) != 1:
            raise InputError("sets", "sets of equal size", "sets of several sizes")
        yield np.array(buf, dtype=np.int64)


def _check_index_array(grid: ActuatorGrid, S: np.ndarray) -> np.ndarray:
    S = np.asarray(S)
    if S.ndim != 2 or not np.issubdtype(S.dtype, np.integer):
        raise InputError("sets", "an int array of candidate indices (n_sets, c)",
                         f"{S.dtype} array of shape {S.shape}")
    if S.size and (S.min() < 0 or S.max() >= grid.size):
        raise InputError("sets", f"candidate indices from 0 to {grid.size - 1}",
                         f"range [{S.min()}, {S.max()}]")
    return S


class _Accumulator:
    """Running counts of :func:`survey_sets` (internal)."""

    def __init__(self, c, s, sym, max_examples, grid):
        self.c, self.s, self.sym, self.max_examples, self.grid = c, s, sym, max_examples, grid
        self.counts = dict.fromkeys(("n", "n_sym", "sing_sym", "sing_asym", "prop_viol",
                                     "gt", "eq", "asym", "forced", "forced_reg",
                                     "accidental"), 0)
        self.rel = {"<": [0, 0], "=": [0, 0], ">": [0, 0]}
        self.examples = {k: [] for k in _EXAMPLE_KEYS}
        self.disp = {}
        self.max_sing = -np.inf
        self.min_reg = np.inf

    def _keep(self, key, S, rel, mask):
        room = self.max_examples - len(self.examples[key])
        if room <= 0:
            return
        for n in np.flatnonzero(mask)[:room]:
            self.examples[key].append((tuple(self.grid.triples[x] for x in S[n]),
                                       float(rel[n])))

    def add(self, S, rel, rtol):
        pairs, unpaired, h, v = _index_dispositions(self.grid, S)
        sing = rel <= rtol
        symm = unpaired == 0
        k = self.counts
        k["n"] += S.shape[0]
        k["n_sym"] += int(symm.sum())
        k["sing_sym"] += int((sing & symm).sum())
        k["sing_asym"] += int((sing & ~symm).sum())
        if np.any(sing):
            self.max_sing = max(self.max_sing, float(rel[sing].max()))
        if np.any(~sing):
            self.min_reg = min(self.min_reg, float(rel[~sing].min()))
        table = np.stack([pairs, unpaired, h, v, sing.astype(int)], axis=1)
        rows, cnt = np.unique(table, axis=0, return_counts=True)
        for row, n in zip(rows, cnt, strict=True):
            key = tuple(int(x) for x in row[:4])
            tot = self.disp.setdefault(key, [0, 0])
            tot[0] += int(n)
            tot[1] += int(n) * int(row[4])
        if self.s is None:
            return
        ph = pairs + h
        for sym_key, m in (("<", ph < self.s), ("=", ph == self.s), (">", ph > self.s)):
            mm = m & symm
            self.rel[sym_key][0] += int(mm.sum())
            self.rel[sym_key][1] += int((mm & sing).sum())
        viol = symm & (ph < self.s) & ~sing
        gt = symm & (ph > self.s) & sing
        eq = symm & (ph == self.s) & sing
        asym = ~symm & sing
        forced = (ph + unpaired < self.s) | (ph > self.s)
        k["prop_viol"] += int(viol.sum())
        k["gt"] += int(gt.sum())
        k["eq"] += int(eq.sum())
        k["asym"] += int(asym.sum())
        k["forced"] += int(forced.sum())
        k["forced_reg"] += int((forced & ~sing).sum())
        k["accidental"] += int((~forced & sing).sum())
        for key, mask in (("proposition_violation", viol), ("counter_gt", gt),
                          ("counter_eq", eq), ("counter_asymmetric", asym),
                          ("forced_regular", forced & ~sing), ("accidental", ~forced & sing)):
            self._keep(key, S, rel, mask)

    def result(self, rtol, seconds):
        k = self.counts
        known = self.s is not None
        rel = {f"p+h{op}s": tuple(v) for op, v in self.rel.items()} if known else {}
        disp = tuple(key + tuple(val) for key, val in sorted(self.disp.items()))
        return SetSurvey(
            c=self.c, s=self.s, symmetry=self.sym, n_sets=k["n"], n_symmetric=k["n_sym"],
            n_asymmetric=k["n"] - k["n_sym"], n_singular_symmetric=k["sing_sym"],
            n_singular_asymmetric=k["sing_asym"], by_relation=rel,
            n_proposition_violations=k["prop_viol"],
            n_conjecture_counterexamples=k["gt"] + k["eq"] + k["asym"],
            n_counter_gt=k["gt"], n_counter_eq=k["eq"], n_counter_asymmetric=k["asym"],
            n_forced=k["forced"], n_forced_regular=k["forced_reg"],
            n_accidental=k["accidental"],
            examples={key: tuple(v) for key, v in self.examples.items()},
            by_disposition=disp,
            max_singular_ratio=self.max_sing if np.isfinite(self.max_sing) else math.nan,
            min_regular_ratio=self.min_reg if np.isfinite(self.min_reg) else math.nan,
            rank_tolerance=float(rtol), seconds=float(seconds))


def survey_symmetric_sets(modal: ModalModel, dof_map: DofMap | None = None, c: int = 6,
                          rtol: float = RANK_RTOL, max_examples: int = 10) -> SetSurvey:
    """Test the Proposition (4.12) and the conjecture on every symmetric set of size ``c``.

    Exhaustive over :func:`enumerate_symmetric_sets`; on the Ch. VI lattice (8,676 sets of
    six) it takes a few hundredths of a second.
    """
    dof_map = dof_map if dof_map is not None else modal.dof_map
    S = symmetric_index_sets(dof_map, c)
    if S.size == 0:
        raise InputError("c", f"a size for which the lattice has symmetric sets (none of "
                              f"size {c})", c)
    return survey_sets(modal, dof_map, S, c, rtol, max_examples)


def sets_from_triples(dof_map: DofMap, sets: Iterable) -> np.ndarray:
    """Candidate-index array (n_sets, c) of sets given as triples (for :func:`survey_sets`)."""
    grid = actuator_grid(dof_map)
    return np.array([[grid.index(t) for t in validate_actuators(dof_map, E)] for E in sets],
                    dtype=np.int64)
