"""Where actuators can go on a lattice and the placement matrix ``B`` (4.8): the grid of
nodes and DOFs, validation of a set against it, the actuated DOFs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from imsc_opt.actuators.parsing import _as_index, _check_distinct, _key, parse_actuators
from imsc_opt.errors import InputError
from imsc_opt.structure.model import DOF_NAMES, DofMap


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


#: The last grids built, by the identity of their DOF map (an atlas point asks for its
#: case's grid six times; building it was ~2 % of the point's seconds).
_GRIDS: dict = {}


def actuator_grid(dof_map: DofMap | None, name: str = "actuators") -> ActuatorGrid:
    """The candidate actuators of a lattice (every ``w, theta_x, theta_y`` of a grid node).

    Nodes inside members or on cables have no triple index (Fig. 4.1) and carry no
    candidate.  Raises :class:`InputError` for a model without a DOF map.  The grid of
    the same DOF map object is built once (its arrays are made read-only).
    """
    if dof_map is None:
        raise InputError(name, "a structure with a DOF map (triple indices (i, j, k) need "
                               "the lattice grid; this model has none)")
    hit = _GRIDS.get(id(dof_map))
    if hit is not None and hit[0] is dof_map:
        return hit[1]
    grid = _build_grid(dof_map, name)
    for a in (grid.dofs, grid.nodes, grid.i, grid.j, grid.k, grid.mirror):
        a.flags.writeable = False
    if len(_GRIDS) >= 16:
        _GRIDS.clear()
    _GRIDS[id(dof_map)] = (dof_map, grid)
    return grid


def _build_grid(dof_map: DofMap, name: str) -> ActuatorGrid:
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
