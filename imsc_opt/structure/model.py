"""The structural model handed to modal analysis: ``M``, ``K`` and an optional DOF map."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

#: DOF types, the report's third triple index ``k`` (Ch. IV): 1 = w (force along z),
#: 2 = theta_x (torque about x), 3 = theta_y (torque about y).
DOF_W, DOF_TX, DOF_TY = 1, 2, 3
DOF_NAMES = {DOF_W: "w", DOF_TX: "theta_x", DOF_TY: "theta_y"}


@dataclass(frozen=True)
class DofMap:
    """Where each degree of freedom sits.

    Attributes
    ----------
    node_ids : ndarray of int, shape (n_nodes,)
        Node numbers (the report's: grid nodes 1..(n_a+1)(n_b+1) row by row, eq. 2.61).
    coords : ndarray, shape (n_nodes, 2)
        In-plane coordinates ``(x, y)`` in inches, lattice centre at the origin, ``x`` along
        side a, ``y`` along side b (up, in the cable-supported configuration).
    grid : ndarray, shape (n_nodes, 2)
        The report's triple-index node coordinates ``(i, j)`` (Fig. 4.1) for grid nodes,
        NaN for nodes inside a member or on a cable.
    dof_node : ndarray of int, shape (n_dof,)
        Index (0-based, into ``node_ids``) of the node of each DOF.
    dof_type : ndarray of int, shape (n_dof,)
        Type of each DOF: 1 = w, 2 = theta_x, 3 = theta_y.
    """

    node_ids: np.ndarray
    coords: np.ndarray
    grid: np.ndarray
    dof_node: np.ndarray
    dof_type: np.ndarray

    @property
    def n_dof(self) -> int:
        return int(self.dof_node.size)

    def dof_index(self, node_id: int, dof_type: int) -> int:
        """Global DOF index of ``dof_type`` at node ``node_id`` (KeyError when absent)."""
        hits = np.flatnonzero(self.node_ids == node_id)
        if hits.size == 0:
            raise KeyError(f"no node {node_id}")
        idx = np.flatnonzero((self.dof_node == hits[0]) & (self.dof_type == dof_type))
        if idx.size == 0:
            raise KeyError(f"node {node_id} has no DOF of type {dof_type}")
        return int(idx[0])

    def grid_node(self, i: float, j: float) -> int:
        """Node id at triple-index grid position ``(i, j)`` (KeyError when off the grid)."""
        hit = np.flatnonzero(np.all(np.isclose(self.grid, [i, j]), axis=1))
        if hit.size == 0:
            raise KeyError(f"no grid node at (i, j) = ({i:g}, {j:g})")
        return int(self.node_ids[hit[0]])

    def mirror_permutation(self, tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray] | None:
        """DOF permutation and signs of the reflection ``x -> -x`` (eqs. 4.3, 4.4).

        Returns ``(perm, sign)`` such that the mirror image of a vector ``u`` is
        ``sign * u[perm]``: ``w`` and ``theta_x`` keep their sign, ``theta_y`` changes it.
        ``None`` when some node has no mirror partner.
        """
        xy = self.coords
        partner = np.empty(len(xy), dtype=int)
        for n, (x, y) in enumerate(xy):
            dist = np.hypot(xy[:, 0] + x, xy[:, 1] - y)
            hit = np.flatnonzero(dist <= tol * (1 + abs(x) + abs(y)))
            if hit.size != 1:
                return None
            partner[n] = hit[0]
        pairs = list(zip(self.dof_node.tolist(), self.dof_type.tolist()))
        lookup = {pair: k for k, pair in enumerate(pairs)}
        perm = np.empty(self.n_dof, dtype=int)
        for k, (nd, t) in enumerate(pairs):
            key = (int(partner[nd]), t)
            if key not in lookup:
                return None
            perm[k] = lookup[key]
        sign = np.where(self.dof_type == DOF_TY, -1.0, 1.0)
        return perm, sign


@dataclass(frozen=True)
class Structure:
    """A discretised structure ``M q'' + K q = Q`` (2.59).

    Attributes
    ----------
    M, K : scipy.sparse.csr_matrix, shape (n_dof, n_dof)
        Symmetric mass (positive definite) and stiffness (positive semi-definite) matrices,
        assembled as ``C^T M_d C`` and ``C^T K_d C`` (2.58-2.60).
    dof_map : DofMap or None
        Node and DOF layout; ``None`` for a loaded model without one.
    name : str
        Short label.
    info : dict
        Provenance: parameters used, configuration, file loaded from.
    """

    M: sp.csr_matrix
    K: sp.csr_matrix
    dof_map: DofMap | None = None
    name: str = "structure"
    info: dict = field(default_factory=dict)

    @property
    def n_dof(self) -> int:
        return int(self.M.shape[0])
